"""Fixtures of the training and evaluation tests (helpers live in training_support.py)."""

from training_support import (  # noqa: F401  (pytest finds fixtures by name)
    directional_world,
    mission_file,
    wall_mission,
    wall_world,
)
