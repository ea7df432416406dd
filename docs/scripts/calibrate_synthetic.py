"""Measure the calibration numbers of the synthetic ATC and THÖR generators on the real data.

Prints, per scene: the per-track walking speed (path length / duration), the path-length and
straightness quantiles, and the route table used by ``src/data/synthetic/calibration.rs``:
one row per (class word, entry stretch, exit stretch) with the number of real tracks. The
entry and exit stretches are arcs of the scene boundary: track end points are projected onto
the boundary, grouped into gates (1-D clusters of the arc-length coordinate, split at gaps of
more than ``GAP`` m), and each row keeps the 5-95 % range of its own end points, widened by
``PAD`` m on each side. Rows with fewer than ``MIN_ROW`` tracks are left out.

    python docs/scripts/calibrate_synthetic.py
"""

from __future__ import annotations

import collections

import numpy as np
from realdata import path_length, real_atc, real_thor

import hig_env

GAP = {"atc": 1.0, "thor": 0.6}
PAD = {"atc": 0.5, "thor": 0.3}
MIN_ROW = {"atc": 2, "thor": 1}
MIN_GATE = {"atc": 5, "thor": 3}
MAX_GATE = {"atc": 5.0, "thor": 3.0}


def split_long(s: np.ndarray, lab: np.ndarray, perim: float, max_len: float) -> np.ndarray:
    """Split every gate whose arc is longer than max_len into equal pieces."""
    out = np.empty_like(lab)
    k = 0
    for g in range(int(lab.max()) + 1):
        idx = np.nonzero(lab == g)[0]
        ref = s[idx[0]]
        d = (s[idx] - ref + perim / 2) % perim - perim / 2
        span = d.max() - d.min()
        pieces = max(1, int(np.ceil(span / max_len)))
        part = np.minimum(((d - d.min()) / max(span, 1e-9) * pieces).astype(int), pieces - 1)
        for j in range(pieces):
            out[idx[part == j]] = k
            k += 1
    return out


def boundary_arcs(boundary: np.ndarray):
    closed = np.r_[boundary, boundary[:1]]
    seg = np.diff(closed, axis=0)
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(seg, axis=1))]
    return closed, seg, cum


def project(closed, seg, cum, p):
    """Arc-length coordinate of the boundary point nearest to p."""
    a = closed[:-1]
    l2 = (seg**2).sum(1)
    s = np.clip(((p - a) * seg).sum(1) / np.where(l2 > 0, l2, 1.0), 0.0, 1.0)
    q = a + s[:, None] * seg
    i = int(np.argmin(((q - p) ** 2).sum(1)))
    return cum[i] + s[i] * (cum[i + 1] - cum[i])


def at(closed, seg, cum, s):
    s = s % cum[-1]
    i = int(np.searchsorted(cum, s, side="right") - 1)
    i = min(i, len(seg) - 1)
    f = (s - cum[i]) / max(cum[i + 1] - cum[i], 1e-12)
    return closed[i] + f * seg[i]


def gates_1d(s: np.ndarray, perim: float, gap: float) -> np.ndarray:
    """Cluster labels of arc coordinates on a circle of length perim, split at big gaps."""
    order = np.argsort(s)
    ss = s[order]
    gaps = np.diff(np.r_[ss, ss[0] + perim])
    cuts = np.nonzero(gaps > gap)[0]
    lab = np.empty(len(s), dtype=int)
    if len(cuts) == 0:
        lab[:] = 0
        return lab
    # Start the first cluster right after the first cut.
    start = (cuts[0] + 1) % len(ss)
    k = 0
    for j in range(len(ss)):
        idx = (start + j) % len(ss)
        lab[order[idx]] = k
        if gaps[idx] > gap:
            k += 1
    return lab


def describe(name, tracks):
    scene = hig_env.Scene.builtin(name)
    closed, seg, cum = boundary_arcs(scene.boundary)
    perim = cum[-1]
    speeds = np.array([path_length(xy) / (t[-1] - t[0]) for _, t, xy in tracks])
    lengths = np.array([path_length(xy) for _, _, xy in tracks])
    straight = np.array([np.linalg.norm(xy[-1] - xy[0]) / path_length(xy) for _, _, xy in tracks])
    print(f"== {name}: {len(tracks)} clean tracks")
    print(f"speed mean {speeds.mean():.3f} std {speeds.std():.3f} m/s")
    print("path length q05..q95", np.round(np.percentile(lengths, [5, 25, 50, 75, 95]), 2))
    print("straightness q05..q95", np.round(np.percentile(straight, [5, 25, 50, 75, 95]), 3))
    words = [hig_env.format_word(scene.signature(xy)) for _, _, xy in tracks]
    print("classes:", collections.Counter(words).most_common())
    s0 = np.array([project(closed, seg, cum, xy[0]) for _, _, xy in tracks])
    s1 = np.array([project(closed, seg, cum, xy[-1]) for _, _, xy in tracks])
    lab = gates_1d(np.r_[s0, s1], perim, GAP[name])
    g0, g1 = lab[: len(tracks)], lab[len(tracks) :]
    lab = split_long(np.r_[s0, s1], lab, perim, MAX_GATE[name])
    g0, g1 = lab[: len(tracks)], lab[len(tracks) :]
    n_gates = int(lab.max()) + 1
    members = [np.r_[s0, s1][lab == k] for k in range(n_gates)]
    big = [k for k in range(n_gates) if len(members[k]) >= MIN_GATE[name]]
    print(f"gates (clusters of >= {MIN_GATE[name]} end points; arc a -> b):")
    for j, k in enumerate(big):
        sv = members[k]
        ref = sv[0]
        d = (sv - ref + perim / 2) % perim - perim / 2
        lo, hi = np.percentile(d, [5, 95])
        pa = at(closed, seg, cum, ref + lo - PAD[name])
        pb = at(closed, seg, cum, ref + hi + PAD[name])
        ends = f"[[{pa[0]:.2f}, {pa[1]:.2f}], [{pb[0]:.2f}, {pb[1]:.2f}]]"
        print(f"    {ends}, // {j}: {len(sv)} end points")
    index = {k: j for j, k in enumerate(big)}
    rows = collections.Counter()
    for i, w in enumerate(words):
        if g0[i] in index and g1[i] in index:
            rows[(w, index[g0[i]], index[g1[i]])] += 1
    print("route table (word, entry gate, exit gate, count):")
    kept = 0
    for (w, a, b), c in sorted(rows.items(), key=lambda kv: (-kv[1], kv[0])):
        if c < MIN_ROW[name]:
            continue
        kept += c
        print(f'    ("{w}", {a}, {b}, {c}),')
    print(f"rows cover {kept} of {len(tracks)} tracks")
    with_rows = {w for (w, _, _), c in rows.items() if c >= MIN_ROW[name]}
    counts = collections.Counter(words)
    print("class weights (real tracks per class, classes with a route):")
    for w, c in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        if w in with_rows:
            print(f'    ("{w}", {c}),')


def main() -> None:
    describe("atc", real_atc(hig_env.Scene.builtin("atc")))
    describe("thor", real_thor())


if __name__ == "__main__":
    main()
