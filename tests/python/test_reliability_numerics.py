"""No NaN reaches an observation, a reward or a metric: random action sequences (hypothesis)
on small envs, and envs over degenerate data (a pedestrian standing still, near-zero motion,
huge coordinates, a single trajectory)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hig_env
from hig_env import _core
from hig_env.errors import InvalidArgumentError, SyntheticDataWarning

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

T = 10


def quiet_make(**kw: Any) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make("HomotopicTracking-Sim3-v0", t_len=T, **kw).unwrapped


ENVS: dict[tuple[str, str], gym.Env] = {}


def env_for(action_mode: str, reward_mode: str) -> gym.Env:
    key = (action_mode, reward_mode)
    if key not in ENVS:
        ENVS[key] = quiet_make(
            action_mode=action_mode, reward_mode=reward_mode, measurement_cost=0.01
        )
    return ENVS[key]


def check_obs(env: gym.Env, obs: dict[str, np.ndarray]) -> None:
    for k, v in obs.items():
        assert np.all(np.isfinite(v)), (k, v)
    assert env.observation_space.contains(obs)


def run_random(env: gym.Env, acts: list[Any], seed: int, to_action: Any) -> None:
    """2 T steps of ``env`` cycling through ``acts`` (each passed through ``to_action``),
    resetting at the end of an episode: every observation, reward and final metric is
    finite."""
    obs, _ = env.reset(seed=seed)
    check_obs(env, obs)
    for i in range(2 * T):
        obs, r, term, trunc, info = env.step(to_action(acts[i % len(acts)]))
        check_obs(env, obs)
        assert np.isfinite(r)
        if term:
            assert all(np.isfinite(info[k]) for k in ("ade", "weight_kld"))
            obs, _ = env.reset()


discrete_actions = st.lists(st.integers(0, 17), min_size=1, max_size=30)
continuous_actions = st.lists(
    st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False, width=32)] * 3), min_size=1, max_size=30
)
seeds = st.integers(0, 2**32 - 1)
reward_modes = st.sampled_from(["homotopic", "metric"])
fuzz = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@fuzz
@given(acts=discrete_actions, seed=seeds, reward_mode=reward_modes)
def test_random_discrete_actions_never_give_nan(acts, seed, reward_mode):
    run_random(env_for("discrete", reward_mode), acts, seed, int)


@fuzz
@given(acts=continuous_actions, seed=seeds, reward_mode=reward_modes)
def test_random_continuous_actions_never_give_nan(acts, seed, reward_mode):
    run_random(env_for("continuous", reward_mode), acts, seed, lambda a: np.array(a, np.float32))


@pytest.fixture(scope="module")
def sim3():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return hig_env.datasets.load("sim3", "train", t_len=T)


def roll(model: _core.EnvModel, episodes: int = 3) -> None:
    core = _core.TrackingCore(model)
    buf = np.empty(model.obs_len, np.float32)
    rng = np.random.default_rng(0)
    for ep in range(episodes):
        core.reset(ep, None, buf)
        assert np.isfinite(buf).all()
        for _ in range(model.t_len - 1):
            r = core.step_discrete(int(rng.integers(18)), buf)[0]
            assert np.isfinite(r) and np.isfinite(buf).all(), (r, buf)
        assert all(np.isfinite(float(v)) for v in core.metrics().values())


def degenerate(ds, kind: str) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
    keep = ds.class_index == 0
    x = ds.trajectories[keep]
    idx = np.zeros(len(x), np.int64)
    classes = [list(ds.classes[0])]
    if kind == "standing":
        x = np.repeat(x[:, :1], T, axis=1)
    elif kind == "same point":
        x = np.zeros_like(x) + np.array([0.0, -9.0])
        classes = [[]]
    elif kind == "near-zero motion":
        rng = np.random.default_rng(0)
        x = np.repeat(x[:, :1], T, axis=1) + 1e-9 * rng.standard_normal(x.shape)
    elif kind == "huge":
        x = x * 1e12
    elif kind == "one trajectory":
        x, idx = x[:1], idx[:1]
    return np.ascontiguousarray(x), idx, classes


@pytest.mark.parametrize("reward_mode", ["homotopic", "metric"])
@pytest.mark.parametrize(
    "kind", ["standing", "same point", "near-zero motion", "huge", "one trajectory"]
)
def test_envs_over_degenerate_data_stay_finite(sim3, kind, reward_mode):
    x, idx, classes = degenerate(sim3, kind)
    m = _core.EnvModel.build(sim3.scene, classes, x, idx, x, idx, None, reward_mode=reward_mode)
    roll(m)


def test_belief_with_huge_and_far_measurements_stays_finite(sim3):
    keep = sim3.class_index <= 1
    m = _core.HomotopicModel.fit(
        np.ascontiguousarray(sim3.trajectories[keep]),
        [list(sim3.classes[k]) for k in sim3.class_index[keep]],
        "sim3",
    )
    for z in [(1e200, 1e200), (-1e300, 0.0)]:
        with pytest.raises(InvalidArgumentError, match=r"coordinates must lie within ±1e150 m"):
            _core.Belief(m).update((0.0, 0.0), 2, z)
        with pytest.raises(InvalidArgumentError, match=r"robot .* is out of range"):
            _core.Belief(m).update(z, 2)
    for z in [(1e12, -1e12), (1e100, 1e100), (-1e150, 1e150)]:
        b = _core.Belief(m)
        b.update((0.0, 0.0), 0, sim3.trajectories[0, 0])
        b.update((0.0, 0.0), 2, z)
        b.update(z, 3, None)
        b.update(z, 4, z)
        assert np.isfinite(b.weights).all() and abs(b.weights.sum() - 1) < 1e-9
        means, covs = b.marginal(5)
        assert np.isfinite(means).all() and np.isfinite(covs).all()
        cube, _ = b.heatcube()
        assert np.isfinite(cube[:, np.asarray(sim3.scene.grid_mask)]).all()
