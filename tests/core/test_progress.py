"""`sar_common.progress`: at a terminal a tqdm bar, elsewhere plain lines, few and complete."""

from __future__ import annotations

import io

from sar_common.progress import LineProgress, progress


class FakeClock:
    """A clock the test moves by hand (seconds)."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_log_gets_one_line_per_interval_and_one_at_the_end() -> None:
    out = io.StringIO()
    clock = FakeClock()
    bar = LineProgress(total=100, desc="victims", unit="victim", file=out, every_s=5.0,
                       clock=clock)
    for _ in range(99):
        clock.t += 0.25      # a line at 5, 10, 15 and 20 s, then the last at the end
        bar.update(1)
    bar.update(1)
    bar.close()
    bar.close()              # closing twice writes nothing more
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert len(lines) == 5
    assert lines[0] == "victims: 20/100 victim (20 %), 5 s, about 20 s left"
    assert lines[-1] == "victims: 100/100 victim (100 %), 25 s"


def test_not_a_terminal_means_lines_and_iteration_works() -> None:
    out = io.StringIO()
    got = list(progress(range(7), desc="maps", unit="map", file=out))
    assert got == list(range(7))
    assert out.getvalue() == "maps: 7/7 map (100 %), 0 s\n"


def test_a_terminal_gets_tqdm() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    bar = progress(total=3, desc="x", file=Tty())
    assert type(bar).__name__ == "tqdm"
    bar.close()


def test_a_postfix_is_shown_as_tqdm_shows_it() -> None:
    """tqdm's `set_postfix` (the training over random victims shows its find rates)."""
    out = io.StringIO()
    bar = LineProgress(total=10, desc="train", unit="ep", file=out, clock=FakeClock())
    bar.update(10)
    bar.set_postfix(found="0.91", false="0.02")
    bar.close()
    assert out.getvalue() == "train: 10/10 ep (100 %), 0 s (found=0.91, false=0.02)\n"
