"""hig_env: homotopic information gain for sparse active target tracking.

A Rust core (scenes and h-signatures, homotopic Gaussian-mixture beliefs, information gain,
an MCTS orienteering planner) behind a Gymnasium environment.
"""

from __future__ import annotations

import os as _os

# Before the compiled core is loaded: its allocator (mimalloc) reserves address space in
# arenas of 1 GiB by default, which a process limit near 1 GB (``ulimit -v``) refuses. Arenas
# of 64 MiB keep the reserve small (mimalloc grows them as it needs more); a value set in the
# environment is kept.
_os.environ.setdefault("MIMALLOC_ARENA_RESERVE", "64MiB")

# First: wraps the callables of _core so argument errors are InvalidArgumentError.
from . import (
    _core_arguments,  # noqa: F401
    datasets,
    envs,
    errors,
    experiment,
    gains,
    synthetic,
)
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
from .gains import GAINS
from .mlp import MLPPolicy
from .policies import GreedyPolicy, MCTSPolicy, RandomPolicy

__all__ = [
    "ENV_IDS",
    "GAINS",
    "GreedyPolicy",
    "MCTSPolicy",
    "MLPPolicy",
    "RandomPolicy",
    "Belief",
    "HigEnvError",
    "HomotopicModel",
    "Scene",
    "__version__",
    "crossing_probabilities",
    "datasets",
    "envs",
    "errors",
    "experiment",
    "fit_gaussian_mixture",
    "format_word",
    "gains",
    "heatcube_nodes",
    "parse_word",
    "plan_heatcube",
    "run_experiment",
    "summarize",
    "synthetic",
]


def _register_envs() -> None:
    """Register ``HomotopicTracking-{ATC,THOR,Sim3..Sim7}-v0`` with Gymnasium.

    The entry point wraps the env in :class:`hig_env.envs.EpisodeEnd`, a step limit that
    follows ``t_len`` (``gymnasium.make(id, t_len=T).spec.max_episode_steps`` is T), so no
    ``TimeLimit`` is registered."""
    from gymnasium.envs.registration import register, registry

    for name, scene in _ENV_IDS.items():
        env_id = f"HomotopicTracking-{name}-v0"
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="hig_env.envs.wrappers:make_tracking_env",
            vector_entry_point="hig_env.envs.vector:HomotopicTrackingVectorEnv",
            max_episode_steps=None,
            kwargs={"scene": scene},
        )


#: Registered env ids (suffix of ``HomotopicTracking-<name>-v0``) and their scenes.
_ENV_IDS = {
    "ATC": "atc",
    "THOR": "thor",
    "Sim3": "sim3",
    "Sim4": "sim4",
    "Sim5": "sim5",
    "Sim6": "sim6",
    "Sim7": "sim7",
}

#: The registered env ids.
ENV_IDS = [f"HomotopicTracking-{name}-v0" for name in _ENV_IDS]

_register_envs()
