"""The end-of-episode metrics arrive in the last info of every episode, whatever ends it:
``gymnasium.make(id, max_episode_steps=n)``, a ``TimeLimit`` anywhere in the wrapper stack,
the sync and async vector envs, stable-baselines3's ``make_vec_env`` with
``Monitor(info_keywords=...)``, the native vector env and ``HigVecEnv``."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hig_env  # noqa: F401 - registers the ids
from hig_env.errors import SyntheticDataWarning

ENV_ID = "HomotopicTracking-Sim3-v0"
METRICS = ("ade", "weight_kld", "success", "n_measurements", "n_detections")
LIMIT = 7  # shorter than the episode (t_len - 1 = 19 steps): the limit ends it

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def actions(k: int) -> int:
    """Sense every third step, else walk east: measurements, detections and misses."""
    return 9 if k % 3 == 0 else 1


def run_to_the_end(env: gym.Env, seed: int = 2) -> tuple[int, bool, bool, dict[str, Any]]:
    env.reset(seed=seed)
    steps, term, trunc, info = 0, False, False, {}
    while not (term or trunc):
        _, _, term, trunc, info = env.step(actions(steps))
        steps += 1
    return steps, term, trunc, info


def reference_metrics(seed: int = 2, steps: int = LIMIT) -> dict[str, Any]:
    """The metrics of the same episode cut by hand, from the core."""
    env = gym.make(ENV_ID, t_len=20).unwrapped
    env.reset(seed=seed)
    for k in range(steps):
        env.step(actions(k))
    return env.core.metrics()


def assert_metrics(info: dict[str, Any], want: dict[str, Any]) -> None:
    assert {k: info[k] for k in METRICS} == pytest.approx(want)


def test_make_with_max_episode_steps():
    env = gym.make(ENV_ID, t_len=20, max_episode_steps=LIMIT)
    assert env.spec.max_episode_steps == LIMIT
    steps, term, trunc, info = run_to_the_end(env)
    assert (steps, term, trunc) == (LIMIT, False, True)
    assert_metrics(info, reference_metrics())


@pytest.mark.parametrize("where", ["outermost", "around the bare env", "under other wrappers"])
def test_time_limit_anywhere_in_the_stack(where):
    base = gym.make(ENV_ID, t_len=20)
    if where == "outermost":
        env = gym.wrappers.TimeLimit(base, LIMIT)
    elif where == "around the bare env":
        env = gym.wrappers.TimeLimit(base.unwrapped, LIMIT)
    else:
        inner = gym.wrappers.TimeLimit(base.unwrapped, LIMIT)
        env = gym.wrappers.RecordEpisodeStatistics(gym.wrappers.ClipReward(inner, -1.0, 1.0))
    steps, term, trunc, info = run_to_the_end(env)
    assert (steps, term, trunc) == (LIMIT, False, True)
    assert_metrics(info, reference_metrics())
    if where == "under other wrappers":
        assert info["episode"]["l"] == LIMIT


def test_every_info_holds_the_metrics_of_the_episode_so_far():
    env = gym.make(ENV_ID, t_len=20)
    _, info = env.reset(seed=2)
    assert {k: info[k] for k in METRICS} == env.unwrapped.core.metrics()
    for k in range(12):
        *_, info = env.step(actions(k))
        assert {m: info[m] for m in METRICS} == env.unwrapped.core.metrics()
        assert info["n_measurements"] == len(env.unwrapped.core.measurements())
    # A new episode starts from its own first measurement, not the last episode's metrics.
    _, info = env.reset(seed=3)
    assert info["n_measurements"] == 1 and info["n_detections"] <= 1


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_sync_and_async_vector_envs(mode):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        envs = gym.make_vec(
            ENV_ID, num_envs=2, vectorization_mode=mode, max_episode_steps=LIMIT, t_len=20
        )
    try:
        envs.reset(seed=2)
        for k in range(LIMIT):
            _, _, term, trunc, infos = envs.step(np.full(2, actions(k)))
        assert trunc.all() and not term.any()
        for m in METRICS:
            assert infos[f"_{m}"].all()
        for i in range(2):
            assert_metrics({m: infos[m][i] for m in METRICS}, reference_metrics(seed=2 + i))
    finally:
        envs.close()


def test_sb3_make_vec_env_with_monitor_info_keywords(tmp_path):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.monitor import load_results

    venv = make_vec_env(
        ENV_ID,
        n_envs=2,
        seed=2,
        monitor_dir=str(tmp_path),
        env_kwargs={"max_episode_steps": LIMIT, "t_len": 20},
        monitor_kwargs={"info_keywords": ("ade", "success")},
    )
    try:
        venv.reset()
        for k in range(LIMIT):
            _, _, dones, infos = venv.step(np.full(2, actions(k)))
    finally:
        venv.close()
    assert dones.all()
    for i in range(2):
        episode = infos[i]["episode"]
        assert episode["l"] == LIMIT and {"r", "t"} <= set(episode)
        want = reference_metrics(seed=2 + i)
        assert episode["ade"] == pytest.approx(want["ade"])
        assert episode["success"] == want["success"]
        assert infos[i]["TimeLimit.truncated"]
    logged = load_results(str(tmp_path))
    assert len(logged) == 2 and {"ade", "success"} <= set(logged.columns)


def test_native_vector_env():
    envs = gym.make_vec(
        ENV_ID,
        num_envs=2,
        vectorization_mode="vector_entry_point",
        max_episode_steps=LIMIT,
        t_len=20,
    )
    envs.reset(seed=2)
    for k in range(LIMIT):
        _, _, term, trunc, infos = envs.step(np.full(2, actions(k)))
    assert trunc.all() and not term.any()
    for i in range(2):
        assert infos["_ade"][i]
        got = {m: infos[m][i] for m in METRICS}
        assert got == pytest.approx(reference_metrics(seed=2 + i))
    envs.close()


def test_hig_vec_env_with_vec_monitor():
    from stable_baselines3.common.vec_env import VecMonitor

    from hig_env.sb3 import HigVecEnv

    venv = VecMonitor(
        HigVecEnv(2, ENV_ID, t_len=20, max_episode_steps=LIMIT), info_keywords=("ade", "success")
    )
    venv.seed(2)
    venv.reset()
    for k in range(LIMIT):
        _, _, dones, infos = venv.step(np.full(2, actions(k)))
    assert dones.all()
    for i in range(2):
        want = reference_metrics(seed=2 + i)
        assert infos[i]["TimeLimit.truncated"]
        assert_metrics(infos[i], want)
        assert infos[i]["episode"]["l"] == LIMIT
        assert infos[i]["episode"]["ade"] == pytest.approx(want["ade"])
    venv.close()
