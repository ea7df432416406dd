"""Drawing a tracking env with matplotlib (imported only when rendering).

One frame shows the scene (domain boundary, obstacles and their rays), the expected-gain map
of the next step, the pedestrian's path so far, the robot, its measurements (robot positions
when sensing, detections as crosses) and the predicted means of the highest-weight
components from now on.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

_NON_INTERACTIVE = ("agg", "pdf", "svg", "ps", "cairo", "template", "pgf")


def _interactive_backend() -> bool:
    import matplotlib

    name = matplotlib.get_backend().lower()
    return not any(name.endswith(b) or name == b for b in _NON_INTERACTIVE) and "inline" not in name


class Renderer:
    """Draws frames of one :class:`hig_env.envs.HomotopicTrackingEnv`.

    ``human=False``: an off-screen Agg figure; :meth:`draw` returns ``(H, W, 3)`` uint8.
    ``human=True``: a pyplot window updated by :meth:`draw` (which returns None); on a
    non-interactive backend the frame is drawn off-screen only.
    """

    def __init__(self, env: Any, human: bool = False, width: float = 7.0, dpi: int = 80) -> None:
        self.env = env
        self.human = human
        self.top_k = 3
        scene = env.model.scene
        x0, x1, y0, y1 = env.model.workspace
        height = float(np.clip(width * (y1 - y0) / max(x1 - x0, 1e-9), 0.5 * width, 1.5 * width))
        size = (width, height + 0.5)
        if human and _interactive_backend():
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=size, dpi=dpi)
            self._pyplot = True
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=size, dpi=dpi)
            FigureCanvasAgg(self.fig)
            self._pyplot = False
        self.ax = self.fig.add_axes((0.07, 0.06, 0.91, 0.86))
        self._boundary = np.asarray(scene.boundary)
        self._obstacles = [np.asarray(p) for p in scene.obstacles]
        self._rays = np.asarray(scene.rays)
        self._reps = np.asarray(scene.representative_points)
        xs, ys = np.asarray(scene.grid_x), np.asarray(scene.grid_y)
        self._grid = (xs, ys, np.asarray(scene.grid_mask).reshape(len(ys), len(xs)))
        self._bounds = env.model.workspace

    def reset(self) -> None:
        """Start of a new episode (nothing kept between episodes)."""

    def _draw_scene(self) -> None:
        ax = self.ax
        b = self._boundary
        ax.plot(np.r_[b[:, 0], b[:1, 0]], np.r_[b[:, 1], b[:1, 1]], color="black", lw=1.0)
        for k, p in enumerate(self._obstacles):
            ax.fill(p[:, 0], p[:, 1], color="0.55", zorder=3)
            ax.annotate(str(k + 1), self._reps[k], ha="center", va="center", fontsize=7, zorder=4)
        for x, y0, y1 in self._rays:
            ax.plot([x, x], [y0, y1], color="0.45", lw=0.7, ls="--", zorder=2)

    def _draw_gain(self) -> None:
        xs, ys, mask = self._grid
        g = np.asarray(self.env.core.gain_map(), dtype=float)
        m = float(g.max()) if g.size else 0.0
        if m <= 0.0 or len(xs) < 2 or len(ys) < 2:
            return
        img = np.ma.masked_where(~mask | (g < 0.02 * m), g / m)
        dx, dy = (xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2
        self.ax.imshow(
            img,
            origin="lower",
            extent=(xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy),
            cmap="viridis",
            alpha=0.45,
            vmin=0.0,
            vmax=1.0,
            zorder=1,
            interpolation="nearest",
        )

    def _draw_episode(self) -> None:
        ax, core = self.ax, self.env.core
        t = core.t
        traj = np.asarray(core.trajectory())
        ax.plot(traj[: t + 1, 0], traj[: t + 1, 1], color="tab:blue", lw=1.5, zorder=5)
        ax.plot(*traj[t], "o", color="tab:blue", ms=6, zorder=6, label="pedestrian")
        w = np.asarray(core.weights())
        for rank, c in enumerate(np.argsort(-w)[: self.top_k]):
            mu = np.asarray(core.component_means(int(c)))
            ax.plot(
                mu[t:, 0],
                mu[t:, 1],
                color="tab:orange",
                lw=2.0 - 0.5 * rank,
                alpha=max(0.25, float(w[c]) ** 0.5),
                zorder=4,
                label="predicted means" if rank == 0 else None,
            )
        meas = core.measurements()
        if meas:
            rob = np.array([m[1] for m in meas])
            ax.plot(rob[:, 0], rob[:, 1], ".", color="tab:red", ms=4, zorder=6, alpha=0.6)
            det = np.array([m[2] for m in meas if m[2] is not None])
            if len(det):
                ax.plot(
                    det[:, 0], det[:, 1], "x", color="black", ms=6, zorder=7, label="detections"
                )
        rx, ry = core.robot
        ax.plot(rx, ry, "s", color="tab:red", ms=8, zorder=8, label="robot")
        circle = _circle(rx, ry, self.env.model.sensor_range)
        ax.plot(circle[:, 0], circle[:, 1], color="tab:red", lw=0.6, alpha=0.5, zorder=8)
        map_sig = self.env.model.class_names[core.status()[4]]
        ax.set_title(f"t = {t}   true {core.true_signature}   MAP {map_sig}", fontsize=9)

    def draw(self) -> npt.NDArray[np.uint8] | None:
        """Draw the current state; the RGB frame (off-screen) or None (a window)."""
        ax = self.ax
        ax.clear()
        self._draw_scene()
        self._draw_gain()
        self._draw_episode()
        x0, x1, y0, y1 = self._bounds
        pad = 0.03 * max(x1 - x0, y1 - y0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
        ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
        if self._pyplot:
            import matplotlib.pyplot as plt

            self.fig.canvas.draw_idle()
            plt.pause(1.0 / float(self.env.metadata.get("render_fps", 8)))
            return None
        self.fig.canvas.draw()
        frame = np.asarray(self.fig.canvas.buffer_rgba())[..., :3]
        return None if self.human else np.ascontiguousarray(frame, dtype=np.uint8)

    def close(self) -> None:
        """Release the figure."""
        if self._pyplot:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
        self.fig = None  # type: ignore[assignment]


def _circle(x: float, y: float, r: float, n: int = 48) -> npt.NDArray[np.float64]:
    a = np.linspace(0.0, 2 * np.pi, n)
    return np.c_[x + r * np.cos(a), y + r * np.sin(a)]


def save_frames(out_dir: str, steps: int = 40, seed: int = 1, **env_kwargs: Any) -> list[str]:
    """Render one frame per registered scene after ``steps`` steps of the MCTS policy and save
    them as ``<out_dir>/env_<scene>.png``. A ``data_dir`` without data for a scene falls back to
    its synthetic data; scenes without any data are skipped. Returns the paths."""
    import os
    import warnings

    import gymnasium as gym
    import matplotlib.image as mpimg

    import hig_env

    from .errors import DataNotFoundError, SyntheticDataWarning

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for env_id in hig_env.ENV_IDS:
        env = None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            # Real data where the given folder has it, else the synthetic data of the scene.
            for kw in (env_kwargs, {k: v for k, v in env_kwargs.items() if k != "data_dir"}):
                try:
                    env = gym.make(env_id, render_mode="rgb_array", split="test", **kw)
                    break
                except DataNotFoundError:
                    continue
        if env is None:
            continue
        policy = hig_env.MCTSPolicy(env, iterations=1000)
        obs, info = env.reset(seed=seed)
        policy.reset()
        for _ in range(steps):
            obs, _, term, trunc, info = env.step(policy(obs, info))
            if term or trunc:
                break
        frame = env.render()
        path = os.path.join(out_dir, f"env_{env.unwrapped.settings.scene}.png")
        mpimg.imsave(path, frame)
        env.close()
        paths.append(path)
    return paths


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="Save one rendered frame per scene.")
    p.add_argument("--out", default="docs/img")
    p.add_argument("--data-dir", default=None)
    a = p.parse_args()
    kw = {"data_dir": a.data_dir} if a.data_dir else {}
    for path in save_frames(a.out, **kw):
        print(path)
