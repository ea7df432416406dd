"""The synthetic generator through Python: shapes, determinism, validity against a NumPy
geometry oracle, the disk cache and its repair, progress reporting and errors."""

from __future__ import annotations

import numpy as np
import pytest

import hig_env
from hig_env import _core, synthetic
from hig_env.errors import CacheWarning, InvalidArgumentError, UnknownSceneError

DT = {"atc": 1.0, "thor": 0.4, "sim3": 0.2, "sim4": 0.2, "sim5": 0.2, "sim6": 0.2, "sim7": 0.2}


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HIG_ENV_CACHE_DIR", str(tmp_path / "cache"))


def inside(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test, vectorised over points."""
    x, y = pts[:, 0][:, None], pts[:, 1][:, None]
    a, b = poly, np.roll(poly, -1, axis=0)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[:, 0] + (y - a[:, 1]) / (b[:, 1] - a[:, 1]) * (b[:, 0] - a[:, 0])
    return ((crosses & (x < xc)).sum(axis=1) % 2) == 1


def edge_distance(poly: np.ndarray, p: np.ndarray) -> float:
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    t = np.clip(((p - a) * d).sum(1) / np.maximum((d * d).sum(1), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * d - p, axis=1).min())


@pytest.mark.parametrize("name", sorted(DT))
def test_tracks_are_valid(name):
    scene = hig_env.Scene.builtin(name)
    tracks = synthetic.generate(name, seed=5, n_walkers=120, progress=False)
    assert len(tracks) >= 115
    assert len({t.id for t in tracks}) == len(tracks)
    for t in tracks:
        assert t.points.ndim == 2 and t.points.shape[1] == 2 and t.points.dtype == np.float64
        assert t.times.shape == (len(t.points),)
        np.testing.assert_allclose(np.diff(t.times), DT[name], atol=1e-9)
        for obstacle in scene.obstacles:
            assert not inside(obstacle, t.points).any(), t.id
        assert inside(scene.boundary, t.points).all(), t.id
        assert edge_distance(scene.boundary, t.points[0]) < 2.0
        assert edge_distance(scene.boundary, t.points[-1]) < 2.0
    assert synthetic.config(name)["dt"] == DT[name]


def test_deterministic_in_the_seed():
    a = synthetic.generate("sim4", seed=11, n_walkers=80, progress=False, cache=False)
    b = synthetic.generate("sim4", seed=11, n_walkers=80, progress=False, cache=False)
    c = synthetic.generate("sim4", seed=12, n_walkers=80, progress=False, cache=False)
    assert [t.id for t in a] == [t.id for t in b]
    for s, t in zip(a, b, strict=True):
        np.testing.assert_array_equal(s.points, t.points)
        np.testing.assert_array_equal(s.times, t.times)
    assert any(
        s.points.shape != t.points.shape or not np.array_equal(s.points, t.points)
        for s, t in zip(a, c, strict=False)
    )


def test_cache_roundtrip_and_repair():
    path = synthetic.cache_path("thor", seed=2, n_walkers=60)
    assert path is not None and "-s2-" in path and path.endswith(".bin")
    assert synthetic.cache_status("thor", 2, 60) == "missing"
    first = synthetic.generate("thor", seed=2, n_walkers=60, progress=False)
    assert synthetic.cache_status("thor", 2, 60) == "valid"
    with open(path, "r+b") as f:
        f.seek(-7, 2)
        f.write(b"garbage")
    assert synthetic.cache_status("thor", 2, 60).startswith("invalid")
    with pytest.warns(CacheWarning, match=path):
        again = synthetic.generate("thor", seed=2, n_walkers=60, progress=False)
    assert synthetic.cache_status("thor", 2, 60) == "valid"
    assert len(first) == len(again)
    for s, t in zip(first, again, strict=True):
        np.testing.assert_array_equal(s.points, t.points)


def test_progress_reports_every_session():
    calls = []
    info = synthetic.config("sim3", n_walkers=250)
    _core.generate_synthetic("sim3", 0, 250, lambda d, n: calls.append((d, n)), False)
    assert sorted(calls) == [(d, info["sessions"]) for d in range(1, info["sessions"] + 1)]
    # The tqdm bar path runs too (the bar itself only shows after half a second).
    assert len(synthetic.generate("sim3", seed=0, n_walkers=250, progress=True, cache=False)) > 200


def test_progress_errors_propagate():
    def boom(done, total):
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        _core.generate_synthetic("sim3", 0, 120, boom, False)


def test_errors():
    with pytest.raises(UnknownSceneError):
        synthetic.generate("mars")
    with pytest.raises(InvalidArgumentError):
        synthetic.generate("sim3", n_walkers=0)
