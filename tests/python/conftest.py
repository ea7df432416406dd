"""Shared fixtures: where the real data lives (``HIG_ENV_SHARED_DATA`` or ``../shared/data``),
and the NumPy h-signature oracle of the scene and dataset tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def shared_data_dir() -> Path:
    """The folder of real data files: ``$HIG_ENV_SHARED_DATA`` or ``<repo>/../shared/data``."""
    env = os.environ.get("HIG_ENV_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


REQUIRE_DATA_ENV = "HIG_ENV_REQUIRE_DATA"


def skip_without_data(reason: str) -> None:
    """Skip a real-data test with ``reason``; under ``HIG_ENV_REQUIRE_DATA=1`` (set by CI) fail
    it instead, so a missing data folder can never pass as a skipped suite."""
    if os.environ.get(REQUIRE_DATA_ENV) == "1" or os.environ.get("CI") in ("true", "1"):
        pytest.fail(f"{reason}; {REQUIRE_DATA_ENV}=1 (or CI) requires the real data", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(autouse=True)
def _fresh_cache_warnings(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test is a run of its own for the once-per-run CacheWarnings (the core lists those
    issued in ``HIG_ENV_CACHE_WARNED``, which the processes it starts inherit)."""
    monkeypatch.delenv("HIG_ENV_CACHE_WARNED", raising=False)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not path.is_dir():
        skip_without_data(f"real data folder {path} is absent (set HIG_ENV_SHARED_DATA)")
    return path


def numpy_signature(path: np.ndarray, rays: np.ndarray) -> list[int]:
    """Reference h-signature: ray k (x = rays[k,0], from y = rays[k,1] to rays[k,2]) is crossed
    by segment a->b when its x is in the half-open interval (min(ax, bx), max(ax, bx)] and the
    segment's height there is in [y0, top]; +k rightwards, -k leftwards, in order along it."""
    word: list[int] = []
    for a, b in zip(path[:-1], path[1:], strict=True):
        if a[0] == b[0]:
            continue
        lo, hi = min(a[0], b[0]), max(a[0], b[0])
        hits = []
        for k, (x, y0, top) in enumerate(rays, start=1):
            if lo < x <= hi:
                s = (x - a[0]) / (b[0] - a[0])
                y = a[1] + s * (b[1] - a[1])
                if y0 <= y <= top:
                    hits.append((s, k if b[0] > a[0] else -k))
        word.extend(letter for _, letter in sorted(hits))
    return word


def numpy_reduce(word: list[int]) -> list[int]:
    """Free-group reduction: adjacent letters ``k``, ``-k`` cancel."""
    out: list[int] = []
    for a in word:
        if out and out[-1] == -a:
            out.pop()
        else:
            out.append(a)
    return out
