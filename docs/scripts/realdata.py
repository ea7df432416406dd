"""Read and clean the real ATC and THÖR tracks of the shared data folder (NumPy only).

Used by ``calibrate_synthetic.py`` and ``plot_data.py``. The data folder is taken from
``HIG_ENV_SHARED_DATA`` and defaults to ``<repo>/../shared/data``.

Cleaning rules (the same ones the realism test applies to real and synthetic tracks):

* ATC (1 Hz): the reference crop (a track that walks right into x > 13 is cut there, one that
  comes from x > 13 starts at its last sample there; samples with x <= -38, y >= 15 or
  y <= -11 are dropped), at least 10 samples left, first and last sample within 2 m of the
  scene boundary, net displacement > 10 m and path length > 10 m.
* THÖR (2.5 Hz): at least 10 samples and net displacement > 3 m.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def shared_data() -> Path:
    """The shared data folder."""
    return Path(os.environ.get("HIG_ENV_SHARED_DATA", REPO.parent / "shared" / "data"))


def read_tracks(path: Path) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Tracks of a ``time,id,x,y,...`` CSV as ``(id, times, points)``, sorted by time."""
    a = np.loadtxt(path, delimiter=",", ndmin=2)
    out = []
    for pid in np.unique(a[:, 1]):
        r = a[a[:, 1] == pid]
        r = r[np.argsort(r[:, 0], kind="stable")]
        out.append((int(pid), r[:, 0].copy(), r[:, 2:4].copy()))
    return out


def atc_crop(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference code's ATC crop (right cut at x = 13, box filter)."""
    big = np.nonzero(xy[:, 0] > 13.0)[0]
    if len(big):
        i_min, i_max = big[0], big[-1]
        if i_min >= 3 and xy[i_min - 3, 0] < xy[i_min, 0]:
            t, xy = t[:i_min], xy[:i_min]
        else:
            t, xy = t[i_max:], xy[i_max:]
    keep = (xy[:, 0] > -38.0) & (xy[:, 1] < 15.0) & (xy[:, 1] > -11.0)
    return t[keep], xy[keep]


def path_length(xy: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def clean_atc(tracks, scene):
    """Apply the ATC rule to ``(id, times, points)`` tracks; returns the kept ones, cropped."""
    out = []
    for pid, t, xy in tracks:
        t, xy = atc_crop(t, xy)
        if len(xy) < 10:
            continue
        if scene.distance_to_boundary(*map(float, xy[0])) >= 2.0:
            continue
        if scene.distance_to_boundary(*map(float, xy[-1])) >= 2.0:
            continue
        if np.linalg.norm(xy[-1] - xy[0]) <= 10.0 or path_length(xy) <= 10.0:
            continue
        out.append((pid, t, xy))
    return out


def clean_thor(tracks):
    """Apply the THÖR rule to ``(id, times, points)`` tracks."""
    return [
        (pid, t, xy)
        for pid, t, xy in tracks
        if len(xy) >= 10 and np.linalg.norm(xy[-1] - xy[0]) > 3.0
    ]


def real_atc(scene):
    folder = shared_data() / "atc" / "online-mod_1hz_20121024"
    if not folder.is_dir():
        raise FileNotFoundError(f"no ATC folder {folder} (set HIG_ENV_SHARED_DATA)")
    tracks = []
    for f in sorted(folder.glob("atc-1024-*.csv")):
        tracks.extend(read_tracks(f))
    return clean_atc(tracks, scene)


def real_thor():
    return clean_thor(read_tracks(shared_data() / "thor" / "thor3_exp-3-run-2.csv"))
