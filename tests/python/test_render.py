"""Rendering: ``rgb_array`` frames that follow the episode, and ``RecordVideo`` writing an mp4."""

from __future__ import annotations

import importlib.util
import warnings

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401
from hig_env.errors import SyntheticDataWarning

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def make(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make("HomotopicTracking-Sim3-v0", render_mode="rgb_array", t_len=20, **kw)


def test_frames_follow_the_episode_and_are_repeatable():
    env = make()
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.flags["C_CONTIGUOUS"]
    frames = [first]
    for a in (1, 1, 10, 3):
        env.step(a)
        frames.append(env.render())
    assert all(f.shape == first.shape for f in frames)
    # The robot moved: every frame differs from the one before it.
    assert all((a != b).any() for a, b in zip(frames, frames[1:], strict=False))
    # Drawing the same state again gives the same pixels (the blitted background is clean).
    assert np.array_equal(env.render(), frames[-1])
    # A fresh env in the same state draws the same frame.
    other = make()
    other.reset(seed=0)
    for a in (1, 1, 10, 3):
        other.step(a)
    assert np.array_equal(other.render(), frames[-1])


@pytest.mark.skipif(
    importlib.util.find_spec("moviepy") is None,
    reason="moviepy is not installed (pip install '.[video]')",
)
def test_record_video_writes_an_mp4(tmp_path):
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"  # RecordVideo warns when its folder exists
    env = RecordVideo(make(), video_folder=str(folder), episode_trigger=lambda e: e == 0)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(9)
        done = term or trunc
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_the_gain_map_layer_is_optional():
    from hig_env.errors import InvalidArgumentError

    on, off = make(), make(render_gain_map=False)
    for env in (on, off):
        env.reset(seed=0)
        for a in (9, 1, 1):
            env.step(a)
    assert on.unwrapped.core.gain_map().max() > 0  # there is a gain to draw
    with_gain, without = on.render(), off.render()
    assert with_gain.shape == without.shape and (with_gain != without).any()
    # Off, the gain image is hidden and the legend does not name it; on, both are there.
    legend = [t.get_text() for t in off.unwrapped._renderer.fig.legends[0].get_texts()]
    assert not off.unwrapped._renderer._gain.get_visible()
    assert "expected gain (next step)" not in legend
    legend = [t.get_text() for t in on.unwrapped._renderer.fig.legends[0].get_texts()]
    assert "expected gain (next step)" in legend and "sensor range" in legend
    with pytest.raises(InvalidArgumentError, match="render_gain_map must be a bool"):
        make(render_gain_map="no")
