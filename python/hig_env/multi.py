"""Several robots tracking several pedestrians: a PettingZoo ``ParallelEnv`` on the Rust core.

:func:`parallel_env` builds :class:`MultiTrackingEnv`; :func:`env` is its AEC form
(PettingZoo's ``parallel_to_aec``); :func:`make` builds a registered id of :data:`MULTI_IDS`
(``HomotopicTracking-Multi-<Scene>-v0``, 2 robots and 3 targets by default).

One episode replays ``n_targets`` pedestrians of the split at once (chosen by the seed, or
``options={"targets": [...]}``), each with its own homotopic belief. Every robot (agent
``robot_<i>``) has the single env's action space and a per-robot observation: the single
env's fields once per target (class belief, predicted position and covariance, ...), the gain
map summed over targets, its own position and the other robots' positions (layout:
``hig_env::env::multi::layout``). A sensing robot measures every target, each target's
detection drawn independently. With ``reward="team"`` every robot receives the team reward
(the realised gains of all measurements minus the measurement costs); with
``reward="agent"`` each its own. With one robot and one target the env is the single env,
bit for bit, for the same seed and actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import logger as gym_logger
from gymnasium import spaces
from gymnasium.utils import seeding

from . import _core, params
from .envs import _build
from .errors import (
    InvalidActionError,
    InvalidArgumentError,
    MissingDependencyError,
    ResetNeededError,
    short_repr,
)

try:
    from pettingzoo import ParallelEnv
    from pettingzoo.utils.conversions import parallel_to_aec
    from pettingzoo.utils.wrappers import BaseWrapper
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise MissingDependencyError(
        "hig_env.multi needs PettingZoo: pip install 'hig-env[multi]'"
    ) from e

__all__ = [
    "MULTI_IDS",
    "MultiTrackingEnv",
    "env",
    "make",
    "parallel_env",
]

#: Registered multi ids and their scenes (every scene with a single-env id).
_MULTI_SCENES = {
    "ATC": "atc",
    "THOR": "thor",
    "Sim3": "sim3",
    "Sim4": "sim4",
    "Sim5": "sim5",
    "Sim6": "sim6",
    "Sim7": "sim7",
}

#: The registered multi-robot env ids.
MULTI_IDS = [f"HomotopicTracking-Multi-{name}-v0" for name in _MULTI_SCENES]

#: Defaults of the registered ids (the core's parameter table).
DEFAULT_ROBOTS, DEFAULT_TARGETS = params.default("n_robots"), params.default("n_targets")

Obs = dict[str, npt.NDArray[np.float32]] | npt.NDArray[np.float32]


class MultiTrackingEnv(ParallelEnv):
    """``n_robots`` robots tracking ``n_targets`` pedestrians (see the module docs).

    ``reset(options={"targets": [i, ...]})`` replays the given trajectories of the split
    (``n_targets`` distinct indices); other option keys are ignored, as PettingZoo's API test
    requires. Arguments are the single env's (:class:`hig_env.envs.HomotopicTrackingEnv`, the
    model and episode ones as keywords) plus
    ``n_robots``, ``n_targets`` and ``reward`` (``"team"`` or ``"agent"``), all with the
    defaults of the core's parameter table (:mod:`hig_env.params`). Terminated for every robot
    at t = T - 1; the last ``infos`` hold each target's metrics
    (``infos[agent]["targets_metrics"]``, one dict per target as the single env's).
    ``render_mode="rgb_array"`` or ``"human"`` draws the team (:meth:`render`; the team's gain
    map too unless ``render_gain_map=False``).
    """

    metadata: dict[str, Any] = {
        "name": "homotopic_tracking_multi_v0",
        "render_modes": list(params.choices("render_mode")),
        "render_fps": 8,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scene: str = params.default("scene"),
        n_robots: int = params.default("n_robots"),
        n_targets: int = params.default("n_targets"),
        reward: str = params.default("reward"),
        render_mode: str | None = params.default("render_mode"),
        render_gain_map: bool = params.default("render_gain_map"),
        **env_kwargs: Any,
    ) -> None:
        self._init_kwargs = dict(
            scene=scene,
            n_robots=n_robots,
            n_targets=n_targets,
            reward=reward,
            render_mode=render_mode,
            render_gain_map=render_gain_map,
            **env_kwargs,
        )
        render_mode = params.check("render_mode", render_mode)
        n_robots = params.check("n_robots", n_robots)
        n_targets = params.check("n_targets", n_targets)
        reward = params.check("reward", reward)
        if env_kwargs.get("node_map"):
            raise InvalidArgumentError(
                "node_map is an observation of the single env; the multi env has no node maps"
            )
        self.settings = _build.EnvSettings.from_kwargs(scene=scene, **env_kwargs)
        self.model, self.data_source = _build.build(self.settings)
        if n_targets > self.model.n_trajectories:
            raise InvalidArgumentError(
                f"n_targets = {n_targets} is larger than the {self.settings.split} split "
                f"({self.model.n_trajectories} trajectories)"
            )
        self.core = _core.MultiCore(self.model, n_robots, n_targets, reward)
        self.render_mode = render_mode
        self.render_gain_map = params.check("render_gain_map", render_gain_map)
        self._renderer: Any = None
        self.reward = reward
        self.n_robots, self.n_targets = n_robots, n_targets
        self.possible_agents = [f"robot_{i}" for i in range(n_robots)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        fields = self.core.obs_fields()
        self._slices = [(name, slice(off, off + n)) for name, off, n, _, _ in fields]
        self._flat = self.settings.obs_mode == "flat"
        if self._flat:
            low = np.concatenate([np.asarray(lo, dtype=np.float32) for *_, lo, _ in fields])
            high = np.concatenate([np.asarray(hi, dtype=np.float32) for *_, hi in fields])
            obs_space: spaces.Space[Any] = spaces.Box(low=low, high=high, dtype=np.float32)
        else:
            obs_space = spaces.Dict(
                {
                    name: spaces.Box(low=lo, high=hi, shape=(n,), dtype=np.float32)
                    for name, _, n, lo, hi in fields
                }
            )
        self._discrete = self.model.action_mode == "discrete"
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: _build.action_space(self.model) for a in self.possible_agents}
        self._np_random: np.random.Generator | None = None
        self._started = False
        self._buf = np.zeros((n_robots, self.core.obs_len), dtype=np.float32)
        self._rewards = np.zeros(n_robots, dtype=np.float64)
        # The episode's seed, targets and actions, replayed when a pickle is loaded.
        self._episode: tuple[int, list[int] | None, list[Any]] | None = None

    # -- PettingZoo API ----------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self.observation_spaces[self._agent(agent)]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[self._agent(agent)]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Obs], dict[str, dict[str, Any]]]:
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        targets = None
        if options:
            # Other keys are ignored: PettingZoo's API test resets with an arbitrary option.
            targets = options.get("targets")
            if targets is not None:
                targets = list(targets)
                if not all(_build.is_int(i) for i in targets):
                    raise InvalidArgumentError(
                        f"options['targets'] must be trajectory indices, got {short_repr(targets)}"
                    )
                targets = [int(i) for i in targets]
        episode_seed = int(self._np_random.integers(2**63))
        self.core.reset(episode_seed, targets, self._buf)
        self._episode = (episode_seed, targets, [])
        self._started = True
        self.agents = list(self.possible_agents)
        obs = self._observations()
        infos = {a: self._info(i) for i, a in enumerate(self.agents)}
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, Obs],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self._started:
            raise ResetNeededError("step called before reset; call reset first")
        if not self.agents:
            raise ResetNeededError("step called after the episode ended; call reset")
        if not isinstance(actions, dict):
            raise InvalidActionError(
                f"actions must be a dict from agent name to action, got {type(actions).__name__}"
            )
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise InvalidActionError(
                f"unknown agent names {short_repr(unknown)}; the agents are {self.possible_agents}"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise InvalidActionError(f"no action for agents {missing!r}")
        if self._discrete:
            a = np.array([self.check_action(ag, actions[ag]) for ag in self.possible_agents])
            a = a.astype(np.int64)
            terminated = self.core.step_discrete(a, self._buf, self._rewards)
        else:
            a = np.stack([self.check_action(ag, actions[ag]) for ag in self.possible_agents])
            terminated = self.core.step_continuous(a, self._buf, self._rewards)
        if self._episode is not None:
            self._episode[2].append(a)
        agents = self.agents
        obs = self._observations()
        rewards = {a: float(self._rewards[i]) for i, a in enumerate(agents)}
        terms = {a: bool(terminated) for a in agents}
        truncs = {a: False for a in agents}
        infos = {a: self._info(i) for i, a in enumerate(agents)}
        if terminated:
            per_target = [self.core.metrics(j) for j in range(self.n_targets)]
            for info in infos.values():
                info["targets_metrics"] = per_target
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle or deep copy holds: the constructor's arguments, the generator and
        the current episode (its seed, targets and actions, replayed on load, so the copy
        steps on exactly as the original); no render window."""
        return {
            "kwargs": dict(self._init_kwargs),
            "np_random": self._np_random,
            "episode": self._episode,
            "agents": list(self.agents),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
        self._np_random = state["np_random"]
        if state["episode"] is not None:
            seed, targets, actions = state["episode"]
            self.core.reset(seed, targets, self._buf)
            step = self.core.step_discrete if self._discrete else self.core.step_continuous
            for a in actions:
                step(a, self._buf, self._rewards)
            self._episode = (seed, targets, list(actions))
            self._started = True
            self.agents = list(state["agents"])

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The current frame (:class:`hig_env.render.TeamRenderer`: every robot and its sensor
        range, every target's path and detections, the team's gain map): an ``(H, W, 3)``
        uint8 array with ``render_mode="rgb_array"``; with ``"human"`` a window, updated by
        ``reset`` and ``step`` too (None is returned)."""
        if self.render_mode is None:
            gym_logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        from .render import TeamRenderer  # lazy: matplotlib only when rendering

        if self._renderer is None:
            self._renderer = TeamRenderer(
                self, human=self.render_mode == "human", gain_map=self.render_gain_map
            )
        return self._renderer.draw()

    def close(self) -> None:
        """Release the render window or figure, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def state(self) -> npt.NDArray[np.float32]:
        """The global state: every robot's observation, concatenated in agent order."""
        return self._buf.ravel().copy()

    def check_action(self, agent: str, action: Any) -> int | npt.NDArray[np.float32]:
        """``action`` of ``agent`` as the core takes it (an int, or a float32 array of shape
        (3,)); :class:`InvalidActionError` naming the agent for anything outside the action
        space."""
        return _core.check_action(action, not self._discrete, agent)

    # -- helpers -----------------------------------------------------------------------

    def _agent(self, agent: Any) -> str:
        if agent not in self._index:
            raise InvalidArgumentError(
                f"unknown agent {short_repr(agent)}; the agents are {self.possible_agents}"
            )
        return agent

    def _observations(self) -> dict[str, Obs]:
        out: dict[str, Obs] = {}
        for i, a in enumerate(self.possible_agents):
            row = self._buf[i].copy()
            out[a] = row if self._flat else {name: row[sl] for name, sl in self._slices}
        return out

    def _info(self, i: int) -> dict[str, Any]:
        return {
            "t": self.core.t,
            "robot": i,
            "targets": self.core.targets,
            "own_reward": float(self.core.own_rewards()[i]),
            "data_source": self.data_source,
        }


def parallel_env(
    scene: str = params.default("scene"),
    n_robots: int = DEFAULT_ROBOTS,
    n_targets: int = DEFAULT_TARGETS,
    **kwargs: Any,
) -> MultiTrackingEnv:
    """The multi-robot env as a PettingZoo ``ParallelEnv`` (see :class:`MultiTrackingEnv`)."""
    return MultiTrackingEnv(scene=scene, n_robots=n_robots, n_targets=n_targets, **kwargs)


def env(
    scene: str = params.default("scene"),
    n_robots: int = DEFAULT_ROBOTS,
    n_targets: int = DEFAULT_TARGETS,
    **kwargs: Any,
) -> Any:
    """The multi-robot env in PettingZoo's AEC form (``parallel_to_aec`` of
    :func:`parallel_env`), which checks each agent's action at the ``step`` that gives it:
    a bad one raises :class:`InvalidActionError` there and is not kept, so the env goes on
    with the next good action."""
    par = parallel_env(scene, n_robots, n_targets, **kwargs)
    return _CheckedAEC(parallel_to_aec(par), par)


class _CheckedAEC(BaseWrapper):
    """An AEC env over :class:`MultiTrackingEnv` that refuses a bad action when it is given
    (``parallel_to_aec`` keeps every action until the last agent's and only then steps)."""

    def __init__(self, aec: Any, parallel: MultiTrackingEnv) -> None:
        super().__init__(aec)
        self._parallel = parallel

    def step(self, action: Any) -> None:
        if not self._parallel._started:
            raise ResetNeededError("step called before reset; call reset first")
        agent = self.agent_selection
        if not (self.terminations.get(agent) or self.truncations.get(agent)):
            if not self._parallel.agents:
                raise ResetNeededError("step called after the episode ended; call reset")
            self._parallel.check_action(agent, action)
        super().step(action)


def make(env_id: str, **kwargs: Any) -> MultiTrackingEnv:
    """The ``ParallelEnv`` of a registered id (:data:`MULTI_IDS`); ``kwargs`` override its
    defaults (2 robots, 3 targets, the test split)."""
    prefix, suffix = "HomotopicTracking-Multi-", "-v0"
    name = env_id[len(prefix) : -len(suffix)] if env_id.startswith(prefix) else None
    if not env_id.endswith(suffix) or name not in _MULTI_SCENES:
        raise InvalidArgumentError(f"unknown multi env id {env_id!r}; known: {MULTI_IDS}")
    return parallel_env(scene=_MULTI_SCENES[name], **kwargs)
