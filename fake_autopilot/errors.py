"""The fake_autopilot exception tree. Each carries its data as attributes."""

from __future__ import annotations

from sar_common.mav import links


class FakeAutopilotError(Exception):
    """Base of every error fake_autopilot raises on purpose."""


class LinkUrlError(FakeAutopilotError, links.LinkUrlError):
    """A `--link` URL that cannot be parsed: names the URL and what is wrong with it."""


class ConfigError(FakeAutopilotError, ValueError):
    """A contradictory or out-of-range option: names the option and the value."""

    def __init__(self, option: str, value: object, problem: str) -> None:
        self.option = option
        self.value = value
        self.problem = problem
        super().__init__(f"{option}: {problem} (got {value!r})")
