"""One benchmark episode: the env the bench plays (:func:`make_env`), the episode plan, and
one policy's episodes as :class:`EpisodeRecord` s (:func:`play_episode`, :func:`run_policy`),
wherever they run (this process, :mod:`.pool`'s processes or :mod:`.ray_bench`'s tasks)."""

from __future__ import annotations

import resource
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
    "available_memory",
    "check_plan_size",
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


#: Bytes one planned episode takes at least (its plan entry and task), and one finished
#: record (the dataclass, ``DE(t)`` and the measurements), kept until the run's end.
PLAN_BYTES_PER_EPISODE = 256
RECORD_BYTES = 4096


def available_memory() -> int:
    """Bytes of memory this process may still take: the kernel's ``MemAvailable``
    (``/proc/meminfo``; 2^46 elsewhere), capped by the address-space limit (``ulimit -v``)."""
    have = 1 << 46
    try:
        with open("/proc/meminfo", "rb") as f:
            for line in f:
                if line.startswith(b"MemAvailable:"):
                    have = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        have = min(have, max(0, soft))
    return have


def _human(n: float) -> str:
    units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"]
    u = 0
    while n >= 1024 and u + 1 < len(units):
        n /= 1024
        u += 1
    return f"{n:.1f} {units[u]}"


def check_plan_size(n_episodes: int, rows: int = 1, what: str = "episodes") -> None:
    """Refuse, before anything is built, a plan of ``n_episodes`` episodes of ``rows``
    policies whose plan and records would not fit in :func:`available_memory`
    (:class:`InvalidArgumentError` naming ``what``, the footprint and the memory)."""
    per = PLAN_BYTES_PER_EPISODE + max(1, int(rows)) * RECORD_BYTES
    need = int(n_episodes) * per
    have = available_memory()
    if need > have:
        raise InvalidArgumentError(
            f"{what} = {n_episodes}: the plan and the records of {max(1, int(rows))} policies "
            f"need about {_human(need)} ({_human(per)} per episode), more than the "
            f"{_human(have)} of memory available"
        )


def episode_plan(
    n_episodes: int, n_trajectories: int, seed: int = 0, rows: int = 1
) -> list[tuple[int, int, int]]:
    """``(episode, reset seed, trajectory)`` of the benchmark's episodes: seed ``seed + i``,
    trajectory ``i mod n_trajectories`` (every test trajectory once before any repeats).
    A plan whose episodes of ``rows`` policies would not fit in memory is refused first
    (:func:`check_plan_size`)."""
    if n_episodes < 1:
        raise InvalidArgumentError(f"episodes must be >= 1, got {n_episodes}")
    check_plan_size(n_episodes, rows)
    last = seed + n_episodes - 1
    if last > 2**64 - 1:
        raise InvalidArgumentError(
            f"seed {seed} with {n_episodes} episodes: the last episode's seed would be {last}, "
            f"above the largest seed 2**64 - 1; use a seed <= {2**64 - n_episodes}"
        )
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
