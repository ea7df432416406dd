"""Running the benchmark's episodes: the episode plan, one policy's episodes as
:class:`EpisodeRecord` s, and :func:`run_bench` over every policy (and a trained model)."""

from __future__ import annotations

import functools
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from ..errors import InvalidArgumentError, SyntheticDataWarning
from ..policies import Policy, run_episode
from .learned import RLlibPolicyFactory, SB3PolicyFactory, model_env_kwargs, train_kwargs
from .policies import DEFAULT_POLICIES, POLICY_NAMES, make_policy
from .report import format_table, summarize

__all__ = [
    "DEFAULT_ENV",
    "EPISODE_METRICS",
    "BenchResult",
    "EpisodeRecord",
    "episode_plan",
    "make_env",
    "run_bench",
    "run_policy",
]


#: The env the benchmark runs on by default.
DEFAULT_ENV = "HomotopicTracking-ATC-v0"


#: Episode-end metrics the env puts in the last ``info`` (``Monitor(info_keywords=...)``).
EPISODE_METRICS = ("ade", "weight_kld", "success", "n_measurements", "n_detections")


def make_env(env_id: str = DEFAULT_ENV, split: str = "test", **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id, split=split, **kwargs)`` without the synthetic-data warning
    (the data source is reported by :class:`BenchResult` instead)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, split=split, **kwargs)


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
    #: Calibration (docs/DESIGN.md, "Calibration"): (measurement, later time) pairs and those
    #: inside the nominal 95 % region of the MAP component and of the mixture.
    coverage_pairs: int = 0
    coverage_map_inside: int = 0
    coverage_mix_inside: int = 0
    #: Prior predictive log-likelihood of the true trajectory per 2-D point, nats.
    prior_loglik_per_point: float = float("nan")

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
            "coverage_pairs",
            "coverage_map_inside",
            "coverage_mix_inside",
            "prior_loglik_per_point",
        )
        return {k: getattr(self, k) for k in keys}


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
        measurements = list(core.measurements())
        calib = env.unwrapped.model.calibration(int(core.trajectory_index), measurements, seed)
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
                de=np.asarray(core.displacement_errors()),
                measurements=measurements,
                coverage_pairs=int(calib["coverage_pairs"]),
                coverage_map_inside=int(calib["coverage_map_inside"]),
                coverage_mix_inside=int(calib["coverage_mix_inside"]),
                prior_loglik_per_point=float(calib["prior_loglik_per_point"]),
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
    #: The scene (``hig_env.Scene``) and the robot's workspace box, for the plots.
    scene: Any = field(default=None, repr=False)
    workspace: tuple[float, float, float, float] | None = None

    def summary(self) -> list[dict[str, Any]]:
        """:func:`summarize` of every policy, in run order."""
        return [summarize(name, recs) for name, recs in self.records.items()]

    def table(self) -> str:
        """The text table printed by the benchmark."""
        return format_table(self.summary())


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
    rllib_checkpoint: str | os.PathLike[str] | None = None,
    ray: str | bool | None = None,
    ray_workers: int | None = None,
) -> BenchResult:
    """Run the policies (and the model, if given) on the same test episodes of ``env_id``.

    ``episodes`` None: every test trajectory once. With a model, the env arguments that shape
    the spaces (:data:`SPACE_KWARGS`) are the ones it was trained with, where known. Returns
    the per-episode records (the model's first with ``model_first``). ``torch_threads`` sets
    torch's thread count when a model is given (one thread is several times faster for these
    small networks on a busy machine; None leaves it). ``rllib_checkpoint`` adds a trained
    RLlib policy (an ``Algorithm.save_to_path`` folder) like ``model``. ``ray`` runs the
    episodes as Ray tasks (:mod:`hig_env.ray_bench`): an address, or True for a local cluster
    (``ray_workers`` tasks at once, default all its CPUs); the records are the local run's.
    """
    kwargs = dict(env_kwargs or {})
    learned: list[tuple[str, Callable[[gym.Env], Policy]]] = []
    if model is not None:
        sb3 = SB3PolicyFactory(model, deterministic=deterministic, torch_threads=torch_threads)
        learned.append((sb3.algo, sb3))
        train_kwargs(kwargs, model_env_kwargs(model))
    if rllib_checkpoint is not None:
        rl = RLlibPolicyFactory(
            rllib_checkpoint, deterministic=deterministic, torch_threads=torch_threads
        )
        learned.append((rl.algo, rl))
        train_kwargs(kwargs, rl.env_kwargs)
    env = make_env(env_id, **kwargs)
    base = env.unwrapped
    n_traj = int(base.model.n_trajectories)
    plan = episode_plan(n_traj if episodes is None else int(episodes), n_traj, seed)
    unknown = [n for n in policies if n not in POLICY_NAMES]  # fail here, not in a worker
    if unknown:
        known = ", ".join(POLICY_NAMES)
        raise InvalidArgumentError(f"unknown policy {unknown[0]!r}; known: {known}")
    built: list[tuple[str, Callable[[gym.Env], Policy]]] = [
        (name, functools.partial(make_policy, name, iterations=iterations, seed=seed))
        for name in policies
    ]
    built = learned + built if model_first else built + learned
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
        if ray is not None and ray is not False:
            from ..ray_bench import RayEpisodeRunner, env_payload

            runner = RayEpisodeRunner(None if ray is True else str(ray), workers=ray_workers)
            runner.submit(env_payload(env, env_id, kwargs), built, plan)
            records = runner.collect(bar)
        else:
            for name, factory in built:
                if bar is not None:
                    bar.set_postfix_str(name)
                records[name] = run_policy(env, factory(env), name, plan, bar)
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
        scene=base.model.scene,
        workspace=tuple(base.model.workspace),
    )
