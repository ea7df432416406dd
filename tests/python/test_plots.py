"""The benchmark's plots: shared axes with integer ticks on counts, one colour scale with
labelled axes and units."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hig_env import bench, drawing
from hig_env.errors import SyntheticDataWarning

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


@pytest.fixture(scope="module")
def result():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return bench.run_bench(
            "HomotopicTracking-Sim3-v0",
            policies=["greedy", "random", "mcts-homotopic"],
            episodes=4,
            iterations=200,
            env_kwargs={"t_len": 30},
            progress=False,
        )


@pytest.fixture
def figures(monkeypatch):
    made = []
    real = drawing.agg_figure

    def capture(*a, **k):
        fig = real(*a, **k)
        made.append(fig)
        return fig

    monkeypatch.setattr(drawing, "agg_figure", capture)
    return made


def test_measurement_histograms_share_x_with_integer_ticks(result, figures, tmp_path):
    bench.plot_measurements(result, tmp_path / "m.png")
    (fig,) = figures
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 3
    for ax in axes[1:]:
        assert ax.get_shared_x_axes().joined(axes[0], ax)
        assert ax.get_xlim() == axes[0].get_xlim()
    for ax in axes:
        for ticks in (ax.get_xticks(), ax.get_yticks()):
            assert np.allclose(ticks, np.round(ticks)), ticks
        assert ax.get_xlabel() and ax.get_ylabel()


def test_sensing_heatmap_has_one_colour_scale_and_units(result, figures, tmp_path):
    bench.plot_sensing_heatmap(result, tmp_path / "s.png")
    (fig,) = figures
    images = [im for ax in fig.axes for im in ax.get_images()]
    assert len(images) == 3
    norms = {(im.norm.vmin, im.norm.vmax) for im in images}
    assert len(norms) == 1
    panels = [ax for ax in fig.axes if ax.get_images()]
    for ax in panels:
        assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    bars = [ax for ax in fig.axes if not ax.get_images() and ax.get_ylabel()]
    assert len(bars) == 1 and "measurements per" in bars[0].get_ylabel()
    # The scale covers the busiest cell of every policy.
    assert norms.pop()[1] >= max(np.ma.max(im.get_array()) for im in images)
