"""Reference policies that act through a tracking env's own action interface.

Each policy is built on an env (a ``gymnasium.make`` result or the bare env) and maps the
current observation and info to an action of that env's action space, so MCTS, greedy,
random and learned agents are compared on exactly the same env. Call :meth:`Policy.reset`
after every ``env.reset`` (or use :func:`run_episode`).
"""

from __future__ import annotations

import copy
from typing import Any, cast

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from . import _core, params
from .errors import InvalidArgumentError
from .gains import check_gain

__all__ = ["GreedyPolicy", "MCTSPolicy", "Policy", "RandomPolicy", "run_episode"]


class Policy:
    """Base class: holds the env, its core and its action mode."""

    #: Whether :meth:`act` reads the observation. :func:`run_episode` lets the env skip
    #: writing the steps' observations (and their expected-gain maps) for a policy that does
    #: not; rewards, info and metrics are the same.
    reads_observation: bool = True

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self.base = cast(Any, getattr(env, "unwrapped", None))
        if not hasattr(self.base, "core") or not hasattr(self.base, "model"):
            raise InvalidArgumentError(
                f"env must be a hig_env tracking env (gymnasium.make of a HomotopicTracking id), "
                f"got {env!r:.80}"
            )
        self.core = self.base.core
        self.discrete = self.base.model.action_mode == "discrete"
        self.speed = float(self.base.model.robot_speed)

    def reset(self) -> None:
        """Forget the previous episode (call after ``env.reset``)."""

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        """The action for the current state."""
        raise NotImplementedError

    def __call__(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        return self.act(obs, info)

    def _move(self, target: tuple[float, float] | None, sense: bool) -> Any:
        """Action that moves straight toward ``target`` (None: stay) and senses or not."""
        rx, ry = self.core.robot
        delta = np.zeros(2) if target is None else np.array([target[0] - rx, target[1] - ry])
        if self.discrete:
            m = _core.nearest_heading(float(delta[0]), float(delta[1]), 0.5 * self.speed)
            return np.int64(_core.encode_action(m, bool(sense)))
        v = delta / self.speed
        n = float(np.hypot(*v))
        if n > 1.0:
            v = v / n
        return np.array([v[0], v[1], 1.0 if sense else -1.0], dtype=np.float32)


class RandomPolicy(Policy):
    """Uniformly random actions from a private copy of the action space. With a ``seed``, the
    space is reseeded at every :meth:`reset` from ``(seed, the env's episode seed)``, so an
    episode's actions depend on that episode alone (and episodes can run in any order or
    process); without one it draws from fresh OS entropy."""

    reads_observation = False

    def __init__(self, env: gym.Env, seed: int | None = None) -> None:
        super().__init__(env)
        self.space = copy.deepcopy(env.action_space)
        self.seed = None if seed is None else params.check("seed", seed)
        self.space.seed(self.seed)

    def reset(self) -> None:
        if self.seed is not None:
            ss = np.random.SeedSequence([int(self.seed), int(self.core.episode_seed)])
            self.space.seed(int(ss.generate_state(1, np.uint64)[0]))

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        return self.space.sample()


class GreedyPolicy(Policy):
    """Move toward the best cell of the current expected-gain map (the gain of sensing at
    t + 1), and sense when the gain at the grid cell nearest to where the robot will be is at
    least ``sense_threshold`` times the map's maximum (and the maximum is above ``min_gain``).
    ``gain`` names the map's gain (None: the env's, that of its ``reward_mode``); another gain
    than the env's is read from a twin env (:class:`hig_env.observer.OwnObservation`)."""

    def __init__(
        self,
        env: gym.Env,
        sense_threshold: float = params.default("sense_threshold"),
        min_gain: float = params.default("min_gain"),
        gain: str | None = None,
    ) -> None:
        super().__init__(env)
        from .observer import OwnObservation

        trained = {} if gain is None else {"reward_mode": check_gain("gain", gain)}
        self.own = OwnObservation(env, trained, "greedy")
        self.reads_observation = self.own.reads_env_observation
        self._gain_core = self.own.observer.twin.core if self.own.observer else self.core
        self.sense_threshold = params.check("sense_threshold", sense_threshold)
        self.min_gain = params.check("min_gain", min_gain)
        scene = self.base.model.scene
        xs, ys = np.asarray(scene.grid_x), np.asarray(scene.grid_y)
        gx, gy = np.meshgrid(xs, ys)
        self._cells = np.c_[gx.ravel(), gy.ravel()]
        self._active = np.asarray(scene.grid_mask).ravel()

    def reset(self) -> None:
        self.own.reset()

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        self.own(obs)
        return self.own.record(self._greedy())

    def _greedy(self) -> Any:
        g = np.asarray(self._gain_core.gain_map(), dtype=float).ravel()
        g = np.where(self._active, g, 0.0)
        best = float(g.max()) if g.size else 0.0
        if best <= self.min_gain:
            return self._move(None, False)
        target = self._cells[int(np.argmax(g))]
        rx, ry = self.core.robot
        delta = target - np.array([rx, ry])
        dist = float(np.hypot(*delta))
        nxt = np.array([rx, ry]) + (delta if dist <= self.speed else delta * self.speed / dist)
        act = np.flatnonzero(self._active)
        near = act[int(np.argmin(np.sum((self._cells[act] - nxt) ** 2, axis=1)))]
        sense = bool(g[near] >= self.sense_threshold * best)
        return self._move((float(target[0]), float(target[1])), sense)


class MCTSPolicy(Policy):
    """The receding-horizon OPTW planner (docs/DESIGN.md section 9) acting through the env.

    At the start and after every measurement it asks the core for a plan from the current
    belief (heatcube of ``gain``, nodes above ``threshold`` of its maximum, ``planner`` =
    ``"mcts"`` with ``iterations`` per call or ``"exact"``) and travels straight to the plan's
    first node, sensing only at that node's time. ``variant`` selects the MCTS settings:
    ``"tuned"`` (default; a deterministic search with best-first expansion of the immediate
    successors and greedy rollouts, not the paper's) or ``"paper"`` (Algorithm 1 as
    published: random expansion over every reachable node, uniformly random rollouts,
    best-mean root child); it is ignored by ``"exact"``. In continuous mode the velocity points at
    the node (capped at the robot's speed), so the robot arrives exactly as the planner's
    straight-line travel does; in discrete mode it takes the heading nearest to the node's
    direction (staying when within half a step). When no node is reachable it stays without
    sensing until the episode ends. The planner's generator at time t is derived from
    ``(seed, t)``, so the policy is deterministic. ``replan="step"`` plans again at every step
    instead (the receding horizon at its shortest): the action is then a function of the
    current state alone, which makes the policy an expert that can label any state, as
    imitation learning needs (:mod:`hig_env.imitation`). ``heatcube="env"`` plans on the
    heatcube the env already holds for its node view (``node_map=True``, the cube of the last
    measurement, of the reward's gain, which must be ``gain``), so that planning at every step
    costs the search alone; ``"fresh"`` (default) builds it from the belief at every plan.
    """

    def __init__(
        self,
        env: gym.Env,
        gain: str = params.default("gain"),
        planner: str = params.default("planner"),
        iterations: int = params.default("iterations"),
        threshold: float = params.default("threshold"),
        seed: int = params.default("seed"),
        variant: str = params.default("variant"),
        replan: str = params.default("replan"),
        heatcube: str = params.default("heatcube"),
    ) -> None:
        super().__init__(env)
        self.replan = params.check("replan", replan)
        heatcube = params.check("heatcube", heatcube)
        # The planner reads the core's belief; only the env's heatcube goes through its view.
        self.reads_observation = heatcube == "env"
        self._plan = self.core.plan_on_view if heatcube == "env" else self.core.plan
        gain, planner, variant = (
            params.check("gain", gain),
            params.check("planner", planner),
            params.check("variant", variant),
        )
        self.gain, self.planner, self.variant = gain, planner, variant
        #: The core's planner name: ``"exact"``, ``"mcts"`` (tuned) or ``"mcts-paper"``.
        self.planner_name = params.planner_name(planner, variant)
        self.iterations = params.check("iterations", iterations)
        self.threshold = params.check("threshold", threshold)
        self.seed = params.check("seed", seed)
        self.target: tuple[float, float, int, float] | None = None
        self._replan = True
        self.nodes: list[tuple[float, float, int, float]] = []

    def reset(self) -> None:
        self.target = None
        self._replan = True
        self.nodes = []

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        t = self.core.t
        if (
            self._replan
            or self.replan == "step"
            or (self.target is not None and self.target[2] <= t)
        ):
            self.target = self._plan(
                self.gain, self.planner_name, self.iterations, self.seed, self.threshold
            )
            self._replan = False
            if self.target is not None:
                self.nodes.append(self.target)
        if self.target is None:
            return self._move(None, False)
        x, y, t_node, _ = self.target
        sense = t + 1 == t_node
        if sense:
            self._replan = True
        return self._move((x, y), sense)


def run_episode(
    env: gym.Env,
    policy: Policy,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
) -> tuple[float, dict[str, Any]]:
    """Run one episode of ``policy`` in ``env``; the total reward and the last info. For a
    policy that does not read the observation (:attr:`Policy.reads_observation`), the env's
    steps skip writing it."""
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    core = policy.core
    blind = not policy.reads_observation and core.observe
    total, done = 0.0, False
    try:
        core.set_observe(not blind)
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs, info))
            total += float(r)
            done = term or trunc
    finally:
        if blind:
            core.set_observe(True)
    return total, info
