"""Learning-curve PNGs: steps and return per episode (one victim), find rates (random victims)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["plot_find_rates", "plot_learning_curve"]


def _moving_average(x: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    window = max(1, min(window, x.size))
    c = np.cumsum(np.insert(x.astype(np.float64), 0, 0.0))
    return (c[window:] - c[:-window]) / window


def plot_learning_curve(steps: NDArray[np.int32], returns: NDArray[np.float64],
                        found: NDArray[np.bool_], path: str | Path, title: str = "") -> Path:
    """Write a two-panel PNG (steps per episode, return per episode) to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = steps.size
    window = max(1, n // 100)
    ep = np.arange(n)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for ax, y, label in ((ax1, steps.astype(float), "steps"), (ax2, returns, "return (dB)")):
        ax.plot(ep, y, lw=0.3, alpha=0.35, color="tab:blue")
        ma = _moving_average(y, window)
        ax.plot(ep[window - 1:], ma, lw=1.2, color="tab:red", label=f"mean of {window}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax1.legend(loc="upper right", fontsize=8)
    ax2.set_xlabel(f"episode (victim found in {found.mean():.1%} of episodes)")
    if title:
        ax1.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_find_rates(outcomes: NDArray[np.int8], path: str | Path) -> Path:
    """Training over random victims: moving rates of true and false finds per episode
    (`outcomes`: 1 found, -1 false find, 0 neither)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = max(1, min(200, len(outcomes) // 10))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(_moving_average((outcomes == 1).astype(np.float64), w), label="found")
    ax.plot(_moving_average((outcomes == -1).astype(np.float64), w), label="false find")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"rate (moving mean of {w})")
    ax.set_ylim(0, 1)
    ax.legend()
    ax.set_title("training over random victims")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
