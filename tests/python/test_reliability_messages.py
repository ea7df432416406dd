"""Errors that say what happened: the AEC multi env refuses a bad action at the call that
gives it and goes on; ``step`` of the multi env before ``reset`` and ``render`` before
``reset`` say so."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from hig_env import multi
from hig_env.errors import InvalidActionError, ResetNeededError, SyntheticDataWarning

T = 12


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return fn(*args, **kwargs)


@pytest.mark.parametrize(
    ("action_mode", "bad"),
    [
        ("discrete", float("nan")),
        ("discrete", 18),
        ("discrete", "3"),
        ("continuous", np.array([np.nan, 0.0, 0.0])),
        ("continuous", np.array([2.0, 0.0, 0.0])),
    ],
)
def test_aec_refuses_a_bad_action_at_its_call_and_stays_usable(action_mode, bad):
    aec = quiet(multi.env, "sim3", 2, 2, t_len=T, action_mode=action_mode)
    ref = quiet(multi.env, "sim3", 2, 2, t_len=T, action_mode=action_mode)
    good = 0 if action_mode == "discrete" else np.zeros(3)
    aec.reset(seed=3)
    ref.reset(seed=3)
    first = aec.agent_selection
    with pytest.raises(InvalidActionError, match=f"of {first}"):
        aec.step(bad)
    assert aec.agent_selection == first  # not taken: the same agent is still to act
    # The env goes on exactly as one that never saw the bad action.
    steps = 0
    while aec.agents:
        agent = aec.agent_selection
        assert agent == ref.agent_selection
        done = aec.terminations[agent] or aec.truncations[agent]
        aec.step(None if done else good)
        ref.step(None if done else good)
        steps += 1
        assert aec.rewards == ref.rewards
    assert steps >= 2 * (T - 1)
    assert not ref.agents


def test_aec_step_before_reset():
    aec = quiet(multi.env, "sim3", 2, 2, t_len=T)
    with pytest.raises(ResetNeededError, match="step called before reset"):
        aec.step(0)


def test_multi_step_before_reset_says_before_reset():
    par = quiet(multi.parallel_env, "sim3", 2, 2, t_len=T)
    with pytest.raises(ResetNeededError, match="step called before reset; call reset first"):
        par.step({"robot_0": 0, "robot_1": 0})
    par.reset(seed=0)
    for _ in range(T - 1):
        par.step({"robot_0": 0, "robot_1": 0})
    with pytest.raises(ResetNeededError, match="after the episode ended"):
        par.step({"robot_0": 0, "robot_1": 0})


def test_render_before_reset_says_render():
    env = quiet(gym.make, "HomotopicTracking-Sim3-v0", render_mode="rgb_array", t_len=T)
    with pytest.raises(ResetNeededError, match="render called before reset"):
        env.unwrapped.render()
    env.reset(seed=0)
    frame = env.unwrapped.render()
    assert frame.ndim == 3


def _load_sim3(cache):
    from hig_env import datasets

    return quiet(datasets.load, "sim3", t_len=20, cache=cache)


@pytest.mark.parametrize("kind", ["fifo", "folder", "device link"])
def test_an_unreplaceable_cache_entry_is_skipped_with_one_true_warning(tmp_path, kind):
    import os

    from hig_env.errors import CacheWarning

    _load_sim3(tmp_path)
    entry = next((tmp_path / "datasets").glob("*.bin"))
    entry.unlink()
    if kind == "fifo":
        os.mkfifo(entry)
    elif kind == "folder":
        entry.mkdir()
    else:
        entry.symlink_to("/dev/null")
    with pytest.warns(CacheWarning) as rec:
        ds = _load_sim3(tmp_path)
    msgs = [str(w.message) for w in rec if issubclass(w.category, CacheWarning)]
    assert len(msgs) == 1, msgs
    assert str(entry) in msgs[0] and "skipped (built, not cached)" in msgs[0], msgs
    assert "replaced" not in msgs[0]
    assert len(ds) > 0
    assert os.path.lexists(entry)  # left as it was
    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheWarning)
        _load_sim3(tmp_path)  # the same process: no second warning


def test_a_file_as_the_cache_folder_is_one_warning(tmp_path):
    from hig_env.errors import CacheWarning

    f = tmp_path / "not-a-folder"
    f.write_text("mine")
    with pytest.warns(CacheWarning, match="is not a folder") as rec:
        _load_sim3(f)
    assert len([w for w in rec if issubclass(w.category, CacheWarning)]) == 1
    assert f.read_text() == "mine"


def test_a_flipped_version_field_is_rebuilt_with_a_warning(tmp_path):
    from hig_env.errors import CacheWarning

    _load_sim3(tmp_path)
    entry = next((tmp_path / "datasets").glob("*.bin"))
    good = entry.read_bytes()
    bad = bytearray(good)
    bad[9] ^= 0x04  # inside the version field (bytes 8..12)
    entry.write_bytes(bytes(bad))
    with pytest.warns(CacheWarning, match="version field says .*rebuilt and replaced"):
        _load_sim3(tmp_path)
    assert entry.read_bytes() == good


@pytest.mark.parametrize(
    "name",
    [
        "hybrid:1e308",
        "hybrid:1e13",
        "gated:inf",
        "trajectory:1e300",
        "gated: 1",
        " homotopic",
        "hybrid:1 ",
        "trajectory:1: 2",
    ],
)
def test_gain_weights_in_range_and_whitespace_refused_alike(name):
    from hig_env.errors import InvalidArgumentError

    with pytest.raises(InvalidArgumentError, match="reward_mode"):
        quiet(gym.make, "HomotopicTracking-Sim3-v0", reward_mode=name, t_len=T)


def test_the_largest_gain_weight_keeps_returns_finite():
    env = quiet(gym.make, "HomotopicTracking-Sim3-v0", reward_mode="hybrid:1e12", t_len=T)
    env.reset(seed=0)
    total = 0.0
    for _ in range(T - 1):
        _, r, term, _, _ = env.step(0)
        total += r
    assert np.isfinite(total)
