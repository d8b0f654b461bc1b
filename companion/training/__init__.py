"""Offline tabular Q-learning on the simulated RF map (the paper's Algorithm 1 and `default`).

`train(config, mission)` is the library entry point; `companion train` is its command line.
"""

from companion.training.config import ALGORITHMS, TrainConfig
from companion.training.trainer import TrainResult, expectation_for, train
from companion.training.world import SimWorld

__all__ = ["ALGORITHMS", "SimWorld", "TrainConfig", "TrainResult", "expectation_for", "train"]
