"""Progress of long work that stays readable whatever the output goes to.

At a terminal, a tqdm bar (carriage returns redraw it in place). Anywhere else (a log file, CI,
a pipe) carriage returns would pile up into one huge line, so `progress` writes a plain line
instead, at most one per `every_s` seconds and one at the end:
`<desc>: 40/120 units (33 %), 12 s, about 24 s left`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import IO, Any, TypeVar

__all__ = ["LineProgress", "progress"]

T = TypeVar("T")


class LineProgress:
    """A progress bar's interface (`update`, `close`, iteration, `with`), as plain lines."""

    def __init__(self, *, total: int | None, desc: str, unit: str, file: IO[str],
                 every_s: float = 5.0, iterable: Iterable[Any] | None = None,
                 clock: Any = time.monotonic) -> None:
        self.total = total
        self.desc = desc
        self.unit = unit
        self.n = 0
        self._file = file
        self._every_s = every_s
        self._iterable = iterable
        self._clock = clock
        self._t0 = clock()
        self._last = self._t0
        self._closed = False
        self._written_n = -1
        self._postfix = ""

    def update(self, n: int = 1) -> None:
        self.n += n
        now = self._clock()
        if now - self._last >= self._every_s:
            self._last = now
            self._write(now)

    def set_postfix(self, **fields: Any) -> None:
        """Figures shown after the count on the next line (tqdm's `set_postfix`)."""
        self._postfix = ", ".join(f"{k}={v}" for k, v in fields.items())

    def close(self) -> None:
        """The last line (unless the last update just wrote it)."""
        if not self._closed:
            self._closed = True
            if self.n != self._written_n:
                self._write(self._clock())

    def _write(self, now: float) -> None:
        self._written_n = self.n
        elapsed = now - self._t0
        line = f"{self.desc}: {self.n}"
        if self.total:
            line += f"/{self.total} {self.unit} ({100 * self.n / self.total:.0f} %)"
        else:
            line += f" {self.unit}"
        line += f", {elapsed:.0f} s"
        if self.total and 0 < self.n < self.total:
            line += f", about {elapsed * (self.total - self.n) / self.n:.0f} s left"
        if self._postfix:
            line += f" ({self._postfix})"
        print(line, file=self._file, flush=True)

    def __iter__(self) -> Iterator[Any]:
        if self._iterable is None:
            raise TypeError("this progress wraps no iterable")
        try:
            for item in self._iterable:
                yield item
                self.update(1)
        finally:
            self.close()

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress(iterable: Iterable[T] | None = None, *, total: int | None = None, desc: str,
             unit: str = "it", file: IO[str] | None = None, leave: bool = True,
             every_s: float = 5.0) -> Any:
    """A tqdm bar on a terminal, else a `LineProgress`; use it as tqdm is used."""
    stream = sys.stderr if file is None else file
    if total is None and iterable is not None and hasattr(iterable, "__len__"):
        total = len(iterable)  # type: ignore[arg-type]
    isatty = getattr(stream, "isatty", None)
    if callable(isatty) and isatty():
        from tqdm import tqdm

        return tqdm(iterable, total=total, desc=desc, unit=unit, file=stream, leave=leave)
    return LineProgress(total=total, desc=desc, unit=unit, file=stream, every_s=every_s,
                        iterable=iterable)
