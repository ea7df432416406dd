"""The benchmark's reference policies by name: the one place a policy name is registered
(:data:`POLICY_NAMES`, :func:`make_policy`); a trained model is added by :mod:`.learned`."""

from __future__ import annotations

import gymnasium as gym

from ..errors import InvalidArgumentError
from ..policies import GreedyPolicy, MCTSPolicy, Policy, RandomPolicy

__all__ = ["DEFAULT_POLICIES", "POLICY_NAMES", "make_policy"]


#: The policies the benchmark runs by default (a ``--model`` adds the learned one).
DEFAULT_POLICIES = ("mcts-homotopic", "mcts-metric", "greedy", "random")


#: Names :func:`make_policy` accepts besides a loaded model.
POLICY_NAMES = (
    "mcts-homotopic",
    "mcts-metric",
    "mcts-paper-homotopic",
    "mcts-paper-metric",
    "exact-homotopic",
    "exact-metric",
    "greedy",
    "greedy-homotopic",
    "random",
)


def make_policy(name: str, env: gym.Env, *, iterations: int = 5000, seed: int = 0) -> Policy:
    """A reference policy by name (see :data:`POLICY_NAMES`): ``mcts-homotopic`` and
    ``mcts-metric`` (the tuned deterministic MCTS with either gain, ``iterations`` per
    replanning), ``mcts-paper-homotopic`` and ``mcts-paper-metric`` (the paper's Algorithm 1),
    ``exact-*`` (the exact OPTW planner), ``greedy`` (= ``greedy-homotopic``: follows the env's
    gain map) and ``random``; all seeded with ``seed``."""
    if name in ("mcts-paper-homotopic", "mcts-paper-metric"):
        gain = name.rsplit("-", 1)[1]
        return MCTSPolicy(
            env, gain=gain, planner="mcts", iterations=iterations, seed=seed, variant="paper"
        )
    if name in ("mcts-homotopic", "mcts-metric", "exact-homotopic", "exact-metric"):
        planner, gain = name.split("-")
        return MCTSPolicy(env, gain=gain, planner=planner, iterations=iterations, seed=seed)
    if name in ("greedy", "greedy-homotopic"):
        return GreedyPolicy(env)
    if name == "random":
        return RandomPolicy(env, seed=seed)
    raise InvalidArgumentError(f"unknown policy {name!r}; known: {', '.join(POLICY_NAMES)}")
