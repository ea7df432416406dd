"""The benchmark's plots: measurements per episode, DE(t), where each policy senses, and
heatcube slices (matplotlib, the ``bench`` extra; the scene drawn by :mod:`hig_env.drawing`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from .report import summarize

if TYPE_CHECKING:
    from .runner import BenchResult

__all__ = [
    "check_plot_dependencies",
    "plot_displacement_error",
    "plot_heatcube",
    "plot_measurements",
    "plot_sensing_heatmap",
    "write_plots",
]


def _grid_shape(n: int, max_cols: int = 3) -> tuple[int, int]:
    cols = min(n, max_cols, int(np.ceil(np.sqrt(n))) if n == 4 else max_cols)
    return (n + cols - 1) // cols, cols


def plot_measurements(result: BenchResult, path: Path) -> Path:
    """Histogram of measurements per episode, one panel per policy (paper Figs. 5a-7a)."""
    names = list(result.records)
    from matplotlib.ticker import MaxNLocator

    from ..drawing import COLORS, agg_figure

    rows, cols = _grid_shape(len(names))
    fig = agg_figure(3.3 * cols, 2.5 * rows)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel()
    counts = {name: np.array([r.n_measurements for r in result.records[name]]) for name in names}
    lo = min(int(c.min()) for c in counts.values())
    hi = max(int(c.max()) for c in counts.values())
    # One set of integer bins for every panel, so the shared x axis compares them.
    width = max(1, int(np.ceil((hi - lo + 1) / 40)))
    bins = np.arange(lo - 0.5, hi + width + 0.5, width)
    for k, ax in enumerate(axes):
        if k >= len(names):
            ax.set_visible(False)
            continue
        name = names[k]
        n = counts[name]
        ax.hist(n, bins=bins, color=COLORS[k % len(COLORS)], alpha=0.85)
        ax.axvline(np.median(n), color="black", lw=1, ls="--")
        ax.set_title(f"{name} (median {np.median(n):g})", fontsize=9)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.tick_params(labelsize=7, labelbottom=True)
        ax.set_xlabel("measurements per episode", fontsize=8)
        ax.set_ylabel("episodes", fontsize=8)
    fig.suptitle(
        f"{result.env_id}: measurements per episode ({result.data_source} data)", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, format="png")
    return path


def plot_displacement_error(result: BenchResult, path: Path) -> Path:
    """Median ``DE(t)`` with the interquartile band per policy (paper Figs. 5b-7b)."""
    from ..drawing import COLORS, agg_figure

    fig = agg_figure(6.5, 3.8)
    ax = fig.add_subplot(1, 1, 1)
    for k, (name, recs) in enumerate(result.records.items()):
        de = np.stack([r.de for r in recs])
        q1, med, q3 = np.percentile(de, [25, 50, 75], axis=0)
        t = np.arange(de.shape[1])
        c = COLORS[k % len(COLORS)]
        ade = summarize(name, recs)["mean_ade_all"]
        ax.plot(t, med, color=c, lw=1.6, label=f"{name} (mean_ade_all {ade:.2f} m)")
        ax.fill_between(t, q1, q3, color=c, alpha=0.18, lw=0)
    ax.set_xlabel("time step t", fontsize=9)
    ax.set_ylabel("DE(t) [m]", fontsize=9)
    ax.set_title(
        f"{result.env_id}: displacement error, median and interquartile range", fontsize=10
    )
    ax.legend(fontsize=8)
    ax.set_ylim(bottom=0)
    ax.tick_params(labelsize=8)
    fig.tight_layout()
    fig.savefig(path, format="png")
    return path


def plot_sensing_heatmap(result: BenchResult, path: Path) -> Path:
    """Where each policy senses (all episodes, the initial measurement at t = 0 left out):
    measurements per ~1 m cell, like the paper's Fig. 1; every panel on one colour scale."""
    from matplotlib.colors import LogNorm

    from ..drawing import agg_figure, draw_scene, set_limits

    scene, bounds = result.scene, result.workspace
    assert scene is not None and bounds is not None
    x0, x1, y0, y1 = bounds
    step = max(0.5, max(x1 - x0, y1 - y0) / 60.0)
    xe = np.arange(x0, x1 + step, step)
    ye = np.arange(y0, y1 + step, step)
    names = list(result.records)
    hists, pts_of = {}, {}
    for name in names:
        pts = np.array(
            [m[1] for r in result.records[name] for m in r.measurements if m[0] > 0]
        ).reshape(-1, 2)
        pts_of[name] = pts
        hists[name] = np.histogram2d(pts[:, 0], pts[:, 1], bins=(xe, ye))[0]
    vmax = max(1.0, max(float(h.max()) for h in hists.values()))
    norm = LogNorm(vmin=1.0, vmax=max(vmax, 1.0 + 1e-9))
    rows, cols = _grid_shape(len(names), max_cols=2 if (x1 - x0) > 1.3 * (y1 - y0) else 3)
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    fig = agg_figure(4.8 * cols + 0.8, (4.8 * aspect + 0.6) * rows + 0.4)
    im = None
    axes = []
    for k, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, k + 1)
        axes.append(ax)
        im = ax.imshow(
            np.ma.masked_equal(hists[name].T, 0),
            origin="lower",
            extent=(xe[0], xe[-1], ye[0], ye[-1]),
            cmap="inferno_r",
            norm=norm,
            interpolation="nearest",
            zorder=1,
        )
        draw_scene(ax, scene, rays=False)
        set_limits(ax, bounds)
        n_ep = len(result.records[name])
        ax.set_title(f"{name}: {len(pts_of[name])} measurements in {n_ep} episodes", fontsize=9)
    fig.suptitle(
        f"{result.env_id}: sensing locations ({result.data_source} data, t = 0 left out)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 0.9, 1))
    cax = fig.add_axes((0.92, 0.15, 0.015, 0.7))
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(f"measurements per {step:.2g} m x {step:.2g} m cell (log scale)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    fig.savefig(path, format="png")
    return path


def _homotopic_model(env: gym.Env) -> Any:
    """The env's fitted :class:`hig_env.HomotopicModel`."""
    base: Any = env.unwrapped
    return base.model.homotopic_model


def plot_heatcube(result: BenchResult, path: Path, policy: str | None = None) -> Path | None:
    """Slices of the homotopic and the metric gain heatcube of one episode (the first of
    ``policy``, default the first MCTS policy), built on the belief after the initial
    measurement at t = 0, at four future times; the pedestrian's true position at each time
    is marked. Returns None when the env's model is not in the model cache."""
    from .._core import Belief

    env = result.env
    if env is None:
        return None
    model = _homotopic_model(env)
    if model is None:
        return None
    names = list(result.records)
    if policy is None:
        policy = next((n for n in names if n.startswith("mcts")), names[0])
    rec = result.records[policy][0]
    env.reset(seed=rec.seed, options={"trajectory": rec.trajectory})
    base: Any = env.unwrapped
    core = base.core
    truth = np.asarray(core.trajectory())
    first = rec.measurements[0]
    belief = Belief(model)
    belief.update(first[1], first[0], first[2])
    scene = base.model.scene
    from ..drawing import agg_figure, draw_scene, grid_extent, set_limits

    extent = grid_extent(np.asarray(scene.grid_x), np.asarray(scene.grid_y))
    cubes = {kind: belief.heatcube(kind, 0) for kind in ("homotopic", "metric")}
    n_times = cubes["homotopic"][0].shape[0]
    t_first = cubes["homotopic"][1]
    times = [t_first + int(round(f * (n_times - 1))) for f in (0.1, 0.3, 0.5, 0.7)]
    bounds = base.model.workspace
    aspect = (bounds[3] - bounds[2]) / max(bounds[1] - bounds[0], 1e-9)
    panel = 2.9
    fig = agg_figure(4 * panel + 0.8, 2 * (panel * aspect + 0.45) + 0.5)
    fig.subplots_adjust(left=0.04, right=0.93, bottom=0.06, top=0.86, wspace=0.18, hspace=0.32)
    for row, kind in enumerate(("homotopic", "metric")):
        cube, t0 = cubes[kind]
        vmax = float(np.nanmax(cube)) if np.isfinite(cube).any() else 1.0
        for col, t in enumerate(times):
            ax = fig.add_subplot(2, len(times), row * len(times) + col + 1)
            sl = cube[t - t0] / (vmax if vmax > 0 else 1.0)
            im = ax.imshow(
                np.ma.masked_invalid(sl),
                origin="lower",
                extent=extent,
                cmap="viridis",
                vmin=0.0,
                vmax=1.0,
                interpolation="nearest",
                zorder=1,
            )
            draw_scene(ax, scene)
            ax.plot(truth[: t + 1, 0], truth[: t + 1, 1], color="white", lw=1.0, zorder=5)
            ax.plot(*truth[t], "o", color="red", ms=4, zorder=6)
            set_limits(ax, bounds)
            ax.set_title(f"{kind} gain, t = {t}", fontsize=8)
        cax = fig.add_axes((0.945, 0.52 - 0.45 * row, 0.012, 0.32))
        fig.colorbar(im, cax=cax).ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{result.env_id}: expected gain of sensing at time t (heatcube slices of the belief "
        f"after the measurement at t = 0)\ntrajectory {rec.trajectory}, class "
        f"{rec.true_signature}; each row scaled by its maximum; red dot: the pedestrian at t",
        fontsize=9,
    )
    fig.savefig(path, format="png")
    return path


def check_plot_dependencies() -> None:
    """Raise :class:`hig_env.errors.MissingDependencyError` naming the extra to install when
    matplotlib (the ``bench`` extra) cannot be imported: a run checks this before any work."""
    from ..errors import MissingDependencyError

    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError as e:
        raise MissingDependencyError(
            f"the plots need matplotlib ({e}): pip install 'hig-env[bench]', or pass --no-plots"
        ) from None


def _through_temporary(plot: Any, result: BenchResult, path: Path) -> Path | None:
    """Draw ``plot`` into a temporary file renamed to ``path`` (none left if it fails)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        drawn = plot(result, tmp)
        if drawn is None:
            return None
        os.replace(tmp, path)
    except OSError as e:  # named by the file the user asked for, not the temporary one
        raise OSError(e.errno, e.strerror or str(e), str(path)) from None
    finally:
        try:
            os.unlink(tmp)
        except OSError:
            pass
    return path


def write_plots(result: BenchResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the benchmark's PNGs into ``out_dir``: ``measurements.png``, ``de_t.png``,
    ``sensing_heatmap.png`` and ``heatcube.png``, each through a temporary file renamed into
    place. Returns the paths written. A signal noted by :func:`.stopping.stop_on_signals`
    stops it between two plots (:class:`.stopping.RunInterrupted`)."""
    from .stopping import check

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for plot, name in (
        (plot_measurements, "measurements.png"),
        (plot_displacement_error, "de_t.png"),
        (plot_sensing_heatmap, "sensing_heatmap.png"),
        (plot_heatcube, "heatcube.png"),
    ):
        check()
        drawn = _through_temporary(plot, result, out / name)
        if drawn is not None:
            paths.append(drawn)
    check()
    return paths
