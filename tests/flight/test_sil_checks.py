"""`companion sil` refuses bad input before it starts any process (exit 2, nothing written)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from flight_support import FP2
from testkit import REPO, console_script

from companion.sil.checks import cell_policy_victim_problem, searcher_problem
from rf_world.mission import load_mission

SIL = [console_script("companion"), "sil"]


def _sil(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SIL, str(FP2), "--out", str(tmp_path / "runs"), *extra],
                          capture_output=True, text=True, cwd=REPO, timeout=120)


@pytest.mark.parametrize(("flags", "named"), [
    (("--victim", "55,38", "--speed", "100000"), "--speed 100000"),
    (("--victim", "55,38", "--searcher", "bogus"), "--searcher"),
    (("--victim", "55,38", "--searcher", "no_such_module_xyz:make"), "no_such_module_xyz"),
    (("--victim", "-5,5"), "--victim -5,5: outside the plan"),
    (("--victim", "55,38", "--policy", "no/such/q.npz"), "--policy no/such/q.npz"),
])
def test_bad_input_is_refused_before_anything_starts(tmp_path: Path, flags: tuple[str, ...],
                                                     named: str) -> None:
    done = _sil(tmp_path, *flags)
    assert done.returncode == 2, done.stderr
    assert named in done.stderr
    assert not (tmp_path / "runs").exists()  # no run directory: nothing was started


def test_a_cell_policy_is_refused_for_another_victim(tmp_path: Path,
                                                     policies: dict[str, Path]) -> None:
    policy = policies["floorplan2"]
    own = load_mission(FP2).victim.position
    assert own is not None
    assert cell_policy_victim_problem(str(policy), own, 2.0) is None
    problem = cell_policy_victim_problem(str(policy), (55.0, 38.0), 2.0)
    assert problem is not None and "cell policy" in problem and "--victims random" in problem
    done = _sil(tmp_path, "--policy", str(policy), "--victim", "55,38")
    assert done.returncode == 2 and "trained for the victim at" in done.stderr
    assert not (tmp_path / "runs").exists()


def test_every_searcher_kind_passes_the_check() -> None:
    from companion.search.kinds import SEARCHER_KINDS

    assert [k for k in SEARCHER_KINDS if searcher_problem(k) is not None] == []
    assert searcher_problem("companion.search.greedy:GreedyAscent") is None
