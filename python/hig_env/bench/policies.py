"""The benchmark's reference policies by name: the one place a policy name is registered
(:data:`POLICY_NAMES`, :func:`make_policy`); a trained model is added by :mod:`.learned`."""

from __future__ import annotations

import gymnasium as gym

from .. import params
from ..errors import InvalidArgumentError
from ..experiment_cli import bench_name
from ..gains import GAINS, check_gain
from ..policies import GreedyPolicy, MCTSPolicy, Policy, RandomPolicy

__all__ = [
    "DEFAULT_POLICIES",
    "POLICY_NAMES",
    "check_policy",
    "experiment_method_error",
    "make_policy",
]


#: The policies the benchmark runs by default (a ``--model`` adds the learned one).
DEFAULT_POLICIES = ("mcts-homotopic", "mcts-metric", "mcts-trajectory", "greedy", "random")


#: Names :func:`make_policy` accepts besides a loaded model.
POLICY_NAMES = (
    *(f"{planner}-{gain}" for planner in ("mcts", "mcts-paper", "exact") for gain in GAINS),
    "greedy",
    "greedy-homotopic",
    "random",
)


def check_policy(name: str) -> str:
    """``name`` if it names a reference policy: one of :data:`POLICY_NAMES`, or a planner with
    a weighted gain (``mcts-trajectory:1:0.1``, ``exact-hybrid:0.3``); else an
    :class:`InvalidArgumentError` listing the known names, or saying that a name ending in
    ``@experiment`` is the ``experiment`` command's."""
    if name in POLICY_NAMES:
        return name
    wrong_command = experiment_method_error(name)
    if wrong_command is not None:
        raise InvalidArgumentError(wrong_command)
    for planner in ("mcts-paper", "mcts", "exact"):
        gain = name.removeprefix(f"{planner}-") if name.startswith(f"{planner}-") else None
        if gain is not None and ":" in gain:
            try:
                check_gain("policy gain", gain)
            except InvalidArgumentError:
                break
            return name
    import difflib

    near = difflib.get_close_matches(name, POLICY_NAMES, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    raise InvalidArgumentError(
        f"unknown policy {name!r}{hint}; known: {', '.join(POLICY_NAMES)}, and a planner with "
        "a weighted gain such as 'mcts-trajectory:1:0.1'"
    )


def experiment_method_error(name: str) -> str | None:
    """The message for ``name`` if it is the ``experiment`` command's name of a reference
    policy (``mcts-homotopic@experiment``): that method runs under the paper protocol, not
    through the env; ``None`` for any other name."""
    same = bench_name(name)
    if same is None:
        return None
    try:
        check_policy(same)
    except InvalidArgumentError:
        return None
    return (
        f"policy {name!r} is a method of the experiment protocol: run it with `python -m "
        f"hig_env experiment`; bench runs the same planner through the env as {same!r} "
        "(docs/DESIGN.md section 11.1)"
    )


def make_policy(
    name: str, env: gym.Env, *, iterations: int = params.default("iterations"), seed: int = 0
) -> Policy:
    """A reference policy by name (see :data:`POLICY_NAMES`): ``mcts-<gain>`` for every gain
    of :data:`hig_env.GAINS` (the tuned deterministic MCTS, ``iterations`` per replanning),
    ``mcts-paper-<gain>`` (the paper's Algorithm 1),
    ``exact-*`` (the exact OPTW planner), ``greedy`` (= ``greedy-homotopic``: follows the
    homotopic gain map, whatever the env's reward) and ``random``; all seeded with ``seed``."""
    check_policy(name)
    if name.startswith("mcts-paper-"):
        gain = name.removeprefix("mcts-paper-")
        return MCTSPolicy(
            env, gain=gain, planner="mcts", iterations=iterations, seed=seed, variant="paper"
        )
    if name.split("-")[0] in ("mcts", "exact"):
        planner, gain = name.split("-", 1)
        return MCTSPolicy(env, gain=gain, planner=planner, iterations=iterations, seed=seed)
    if name in ("greedy", "greedy-homotopic"):
        return GreedyPolicy(env, gain="homotopic")
    if name == "random":
        return RandomPolicy(env, seed=seed)
    raise InvalidArgumentError(f"unknown policy {name!r}; known: {', '.join(POLICY_NAMES)}")
