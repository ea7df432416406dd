"""The learning-curve figure of a training run (``learning_curve.png`` of
``baselines/train.py`` and ``baselines/rllib_train.py``): the episode return against env
steps on the left, the success rate and the measurements per episode (a second axis) on the
right."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["TrainingProgress", "plot_training_curve"]


@dataclass
class TrainingProgress:
    """Training episodes' statistics at env steps ``steps``: success rate in percent and
    measurements per episode, each over the window named by ``window`` (``"rolling 100"``)."""

    steps: npt.NDArray[np.float64]
    success_pct: npt.NDArray[np.float64]
    measurements: npt.NDArray[np.float64]
    window: str
    #: The matplotlib line format (``"-"``, or ``"o-"`` for a point per iteration).
    style: str = "-"


def plot_training_curve(
    path: str | os.PathLike[str],
    title: str,
    draw_returns: Callable[[Any], None],
    progress: TrainingProgress | None,
) -> Path:
    """Write the figure to ``path``: ``draw_returns(ax)`` draws the returns (with labels for
    the legend) on the left axes; ``progress`` (None: left empty) the right panel."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.8), dpi=110)
    FigureCanvasAgg(fig)
    ax1 = fig.add_subplot(1, 2, 1)
    ax2 = fig.add_subplot(1, 2, 2)
    draw_returns(ax1)
    if progress is not None:
        p = progress
        ax2.plot(p.steps, p.success_pct, p.style, ms=3, color="tab:green", lw=1.2)
        ax2.set_ylabel(f"success % ({p.window})", fontsize=8, color="tab:green")
        ax2.set_ylim(0, 105)
        ax3 = ax2.twinx()
        ax3.plot(p.steps, p.measurements, p.style, ms=3, color="tab:purple", lw=1.2)
        ax3.set_ylabel("measurements per episode", fontsize=8, color="tab:purple")
        ax3.tick_params(labelsize=7)
    for ax in (ax1, ax2):
        ax.set_xlabel("env steps", fontsize=8)
        ax.tick_params(labelsize=7)
    ax1.set_ylabel("episode return", fontsize=8)
    ax1.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)
