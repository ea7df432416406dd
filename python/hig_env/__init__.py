"""hig_env: homotopic information gain for sparse active target tracking.

A Rust core (scenes and h-signatures, homotopic Gaussian-mixture beliefs, information gain,
an MCTS orienteering planner) behind a Gymnasium environment.
"""

from __future__ import annotations

from . import datasets, errors, experiment
from ._core import (
    Belief,
    HomotopicModel,
    Scene,
    __version__,
    crossing_probabilities,
    fit_gaussian_mixture,
    format_word,
    heatcube_nodes,
    parse_word,
    plan_heatcube,
)
from .errors import HigEnvError
from .experiment import run_experiment, summarize

__all__ = [
    "Belief",
    "HigEnvError",
    "HomotopicModel",
    "Scene",
    "__version__",
    "crossing_probabilities",
    "datasets",
    "errors",
    "experiment",
    "fit_gaussian_mixture",
    "format_word",
    "heatcube_nodes",
    "parse_word",
    "plan_heatcube",
    "run_experiment",
    "summarize",
]
