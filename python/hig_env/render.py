"""Drawing a tracking env with matplotlib (imported only when rendering).

:class:`Renderer` draws the single env: the scene (domain boundary, obstacles and their rays),
the expected-gain map of the next step, the pedestrian's path so far, the robot and its sensor
range, its measurements (robot positions when sensing, detections as crosses) and the
predicted means of the highest-weight components from now on. :class:`TeamRenderer` draws the
multi env: every robot, every target and the team's gain map.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import params

_NON_INTERACTIVE = ("agg", "pdf", "svg", "ps", "cairo", "template", "pgf")


def _interactive_backend() -> bool:
    import matplotlib

    name = matplotlib.get_backend().lower()
    return not any(name.endswith(b) or name == b for b in _NON_INTERACTIVE) and "inline" not in name


#: The gain map's colour map and opacity.
GAIN_CMAP, GAIN_ALPHA = "viridis", 0.45


def _gain_color() -> Any:
    """The gain map's colour at its maximum (for the legend)."""
    import matplotlib

    return matplotlib.colormaps[GAIN_CMAP](1.0)


def _blank(shape: tuple[int, ...]) -> np.ma.MaskedArray:
    """A fully masked image of zeros. (``np.ma.masked_all`` leaves its data uninitialised, and
    the colormap scales the data under the mask too: garbage there overflows.)"""
    return np.ma.masked_array(np.zeros(shape), mask=True)


class _Frames:
    """The figure, the scene and the frame loop shared by :class:`Renderer` and
    :class:`TeamRenderer`.

    ``human=False``: an off-screen Agg figure; :meth:`draw` returns ``(H, W, 3)`` uint8.
    ``human=True``: a pyplot window updated by :meth:`draw` (which returns None); on a
    non-interactive backend (no display) the frame is drawn off-screen only.

    The scene, the axes and the legend are drawn once; a frame updates the data of the few
    artists that change (subclasses create them in ``_add_artists``, list them in
    ``_dynamic`` and set them in ``_update``) and, off-screen, draws only those over a saved
    copy of the static background (blitting), which keeps a frame at a few milliseconds.
    """

    def __init__(
        self,
        env: Any,
        human: bool = False,
        width: float = 7.0,
        dpi: int = 80,
        gain_map: bool = True,
    ) -> None:
        from .drawing import draw_scene, grid_extent, set_limits

        self.env = env
        model = env.model
        self.human = human
        self._fps = float(env.metadata.get("render_fps", 8))
        scene = model.scene
        x0, x1, y0, y1 = model.workspace
        height = float(np.clip(width * (y1 - y0) / max(x1 - x0, 1e-9), 0.5 * width, 1.5 * width))
        size = (width, height + 0.5)
        if human and _interactive_backend():
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=size, dpi=dpi)
            self._pyplot = True
        else:
            from .drawing import agg_figure

            self.fig = agg_figure(*size, dpi=dpi)
            self._pyplot = False
        ax = self.ax = self.fig.add_axes((0.08, 0.1, 0.9, 0.76))
        draw_scene(ax, scene, rays=True, labels=True)
        set_limits(ax, model.workspace, pad=0.03)
        xs, ys = np.asarray(scene.grid_x), np.asarray(scene.grid_y)
        self._mask = np.asarray(scene.grid_mask).reshape(len(ys), len(xs))
        self._has_grid = len(xs) >= 2 and len(ys) >= 2
        self._show_gain = gain_map
        self._gain = ax.imshow(
            _blank(self._mask.shape),
            origin="lower",
            extent=grid_extent(xs, ys) if self._has_grid else (0, 1, 0, 1),
            cmap=GAIN_CMAP,
            alpha=GAIN_ALPHA,
            vmin=0.0,
            vmax=1.0,
            zorder=1,
            interpolation="nearest",
        )
        self._title = ax.set_title(" ", fontsize=9)
        self._circle = _circle(0.0, 0.0, model.sensor_range)
        self._dynamic: list[Any] = []
        self._background: Any = None
        self._add_artists()

    def _add_artists(self) -> None:
        """Create the artists of a frame (listed in ``_dynamic``) and the legend."""
        raise NotImplementedError

    def _legend(self, handles: list[Any]) -> None:
        """The static legend above the axes (so it never lies under the moving artists), with
        the scene's rays and the gain map after ``handles``."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles = [*handles, Line2D([], [], color="0.45", lw=0.6, ls="--", label="obstacle rays")]
        if self._show_gain:
            handles.append(
                Patch(facecolor=_gain_color(), alpha=GAIN_ALPHA, label="expected gain (next step)")
            )
        else:
            self._dynamic.remove(self._gain)
            self._gain.set_visible(False)
        self.fig.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.53, 1.0),
            ncol=4,
            fontsize=7,
            frameon=False,
        )
        for a in self._dynamic:
            a.set_animated(not self._pyplot)

    def _draw_gain(self, g: npt.NDArray[np.float64]) -> None:
        """The gain map ``g`` (the full grid, row-major ``(ny, nx)``) over the walkable cells,
        divided by its maximum; cells below 2 % of it are left clear."""
        if not (self._has_grid and self._show_gain):
            return
        g = np.asarray(g, dtype=float).reshape(self._mask.shape)
        m = float(g.max())
        if m > 0.0:
            self._gain.set_data(np.ma.masked_where(~self._mask | (g < 0.02 * m), g / m))
        else:
            self._gain.set_data(_blank(self._mask.shape))

    def _update(self) -> None:
        raise NotImplementedError

    def draw(self) -> npt.NDArray[np.uint8] | None:
        """Draw the current state; the RGB frame (off-screen) or None (a window)."""
        self._update()
        if self._pyplot:
            import matplotlib.pyplot as plt

            self.fig.canvas.draw_idle()
            plt.pause(1.0 / self._fps)
            return None
        canvas: Any = self.fig.canvas  # the Agg canvas (buffer and blitting methods)
        if self._background is None:
            canvas.draw()  # the static figure; the animated artists are left out
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._background)
        for a in self._dynamic:
            self.fig.draw_artist(a)
        if self.human:
            return None
        frame = np.asarray(canvas.buffer_rgba())[..., :3]
        return np.ascontiguousarray(frame, dtype=np.uint8)

    def reset(self) -> None:
        """Start of a new episode (nothing kept between episodes)."""

    def close(self) -> None:
        """Release the figure."""
        if self._pyplot:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
        self.fig = None  # type: ignore[assignment]


class Renderer(_Frames):
    """Draws frames of one :class:`hig_env.envs.HomotopicTrackingEnv` (see :class:`_Frames`
    for the modes): the scene, the expected-gain map of the next step (the env's
    ``gain_map`` observation before its division by the maximum), the pedestrian's path so
    far, the robot and its sensor range, its measurements (robot positions when sensing,
    detections as crosses) and the predicted means of the highest-weight components from now
    on."""

    def _add_artists(self) -> None:
        from matplotlib.lines import Line2D

        self.top_k = 3
        ax = self.ax
        # The dynamic artists, created empty and given data every frame.
        (self._path,) = ax.plot([], [], color="tab:blue", lw=1.5, zorder=5)
        (self._ped,) = ax.plot([], [], "o", color="tab:blue", ms=6, zorder=6)
        self._means = [
            ax.plot([], [], color="tab:orange", lw=2.0 - 0.5 * k, zorder=4)[0]
            for k in range(self.top_k)
        ]
        (self._sensed,) = ax.plot([], [], ".", color="tab:red", ms=4, zorder=6, alpha=0.6)
        (self._det,) = ax.plot([], [], "x", color="black", ms=6, zorder=7)
        (self._robot,) = ax.plot([], [], "s", color="tab:red", ms=8, zorder=8)
        (self._range,) = ax.plot([], [], color="tab:red", lw=0.6, alpha=0.5, zorder=8)
        self._dynamic = [
            self._gain,
            self._path,
            *self._means,
            self._sensed,
            self._det,
            self._ped,
            self._robot,
            self._range,
            self._title,
        ]
        self._legend(
            [
                Line2D([], [], marker="o", color="tab:blue", label="pedestrian"),
                Line2D([], [], color="tab:orange", lw=2.0, label="predicted means"),
                Line2D([], [], marker="x", ls="", color="black", label="detections"),
                Line2D([], [], marker="s", ls="", color="tab:red", label="robot"),
                Line2D([], [], marker=".", ls="", color="tab:red", label="sensed from"),
                Line2D([], [], color="tab:red", lw=0.6, alpha=0.5, label="sensor range"),
            ]
        )

    def _update(self) -> None:
        core = self.env.core
        t = core.t
        self._draw_gain(np.asarray(core.gain_map(), dtype=float))
        traj = np.asarray(core.trajectory())
        self._path.set_data(traj[: t + 1, 0], traj[: t + 1, 1])
        self._ped.set_data(traj[t : t + 1, 0], traj[t : t + 1, 1])
        w = np.asarray(core.weights())
        order = np.argsort(-w)[: self.top_k]
        for k, line in enumerate(self._means):
            if k < len(order):
                c = int(order[k])
                mu = np.asarray(core.component_means(c))
                line.set_data(mu[t:, 0], mu[t:, 1])
                line.set_alpha(max(0.25, float(w[c]) ** 0.5))
            else:
                line.set_data([], [])
        meas = core.measurements()
        rob = np.array([m[1] for m in meas], dtype=float).reshape(-1, 2)
        self._sensed.set_data(rob[:, 0], rob[:, 1])
        det = np.array([m[2] for m in meas if m[2] is not None], dtype=float).reshape(-1, 2)
        self._det.set_data(det[:, 0], det[:, 1])
        rx, ry = core.robot
        self._robot.set_data([rx], [ry])
        self._range.set_data(self._circle[:, 0] + rx, self._circle[:, 1] + ry)
        map_sig = self.env.model.class_names[core.status()[4]]
        self._title.set_text(f"t = {t}   true {core.true_signature}   MAP {map_sig}")


#: Colours of the robots and of the targets of the multi env's frames (cycled).
ROBOT_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive")
TARGET_COLORS = ("tab:blue", "tab:green", "tab:cyan", "tab:orange", "tab:gray")


class TeamRenderer(_Frames):
    """Draws frames of a :class:`hig_env.multi.MultiTrackingEnv` (see :class:`_Frames` for
    the modes): the scene, the team's gain map (the expected gain of sensing at each cell at
    t + 1, summed over the targets: the ``gain_map`` the robots observe, before its division
    by the maximum), every target's path so far (one colour each) with its detections
    (crosses of its colour), and every robot (a square of its own colour) with its sensor
    range. The title names each target's most probable class."""

    def _add_artists(self) -> None:
        from matplotlib.lines import Line2D

        env = self.env
        ax = self.ax
        self._trajectories = np.asarray(env.model.trajectories())
        self._paths, self._peds, self._dets = [], [], []
        for j in range(env.n_targets):
            c = TARGET_COLORS[j % len(TARGET_COLORS)]
            self._paths.append(ax.plot([], [], color=c, lw=1.5, zorder=5)[0])
            self._peds.append(ax.plot([], [], "o", color=c, ms=6, zorder=6)[0])
            self._dets.append(ax.plot([], [], "x", color=c, ms=7, mew=2, zorder=7)[0])
        self._robots, self._ranges = [], []
        for i in range(env.n_robots):
            c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
            self._robots.append(ax.plot([], [], "s", color=c, ms=8, zorder=8)[0])
            self._ranges.append(ax.plot([], [], color=c, lw=0.6, alpha=0.6, zorder=8)[0])
        self._dynamic = [
            self._gain,
            *self._paths,
            *self._dets,
            *self._peds,
            *self._robots,
            *self._ranges,
            self._title,
        ]
        self._legend(
            [
                *(
                    Line2D(
                        [], [], marker="o", color=self._paths[j].get_color(), label=f"target {j}"
                    )
                    for j in range(env.n_targets)
                ),
                *(
                    Line2D(
                        [],
                        [],
                        marker="s",
                        ls="",
                        color=self._robots[i].get_color(),
                        label=f"robot_{i} + sensor range",
                    )
                    for i in range(env.n_robots)
                ),
                Line2D([], [], marker="x", ls="", color="0.3", mew=2, label="its detections"),
            ]
        )

    def _update(self) -> None:
        env, core = self.env, self.env.core
        t = core.t
        self._draw_gain(np.asarray(core.gain_map(), dtype=float))
        names = env.model.class_names
        maps = []
        for j, k in enumerate(core.targets):
            traj = self._trajectories[k]
            self._paths[j].set_data(traj[: t + 1, 0], traj[: t + 1, 1])
            self._peds[j].set_data(traj[t : t + 1, 0], traj[t : t + 1, 1])
            det = np.array(
                [m[2] for m in core.measurements(j) if m[2] is not None], dtype=float
            ).reshape(-1, 2)
            self._dets[j].set_data(det[:, 0], det[:, 1])
            maps.append(names[int(np.argmax(core.class_belief(j)))])
        for i, (rx, ry) in enumerate(core.robots):
            self._robots[i].set_data([rx], [ry])
            self._ranges[i].set_data(self._circle[:, 0] + rx, self._circle[:, 1] + ry)
        self._title.set_text(f"t = {t}   MAP per target: {'  '.join(maps)}")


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
        frame: Any = env.render()
        scene_name = env.unwrapped.settings.scene  # type: ignore[attr-defined]
        path = os.path.join(out_dir, f"env_{scene_name}.png")
        mpimg.imsave(path, frame)
        env.close()
        paths.append(path)
    return paths


def save_team_frame(
    out_dir: str,
    scene: str = params.default("scene"),
    steps: int = 25,
    seed: int = 0,
    **env_kwargs: Any,
) -> str:
    """Render the multi env of ``scene`` (2 robots, 3 targets) after ``steps`` steps of the
    coordinated team planner and save it as ``<out_dir>/multi_<scene>.png``; returns the
    path."""
    import os

    import matplotlib.image as mpimg

    from .bench.multi import TeamPlannerPolicy
    from .multi import parallel_env

    os.makedirs(out_dir, exist_ok=True)
    team = parallel_env(scene, render_mode="rgb_array", **env_kwargs)
    team.reset(seed=seed)
    planner = TeamPlannerPolicy(team, coordinated=True, iterations=500)
    for _ in range(steps):
        if not team.agents:
            break
        team.step(planner.act())
    path = os.path.join(out_dir, f"multi_{scene}.png")
    frame: Any = team.render()
    mpimg.imsave(path, frame)
    team.close()
    return path


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(
        description="Save one rendered frame per scene and one of the multi env (sim3)."
    )
    p.add_argument("--out", default="docs/img")
    p.add_argument("--data-dir", default=None)
    a = p.parse_args()
    kw = {"data_dir": a.data_dir} if a.data_dir else {}
    for path in save_frames(a.out, **kw):
        print(path)
    print(save_team_frame(a.out, scene="sim3"))
