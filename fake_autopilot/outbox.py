"""What the pure core hands its shell: messages per link, STATUSTEXTs, the heartbeat-now flag."""

from __future__ import annotations

from fake_autopilot.protocol import Msg, Severity

__all__ = ["STATUSTEXT_LEN", "Outbox"]

STATUSTEXT_LEN = 50


class Outbox:
    """Messages waiting to be sent: (link, or None for every link, Msg), in order.

    `heartbeat_now` asks the shell for an extra HEARTBEAT at once (after a mode change or
    arming, as the real autopilots do). `now_wall` is the wall time of the input being handled,
    for rate-limited STATUSTEXTs.
    """

    def __init__(self) -> None:
        self.items: list[tuple[int | None, Msg]] = []
        self.heartbeat_now = False
        self.now_wall = 0.0
        self._text_last: dict[str, float] = {}

    def send(self, msg: Msg, link: int | None = None) -> None:
        self.items.append((link, msg))

    def text(self, severity: Severity, text: str, *, key: str | None = None,
             every_s: float = 0.0) -> None:
        """STATUSTEXT to every link; `key`/`every_s` rate-limit repeats (wall seconds)."""
        if key is not None:
            last = self._text_last.get(key)
            if last is not None and self.now_wall - last < every_s:
                return
            self._text_last[key] = self.now_wall
        self.send(Msg("STATUSTEXT", {"severity": int(severity), "text": text[:STATUSTEXT_LEN]}))

    def forget_rate_limits(self) -> None:
        """A reboot: the next STATUSTEXT of every kind goes out."""
        self._text_last.clear()

    def drain(self) -> list[tuple[int | None, Msg]]:
        items, self.items = self.items, []
        return items
