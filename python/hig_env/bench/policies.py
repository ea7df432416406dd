"""The benchmark's reference policies by name: the one place a policy name is registered
(:data:`POLICY_NAMES`, :func:`make_policy`); a trained model is added by :mod:`.learned`."""

from __future__ import annotations

import gymnasium as gym

from ..errors import InvalidArgumentError
from ..gains import GAINS
from ..policies import GreedyPolicy, MCTSPolicy, Policy, RandomPolicy

__all__ = ["DEFAULT_POLICIES", "POLICY_NAMES", "make_policy"]


#: The policies the benchmark runs by default (a ``--model`` adds the learned one).
DEFAULT_POLICIES = ("mcts-homotopic", "mcts-metric", "mcts-trajectory", "greedy", "random")


#: Names :func:`make_policy` accepts besides a loaded model.
POLICY_NAMES = (
    *(f"{planner}-{gain}" for planner in ("mcts", "mcts-paper", "exact") for gain in GAINS),
    "greedy",
    "greedy-homotopic",
    "random",
)


def make_policy(name: str, env: gym.Env, *, iterations: int = 5000, seed: int = 0) -> Policy:
    """A reference policy by name (see :data:`POLICY_NAMES`): ``mcts-<gain>`` for every gain
    of :data:`hig_env.GAINS` (the tuned deterministic MCTS, ``iterations`` per replanning),
    ``mcts-paper-<gain>`` (the paper's Algorithm 1),
    ``exact-*`` (the exact OPTW planner), ``greedy`` (= ``greedy-homotopic``: follows the env's
    gain map) and ``random``; all seeded with ``seed``."""
    if name in POLICY_NAMES and name.startswith("mcts-paper-"):
        gain = name.removeprefix("mcts-paper-")
        return MCTSPolicy(
            env, gain=gain, planner="mcts", iterations=iterations, seed=seed, variant="paper"
        )
    if name in POLICY_NAMES and name.split("-")[0] in ("mcts", "exact"):
        planner, gain = name.split("-", 1)
        return MCTSPolicy(env, gain=gain, planner=planner, iterations=iterations, seed=seed)
    if name in ("greedy", "greedy-homotopic"):
        return GreedyPolicy(env)
    if name == "random":
        return RandomPolicy(env, seed=seed)
    raise InvalidArgumentError(f"unknown policy {name!r}; known: {', '.join(POLICY_NAMES)}")
