"""One benchmark episode: the env the bench plays (:func:`make_env`), the episode plan, and
one policy's episodes as :class:`EpisodeRecord` s (:func:`play_episode`, :func:`run_policy`),
wherever they run (this process, :mod:`.pool`'s processes or :mod:`.ray_bench`'s tasks)."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from .. import params
from ..errors import InvalidArgumentError, SyntheticDataWarning
from ..policies import Policy, run_episode

__all__ = [
    "DEFAULT_ENV",
    "EPISODE_METRICS",
    "ROW_FIELDS",
    "EpisodeRecord",
    "episode_plan",
    "make_env",
    "play_episode",
    "run_policy",
]


#: The env the benchmark runs on by default.
DEFAULT_ENV = "HomotopicTracking-ATC-v0"


#: Episode-end metrics the env puts in the last ``info`` (``Monitor(info_keywords=...)``).
EPISODE_METRICS = ("ade", "weight_kld", "success", "n_measurements", "n_detections")


def make_env(
    env_id: str = DEFAULT_ENV, split: str = params.default("eval_split"), **kwargs: Any
) -> gym.Env:
    """``gymnasium.make(env_id, split=split, **kwargs)`` without the synthetic-data warning
    (the data source is reported by :class:`BenchResult` instead)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, split=split, **kwargs)


#: The columns of ``episodes.csv``: the scalar fields of :class:`EpisodeRecord`.
ROW_FIELDS = (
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
    "pred_loglik",
)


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
    pred_loglik: float = float("nan")

    def row(self) -> dict[str, Any]:
        """The scalar fields (a CSV row, the columns :data:`ROW_FIELDS`)."""
        return {k: getattr(self, k) for k in ROW_FIELDS}

    def to_json(self) -> dict[str, Any]:
        """Every field as JSON values (``de`` and ``measurements`` as lists);
        :meth:`from_json` gives the record back exactly (floats round-trip through JSON)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["de"] = [float(x) for x in np.asarray(self.de, dtype=np.float64)]
        d["measurements"] = [
            [int(t), [float(p[0]), float(p[1])], None if z is None else [float(z[0]), float(z[1])]]
            for t, p, z in self.measurements
        ]
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> EpisodeRecord:
        """The record of a :meth:`to_json` dict."""
        kw = {f.name: d[f.name] for f in fields(cls) if f.name in d}
        kw["de"] = np.asarray(d["de"], dtype=np.float64)
        kw["measurements"] = [
            (int(t), (float(p[0]), float(p[1])), None if z is None else (float(z[0]), float(z[1])))
            for t, p, z in d["measurements"]
        ]
        return cls(**kw)


def episode_plan(n_episodes: int, n_trajectories: int, seed: int = 0) -> list[tuple[int, int, int]]:
    """``(episode, reset seed, trajectory)`` of the benchmark's episodes: seed ``seed + i``,
    trajectory ``i mod n_trajectories`` (every test trajectory once before any repeats)."""
    if n_episodes < 1:
        raise InvalidArgumentError(f"episodes must be >= 1, got {n_episodes}")
    return [(i, seed + i, i % n_trajectories) for i in range(n_episodes)]


def play_episode(
    env: gym.Env, policy: Policy, name: str, episode: int, seed: int, trajectory: int
) -> EpisodeRecord:
    """One planned episode ``(episode, seed, trajectory)`` of ``policy`` (named ``name``) on
    ``env``: its record. A function of its arguments alone (bar ``wall_time``), wherever and
    in whatever order it runs."""
    base: Any = env.unwrapped  # the tracking env (its core and model)
    core = base.core
    t0 = time.perf_counter()
    total, info = run_episode(env, policy, seed=seed, options={"trajectory": trajectory})
    wall = time.perf_counter() - t0
    if "ade" not in info:  # truncated by a wrapper before the end: metrics of the state
        info = {**info, **core.metrics()}
    measurements = list(core.measurements())
    calib = base.model.calibration(int(core.trajectory_index), measurements, seed)
    return EpisodeRecord(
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
        pred_loglik=float(calib["pred_loglik"]),
    )


def run_policy(
    env: gym.Env,
    policy: Policy,
    name: str,
    plan: Sequence[tuple[int, int, int]],
    progress: Any = None,
) -> list[EpisodeRecord]:
    """Run ``policy`` on the planned episodes of ``env``; ``progress`` (a tqdm bar or None) is
    advanced once per episode."""
    out = []
    for episode, seed, trajectory in plan:
        out.append(play_episode(env, policy, name, episode, seed, trajectory))
        if progress is not None:
            progress.update(1)
    return out
