"""Logging set-up of the project's processes: verbose means our own loggers, not every library.

`-v` (or `--log-level DEBUG`) turns on DEBUG for the loggers under `PROJECT_LOGGERS` only; the
libraries keep INFO (matplotlib's font search, MAVSDK's and Zenoh's internals would otherwise
flood a flight's log), or the chosen level where that is quieter.
"""

from __future__ import annotations

import logging

__all__ = ["PROJECT_LOGGERS", "configure_logging", "parse_level"]

PROJECT_LOGGERS: tuple[str, ...] = ("companion", "rf_world", "fake_autopilot", "sar_common",
                                    "rf_receiver")


def parse_level(name: str) -> int:
    """`DEBUG`, `info`, `WARNING`, ... as a logging level; ValueError for anything else."""
    levels = logging.getLevelNamesMapping()
    try:
        return levels[name.strip().upper()]
    except KeyError:
        known = ", ".join(k for k in ("DEBUG", "INFO", "WARNING", "ERROR") if k in levels)
        raise ValueError(f"unknown log level {name!r} (expected one of {known})") from None


def configure_logging(process: str, level: int = logging.INFO) -> None:
    """Log to stderr as `<time> <process> <LEVEL> <message>`.

    The project's loggers get `level`; the root logger, and so every library, gets INFO or
    `level` if that is higher. Like `logging.basicConfig`, it adds no second handler to a root
    logger that already has one.
    """
    logging.basicConfig(level=max(level, logging.INFO),
                        format=f"%(asctime)s {process} %(levelname)s %(message)s")
    for name in PROJECT_LOGGERS:
        logging.getLogger(name).setLevel(level)
