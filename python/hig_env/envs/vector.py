"""The batched tracking env as a Gymnasium ``VectorEnv`` (next-step autoreset)."""

from __future__ import annotations

from typing import Any, cast

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from .. import _core, params
from ..errors import InvalidArgumentError, short_repr
from . import _build


class HomotopicTrackingVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` tracking envs over one shared model, stepped together in Rust threads.

    Same arguments as :class:`hig_env.envs.HomotopicTrackingEnv`, plus ``num_envs`` and
    ``max_episode_steps`` (truncation, as ``TimeLimit``; None: episodes end only by
    termination at t = T - 1). Autoreset is ``AutoresetMode.NEXT_STEP``: the step after a
    sub-env's episode ended resets it (its action is ignored, reward 0, flags False).
    ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` exactly as the single env's
    ``reset(seed=s + i)``, so each sub-env replays the single env's episodes.
    ``reset(options={"reset_mask": mask})`` resets only the masked sub-envs;
    ``options={"trajectory": i or [i_0, ..]}`` picks trajectories. ``infos`` holds the single
    env's per-step keys for every sub-env (``t``, ``detected``, ``n_measurements``, ``ood``,
    ``map_signature``, ``true_signature``, ``data_source``, ``trajectory`` and, in discrete
    mode, ``action_mask`` of shape ``(num_envs, 18)``), and its end-of-episode metrics
    (``ade``, ``weight_kld``, ``success``, ``n_detections``) for sub-envs whose episode ended in
    this step, terminated or truncated (with Gymnasium's ``_key`` masks): the batch ends its
    episodes itself (at t = T - 1 or at ``max_episode_steps``), so the step that ends one is
    known and its info holds the metrics; the single env, which any outer ``TimeLimit`` may
    cut, has them in every info instead. ``obs_mode="flat"``
    gives observations of shape ``(num_envs, obs_len)``.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int | None = None, **env_kwargs: Any
    ) -> None:
        """``env_kwargs``: the single env's arguments, checked by the core's parameter table
        (:mod:`hig_env.params`; ``render_mode`` and ``render_gain_map`` only as None / True:
        the batch does not render)."""
        self._init_args = (num_envs, max_episode_steps, dict(env_kwargs))
        if not _build.is_int(num_envs) or num_envs < 1:
            raise InvalidArgumentError(f"num_envs must be an int >= 1, got {short_repr(num_envs)}")
        if max_episode_steps is not None and (
            not _build.is_int(max_episode_steps) or max_episode_steps < 1
        ):
            raise InvalidArgumentError(
                "max_episode_steps must be an int >= 1 or None, got "
                f"{short_repr(max_episode_steps)}"
            )
        render_mode = env_kwargs.pop("render_mode", params.default("render_mode"))
        render_gain_map = env_kwargs.pop("render_gain_map", params.default("render_gain_map"))
        if params.check("render_mode", render_mode) is not None or not params.check(
            "render_gain_map", render_gain_map
        ):
            raise InvalidArgumentError(
                "the vector env does not render (render_mode, render_gain_map); use the single env"
            )
        self.settings = _build.EnvSettings.from_kwargs(**env_kwargs)
        self.model, self.data_source = _build.build(self.settings)
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = None
        self.core = _core.BatchCore(
            self.model,
            self.num_envs,
            "next_step",
            None if max_episode_steps is None else int(max_episode_steps),
        )
        self.single_observation_space = _build.observation_space(self.model, self.settings.obs_mode)
        self.single_action_space = _build.action_space(self.model)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._slices = _build.obs_slices(self.model)
        self._flat = self.settings.obs_mode == "flat"
        self._d = self.model.obs_len
        self._class_names = np.array(self.model.class_names, dtype=object)
        self._discrete = self.model.action_mode == "discrete"
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._next_seeds = np.zeros(self.num_envs, dtype=np.uint64)
        self._pending = np.zeros(self.num_envs, dtype=bool)
        self._true_sig = np.array([""] * self.num_envs, dtype=object)
        self._traj = np.full(self.num_envs, -1, dtype=np.int64)
        self._rew = np.zeros(self.num_envs, dtype=np.float64)
        self._every = np.ones(self.num_envs, dtype=np.bool_)
        self._source = np.full(self.num_envs, self.data_source, dtype=object)
        self._last_obs: Any = None  # the last observations (None before the first reset)
        # The core's reset calls since the last full reset, replayed when a pickle is loaded
        # (a pickle is taken only before the first step after a full reset: see __getstate__).
        self._log: list[tuple[Any, ...]] = []
        self._stepped = False

    # -- seeding -------------------------------------------------------------------------

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, _ = seeding.np_random(None)
            self._rngs[i] = rng
        return rng

    def _draw(self, i: int) -> int:
        return int(self._rng(i).integers(2**63))

    # -- VectorEnv API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, npt.NDArray[np.float32]], dict[str, Any]]:
        n = self.num_envs
        if _build.is_int(seed):
            s0 = int(cast(int, seed))
            super().reset(seed=s0)
            seeds: list[int | None] = [s0 + i for i in range(n)]
        elif seed is None:
            seeds = [None] * n
        else:
            seeds = list(cast("list[int | None]", seed))
            if len(seeds) != n:
                raise InvalidArgumentError(f"reset got {len(seeds)} seeds for {n} envs")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        traj = options.pop("trajectory", None)
        if options:
            raise InvalidArgumentError(
                f"unknown reset options {sorted(options)}; known: 'reset_mask', 'trajectory'"
            )
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise InvalidArgumentError(
                    f"options['reset_mask'] must be a bool array of shape ({n},), got "
                    f"{mask.dtype} {mask.shape}"
                )
        trajectories: list[int | None] | None = None
        if traj is not None:
            items = [traj] * n if isinstance(traj, (int, np.integer)) else list(traj)
            if len(items) != n:
                raise InvalidArgumentError(f"options['trajectory'] has {len(items)} entries")
            trajectories = [None if v is None else int(v) for v in items]
        ep = np.zeros(n, dtype=np.uint64)
        for i in range(n):
            if mask is not None and not mask[i]:
                continue
            if seeds[i] is not None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
            ep[i] = self._draw(i)
        obs = np.zeros((n, self._d), dtype=np.float32)
        if mask is not None:
            obs[:] = self._last_obs if self._last_obs is not None else 0.0
        core_mask = None if mask is None else mask.astype(bool)
        self.core.reset(ep, obs, trajectories, core_mask)
        if core_mask is None:
            self._log, self._stepped = [], False
        self._log.append(("reset", ep.copy(), trajectories, core_mask))
        for i in range(n):
            if mask is None or mask[i]:
                self._pending[i] = False
                self._true_sig[i] = self.core.true_signature(i)
                self._traj[i] = self.core.trajectory_index(i)
        self._last_obs = obs
        return self._obs(obs), self._infos(None)

    def step(
        self, actions: Any
    ) -> tuple[
        dict[str, npt.NDArray[np.float32]],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        n = self.num_envs
        acts = self._actions(actions)
        if self._pending.any():
            for i in np.flatnonzero(self._pending):
                self._next_seeds[i] = self._draw(int(i))
        obs = np.empty((n, self._d), dtype=np.float32)
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=np.bool_)
        truncated = np.zeros(n, dtype=np.bool_)
        reset = np.zeros(n, dtype=np.bool_)
        self.core.step(acts, self._next_seeds, obs, rewards, terminated, truncated, reset)
        self._stepped = True
        if reset.any():
            for i in np.flatnonzero(reset):
                self._true_sig[i] = self.core.true_signature(int(i))
                self._traj[i] = self.core.trajectory_index(int(i))
        self._pending = terminated | truncated
        self._last_obs = obs
        return self._obs(obs), rewards, terminated, truncated, self._infos(self._pending)

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """``(num_envs, N_ACTIONS)`` masks (see the single env's ``action_masks``)."""
        return self.core.action_masks()

    def close_extras(self, **kwargs: Any) -> None:
        pass

    # -- pickling ------------------------------------------------------------------------

    _STATE = ("_rngs", "_next_seeds", "_pending", "_true_sig", "_traj", "_last_obs", "_log")

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle or deep copy holds: the constructor's arguments, the generators, the
        sub-envs' bookkeeping and the core's reset calls since the last full reset (replayed on
        load, so the copy steps on exactly as the original). The sub-envs' episodes live in
        the core, so an env that has stepped since its last full reset is refused (keeping
        every step to replay would grow without bound over a training run)."""
        if self._stepped:
            raise InvalidArgumentError(
                "a HomotopicTrackingVectorEnv pickles only before its first step after a full "
                "reset (its sub-envs' episodes live in the core): reset() it first, or make a "
                "new one with the same arguments"
            )
        state = {k: getattr(self, k) for k in self._STATE}
        return {
            "args": self._init_args,
            "np_random": getattr(self, "_np_random", None),
            "np_random_seed": getattr(self, "_np_random_seed", None),
            "spec": getattr(self, "spec", None),
            "state": state,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        num_envs, max_episode_steps, env_kwargs = state["args"]
        self.__init__(num_envs, max_episode_steps, **env_kwargs)  # type: ignore[misc]
        if state["np_random"] is not None:
            self._np_random = state["np_random"]
            self._np_random_seed = state["np_random_seed"]
        self.spec = state["spec"]
        n = self.num_envs
        obs = np.zeros((n, self._d), dtype=np.float32)
        for _, ep, trajectories, mask in state["state"]["_log"]:
            self.core.reset(ep, obs, trajectories, mask)
        for k, v in state["state"].items():
            setattr(self, k, v)

    # -- helpers -------------------------------------------------------------------------

    def _actions(self, actions: Any) -> npt.NDArray[Any]:
        """``actions`` as the batched core steps with them, converted and checked by the
        core (:class:`InvalidActionError` naming the first bad env)."""
        return _core.check_actions(actions, self.num_envs, not self._discrete)

    def _obs(self, obs: npt.NDArray[np.float32]) -> Any:
        """The batched observation of the flat ``(num_envs, obs_len)`` buffer."""
        if self._flat:
            return obs
        return {name: obs[:, sl] for name, sl in self._slices}

    def obs_row(self, obs: Any, i: int) -> Any:
        """Sub-env ``i``'s observation (a copy) from a batched observation."""
        if self._flat:
            return obs[i].copy()
        return {k: a[i].copy() for k, a in obs.items()}

    def _infos(self, ended: npt.NDArray[np.bool_] | None) -> dict[str, Any]:
        t, det, nm, ood, mapc = self.core.status()
        # One shared mask for the keys every sub-env has (a fresh copy per call).
        every = self._every.copy()
        info: dict[str, Any] = {}
        for k, v in (
            ("t", t),
            ("detected", det),
            ("n_measurements", nm),
            ("ood", ood),
            ("map_signature", self._class_names[mapc]),
            ("true_signature", self._true_sig.copy()),
            ("data_source", self._source.copy()),
            ("trajectory", self._traj.copy()),
        ):
            info[k] = v
            info[f"_{k}"] = every
        if self._discrete:
            info["action_mask"] = self.core.action_masks()
            info["_action_mask"] = every
        if ended is not None and ended.any():
            # The metrics of every finished episode at once, in parallel in Rust.
            ade, kld, success, n_det = self.core.metrics_batch(ended)
            for k, v in (
                ("ade", ade),
                ("weight_kld", kld),
                ("success", success),
                ("n_detections", n_det),
            ):
                info[k] = v
                info[f"_{k}"] = ended.copy()
        return info
