"""The contracts in `sar_common`, each defined once: the action table, the grid alignment and
the YAML 1.2 float rule; and both mission readers (rf_world's and the flight's) agree on them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from testkit import REPO

from companion.flight.mission_file import FlightMission
from companion.training.trainer import grid_meta
from rf_world.grid import ACTIONS, HEADINGS_DEG, GridSpec
from rf_world.mission import load_mission
from sar_common.actions import ACTION_DXDY, ACTION_NAMES, N_ACTIONS, step_length_m
from sar_common.actions import HEADINGS_DEG as SHARED_HEADINGS
from sar_common.grid import align_grid
from sar_common.yaml12 import load_yaml


def test_action_table_is_design_section_2() -> None:
    assert ACTION_NAMES == ("N", "NE", "E", "SE", "S", "SW", "W", "NW") and N_ACTIONS == 8
    for a, (heading, (dx, dy)) in enumerate(zip(SHARED_HEADINGS, ACTION_DXDY, strict=True)):
        assert heading == 45.0 * a
        # The step points where the heading does (clockwise from north, x east, y north).
        rad = math.radians(heading)
        assert (dx, dy) == (round(math.sin(rad) / max(abs(math.sin(rad)), abs(math.cos(rad)))),
                            round(math.cos(rad) / max(abs(math.sin(rad)), abs(math.cos(rad)))))
        assert step_length_m(a, 2.0) == pytest.approx(2.0 * math.hypot(dx, dy))
    # rf_world's arrays are views of the one table, not a second one.
    assert ACTIONS.tolist() == [list(d) for d in ACTION_DXDY]
    assert HEADINGS_DEG.tolist() == list(SHARED_HEADINGS)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(w=st.floats(2.0, 120.0), h=st.floats(2.0, 120.0), s=st.sampled_from([0.5, 1.0, 2.5]),
       fx=st.floats(0.01, 0.99), fy=st.floats(0.01, 0.99))
def test_grid_is_aligned_with_the_start_and_inside_the_plan(w: float, h: float, s: float,
                                                            fx: float, fy: float) -> None:
    x0, y0 = fx * w, fy * h
    g = align_grid((w, h), s, (x0, y0))
    xs = g.origin_x + np.arange(g.nx) * s
    ys = g.origin_y + np.arange(g.ny) * s
    # Every centre strictly inside the plan, and no further one would be.
    eps = 1e-9
    assert xs[0] > 0 and xs[-1] < w and ys[0] > 0 and ys[-1] < h
    assert xs[0] - s < eps and xs[-1] + s > w - eps and ys[0] - s < eps and ys[-1] + s > h - eps
    # The take-off point is a whole number of steps from the origin: a cell centre.
    for origin, start in ((g.origin_x, x0), (g.origin_y, y0)):
        steps = (start - origin) / s
        assert abs(steps - round(steps)) < 1e-9


def test_yaml_12_floats() -> None:
    data = load_yaml("a: 2.4e9\nb: 5e-1\nc: '2.4e9'\nd: 1.5\ne: 3\nf: 1e\n")
    assert data == {"a": 2.4e9, "b": 0.5, "c": "2.4e9", "d": 1.5, "e": 3, "f": "1e"}
    assert isinstance(data["a"], float)
    # PyYAML's own SafeLoader (YAML 1.1) is unchanged: the rule is ours, not global.
    assert yaml.safe_load("a: 2.4e9") == {"a": "2.4e9"}


def test_both_mission_readers_agree_on_floats_and_the_grid(tmp_path: Path) -> None:
    """The flight's reader (no rf_world) and rf_world's read the same numbers and place the
    same grid, with an exponent float where YAML 1.1 would see a string."""
    text = (REPO / "missions" / "floorplan2.yaml").read_text()
    assert "spacing_m: 1.0" in text
    path = tmp_path / "exp.yaml"
    path.write_text(text.replace("spacing_m: 1.0", "spacing_m: 5e-1"))
    world, flight = load_mission(path), FlightMission.load(path)
    assert world.grid.spacing_m == flight.spacing_m == 0.5
    assert grid_meta(world) == flight.grid()
    spec = GridSpec.for_mission(world)
    g = flight.grid()
    assert (spec.origin_x, spec.origin_y, spec.nx, spec.ny) == (g.origin_x, g.origin_y,
                                                                g.nx, g.ny)
