"""Realism of the synthetic ATC and THÖR datasets against the real data.

The real tracks are read with NumPy from the shared data folder (``HIG_ENV_SHARED_DATA``,
default ``<repo>/../shared/data``); the tests skip when it is absent. Both sides are cleaned
with the same rule and compared on:

* mean walking speed (mean over tracks of path length / duration): within 10 %;
* two-sample Kolmogorov-Smirnov statistic of path length and of straightness
  (net displacement / path length): at most 0.2;
* total-variation distance of the class frequencies (reduced h-signatures) over the real
  data's classes, every other class pooled into one "other" bin: at most 0.25.

Cleaning rules. ATC (1 Hz, both sides): the reference crop (a track walking right into
x > 13 is cut there, one coming from x > 13 starts at its last sample there; samples with
x <= -38, y >= 15 or y <= -11 dropped), at least 10 samples, both ends within 2 m of the scene
boundary, net displacement > 10 m and path length > 10 m. THÖR (2.5 Hz, both sides): at least
10 samples and net displacement > 3 m.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from conftest import skip_without_data
from scipy.stats import ks_2samp

import hig_env
from hig_env import synthetic

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("HIG_ENV_SHARED_DATA", REPO.parent / "shared" / "data"))
ATC_DIR = DATA / "atc" / "online-mod_1hz_20121024"
THOR_CSV = DATA / "thor" / "thor3_exp-3-run-2.csv"

# Acceptance bounds; the measured values (seed 0, default walkers) are in docs/DATA.md.
BOUNDS = {"speed_rel": 0.10, "ks": 0.20, "tv": 0.25}


def read_csv_tracks(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    a = np.loadtxt(path, delimiter=",", ndmin=2)
    out = []
    for pid in np.unique(a[:, 1]):
        r = a[a[:, 1] == pid]
        r = r[np.argsort(r[:, 0], kind="stable")]
        out.append((r[:, 0], r[:, 2:4]))
    return out


def length(xy: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def atc_clean(tracks, scene):
    out = []
    for t, xy in tracks:
        big = np.nonzero(xy[:, 0] > 13.0)[0]
        if len(big):
            i_min, i_max = big[0], big[-1]
            if i_min >= 3 and xy[i_min - 3, 0] < xy[i_min, 0]:
                t, xy = t[:i_min], xy[:i_min]
            else:
                t, xy = t[i_max:], xy[i_max:]
        keep = (xy[:, 0] > -38.0) & (xy[:, 1] < 15.0) & (xy[:, 1] > -11.0)
        t, xy = t[keep], xy[keep]
        if len(xy) < 10:
            continue
        ends = (xy[0], xy[-1])
        if any(scene.distance_to_boundary(float(p[0]), float(p[1])) >= 2.0 for p in ends):
            continue
        if np.linalg.norm(xy[-1] - xy[0]) <= 10.0 or length(xy) <= 10.0:
            continue
        out.append((t, xy))
    return out


def thor_clean(tracks):
    return [(t, xy) for t, xy in tracks if len(xy) >= 10 and np.linalg.norm(xy[-1] - xy[0]) > 3.0]


def stats(tracks, scene):
    speed = np.array([length(xy) / (t[-1] - t[0]) for t, xy in tracks])
    lengths = np.array([length(xy) for _, xy in tracks])
    straight = np.array([np.linalg.norm(xy[-1] - xy[0]) / length(xy) for _, xy in tracks])
    words = Counter(tuple(scene.signature(np.ascontiguousarray(xy))) for _, xy in tracks)
    return speed, lengths, straight, words


def tv_distance(real: Counter, syn: Counter) -> float:
    nr, ns = sum(real.values()), sum(syn.values())
    keys = list(real)
    p = np.array([real[k] / nr for k in keys] + [0.0])
    q = np.array([syn.get(k, 0) / ns for k in keys] + [1.0 - sum(syn.get(k, 0) for k in keys) / ns])
    return 0.5 * float(np.abs(p - q).sum())


def compare(name: str, real, syn):
    scene = hig_env.Scene.builtin(name)
    rs, rl, rst, rw = stats(real, scene)
    ss, sl, sst, sw = stats(syn, scene)
    return {
        "n_real": len(real),
        "n_syn": len(syn),
        "speed_real": float(rs.mean()),
        "speed_syn": float(ss.mean()),
        "speed_rel": abs(ss.mean() / rs.mean() - 1.0),
        "ks_length": float(ks_2samp(rl, sl).statistic),
        "ks_straightness": float(ks_2samp(rst, sst).statistic),
        "tv": tv_distance(rw, sw),
    }


def synthetic_tracks(name: str):
    tracks = synthetic.generate(name, seed=0, progress=False, cache=False)
    return [(t.times, t.points) for t in tracks]


def check(m):
    assert m["speed_rel"] <= BOUNDS["speed_rel"], m
    assert m["ks_length"] <= BOUNDS["ks"], m
    assert m["ks_straightness"] <= BOUNDS["ks"], m
    assert m["tv"] <= BOUNDS["tv"], m


def test_atc_realism():
    if not ATC_DIR.is_dir():
        skip_without_data(f"real ATC data not found at {ATC_DIR}")
    scene = hig_env.Scene.builtin("atc")
    real = []
    for f in sorted(ATC_DIR.glob("atc-1024-*.csv")):
        real.extend(read_csv_tracks(f))
    real = atc_clean(real, scene)
    syn = atc_clean(synthetic_tracks("atc"), scene)
    assert len(real) > 500 and len(syn) > 2000
    m = compare("atc", real, syn)
    print("atc", m)
    check(m)


def test_thor_realism():
    if not THOR_CSV.is_file():
        skip_without_data(f"real THÖR data not found at {THOR_CSV}")
    real = thor_clean(read_csv_tracks(THOR_CSV))
    syn = thor_clean(synthetic_tracks("thor"))
    assert len(real) > 50 and len(syn) > 500
    m = compare("thor", real, syn)
    print("thor", m)
    check(m)


def test_tv_distance_oracle():
    # Identical shares: 0; disjoint: 1; half the mass moved to an unknown class: 0.5.
    a = Counter({(1,): 2, (): 2})
    assert tv_distance(a, a) == 0.0
    assert tv_distance(a, Counter({(5,): 3})) == pytest.approx(1.0)
    assert tv_distance(a, Counter({(1,): 1, (): 1, (7,): 2})) == pytest.approx(0.5)
