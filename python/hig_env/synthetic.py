"""Synthetic pedestrian tracks for the built-in scenes: the default data when no real data is
configured.

The generator (Rust core) simulates walkers between the entrances of a scene, around its
obstacles, with route choice over homotopy classes, per-walker speeds, smooth heading noise
and collision avoidance (ORCA). ATC and THÖR are calibrated on the real data (see
``docs/DATA.md``). Datasets are cached on disk, in ``$HIG_ENV_CACHE_DIR/synthetic`` when set,
else in the user cache folder (``.../hig-env/synthetic``), keyed by scene, generator version,
config and seed; a damaged cache file is regenerated with a ``CacheWarning`` naming it.

>>> from hig_env import synthetic
>>> tracks = synthetic.generate("sim3", seed=0)          # doctest: +SKIP
>>> tracks[0].points.shape                               # doctest: +SKIP
(101, 2)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from . import _core, params
from .errors import InvalidArgumentError, short_repr

__all__ = ["SyntheticTrack", "cache_path", "cache_status", "config", "generate"]


class SyntheticTrack(NamedTuple):
    """One generated pedestrian: id, time stamps (N,) in seconds, positions (N, 2) in metres."""

    id: str
    times: npt.NDArray[np.float64]
    points: npt.NDArray[np.float64]


def config(scene: str, n_walkers: int | None = params.default("n_walkers")) -> dict[str, Any]:
    """The generator settings of a scene: sample interval ``dt`` (s), ``n_walkers``,
    ``sessions`` (independently simulated groups; the unit of the progress bar),
    ``generator_version`` and ``config_hash``."""
    dt, n, sessions, version, digest = _core.synthetic_config(
        scene, params.check("n_walkers", n_walkers)
    )
    return {
        "dt": dt,
        "n_walkers": n,
        "sessions": sessions,
        "generator_version": version,
        "config_hash": digest,
    }


def cache_path(
    scene: str,
    seed: int = params.default("seed"),
    n_walkers: int | None = params.default("n_walkers"),
) -> str | None:
    """Path of the dataset's cache file (None when there is no cache folder)."""
    return _core.synthetic_cache_path(scene, *_checked(seed, n_walkers))


def cache_status(
    scene: str,
    seed: int = params.default("seed"),
    n_walkers: int | None = params.default("n_walkers"),
) -> str:
    """``"disabled"``, ``"missing"``, ``"valid"`` or ``"invalid: <reason>"``."""
    return _core.synthetic_cache_status(scene, *_checked(seed, n_walkers))


def _checked(seed: Any, n_walkers: Any) -> tuple[int, int | None]:
    """``seed`` and ``n_walkers`` checked by the core's parameter table."""
    return params.check("seed", seed), params.check("n_walkers", n_walkers)


def generate(
    scene: str,
    seed: int = params.default("seed"),
    n_walkers: int | None = params.default("n_walkers"),
    *,
    progress: bool = True,
    cache: bool = True,
) -> list[SyntheticTrack]:
    """Synthetic tracks of a built-in scene (``atc``, ``thor``, ``sim3`` .. ``sim7``).

    Same ``(scene, seed, n_walkers)``, same tracks. ``n_walkers=None`` uses the scene's
    default (enough for the paper's class counts). With ``progress``, a tqdm bar appears when
    generation takes more than half a second (never on a cache hit).
    """
    seed, n_walkers = _checked(seed, n_walkers)
    if not isinstance(cache, (bool, np.bool_)):
        raise InvalidArgumentError(f"cache must be True or False, got {short_repr(cache)}")
    bar = None

    def report(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=total, desc=f"synthetic {scene}", unit="session", delay=0.5, leave=False
            )
        bar.update(done - bar.n)

    try:
        raw = _core.generate_synthetic(
            scene, seed, n_walkers, report if progress else None, bool(cache)
        )
    finally:
        if bar is not None:
            bar.close()
    return [SyntheticTrack(i, t, p) for i, t, p in raw]
