"""Gymnasium conventions a newcomer relies on: spec round trip, registry listing, the step
limit and the episode metrics on truncation, flat observations, action masks in ``info``,
pickling, headless human rendering, and vector-env parity with the single env."""

from __future__ import annotations

import copy
import io
import pickle
import warnings
from contextlib import redirect_stdout
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hig_env
from hig_env.errors import SyntheticDataWarning

ENV_ID = "HomotopicTracking-Sim3-v0"
METRICS = ("ade", "weight_kld", "success", "n_measurements", "n_detections")

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def make(**kw: Any) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(ENV_ID, **{"t_len": 20, **kw})


def run(env: gym.Env, seed: int, actions: list[Any]) -> list[tuple[Any, ...]]:
    out = []
    obs, info = env.reset(seed=seed)
    out.append((obs, info))
    for a in actions:
        out.append(env.step(a))
    return out


def same_obs(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


def test_help_on_the_env_class_works_after_importing_the_package():
    buf = io.StringIO()
    with redirect_stdout(buf):
        help(hig_env.envs.HomotopicTrackingEnv)
    assert "obs_mode" in buf.getvalue() and "action_mask" in buf.getvalue()


def test_pprint_registry_lists_every_id():
    buf = io.StringIO()
    with redirect_stdout(buf):
        gym.pprint_registry()
    for env_id in hig_env.ENV_IDS:
        assert env_id in buf.getvalue()


def test_spec_round_trip():
    env = make(reward_mode="metric")
    spec = env.spec
    assert spec is not None and spec.kwargs["reward_mode"] == "metric"
    again = gym.make(spec)
    assert again.spec == spec
    assert again.unwrapped.settings == env.unwrapped.settings
    a = run(env, 4, [9, 1, 12])
    b = run(again, 4, [9, 1, 12])
    for x, y in zip(a, b, strict=True):
        assert same_obs(x[0], y[0])


@pytest.mark.parametrize("t_len", [20, 150])
def test_step_limit_follows_t_len(t_len):
    env = make(t_len=t_len)
    assert env.spec.max_episode_steps == t_len
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, term, trunc, info = env.step(0)
        steps += 1
        done = term or trunc
    # The episode terminates at t = T - 1, before the limit truncates it.
    assert (steps, term, trunc) == (t_len - 1, True, False)
    assert all(k in info for k in METRICS)


def test_metrics_on_truncation_by_the_step_limit():
    from hig_env.envs import EpisodeEnd

    env = EpisodeEnd(make(), max_episode_steps=7)
    assert env.spec.max_episode_steps == 7
    env.reset(seed=2)
    for k in range(7):
        _, _, term, trunc, info = env.step(9 if k % 3 == 0 else 1)
        assert not term
        assert trunc == (k == 6)
        assert all(m in info for m in METRICS)
    want = env.unwrapped.core.metrics()
    assert {k: info[k] for k in METRICS} == want
    # The metrics of the state are those of the env's own computation: the ADE is the mean of
    # the core's DE(t).
    assert info["ade"] == pytest.approx(float(np.mean(env.unwrapped.core.displacement_errors())))


def test_monitor_info_keywords_work_on_truncated_episodes(tmp_path):
    from stable_baselines3.common.monitor import Monitor

    from hig_env.envs import EpisodeEnd

    env = Monitor(EpisodeEnd(make(), 5), info_keywords=("ade", "success"))
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, info = env.step(9)
        done = term or trunc
    assert "episode" in info and set(("ade", "success")) <= set(info)


def test_flat_observation_is_the_flattened_dict():
    d, f = make(), make(obs_mode="flat")
    assert isinstance(f.observation_space, gym.spaces.Box)
    assert f.observation_space == gym.spaces.flatten_space(d.observation_space)
    acts = [9, 3, 3, 12, 0, 5]
    for x, y in zip(run(d, 1, acts), run(f, 1, acts), strict=True):
        assert y[0].shape == f.observation_space.shape
        assert f.observation_space.contains(y[0])
        assert np.array_equal(gym.spaces.flatten(d.observation_space, x[0]), y[0])
    from gymnasium.utils.env_checker import check_env

    check_env(f.unwrapped)


def test_flat_vector_env_matches_the_single_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        vec = gym.make_vec(
            ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", t_len=20, obs_mode="flat"
        )
    single = make(obs_mode="flat")
    assert vec.single_observation_space == single.observation_space
    obs, _ = vec.reset(seed=5)
    o1, _ = single.reset(seed=6)
    assert obs.shape == (2, single.observation_space.shape[0])
    assert np.array_equal(obs[1], o1)
    vec.close()


def test_action_mask_in_info_is_the_envs_mask():
    env = make()
    obs, info = env.reset(seed=0)
    for _ in range(12):
        mask = info["action_mask"]
        assert mask.dtype == np.bool_ and mask.shape == (hig_env._core.N_ACTIONS,)
        assert np.array_equal(mask, env.unwrapped.action_masks())
        a = env.action_space.sample(mask.astype(np.int8))
        assert mask[a]
        obs, _, term, trunc, info = env.step(a)
    # Walking into the workspace's corner masks the moves that would leave it.
    env.reset(seed=0)
    for _ in range(19):
        _, _, term, trunc, info = env.step(2)  # north-east
        if term or trunc:
            break
    assert not info["action_mask"].all()
    continuous = make(action_mode="continuous")
    _, info = continuous.reset(seed=0)
    assert "action_mask" not in info


@pytest.mark.parametrize("obs_mode", ["dict", "flat"])
@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
def test_pickle_and_deepcopy_continue_the_episode(obs_mode, action_mode):
    env = make(obs_mode=obs_mode, action_mode=action_mode)
    env.action_space.seed(3)
    env.reset(seed=11)
    for _ in range(6):
        env.step(env.action_space.sample())
    before = env.unwrapped.core.measurements()
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = [env.action_space.sample() for _ in range(20)]
    ref = []
    for a in actions:
        ref.append(env.step(a))
        if ref[-1][2] or ref[-1][3]:
            break
    for c in clones:
        assert c.spec == env.spec
        assert c.unwrapped.core.measurements() == before
        for a, want in zip(actions, ref, strict=False):
            got = c.step(a)
            assert same_obs(got[0], want[0])
            assert got[1:4] == want[1:4]
            assert got[4].keys() == want[4].keys()
    # The generator is restored: the next episode is the same one.
    nxt = env.reset()[0]
    for c in clones:
        assert same_obs(c.reset()[0], nxt)


def test_a_fresh_env_pickles():
    env = make()
    c = pickle.loads(pickle.dumps(env.unwrapped))
    assert c.settings == env.unwrapped.settings
    assert same_obs(c.reset(seed=1)[0], env.reset(seed=1)[0])


def test_a_copy_keeps_the_model_arguments():
    # The paper's model (fixed ridge: Gaussian components) must survive a pickle and a copy.
    env = make(n_components=1, reg_covar=1e-6)
    for c in (pickle.loads(pickle.dumps(env.unwrapped)), copy.deepcopy(env.unwrapped)):
        assert c.settings == env.unwrapped.settings
        assert c.settings.reg_covar == 1e-6 and c.settings.n_components == 1
        assert c.model.total_components == env.unwrapped.model.total_components


def test_headless_human_render():
    import matplotlib

    matplotlib.use("Agg")
    env = make(render_mode="human")
    env.reset(seed=0)
    for _ in range(3):
        env.step(9)
    assert env.render() is None
    env.close()
    env.close()


def test_vector_env_infos_and_attributes_match_the_single_env():
    from stable_baselines3.common.vec_env import VecMonitor

    from hig_env.envs import EpisodeEnd
    from hig_env.sb3 import HigVecEnv

    single = EpisodeEnd(make(), 6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        vec = gym.make_vec(
            ENV_ID,
            num_envs=2,
            vectorization_mode="vector_entry_point",
            t_len=20,
            max_episode_steps=6,
        )
        sb3 = HigVecEnv(2, env_id=ENV_ID, t_len=20, max_episode_steps=6)
    _, info = single.reset(seed=0)
    _, vinfo = vec.reset(seed=0)
    sb3.seed(0)
    sb3.reset()
    # The single env has the metrics in every info; the batch in the info that ends an episode.
    step_keys = set(info) - {"ade", "weight_kld", "success", "n_detections"}
    assert step_keys <= {k for k in vinfo if not k.startswith("_")}
    assert step_keys <= set(sb3.reset_infos[0])
    assert vinfo["trajectory"][0] == info["trajectory"]
    assert np.array_equal(vinfo["action_mask"][0], info["action_mask"])
    for _ in range(6):
        _, _, term, trunc, info = single.step(9)
        _, _, vterm, vtrunc, vinfo = vec.step(np.array([9, 9]))
        _, _, dones, sinfos = sb3.step(np.array([9, 9]))
    assert trunc and vtrunc.all() and dones.all()
    end_keys = set(info)
    assert end_keys <= {k for k in vinfo if not k.startswith("_")}
    assert end_keys <= set(sinfos[0]), end_keys - set(sinfos[0])
    assert vinfo["ade"][0] == pytest.approx(info["ade"])
    assert sinfos[0]["ade"] == pytest.approx(info["ade"])
    assert sinfos[0]["trajectory"] == info["trajectory"]
    # Attributes: the spec and the shared model are there for SB3's get_attr.
    spec = sb3.get_attr("spec")[0]
    assert spec is not None and spec.id == ENV_ID and spec.kwargs["t_len"] == 20
    for attr in ("model", "settings", "data_source"):
        assert sb3.get_attr(attr)[0] is not None and hasattr(single.unwrapped, attr)
    assert vec.metadata["autoreset_mode"] is not None
    assert "VecMonitor" in (HigVecEnv.__doc__ or "")
    mon = VecMonitor(sb3, info_keywords=("ade", "success"))
    mon.reset()
    for _ in range(6):
        _, _, dones, infos = mon.step(np.array([0, 0]))
    assert dones.all()
    assert {"r", "l", "ade", "success"} <= set(infos[0]["episode"])
    vec.close()
    sb3.close()


def test_the_cores_action_table_is_what_the_env_does():
    from hig_env import _core

    table = _core.action_table()
    assert [row[0] for row in table] == list(range(_core.N_ACTIONS))
    assert _core.N_ACTIONS == 2 * _core.N_MOVES
    env = make().unwrapped
    speed = env.model.robot_speed
    for a, move, sense, heading in table:
        assert _core.encode_action(move, sense) == a
        _, info = env.reset(seed=0)
        before, n0 = np.array(env.core.robot), env.core.status()[2]
        env.step(a)
        delta = np.array(env.core.robot) - before
        want = (
            np.zeros(2)
            if heading is None
            else speed * np.array([np.cos(np.radians(heading)), np.sin(np.radians(heading))])
        )
        if info["action_mask"][a]:  # the full move (a masked one stops on the edge)
            assert np.allclose(delta, want, atol=1e-9), (a, delta, want)
        else:
            assert np.linalg.norm(delta) < speed and delta @ want >= 0
        assert env.core.status()[2] - n0 == int(sense)
        if heading is not None:
            assert _core.nearest_heading(*want) == move
    with pytest.raises(hig_env.errors.InvalidArgumentError, match="move must be in 0..8"):
        _core.encode_action(9, False)
