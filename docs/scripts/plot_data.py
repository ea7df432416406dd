"""Draw the datasets of every built-in scene: ``docs/img/data_<scene>.png``.

Tracks are coloured by class (reduced h-signature; the legend lists the most frequent classes
with their track counts, the rest are grey). For ATC and THÖR the cleaned real tracks (left;
read from the shared data folder, see ``realdata.py``) are drawn beside the synthetic ones
cleaned the same way (right), the synthetic ones subsampled at random to the number of real
tracks so that densities compare. For the simulated scenes at most ``PER_CLASS`` tracks per
class are drawn (and as many again, in grey, of all classes outside the legend).

    python docs/scripts/plot_data.py [scene ...]
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from realdata import REPO, clean_atc, clean_thor, real_atc, real_thor  # noqa: E402

import hig_env  # noqa: E402
from hig_env import synthetic  # noqa: E402

PER_CLASS = 25
TOP = 14
OUT = REPO / "docs" / "img"


def draw_scene(ax, scene):
    b = scene.boundary
    ax.plot(np.r_[b[:, 0], b[0, 0]], np.r_[b[:, 1], b[0, 1]], "k-", lw=1.0)
    for k, o in enumerate(scene.obstacles, start=1):
        ax.fill(o[:, 0], o[:, 1], color="0.35", zorder=3)
        c = scene.representative_points[k - 1]
        ax.annotate(str(k), c, color="w", ha="center", va="center", fontsize=7, zorder=4)
    xmin, xmax, ymin, ymax = scene.bounds
    for x, y0, y1 in scene.rays:
        ax.plot([x, x], [y0, min(y1, ymax)], ":", color="0.5", lw=0.8, zorder=2)
    pad = 0.03 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def words_of(scene, tracks):
    return [hig_env.format_word(scene.signature(np.ascontiguousarray(xy))) for xy in tracks]


def draw_tracks(ax, scene, tracks, colours, title, rng, per_class=None, total=None):
    words = words_of(scene, tracks)
    order = rng.permutation(len(tracks))
    if total is not None:
        order = order[:total]
    shown = Counter()
    grey = 0
    for i in order:
        w = words[i]
        if per_class is not None:
            # Classes outside the legend share one budget of grey tracks.
            if w not in colours:
                if grey >= 2 * per_class:
                    continue
                grey += 1
            elif shown[w] >= per_class:
                continue
        shown[w] += 1
        xy = tracks[i]
        c = colours.get(w, (0.75, 0.75, 0.75))
        ax.plot(xy[:, 0], xy[:, 1], "-", color=c, lw=0.7, alpha=0.85, zorder=1)
        ax.plot(*xy[0], "o", color=c, ms=2.0, zorder=1)
    counts = Counter(words)
    n_cls = sum(1 for w, n in counts.items() if w != "()")
    ax.set_title(f"{title}: {len(tracks)} tracks, {n_cls} non-empty classes", fontsize=9)
    return counts


def colour_map(counts: Counter):
    cmap = plt.get_cmap("tab20")
    top = [w for w, _ in counts.most_common(TOP)]
    return {w: cmap(i % 20) for i, w in enumerate(top)}


def legend(fig, colours, counts_list, labels):
    handles = []
    for w, c in colours.items():
        n = " / ".join(str(cnt.get(w, 0)) for cnt in counts_list)
        handles.append(plt.Line2D([], [], color=c, lw=2, label=f"{w}  {n}"))
    title = "class  " + " / ".join(labels)
    fig.legend(
        handles=handles,
        loc="center right",
        fontsize=7,
        title=title,
        title_fontsize=7,
        frameon=False,
    )


def plot(name: str, rng) -> Path:
    scene = hig_env.Scene.builtin(name)
    syn = [t.points for t in synthetic.generate(name, seed=0, progress=False)]
    if name in ("atc", "thor"):
        if name == "atc":
            real = [xy for _, _, xy in real_atc(scene)]
            syn = [
                xy
                for _, _, xy in clean_atc(
                    [(0, np.arange(len(p), dtype=float), p) for p in syn], scene
                )
            ]
        else:
            real = [xy for _, _, xy in real_thor()]
            syn = [
                xy for _, _, xy in clean_thor([(0, np.arange(len(p), dtype=float), p) for p in syn])
            ]
        wide = name == "atc"
        fig, axes = plt.subplots(1, 2, figsize=(17, 4.6) if wide else (13, 6.2))
        real_counts = Counter(words_of(scene, real))
        colours = colour_map(real_counts)
        for ax in axes:
            draw_scene(ax, scene)
        rc = draw_tracks(axes[0], scene, real, colours, f"{name} real", rng)
        sc = draw_tracks(axes[1], scene, syn, colours, f"{name} synthetic", rng, total=len(real))
        legend(fig, colours, [rc, sc], ["real", "synthetic"])
        fig.subplots_adjust(left=0.04, right=0.86 if wide else 0.8, wspace=0.1)
    else:
        fig, ax = plt.subplots(figsize=(8.5, 6.2))
        draw_scene(ax, scene)
        counts = Counter(words_of(scene, syn))
        colours = colour_map(counts)
        sc = draw_tracks(ax, scene, syn, colours, f"{name} synthetic", rng, per_class=PER_CLASS)
        legend(fig, colours, [sc], ["synthetic"])
        fig.subplots_adjust(left=0.08, right=0.68)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"data_{name}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv: list[str]) -> None:
    names = argv or hig_env.Scene.names()
    for name in names:
        print(plot(name, np.random.default_rng(0)))


if __name__ == "__main__":
    main(sys.argv[1:])
