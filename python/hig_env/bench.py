"""The policy benchmark: ``python -m hig_env bench``.

Every policy runs on the same env (one ``gymnasium.make`` of the test split) and the same
episodes: episode ``i`` is ``env.reset(seed=seed + i, options={"trajectory": i % N})`` with N
test trajectories, so each policy sees the same trajectory and, because every random draw of
an episode is a function of the episode seed and the time step, the same measurement noise
and detection outcomes wherever it senses at the same time and place. Policies act through
the env's own action interface (:mod:`hig_env.policies`); a trained stable-baselines3 model
(PPO, A2C, DQN or MaskablePPO) plays through :class:`SB3Policy`.

The metrics are the ones the env reports in the final step's ``info`` (SPEC section 8):
``success`` (a detection after t = 0), ``n_measurements`` (t = 0 included), ``ade`` (mean over
t of ``DE(t) = |y_t - mu_{c*,t}|``, ``c*`` the highest-weight final component) and
``weight_kld`` (eq. 15); the wall time is the whole episode (reset, policy and env steps).
``DE(t)`` itself is read from the final posterior for the plots.

Functions here are the building blocks of ``baselines/evaluate.py`` and
``baselines/reproduce_paper.py`` too: :func:`make_env`, :func:`make_policy`, :func:`run_policy`,
:func:`summarize`, :func:`format_table`, :func:`markdown_table`, :func:`write_plots` and
:func:`update_markdown_section`.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from .errors import InvalidArgumentError, SyntheticDataWarning
from .policies import GreedyPolicy, MCTSPolicy, Policy, RandomPolicy, run_episode

__all__ = [
    "DEFAULT_ENV",
    "DEFAULT_POLICIES",
    "BenchResult",
    "EpisodeRecord",
    "SB3Policy",
    "format_table",
    "load_model",
    "main",
    "make_env",
    "make_policy",
    "markdown_table",
    "run_bench",
    "run_policy",
    "summarize",
    "update_markdown_section",
    "write_plots",
]

#: The env the benchmark runs on by default.
DEFAULT_ENV = "HomotopicTracking-ATC-v0"
#: The policies the benchmark runs by default (a ``--model`` adds the learned one).
DEFAULT_POLICIES = ("mcts-homotopic", "mcts-metric", "greedy", "random")
#: Names :func:`make_policy` accepts besides a loaded model.
POLICY_NAMES = (
    "mcts-homotopic",
    "mcts-metric",
    "exact-homotopic",
    "exact-metric",
    "greedy",
    "greedy-homotopic",
    "random",
)
#: Episode-end metrics the env puts in the last ``info`` (``Monitor(info_keywords=...)``).
EPISODE_METRICS = ("ade", "weight_kld", "success", "n_measurements", "n_detections")


# -- env and policies ------------------------------------------------------------------------


def make_env(env_id: str = DEFAULT_ENV, split: str = "test", **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id, split=split, **kwargs)`` without the synthetic-data warning
    (the data source is reported by :class:`BenchResult` instead)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, split=split, **kwargs)


_ALGOS = ("ppo", "maskable-ppo", "a2c", "dqn")


def _algo_class(name: str) -> Any:
    if name == "maskable-ppo":
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "a2c": sb3.A2C, "dqn": sb3.DQN}[name]


def _guess_algo(path: Path) -> list[str]:
    """Algorithms to try for a saved model, most likely first: the saved hyperparameters tell
    PPO (``clip_range``) from A2C and DQN (``exploration_rate``); the policy class tells
    MaskablePPO."""
    try:
        import zipfile

        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode())
    except Exception:  # noqa: BLE001 - an unreadable file falls through to plain trying
        return list(_ALGOS)
    policy = json.dumps(data.get("policy_class", ""))  # holds the policy's module name
    if "maskable" in policy.lower():
        first = "maskable-ppo"
    elif "exploration_rate" in data or "target_update_interval" in data:
        first = "dqn"
    elif "clip_range" in data:
        first = "ppo"
    else:
        first = "a2c"
    return [first, *(a for a in _ALGOS if a != first)]


def load_model(path: str | os.PathLike[str], device: str = "cpu") -> tuple[Any, str]:
    """Load a stable-baselines3 model zip of any of PPO, MaskablePPO, A2C or DQN; returns
    ``(model, algorithm name)``. The algorithms are tried in turn, the likeliest first."""
    p = Path(path)
    if not p.exists() and p.with_suffix(".zip").exists():
        p = p.with_suffix(".zip")
    if not p.is_file():
        raise InvalidArgumentError(f"model file {os.fspath(path)!r} does not exist")
    errors = []
    for name in _guess_algo(p):
        try:
            cls = _algo_class(name)
        except ImportError as e:
            errors.append(f"{name}: {e}")
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return cls.load(p, device=device), name
        except Exception as e:  # noqa: BLE001 - try the next algorithm
            errors.append(f"{name}: {type(e).__name__}: {e}")
    raise InvalidArgumentError(
        f"{os.fspath(p)!r} is not a PPO, MaskablePPO, A2C or DQN model: " + "; ".join(errors)
    )


def _obs_normalizer(model_path: Path, env: gym.Env) -> Callable[[Any], Any] | None:
    """Observation normalisation saved next to a model (``vecnormalize.pkl``), if any."""
    stats = model_path.parent / "vecnormalize.pkl"
    if not stats.is_file():
        return None
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: env])
    vn = VecNormalize.load(os.fspath(stats), venv)
    vn.training = False
    return vn.normalize_obs if vn.norm_obs else None


class SB3Policy(Policy):
    """A trained stable-baselines3 model acting in a tracking env.

    ``model.predict(obs, deterministic=deterministic)`` on the env's own observation (after the
    saved ``VecNormalize`` statistics, if the model was trained with them); MaskablePPO gets
    the env's ``action_masks()``.
    """

    def __init__(
        self,
        env: gym.Env,
        model: Any,
        deterministic: bool = True,
        normalize: Callable[[Any], Any] | None = None,
    ) -> None:
        super().__init__(env)
        if model.observation_space != self.base.observation_space:
            raise InvalidArgumentError(
                "the model was trained on another observation space than this env's: "
                f"{model.observation_space} vs {self.base.observation_space}"
            )
        if model.action_space != self.base.action_space:
            raise InvalidArgumentError(
                f"the model's action space {model.action_space} is not this env's "
                f"{self.base.action_space}"
            )
        self.model = model
        self.deterministic = bool(deterministic)
        self.normalize = normalize
        self.masked = type(model).__name__ == "MaskablePPO"

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        o = self.normalize(obs) if self.normalize is not None else obs
        kw = {"action_masks": self.base.action_masks()} if self.masked else {}
        action, _ = self.model.predict(o, deterministic=self.deterministic, **kw)
        return action


#: Env arguments that change the observation or action space: a model is evaluated with the
#: values it was trained with.
SPACE_KWARGS = ("action_mode", "gain_map", "t_len", "include_empty", "scene")


def model_env_kwargs(model: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``env_kwargs`` a model was trained with (``config.yml`` next to it, as written by
    ``baselines/train.py``), or {} without that file."""
    cfg = Path(model).resolve().parent / "config.yml"
    if not cfg.is_file():
        return {}
    import yaml

    data = yaml.safe_load(cfg.read_text()) or {}
    kw = dict(data.get("env_kwargs") or {}) if isinstance(data, dict) else {}
    kw.pop("split", None)
    return kw


def make_policy(name: str, env: gym.Env, *, iterations: int = 5000, seed: int = 0) -> Policy:
    """A reference policy by name (see :data:`POLICY_NAMES`): ``mcts-homotopic`` and
    ``mcts-metric`` (the paper's planner with either gain, ``iterations`` per replanning),
    ``exact-*`` (the exact OPTW planner), ``greedy`` (= ``greedy-homotopic``: follows the env's
    gain map) and ``random``; all seeded with ``seed``."""
    if name in ("mcts-homotopic", "mcts-metric", "exact-homotopic", "exact-metric"):
        planner, gain = name.split("-")
        return MCTSPolicy(env, gain=gain, planner=planner, iterations=iterations, seed=seed)
    if name in ("greedy", "greedy-homotopic"):
        return GreedyPolicy(env)
    if name == "random":
        return RandomPolicy(env, seed=seed)
    raise InvalidArgumentError(f"unknown policy {name!r}; known: {', '.join(POLICY_NAMES)}")


# -- running episodes -------------------------------------------------------------------------


@dataclass
class EpisodeRecord:
    """One episode of one policy: the env's end-of-episode metrics and what the plots need."""

    policy: str
    episode: int
    seed: int
    trajectory: int
    ret: float
    success: bool
    n_measurements: int
    n_detections: int
    ade: float
    weight_kld: float
    wall_time: float
    true_signature: str
    map_signature: str
    #: ``DE(t)`` for t = 0 .. T-1 (highest-weight final component).
    de: npt.NDArray[np.float64] = field(repr=False)
    #: ``(t, (x, y) robot, (zx, zy) or None)`` of every measurement, t = 0 included.
    measurements: list[tuple[int, tuple[float, float], tuple[float, float] | None]] = field(
        repr=False
    )

    def row(self) -> dict[str, Any]:
        """The scalar fields (a CSV row)."""
        keys = (
            "policy",
            "episode",
            "seed",
            "trajectory",
            "ret",
            "success",
            "n_measurements",
            "n_detections",
            "ade",
            "weight_kld",
            "wall_time",
            "true_signature",
            "map_signature",
        )
        return {k: getattr(self, k) for k in keys}


def _displacement_errors(core: Any) -> npt.NDArray[np.float64]:
    w = np.asarray(core.weights())
    mu = np.asarray(core.component_means(int(np.argmax(w))))
    truth = np.asarray(core.trajectory())
    return np.linalg.norm(truth - mu, axis=1)


def episode_plan(n_episodes: int, n_trajectories: int, seed: int = 0) -> list[tuple[int, int, int]]:
    """``(episode, reset seed, trajectory)`` of the benchmark's episodes: seed ``seed + i``,
    trajectory ``i mod n_trajectories`` (every test trajectory once before any repeats)."""
    if n_episodes < 1:
        raise InvalidArgumentError(f"episodes must be >= 1, got {n_episodes}")
    return [(i, seed + i, i % n_trajectories) for i in range(n_episodes)]


def run_policy(
    env: gym.Env,
    policy: Policy,
    name: str,
    plan: Sequence[tuple[int, int, int]],
    progress: Any = None,
) -> list[EpisodeRecord]:
    """Run ``policy`` on the planned episodes of ``env``; ``progress`` (a tqdm bar or None) is
    advanced once per episode."""
    core = env.unwrapped.core
    out = []
    for episode, seed, trajectory in plan:
        t0 = time.perf_counter()
        total, info = run_episode(env, policy, seed=seed, options={"trajectory": trajectory})
        wall = time.perf_counter() - t0
        if "ade" not in info:  # truncated by a wrapper before the end: metrics of the state
            info = {**info, **core.metrics()}
        out.append(
            EpisodeRecord(
                policy=name,
                episode=episode,
                seed=seed,
                trajectory=trajectory,
                ret=total,
                success=bool(info["success"]),
                n_measurements=int(info["n_measurements"]),
                n_detections=int(info["n_detections"]),
                ade=float(info["ade"]),
                weight_kld=float(info["weight_kld"]),
                wall_time=wall,
                true_signature=str(info["true_signature"]),
                map_signature=str(info["map_signature"]),
                de=_displacement_errors(core),
                measurements=list(core.measurements()),
            )
        )
        if progress is not None:
            progress.update(1)
    return out


@dataclass
class BenchResult:
    """Episodes of every policy on one env."""

    env_id: str
    env_kwargs: dict[str, Any]
    data_source: str
    n_trajectories: int
    seed: int
    iterations: int
    records: dict[str, list[EpisodeRecord]]
    env: gym.Env | None = field(default=None, repr=False)

    def summary(self) -> list[dict[str, Any]]:
        """:func:`summarize` of every policy, in run order."""
        return [summarize(name, recs) for name, recs in self.records.items()]

    def table(self) -> str:
        """The text table printed by the benchmark."""
        return format_table(self.summary())


def summarize(name: str, records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Summary of one policy's episodes: success rate (%), median measurements (t = 0
    included), mean ADE over all episodes and over the successful ones, mean weight KLD,
    median wall time per episode (s), mean return, and the number of episodes."""
    succ = np.array([r.success for r in records], dtype=bool)
    ade = np.array([r.ade for r in records], dtype=float)
    return {
        "policy": name,
        "episodes": len(records),
        "success_pct": 100.0 * float(succ.mean()) if len(records) else float("nan"),
        "median_measurements": float(np.median([r.n_measurements for r in records])),
        "mean_ade": float(ade.mean()),
        "mean_ade_success": float(ade[succ].mean()) if succ.any() else float("nan"),
        "mean_weight_kld": float(np.mean([r.weight_kld for r in records])),
        "median_wall_s": float(np.median([r.wall_time for r in records])),
        "mean_return": float(np.mean([r.ret for r in records])),
    }


_COLUMNS = (
    ("policy", "policy", "{}"),
    ("episodes", "episodes", "{:d}"),
    ("success %", "success_pct", "{:.1f}"),
    ("median meas.", "median_measurements", "{:g}"),
    ("mean ADE [m]", "mean_ade", "{:.2f}"),
    ("median wall [ms]", "median_wall_s", "ms"),
    ("mean return", "mean_return", "{:.3f}"),
)


def _cells(row: dict[str, Any]) -> list[str]:
    out = []
    for _, key, fmt in _COLUMNS:
        v = row[key]
        out.append(f"{1000 * v:.1f}" if fmt == "ms" else fmt.format(v))
    return out


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """Aligned text table of :func:`summarize` rows."""
    head = [c[0] for c in _COLUMNS]
    body = [_cells(r) for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]

    def line(cells: list[str]) -> str:
        first = cells[0].ljust(widths[0])
        rest = [c.rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest])

    return "\n".join([line(head), line(["-" * w for w in widths]), *map(line, body)])


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table of :func:`summarize` rows (same columns as :func:`format_table`)."""
    head = [c[0] for c in _COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in rows]
    return "\n".join(lines)


def run_bench(
    env_id: str = DEFAULT_ENV,
    policies: Sequence[str] = DEFAULT_POLICIES,
    episodes: int | None = None,
    seed: int = 0,
    iterations: int = 5000,
    model: str | os.PathLike[str] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    deterministic: bool = True,
    model_first: bool = False,
    torch_threads: int | None = 1,
) -> BenchResult:
    """Run the policies (and the model, if given) on the same test episodes of ``env_id``.

    ``episodes`` None: every test trajectory once. With a model, the env arguments that shape
    the spaces (:data:`SPACE_KWARGS`) are the ones it was trained with, where known. Returns
    the per-episode records (the model's first with ``model_first``). ``torch_threads`` sets
    torch's thread count when a model is given (one thread is several times faster for these
    small networks on a busy machine; None leaves it).
    """
    kwargs = dict(env_kwargs or {})
    if model is not None:
        trained = model_env_kwargs(model)
        for k in SPACE_KWARGS:
            if k in trained and kwargs.get(k, trained[k]) != trained[k]:
                print(f"note: {k} = {trained[k]!r} as the model was trained (not {kwargs[k]!r})")
            if k in trained:
                kwargs[k] = trained[k]
    env = make_env(env_id, **kwargs)
    base = env.unwrapped
    n_traj = int(base.model.n_trajectories)
    plan = episode_plan(n_traj if episodes is None else int(episodes), n_traj, seed)
    built: list[tuple[str, Policy]] = [
        (name, make_policy(name, env, iterations=iterations, seed=seed)) for name in policies
    ]
    if model is not None:
        if torch_threads is not None:
            import torch

            torch.set_num_threads(int(torch_threads))
        loaded, algo = load_model(model)
        norm = _obs_normalizer(Path(model), env)
        learned = (algo, SB3Policy(env, loaded, deterministic=deterministic, normalize=norm))
        if model_first:
            built.insert(0, learned)
        else:
            built.append(learned)
    if not built:
        raise InvalidArgumentError("no policies to run")
    names = [n for n, _ in built]
    if len(set(names)) != len(names):
        raise InvalidArgumentError(f"policy names repeat: {names}")
    records: dict[str, list[EpisodeRecord]] = {}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(plan) * len(built), unit="ep", desc=env_id, dynamic_ncols=True)
    try:
        for name, pol in built:
            if bar is not None:
                bar.set_postfix_str(name)
            records[name] = run_policy(env, pol, name, plan, bar)
    finally:
        if bar is not None:
            bar.close()
    return BenchResult(
        env_id=env_id,
        env_kwargs=kwargs,
        data_source=str(base.data_source),
        n_trajectories=n_traj,
        seed=seed,
        iterations=iterations,
        records=records,
        env=env,
    )


# -- plots ------------------------------------------------------------------------------------


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    return fig


_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _draw_scene(ax: Any, scene: Any, rays: bool = True) -> None:
    b = np.asarray(scene.boundary)
    ax.plot(np.r_[b[:, 0], b[:1, 0]], np.r_[b[:, 1], b[:1, 1]], color="black", lw=0.8)
    for p in scene.obstacles:
        p = np.asarray(p)
        ax.fill(p[:, 0], p[:, 1], facecolor="0.35", edgecolor="black", lw=0.5, zorder=3)
    if rays:
        for x, y0, y1 in np.asarray(scene.rays):
            ax.plot([x, x], [y0, y1], color="0.5", lw=0.5, ls=":", zorder=2)


def _limits(ax: Any, bounds: tuple[float, float, float, float]) -> None:
    x0, x1, y0, y1 = bounds
    pad = 0.02 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)


def _grid_shape(n: int, max_cols: int = 3) -> tuple[int, int]:
    cols = min(n, max_cols, int(np.ceil(np.sqrt(n))) if n == 4 else max_cols)
    return (n + cols - 1) // cols, cols


def plot_measurements(result: BenchResult, path: Path) -> Path:
    """Histogram of measurements per episode, one panel per policy (paper Figs. 5a-7a)."""
    names = list(result.records)
    rows, cols = _grid_shape(len(names))
    fig = _figure(3.3 * cols, 2.5 * rows)
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1)
        n = np.array([r.n_measurements for r in result.records[name]])
        bins = np.arange(n.min() - 0.5, n.max() + 1.5, max(1, int(np.ceil((np.ptp(n) + 1) / 40))))
        ax.hist(n, bins=bins, color=_COLORS[k % len(_COLORS)], alpha=0.85)
        ax.axvline(np.median(n), color="black", lw=1, ls="--")
        ax.set_title(f"{name} (median {np.median(n):g})", fontsize=9)
        ax.set_xlabel("measurements per episode", fontsize=8)
        ax.set_ylabel("episodes", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{result.env_id}: measurements per episode ({result.data_source} data)", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_displacement_error(result: BenchResult, path: Path) -> Path:
    """Median ``DE(t)`` with the interquartile band per policy (paper Figs. 5b-7b)."""
    fig = _figure(6.5, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    for k, (name, recs) in enumerate(result.records.items()):
        de = np.stack([r.de for r in recs])
        q1, med, q3 = np.percentile(de, [25, 50, 75], axis=0)
        t = np.arange(de.shape[1])
        c = _COLORS[k % len(_COLORS)]
        ax.plot(t, med, color=c, lw=1.6, label=f"{name} (ADE {de.mean():.2f} m)")
        ax.fill_between(t, q1, q3, color=c, alpha=0.18, lw=0)
    ax.set_xlabel("t", fontsize=9)
    ax.set_ylabel("DE(t) [m]", fontsize=9)
    ax.set_title(
        f"{result.env_id}: displacement error, median and interquartile range", fontsize=10
    )
    ax.legend(fontsize=8)
    ax.set_ylim(bottom=0)
    ax.tick_params(labelsize=8)
    fig.tight_layout()
    fig.savefig(path)
    return path


def plot_sensing_heatmap(result: BenchResult, path: Path) -> Path:
    """Where each policy senses (all episodes, the initial measurement at t = 0 left out):
    visit counts on ~1 m bins, like the paper's Fig. 1."""
    env = result.env
    assert env is not None
    scene = env.unwrapped.model.scene
    bounds = env.unwrapped.model.workspace
    x0, x1, y0, y1 = bounds
    step = max(0.5, max(x1 - x0, y1 - y0) / 60.0)
    xe = np.arange(x0, x1 + step, step)
    ye = np.arange(y0, y1 + step, step)
    names = list(result.records)
    rows, cols = _grid_shape(len(names), max_cols=2 if (x1 - x0) > 1.3 * (y1 - y0) else 3)
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    fig = _figure(4.8 * cols, (4.8 * aspect + 0.5) * rows + 0.4)
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1)
        pts = np.array(
            [m[1] for r in result.records[name] for m in r.measurements if m[0] > 0]
        ).reshape(-1, 2)
        h, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=(xe, ye))
        img = np.ma.masked_equal(h.T, 0)
        im = ax.imshow(
            img,
            origin="lower",
            extent=(xe[0], xe[-1], ye[0], ye[-1]),
            cmap="inferno_r",
            interpolation="nearest",
            zorder=1,
        )
        _draw_scene(ax, scene, rays=False)
        _limits(ax, bounds)
        n_ep = len(result.records[name])
        ax.set_title(f"{name}: {len(pts)} measurements in {n_ep} episodes", fontsize=9)
        cb = fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
        cb.ax.tick_params(labelsize=7)
    fig.suptitle(f"{result.env_id}: sensing locations (visits per cell)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    return path


def _homotopic_model(env: gym.Env) -> Any:
    """The env's fitted :class:`hig_env.HomotopicModel`."""
    return env.unwrapped.model.homotopic_model


def plot_heatcube(result: BenchResult, path: Path, policy: str | None = None) -> Path | None:
    """Slices of the homotopic and the metric gain heatcube of one episode (the first of
    ``policy``, default the first MCTS policy), built on the belief after the initial
    measurement at t = 0, at four future times; the pedestrian's true position at each time
    is marked. Returns None when the env's model is not in the model cache."""
    from ._core import Belief

    env = result.env
    assert env is not None
    model = _homotopic_model(env)
    if model is None:
        return None
    names = list(result.records)
    if policy is None:
        policy = next((n for n in names if n.startswith("mcts")), names[0])
    rec = result.records[policy][0]
    env.reset(seed=rec.seed, options={"trajectory": rec.trajectory})
    core = env.unwrapped.core
    truth = np.asarray(core.trajectory())
    first = rec.measurements[0]
    belief = Belief(model)
    belief.update(first[1], first[0], first[2])
    scene = env.unwrapped.model.scene
    xs, ys = np.asarray(scene.grid_x), np.asarray(scene.grid_y)
    dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
    extent = (xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy)
    cubes = {kind: belief.heatcube(kind, 0) for kind in ("homotopic", "metric")}
    n_times = cubes["homotopic"][0].shape[0]
    t_first = cubes["homotopic"][1]
    times = [t_first + int(round(f * (n_times - 1))) for f in (0.1, 0.3, 0.5, 0.7)]
    bounds = env.unwrapped.model.workspace
    aspect = (bounds[3] - bounds[2]) / max(bounds[1] - bounds[0], 1e-9)
    panel = 2.9
    fig = _figure(4 * panel + 0.8, 2 * (panel * aspect + 0.45) + 0.5)
    fig.subplots_adjust(left=0.04, right=0.93, bottom=0.06, top=0.86, wspace=0.18, hspace=0.32)
    for row, kind in enumerate(("homotopic", "metric")):
        cube, t0 = cubes[kind]
        vmax = float(np.nanmax(cube)) if np.isfinite(cube).any() else 1.0
        for col, t in enumerate(times):
            ax = fig.add_subplot(2, len(times), row * len(times) + col + 1)
            sl = cube[t - t0] / (vmax if vmax > 0 else 1.0)
            im = ax.imshow(
                np.ma.masked_invalid(sl),
                origin="lower",
                extent=extent,
                cmap="viridis",
                vmin=0.0,
                vmax=1.0,
                interpolation="nearest",
                zorder=1,
            )
            _draw_scene(ax, scene)
            ax.plot(truth[: t + 1, 0], truth[: t + 1, 1], color="white", lw=1.0, zorder=5)
            ax.plot(*truth[t], "o", color="red", ms=4, zorder=6)
            _limits(ax, bounds)
            ax.set_title(f"{kind} gain, t = {t}", fontsize=8)
        cax = fig.add_axes((0.945, 0.52 - 0.45 * row, 0.012, 0.32))
        fig.colorbar(im, cax=cax).ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{result.env_id}: expected gain of sensing at time t (heatcube slices of the belief "
        f"after the measurement at t = 0)\ntrajectory {rec.trajectory}, class "
        f"{rec.true_signature}; each row scaled by its maximum; red dot: the pedestrian at t",
        fontsize=9,
    )
    fig.savefig(path)
    return path


def write_plots(result: BenchResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the benchmark's PNGs into ``out_dir``: ``measurements.png``, ``de_t.png``,
    ``sensing_heatmap.png`` and ``heatcube.png``. Returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_measurements(result, out / "measurements.png"),
        plot_displacement_error(result, out / "de_t.png"),
        plot_sensing_heatmap(result, out / "sensing_heatmap.png"),
    ]
    cube = plot_heatcube(result, out / "heatcube.png")
    if cube is not None:
        paths.append(cube)
    return paths


def write_records(result: BenchResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``episodes.csv`` (one row per episode), ``summary.json`` and ``table.txt``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [r.row() for recs in result.records.values() for r in recs]
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    meta = {
        "env_id": result.env_id,
        "env_kwargs": result.env_kwargs,
        "data_source": result.data_source,
        "n_trajectories": result.n_trajectories,
        "seed": result.seed,
        "iterations": result.iterations,
        "summary": result.summary(),
    }
    (out / "summary.json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    (out / "table.txt").write_text(result.table() + "\n")
    return [out / "episodes.csv", out / "summary.json", out / "table.txt"]


# -- markdown sections --------------------------------------------------------------------------


#: The start of a new ``docs/RESULTS.md``.
RESULTS_PREAMBLE = """# Results

Sections of this file are written by scripts; each lies between `<!-- name:begin -->` and
`<!-- name:end -->` markers and is replaced only by its own script.
"""


def update_markdown_section(
    path: str | os.PathLike[str], key: str, title: str, body: str, preamble: str = ""
) -> None:
    """Create or replace one section of a Markdown file, leaving the rest untouched.

    The section is everything between ``<!-- key:begin -->`` and ``<!-- key:end -->``; when the
    markers are absent it is appended (with ``## title`` above it). A new file starts with
    ``preamble``.
    """
    p = Path(path)
    text = p.read_text() if p.exists() else preamble
    begin, end = f"<!-- {key}:begin -->", f"<!-- {key}:end -->"
    block = f"{begin}\n{body.strip()}\n{end}"
    pat = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if pat.search(text):
        text = pat.sub(lambda _: block, text, count=1)
    else:
        text = text.rstrip("\n") + ("\n\n" if text.strip() else "") + f"## {title}\n\n{block}\n"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text if text.endswith("\n") else text + "\n")


# -- command line -----------------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``bench`` command's arguments."""
    p.add_argument("--env", default=DEFAULT_ENV, help=f"env id (default {DEFAULT_ENV})")
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes per policy (default: every test trajectory once)",
    )
    p.add_argument(
        "--policies",
        default=",".join(DEFAULT_POLICIES),
        help=f"comma-separated, from {', '.join(POLICY_NAMES)} (default %(default)s)",
    )
    p.add_argument("--model", default=None, help="a trained SB3 model zip to add")
    p.add_argument("--out", default=None, help="output folder (default hig-bench/<env>-<time>)")
    p.add_argument("--seed", type=int, default=0, help="seed of episode 0 (default 0)")
    p.add_argument("--iterations", type=int, default=5000, help="MCTS iterations per replanning")
    p.add_argument("--include-empty", action="store_true", help="keep the class () (ablation)")
    p.add_argument("--reward-mode", default="homotopic", choices=("homotopic", "metric"))
    p.add_argument("--action-mode", default="discrete", choices=("discrete", "continuous"))
    p.add_argument("--data-dir", default=None, help="real data folder (default $HIG_ENV_DATA)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def default_out_dir(env_id: str) -> Path:
    """``hig-bench/<scene>-<YYYYmmdd-HHMMSS>`` in the working directory."""
    name = env_id.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    return Path("hig-bench") / f"{name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def env_kwargs_from(args: argparse.Namespace) -> dict[str, Any]:
    """Env keyword arguments from the command line."""
    kw: dict[str, Any] = {
        "include_empty": bool(args.include_empty),
        "reward_mode": args.reward_mode,
        "action_mode": args.action_mode,
    }
    if args.data_dir:
        kw["data_dir"] = args.data_dir
    return kw


def main(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments; print the table and where the files went."""
    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    t0 = time.perf_counter()
    result = run_bench(
        args.env,
        policies=policies,
        episodes=args.episodes,
        seed=args.seed,
        iterations=args.iterations,
        model=args.model,
        env_kwargs=env_kwargs_from(args),
        progress=not args.no_progress,
    )
    out = Path(args.out) if args.out else default_out_dir(args.env)
    files = write_records(result, out)
    if not args.no_plots:
        files += write_plots(result, out)
    n = len(next(iter(result.records.values())))
    print(
        f"\n{result.env_id}: {n} test episodes per policy ({result.n_trajectories} test "
        f"trajectories, {result.data_source} data), seeds {args.seed}..{args.seed + n - 1}, "
        f"MCTS {args.iterations} iterations per replanning\n"
    )
    print(result.table())
    print(f"\nwrote {len(files)} files to {out.resolve()}/ in {time.perf_counter() - t0:.1f} s:")
    for f in files:
        print(f"  {f.name}")
    return 0
