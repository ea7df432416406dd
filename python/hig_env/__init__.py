"""hig_env: homotopic information gain for sparse active target tracking.

A Rust core (scenes and h-signatures, homotopic Gaussian-mixture beliefs, information gain,
an MCTS orienteering planner) behind a Gymnasium environment.
"""

from __future__ import annotations

from . import errors, synthetic
from ._core import Scene, __version__, format_word, parse_word
from .errors import HigEnvError

__all__ = [
    "HigEnvError",
    "Scene",
    "__version__",
    "errors",
    "format_word",
    "parse_word",
    "synthetic",
]
