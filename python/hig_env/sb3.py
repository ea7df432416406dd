"""The batched tracking env as a stable-baselines3 ``VecEnv`` (same-step autoreset).

SB3 does not take a Gymnasium ``VectorEnv``; :class:`HigVecEnv` wraps the same Rust batch
with SB3's conventions: ``reset()`` returns only the observations (infos in ``reset_infos``),
``step`` returns ``(obs, rewards, dones, infos)`` with ``infos`` a list of dicts, and an env
whose episode ends is reset within the same step: its returned observation is the next
episode's first one, the last one is ``infos[i]["terminal_observation"]``, and
``infos[i]["TimeLimit.truncated"]`` says whether the episode was cut by the time limit.
Seeds set with ``seed(s)`` give env ``i`` the seed ``s + i`` at the next ``reset()``, exactly as
the single env's ``reset(seed=s + i)``.

Each ``infos[i]`` has the single env's keys (``t``, ``detected``, ``n_measurements``,
``trajectory``, ``action_mask``, ..., and the end-of-episode metrics ``ade``, ``success``, ...
when the episode ended). The batch is not wrapped in ``Monitor``: wrap it in SB3's
``VecMonitor`` to get the ``infos[i]["episode"]`` summary (return, length, time) and the
monitor CSV, e.g. ``VecMonitor(HigVecEnv(8, "HomotopicTracking-ATC-v0"),
info_keywords=("ade", "success"))``.
"""

from __future__ import annotations

from collections.abc import Sequence
from copy import deepcopy
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from . import _core
from .envs.vector import HomotopicTrackingVectorEnv

__all__ = ["HigVecEnv"]


class HigVecEnv(VecEnv):
    """``num_envs`` tracking envs in one Rust batch, as an SB3 ``VecEnv``.

    Wrap it in ``VecMonitor`` for the ``infos[i]["episode"]`` summary (the batch has no
    ``Monitor`` of its own); ``get_attr("spec")`` is the id's spec with the batch's kwargs.

    Args:
        num_envs: number of envs.
        env_id: a registered id (``"HomotopicTracking-ATC-v0"``) whose kwargs and
            ``max_episode_steps`` are the defaults; None: the scene comes from ``env_kwargs``.
        max_episode_steps: truncation (None: the id's, or no truncation).
        **env_kwargs: arguments of :class:`hig_env.envs.HomotopicTrackingEnv`.
    """

    def __init__(
        self,
        num_envs: int = 1,
        env_id: str | None = None,
        max_episode_steps: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        kwargs: dict[str, Any] = {}
        spec = None
        if env_id is not None:
            spec = deepcopy(gym.spec(env_id))
            kwargs.update(spec.kwargs)
            if max_episode_steps is None:
                max_episode_steps = spec.max_episode_steps
        kwargs.update(env_kwargs)
        kwargs.pop("render_mode", None)
        # The Gymnasium vector env validates the arguments and owns the batch.
        self._vec = HomotopicTrackingVectorEnv(
            num_envs=num_envs, max_episode_steps=max_episode_steps, **kwargs
        )
        if spec is not None:
            spec.kwargs = dict(kwargs)
            spec.max_episode_steps = max_episode_steps or self._vec.model.t_len
        #: The spec of the env id the batch was made from (its kwargs the batch's), or None.
        self.spec = spec
        self.render_mode = None
        self._actions: npt.NDArray[Any] | None = None
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        super().__init__(
            num_envs, self._vec.single_observation_space, self._vec.single_action_space
        )

    @property
    def core(self) -> _core.BatchCore:
        """The Rust batch."""
        return self._vec.core

    # -- VecEnv API ----------------------------------------------------------------------

    def reset(self) -> dict[str, npt.NDArray[np.float32]]:
        v = self._vec
        for i, s in enumerate(self._seeds):
            if s is not None:
                v._rngs[i], _ = seeding.np_random(int(s))
        trajectories = [opts.get("trajectory") for opts in self._options]
        options = {"trajectory": trajectories} if any(t is not None for t in trajectories) else None
        obs, infos = v.reset(options=options)
        self.reset_infos = self._split_infos(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        self._elapsed[:] = 0
        return obs

    def step_async(self, actions: npt.NDArray[Any]) -> None:
        self._actions = actions

    def step_wait(
        self,
    ) -> tuple[Any, npt.NDArray[np.float64], npt.NDArray[np.bool_], list[dict[str, Any]]]:
        v = self._vec
        obs, rewards, terminated, truncated, infos = v.step(self._actions)
        dones = terminated | truncated
        out = self._split_infos(infos, self.num_envs)
        if dones.any():
            flat = v._last_obs.copy()
            for i in np.flatnonzero(dones):
                out[i]["terminal_observation"] = v.obs_row(obs, int(i))
                out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            _, reset_infos = v.reset(options={"reset_mask": dones})
            flat[dones] = v._last_obs[dones]
            v._last_obs = flat
            obs = v._obs(flat)
            fresh = self._split_infos(reset_infos, self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = fresh[i]
        return obs, rewards, dones, out

    def close(self) -> None:
        self._vec.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        if attr_name == "render_mode":
            return [None] * len(idx)
        if attr_name == "spec":
            return [self.spec] * len(idx)
        if attr_name in ("observation_space", "action_space"):
            space = getattr(self._vec, f"single_{attr_name}")
            return [space] * len(idx)
        if hasattr(self._vec, attr_name):
            return [getattr(self._vec, attr_name)] * len(idx)
        raise AttributeError(f"HigVecEnv envs have no attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self._vec, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "action_masks":
            masks = self._vec.action_masks()
            return [masks[i] for i in idx]
        raise AttributeError(f"HigVecEnv envs have no method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs

    # -- helpers -------------------------------------------------------------------------

    @staticmethod
    def _split_infos(infos: dict[str, Any], n: int) -> list[dict[str, Any]]:
        """The per-env dicts of a Gymnasium vector info dict: env ``i`` gets key ``k`` when
        ``infos["_k"][i]`` is True (or there is no mask), as a Python scalar. Each column is
        converted once (``tolist``) and the keys every env has are zipped in one pass."""
        keys: list[str] = []
        cols: list[list[Any]] = []
        partial: list[tuple[str, list[Any], list[int]]] = []
        for k, v in infos.items():
            if k.startswith("_"):
                continue
            vals = v.tolist() if isinstance(v, np.ndarray) and v.ndim == 1 else list(v)
            mask = infos.get(f"_{k}")
            if mask is None or bool(np.all(mask)):
                keys.append(k)
                cols.append(vals)
            else:
                partial.append((k, vals, np.flatnonzero(mask).tolist()))
        rows = zip(*cols, strict=True)
        out = (
            [dict(zip(keys, row, strict=True)) for row in rows] if keys else [{} for _ in range(n)]
        )
        for k, vals, idx in partial:
            for i in idx:
                out[i][k] = vals[i]
        return out
