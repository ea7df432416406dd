"""The single tracking environment, ``HomotopicTracking-*-v0``."""

from __future__ import annotations

import os
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from .. import _core, params
from ..errors import InvalidArgumentError, ResetNeededError
from . import _build

#: An observation: the Dict of fields, or the flat vector with ``obs_mode="flat"``.
Obs = dict[str, npt.NDArray[np.float32]] | npt.NDArray[np.float32]


class HomotopicTrackingEnv(gym.Env[Obs, Any]):
    """Sparse active tracking of one pedestrian with a homotopic Gaussian-mixture belief.

    ## Description

    A sensing robot moves through a scene (the ATC mall, the THÖR room, or the simulated
    rooms ``sim3`` .. ``sim7``) while a pedestrian, replayed from a dataset, walks around the
    obstacles. The robot decides where to go and when to take a measurement. Its belief over the
    pedestrian's whole trajectory is the homotopic Gaussian mixture of "Homotopic information
    gain for sparse active target tracking" (Wakulicz et al.): one set of Gaussian components
    per homotopy class, weighted by a variable-order Markov model over h-signature letters
    (eqs. 1, 3) and conditioned exactly on every detection (eqs. 4-5, 11-12). One time step is
    one sample of the resampled trajectory (T samples, 100 by default). All dynamics live in
    the Rust core; this class only adapts it to Gymnasium.

    ## Action Space

    ``action_mode="discrete"`` (default): ``Discrete(18)``, ``a = m + 9 s`` (the core's
    table: ``hig_env._core.action_table()``, ``hig_env._core.encode_action(m, s)``):

    | a | move m | sense s |
    |---|---|---|
    | 0 / 9 | stay | no / yes |
    | 1 / 10 | east (heading 0 deg) | no / yes |
    | 2 .. 8 / 11 .. 17 | headings 45 .. 315 deg counter-clockwise | no / yes |

    Every heading moves the full robot speed (1 m per step).

    ``action_mode="continuous"``: ``Box(-1, 1, (3,), float32)`` = ``(vx, vy, s)``: the robot
    moves ``speed * (vx, vy)``, with ``(vx, vy)`` rescaled to norm 1 when its norm exceeds 1, and
    senses when ``s > 0``.

    The robot moves in the scene's workspace, the axis-aligned box covering the walkable domain
    and the planner's sensing grid (``env.unwrapped.model.workspace``); a move that would leave
    it stops on its edge. Obstacles and the walkable boundary do not block the robot, which
    senses from above, as in the paper (some of the reference planner's ATC sensing locations
    lie outside the drawn boundary). ``action_masks()`` gives the Discrete(18) mask for
    MaskablePPO (moves leaving the workspace are masked), and every ``info`` holds the same
    mask as ``info["action_mask"]`` (Gymnasium's convention:
    ``env.action_space.sample(info["action_mask"].astype(np.int8))``). An action
    outside the space (out of range, NaN or inf, wrong shape or dtype) raises
    :class:`hig_env.errors.InvalidActionError` naming the value.

    ## Observation Space

    A ``Dict`` of float32 ``Box`` es (keys in Gymnasium's sorted order); H classes,
    K components, a sensing grid of ny x nx cells. The bounds are exact.

    | key | shape | bounds | meaning |
    |---|---|---|---|
    | ``class_belief`` | (H,) | [0, 1] | posterior class probabilities (sum of component weights per class) |
    | ``detected`` | (1,) | {0, 1} | the last measurement detected the pedestrian |
    | ``gain_map`` | (ny*nx,) | [0, 1] | expected information gain (of the kind ``reward_mode`` names: homotopic, eqs. 6-8, metric, eq. 14, ...) of sensing at each grid cell at t+1, divided by its maximum; masked cells 0; all 0 at the last step |
    | ``homotopic_belief`` | (H,) | [0, 1] | ``p(h \\| rho_t)``, the class belief of the partial signature of the detections (eq. 1) |
    | ``n_measurements`` | (1,) | [0, 1] | measurements taken so far (the one at t = 0 included) / T |
    | ``node_value`` | (ny*nx,) | [0, 1] | with ``node_map=True``: the planner's view, the best node (heatcube value of the remaining times t+1 .. T-1 at least 0.8 of the cube's maximum, divided by it) of each cell that the robot can still reach in time; 0 if none |
    | ``node_wait`` | (ny*nx,) | [0, 1] | with ``node_map=True``: steps to the earliest reachable node of each cell, divided by T - 1; 1 if none |
    | ``pred_cov`` | (6,) | [0, 1], [0, 1], [-1, 1] twice | covariance of the highest-weight component at t and t+1: ``sd_x / (sd_x + hx)``, ``sd_y / (sd_y + hy)``, correlation |
    | ``pred_mean`` | (4,) | [-1, 1] | its mean at t and t+1, normalised like the robot, clipped |
    | ``robot`` | (3,) | [-1, 1], [-1, 1], [0, 1] | robot ``(x - cx) / hx``, ``(y - cy) / hy``, time ``t / (T - 1)`` |
    | ``weights`` | (K,) | [0, 1] | component weights |

    With ``class_view="ranked"`` the three class-indexed fields (``class_belief``,
    ``homotopic_belief``, ``weights``), whose slots follow the fitted model's class list and
    component count, are replaced by fields of fixed length R = 4 that mean the same on every
    dataset of a scene (a policy trained on synthetic ATC reads real ATC hours):

    | key | shape | bounds | meaning |
    |---|---|---|---|
    | ``class_rank`` | (4,) | [0, 1] | the 4 largest class probabilities, largest first (0 past the class count) |
    | ``homotopic_rank`` | (4,) | [0, 1] | ``p(h \\| rho_t)`` of those same classes, in that order |
    | ``weight_rank`` | (4,) | [0, 1] | the 4 largest component weights, largest first |

    ``(cx, cy)`` and ``(hx, hy)`` are the centre and half-widths of the workspace box.
    With ``gain_map=False`` the ``gain_map`` key is left out; ``node_value`` and ``node_wait``
    are there only with ``node_map=True`` (docs/DESIGN.md section 10.5: what the planner sees,
    for learned policies; it evaluates the heatcube once per measurement).

    ``obs_mode="flat"``: one float32 ``Box`` of shape ``(obs_len,)``, these fields
    concatenated in the table's (sorted) order, with the same bounds; it equals
    ``gymnasium.spaces.flatten`` of the Dict observation, so a model trained behind
    ``FlattenObservation`` and one trained on the flat mode take the same input. Use it for
    learners whose default encoders take a flat vector (RLlib's, ``MlpPolicy``).

    ## Rewards

    Only a sensing action earns a reward; moving alone earns 0.

    * ``reward_mode="homotopic"``: the realised homotopic information gain
      ``KL(b_new || b_old)`` of the homotopic belief ``p(h | rho)`` caused by the measurement
      (the realisation of eqs. 6-8; the old probabilities are floored at 1e-12 inside the
      logarithm). It is 0 unless the detections reveal a new crossing of an obstacle ray.
    * ``reward_mode="metric"``: the growth of the mixture's information about the trajectory,
      ``sum_c w_c 1/2 ln det(Sigma_c,OO + R_O) / det(R_O)`` (eq. 14 over the measurement set;
      a detection adds ``1/2 ln det(I + P_c,t / r)`` per component by the matrix determinant
      lemma; a miss only moves the weights).
    * ``reward_mode="hybrid[:lambda]"`` / ``"gated[:lambda]"``: homotopic plus ``lambda``
      times metric (gated: only while a crossing can still change the class belief).
    * ``reward_mode="trajectory[:mu[:c]]"``: homotopic plus ``mu`` times the growth of
      ``sum_c w_c D_c``, ``D_c`` the reduction of the trajectory's mean squared error the
      detections brought under component c (docs/DESIGN.md section 8.6); the planner's cost
      ``c`` is not charged here, ``measurement_cost`` is.

    Every mode minus ``measurement_cost`` for every sensing action (the names are those of
    :data:`hig_env.GAINS`).

    ## Starting State

    ``reset`` picks a trajectory of the split (seeded; ``options={"trajectory": i}`` picks
    trajectory ``i``), puts the robot at the pedestrian's first position plus (0.01, 0.01) m
    (clamped to the workspace),
    and takes the initial measurement at t = 0 (the paper's protocol). The detection
    probability is ``A exp(-d^2 / 2 r^2)`` (eq. 9, A = 1, r = 4 m) and the noise
    ``R(d) = (sigma0^2 + alpha d) I`` (eq. 2). Every random draw of an episode is a function of
    the episode seed and the time step only, so a policy that senses at other times sees the
    same measurement at the same (seed, t).

    ## Episode End

    Terminated when t reaches T - 1 (after T - 1 steps). The registered ids wrap the env in
    :class:`hig_env.envs.EpisodeEnd`, a step limit that follows ``t_len`` (``env.spec.
    max_episode_steps`` is T, a safety net that does not fire); any other step limit cuts
    episodes shorter: ``gymnasium.make(id, max_episode_steps=n)``, a ``TimeLimit`` anywhere in
    the wrapper stack, ``EpisodeEnd(env, max_episode_steps=n)``.

    The evaluation metrics are in every ``info`` (``reset``'s too), as those of the episode so
    far, so the last ``info`` of an episode holds the end-of-episode metrics whatever ended
    it (termination, any step limit, a vector env's, stable-baselines3's
    ``Monitor(env, info_keywords=("ade", "success"))`` reads them there): ``ade`` (average
    displacement error ``(1/T) sum_t ||y_t - mu_t||`` of the highest-weight component's
    posterior mean ``mu_t`` over the whole trajectory ``y``), ``weight_kld`` (eq. 15, against
    the ground truth of docs/DESIGN.md section 12.2: the belief after a detection at every
    point of the whole trajectory, as :func:`hig_env.run_experiment` uses it), ``success`` (a
    detection after t = 0), ``n_measurements`` and ``n_detections``. They depend on the
    measurements only, so the env computes them only when a measurement is taken
    (``env.unwrapped.core.metrics()`` is the same computation).
    Every step's ``info`` also holds ``t``, ``detected``, ``true_signature`` and
    ``map_signature`` (class words as the paper prints them, e.g. ``(+1,+2)``),
    ``data_source`` (``"real"`` or ``"synthetic"``), ``ood`` (no class is compatible with the
    partial signature), ``trajectory`` (index in the split) and, in discrete mode,
    ``action_mask``.

    ## Arguments

    The ``env`` rows of the core's parameter table (:mod:`hig_env.params`, which checks every
    argument); ``scene`` is set by the id.

    {env_arguments}

    The model is fitted on the training split and cached in the user cache directory
    (``$HIG_ENV_CACHE_DIR`` overrides it), so building an env again is fast. The env pickles
    and deep-copies (its arguments, generator and the actions of the current episode, which
    are replayed on load: every draw of an episode is a function of its seed and time step),
    so it can cross process boundaries (``SubprocVecEnv``, Ray).

    ## Vectorized

    ``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")`` gives
    :class:`hig_env.envs.HomotopicTrackingVectorEnv`: all sub-envs share one model and are
    stepped together in Rust threads with next-step autoreset; sub-env ``i`` seeded with
    ``seed + i`` replays exactly the episodes of this env seeded with ``seed + i``.
    :class:`hig_env.sb3.HigVecEnv` is the same batch as a stable-baselines3 ``VecEnv``.
    In subprocess workers use the ``"hig_env:HomotopicTracking-ATC-v0"`` form, which imports
    ``hig_env`` (and so registers the ids) before making the env.

    ## Version History

    * v0: initial version.

    ## Example

    With real data configured (``HIG_ENV_DATA`` or ``data_dir=``; otherwise the synthetic data
    is used, with a warning):

    >>> import gymnasium as gym
    >>> import hig_env
    >>> env = gym.make("HomotopicTracking-ATC-v0", t_len=20)
    >>> obs, info = env.reset(seed=0)
    >>> sorted(obs)[:3]
    ['class_belief', 'detected', 'gain_map']
    >>> obs, reward, terminated, truncated, info = env.step(9)  # stay and sense
    >>> info["t"], type(reward).__name__, terminated
    (1, 'float', False)
    """

    metadata: dict[str, Any] = {
        "render_modes": list(params.choices("render_mode")),
        "render_fps": 8,
    }

    def __init__(
        self,
        scene: str = params.default("scene"),
        include_empty: bool = params.default("include_empty"),
        reward_mode: str = params.default("reward_mode"),
        measurement_cost: float = params.default("measurement_cost"),
        action_mode: str = params.default("action_mode"),
        data_dir: str | os.PathLike[str] | None = params.default("data_dir"),
        split: str = params.default("split"),
        seed_dataset: int = params.default("seed_dataset"),
        render_mode: str | None = params.default("render_mode"),
        t_len: int = params.default("t_len"),
        gain_map: bool = params.default("gain_map"),
        obs_mode: str = params.default("obs_mode"),
        n_components: int | str = params.default("n_components"),
        reg_covar: float | str = params.default("reg_covar"),
        node_map: bool = params.default("node_map"),
        class_view: str = params.default("class_view"),
        test_data_dir: str | os.PathLike[str] | None = params.default("test_data_dir"),
        render_gain_map: bool = params.default("render_gain_map"),
    ) -> None:
        # One dict of the model and episode arguments: the settings and what a pickle keeps.
        args = {
            "scene": scene,
            "include_empty": include_empty,
            "reward_mode": reward_mode,
            "measurement_cost": measurement_cost,
            "action_mode": action_mode,
            "data_dir": data_dir,
            "split": split,
            "seed_dataset": seed_dataset,
            "t_len": t_len,
            "gain_map": gain_map,
            "obs_mode": obs_mode,
            "n_components": n_components,
            "reg_covar": reg_covar,
            "node_map": node_map,
            "class_view": class_view,
            "test_data_dir": test_data_dir,
        }
        self._init_kwargs = {**args, "render_mode": render_mode, "render_gain_map": render_gain_map}
        self.render_gain_map = params.check("render_gain_map", render_gain_map)
        render_mode = params.check("render_mode", render_mode)
        self.settings = _build.EnvSettings.from_kwargs(**args)
        self.model, self.data_source = _build.build(self.settings)
        self.core = _core.TrackingCore(self.model)
        self.render_mode = render_mode
        self.observation_space = _build.observation_space(self.model, self.settings.obs_mode)
        self.action_space = _build.action_space(self.model)
        self._slices = _build.obs_slices(self.model)
        self._flat = self.settings.obs_mode == "flat"
        self._obs_len = self.model.obs_len
        self._last_buf = np.zeros(self._obs_len, dtype=np.float32)
        self._class_names = self.model.class_names
        self._discrete = self.model.action_mode == "discrete"
        self._true_signature = ""
        self._trajectory = -1
        self._renderer: Any = None
        # The current episode for pickling: (episode seed, trajectory, actions so far).
        self._episode_seed: int | None = None
        self._actions: list[Any] = []
        # The episode's metrics and the measurement count they are of (they change only when
        # a measurement is taken, so they are computed then).
        self._metrics: dict[str, Any] = {}
        self._metrics_at = -1

    # -- Gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        super().reset(seed=seed)
        trajectory = None
        if options:
            unknown = set(options) - {"trajectory"}
            if unknown:
                raise InvalidArgumentError(
                    f"unknown reset options {sorted(unknown)}; the only option is 'trajectory'"
                )
            trajectory = options.get("trajectory")
            if trajectory is not None:
                if not _build.is_int(trajectory):
                    raise InvalidArgumentError(
                        f"options['trajectory'] must be an int, got {trajectory!r}"
                    )
                if not 0 <= trajectory < self.model.n_trajectories:
                    raise InvalidArgumentError(
                        f"options['trajectory'] = {trajectory} is out of range: the split has "
                        f"{self.model.n_trajectories} trajectories"
                    )
                trajectory = int(trajectory)
        return self.start_episode(int(self.np_random.integers(2**63)), trajectory)

    def start_episode(
        self, episode_seed: int, trajectory: int | None = None
    ) -> tuple[Obs, dict[str, Any]]:
        """Start the episode of the core's ``episode_seed`` (``env.unwrapped.core.
        episode_seed``, the seed every draw of an episode derives from) on ``trajectory``
        (None: the seed's), as :meth:`reset` does after deriving that seed from its own: an env
        with other observation settings replays another env's episode this way
        (:class:`hig_env.observer.Observer`). Returns the first observation and info."""
        buf = np.empty(self._obs_len, dtype=np.float32)
        status = self.core.reset(int(episode_seed), trajectory, buf)
        self._last_buf = buf
        self._episode_seed, self._actions = episode_seed, []
        self._metrics_at = -1
        self._true_signature = self.core.true_signature
        self._trajectory = self.core.trajectory_index
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return self._obs(buf), self._info(status)

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        # A core that does not write the observation (TrackingCore.set_observe) returns the
        # last one again, still an element of the observation space.
        buf = np.empty(self._obs_len, dtype=np.float32) if self.core.observe else self._last_buf
        # The core converts and checks the action (InvalidActionError naming the value).
        a = _core.check_action(action, not self._discrete)
        if self._discrete:
            out = self.core.step_discrete(a, buf)
        else:
            out = self.core.step_continuous(a, buf)
        self._actions.append(a)
        self._last_buf = buf
        reward, terminated = float(out[0]), bool(out[1])
        info = self._info(out[2:])
        if self.render_mode == "human":
            self.render()
        return self._obs(buf), reward, terminated, False, info

    def render(self) -> Any:  # an (H, W, 3) uint8 frame, or None
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        if self._episode_seed is None:
            raise ResetNeededError("render called before reset; call reset first")
        from .. import render as _render  # lazy: matplotlib only when rendering

        if self._renderer is None:
            self._renderer = _render.Renderer(
                self, human=self.render_mode == "human", gain_map=self.render_gain_map
            )
        return self._renderer.draw()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- extras --------------------------------------------------------------------------

    def action_masks(self) -> npt.NDArray[np.bool_]:
        """Discrete(N_ACTIONS) mask for MaskablePPO: False for moves that would leave the
        workspace."""
        return self.core.action_mask()

    # -- helpers -------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle or deep copy holds: the constructor's arguments, the generator, the
        spec and the current episode (its seed, trajectory and actions, replayed on load)."""
        episode = None
        if self._episode_seed is not None:
            episode = (self._episode_seed, self._trajectory, list(self._actions))
        return {
            "kwargs": dict(self._init_kwargs),
            "np_random": self._np_random,
            "np_random_seed": getattr(self, "_np_random_seed", None),
            "spec": self.spec,
            "episode": episode,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
        self._np_random = state["np_random"]
        self._np_random_seed = state["np_random_seed"]
        self.spec = state["spec"]
        if state["episode"] is not None:
            seed, trajectory, actions = state["episode"]
            buf = np.empty(self._obs_len, dtype=np.float32)
            self.core.reset(seed, trajectory, buf)
            self._true_signature = self.core.true_signature
            self._trajectory = self.core.trajectory_index
            step = self.core.step_discrete if self._discrete else self.core.step_continuous
            for a in actions:
                step(a, buf)
            self._episode_seed, self._actions = seed, list(actions)

    def _obs(self, buf: npt.NDArray[np.float32]) -> Obs:
        if self._flat:
            return buf
        return {name: buf[sl] for name, sl in self._slices}

    def _info(self, status: tuple[Any, ...]) -> dict[str, Any]:
        t, detected, n_meas, ood, map_class = status
        if n_meas != self._metrics_at:
            self._metrics, self._metrics_at = self.core.metrics(), n_meas
        info = {
            **self._metrics,
            "t": t,
            "detected": detected,
            "n_measurements": n_meas,
            "true_signature": self._true_signature,
            "map_signature": self._class_names[map_class],
            "data_source": self.data_source,
            "ood": ood,
            "trajectory": self._trajectory,
        }
        if self._discrete:
            info["action_mask"] = self.core.action_mask()
        return info


HomotopicTrackingEnv.__doc__ = (HomotopicTrackingEnv.__doc__ or "").replace(
    "{env_arguments}", params.doc_table("env").replace("\n", "\n    ")
)
