"""`--victim -5,5` is a value, not a flag (sar_common.argv)."""

from __future__ import annotations

from sar_common.argv import glue_values


def test_a_negative_coordinate_pair_is_glued_to_its_flag() -> None:
    argv = ["serve", "m.yaml", "--victim", "-5,5", "--victim", "3,-4", "--uav", "u"]
    assert glue_values(argv, ("--victim",)) == [
        "serve", "m.yaml", "--victim=-5,5", "--victim", "3,-4", "--uav", "u"]


def test_other_tokens_are_left_alone() -> None:
    argv = ["--victim", "--speed", "-5,5", "--speed", "-1.5e2,3"]
    assert glue_values(argv, ("--victim",)) == argv
    assert glue_values(["--victim", "-1.5e2,-3"], ("--victim",)) == ["--victim=-1.5e2,-3"]
