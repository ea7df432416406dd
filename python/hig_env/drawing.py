"""Drawing a scene with matplotlib: the one style shared by the env's frames
(:mod:`hig_env.render`) and the benchmark's plots (:mod:`hig_env.bench`).

Imported only when something is drawn (matplotlib is the ``bench``/``plot``/``video`` extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["agg_figure", "draw_scene", "grid_extent", "set_limits"]

#: Colours of the policies in the benchmark plots, in run order.
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def agg_figure(width: float, height: float, dpi: int = 110) -> Any:
    """An off-screen (Agg) figure of ``width`` x ``height`` inches, without pyplot."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def draw_scene(ax: Any, scene: Any, rays: bool = True, labels: bool = False) -> list[Any]:
    """Draw the walkable boundary, the obstacles (numbered when ``labels``) and, with ``rays``,
    the obstacles' rays (the h-signature's crossing lines) on ``ax``; returns the artists."""
    out: list[Any] = []
    b = np.asarray(scene.boundary)
    out += ax.plot(np.r_[b[:, 0], b[:1, 0]], np.r_[b[:, 1], b[:1, 1]], color="black", lw=0.8)
    reps = np.asarray(scene.representative_points)
    for k, p in enumerate(scene.obstacles):
        p = np.asarray(p)
        out += ax.fill(p[:, 0], p[:, 1], facecolor="0.45", edgecolor="black", lw=0.5, zorder=3)
        if labels:
            out.append(
                ax.annotate(str(k + 1), reps[k], ha="center", va="center", fontsize=7, zorder=4)
            )
    if rays:
        for x, y0, y1 in np.asarray(scene.rays):
            out += ax.plot([x, x], [y0, y1], color="0.45", lw=0.6, ls="--", zorder=2)
    return out


def set_limits(ax: Any, bounds: tuple[float, float, float, float], pad: float = 0.02) -> None:
    """Equal-aspect limits of the box ``(x0, x1, y0, y1)`` with a margin of ``pad`` times its
    larger side, and the axis labels in metres."""
    x0, x1, y0, y1 = bounds
    m = pad * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - m, x1 + m)
    ax.set_ylim(y0 - m, y1 + m)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)


def grid_extent(
    xs: npt.NDArray[np.float64], ys: npt.NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """``imshow`` extent of cells centred on the grid coordinates ``xs`` x ``ys``."""
    dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
    return (xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy)
