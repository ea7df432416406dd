"""The multi-robot env as a stable-baselines3 ``VecEnv`` with parameter sharing.

:class:`MultiAgentVecEnv` runs ``num_envs`` multi envs in one Rust batch
(``_core.MultiBatchCore``, stepped in parallel with the GIL released) and presents every
robot of every env as one slot of an SB3 ``VecEnv`` (``num_envs * n_robots`` slots, env-major),
as SuperSuit's ``pettingzoo_env_to_vec_env`` + ``concat_vec_envs`` do; one SB3 policy then
acts for every robot (parameter sharing). SuperSuit is not used: its vector wrappers step
each env in Python, and this batch steps them all in one core call.

Conventions are :class:`hig_env.sb3.HigVecEnv`'s: ``reset()`` returns only the observations,
an env whose episode ends (every robot terminates at t = T - 1) is reset within the same
step, its robots' last observations in ``infos[k]["terminal_observation"]`` and the
per-target metrics in ``infos[k]["targets_metrics"]``. ``seed(s)`` seeds slot ``k`` with
``s + k``; env ``i`` takes the seed of its first slot, ``s + i * n_robots``, and replays the
episodes of ``MultiTrackingEnv.reset(seed=s + i * n_robots)`` and its successors.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from . import _core
from .errors import SyntheticDataWarning
from .multi import MultiTrackingEnv

__all__ = ["MultiAgentVecEnv"]


class MultiAgentVecEnv(VecEnv):
    """``num_envs`` multi envs, one ``VecEnv`` slot per robot (see the module docs).

    Args:
        num_envs: number of multi envs N (the VecEnv has ``N * n_robots`` slots).
        **env_kwargs: arguments of :class:`hig_env.multi.MultiTrackingEnv` (``scene``,
            ``n_robots``, ``n_targets``, ``reward``, ...).
    """

    def __init__(self, num_envs: int = 1, **env_kwargs: Any) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            self.template = MultiTrackingEnv(**env_kwargs)
        t = self.template
        self.n_envs, self.n_robots = int(num_envs), t.n_robots
        self.core = _core.MultiBatchCore(t.model, t.n_robots, t.n_targets, self.n_envs, t.reward)
        self._discrete = t.model.action_mode == "discrete"
        self._flat = t.settings.obs_mode == "flat"
        d = t.core.obs_len
        shape = (self.n_envs, self.n_robots, d)
        self._obs, self._final = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
        self._rewards = np.zeros((self.n_envs, self.n_robots), np.float64)
        self._terminated = np.zeros(self.n_envs, dtype=bool)
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(self.n_envs)]
        self._actions: npt.NDArray[Any] | None = None
        self.render_mode = None
        agent = t.possible_agents[0]
        super().__init__(
            self.n_envs * self.n_robots, t.observation_space(agent), t.action_space(agent)
        )

    def _view(self, flat: npt.NDArray[np.float32]) -> Any:
        rows = flat.reshape(self.num_envs, -1)
        if self._flat:
            return rows.copy()
        return {name: rows[:, sl].copy() for name, sl in self.template._slices}

    def _next_seeds(self) -> npt.NDArray[np.uint64]:
        return np.array([int(r.integers(2**63)) for r in self._rngs], dtype=np.uint64)

    # -- VecEnv API --------------------------------------------------------------------

    def reset(self) -> Any:
        for i in range(self.n_envs):
            s = self._seeds[i * self.n_robots]
            if s is not None:
                self._rngs[i], _ = seeding.np_random(int(s))
        self.core.reset(self._next_seeds(), self._obs)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._view(self._obs)

    def step_async(self, actions: npt.NDArray[Any]) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[Any, npt.NDArray[np.float64], npt.NDArray[np.bool_], list[dict]]:
        a = self._actions
        seeds = self._next_seeds()
        if self._discrete:
            acts = np.ascontiguousarray(a, dtype=np.int64).reshape(self.n_envs, self.n_robots)
            self.core.step_discrete(
                acts, seeds, self._obs, self._rewards, self._terminated, self._final
            )
        else:
            moves = np.ascontiguousarray(a, dtype=np.float32).reshape(self.n_envs, self.n_robots, 3)
            self.core.step_continuous(
                moves, seeds, self._obs, self._rewards, self._terminated, self._final
            )
        dones = np.repeat(self._terminated, self.n_robots)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        final = self._view(self._final)
        for i in np.flatnonzero(self._terminated):
            metrics = self.core.finished_metrics(int(i))
            for r in range(self.n_robots):
                k = int(i) * self.n_robots + r
                if self._flat:
                    infos[k]["terminal_observation"] = final[k]
                else:
                    infos[k]["terminal_observation"] = {n: v[k] for n, v in final.items()}
                infos[k]["TimeLimit.truncated"] = False
                infos[k]["targets_metrics"] = metrics
        return self._view(self._obs), self._rewards.ravel().copy(), dones, infos

    def close(self) -> None:
        """Nothing to release."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        if attr_name == "render_mode":
            return [None] * len(idx)
        if attr_name in ("observation_space", "action_space"):
            return [getattr(self, attr_name)] * len(idx)
        if hasattr(self.template, attr_name):
            return [getattr(self.template, attr_name)] * len(idx)
        raise AttributeError(f"MultiAgentVecEnv envs have no attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.template, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kw: Any
    ) -> list[Any]:
        raise AttributeError(f"MultiAgentVecEnv envs have no method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
