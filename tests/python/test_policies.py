"""Reference policies through the env, against the core's own plan-travel-sense protocol."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import shared_data_dir, skip_without_data

import hig_env
from hig_env import _core
from hig_env.errors import DataNotFoundError, InvalidArgumentError, SyntheticDataWarning
from hig_env.policies import run_episode


def make(**kw):
    shared = shared_data_dir()
    if shared.is_dir():
        kw.setdefault("data_dir", str(shared))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        try:
            return gym.make("HomotopicTracking-ATC-v0", split="test", **kw)
        except DataNotFoundError as e:
            skip_without_data(f"no data available ({e})")


@pytest.mark.parametrize(
    ("gain", "planner", "variant"),
    [
        ("homotopic", "mcts", "tuned"),
        ("metric", "mcts", "tuned"),
        ("homotopic", "exact", "tuned"),
        ("homotopic", "mcts", "paper"),
        ("metric", "mcts", "paper"),
        ("hybrid", "mcts", "tuned"),
        ("gated", "exact", "tuned"),
    ],
)
def test_mcts_through_the_env_equals_the_reference_protocol(gain, planner, variant):
    env = make(action_mode="continuous", reward_mode=gain)
    policy = hig_env.MCTSPolicy(
        env, gain=gain, planner=planner, iterations=1000, seed=3, variant=variant
    )
    core = env.unwrapped.core
    n_sensed = 0
    for seed in range(4):
        _, info = run_episode(env, policy, seed=seed)
        ref = _core.reference_episode(
            env.unwrapped.model,
            core.episode_seed,
            core.trajectory_index,
            gain=gain,
            planner="mcts-paper" if (planner, variant) == ("mcts", "paper") else planner,
            iterations=1000,
            plan_seed=3,
        )
        got, want = core.measurements(), ref["measurements"]
        assert [m[0] for m in got] == [m[0] for m in want], seed
        for (_, rg, zg), (_, rw, zw) in zip(got, want, strict=True):
            # The env's continuous action is float32, so the robot arrives within ~1e-6 m.
            np.testing.assert_allclose(rg, rw, atol=1e-4)
            assert (zg is None) == (zw is None)
            if zg is not None:
                np.testing.assert_allclose(zg, zw, atol=1e-4)
        assert [n[2] for n in policy.nodes] == [n[2] for n in ref["nodes"]]
        m = ref["metrics"]
        assert info["success"] == m["success"] and info["n_measurements"] == m["n_measurements"]
        assert info["n_detections"] == m["n_detections"]
        assert info["ade"] == pytest.approx(m["ade"], rel=1e-5, abs=1e-6)
        assert info["weight_kld"] == pytest.approx(m["weight_kld"], rel=1e-4, abs=1e-6)
        n_sensed += len(got)
    assert n_sensed > 4  # the planner did choose nodes


def test_the_paper_variant_reaches_the_planner():
    """variant="paper" plans with Algorithm 1: on some episode its nodes differ from the tuned
    search's, and a bench policy name selects it."""
    env = make(action_mode="continuous", reward_mode="metric")
    nodes = {}
    for variant in ("tuned", "paper"):
        policy = hig_env.MCTSPolicy(env, gain="metric", iterations=300, seed=1, variant=variant)
        runs = []
        for seed in range(4):
            run_episode(env, policy, seed=seed)
            runs.append(list(policy.nodes))
        nodes[variant] = runs
    assert nodes["tuned"] != nodes["paper"]
    from hig_env import bench

    p = bench.make_policy("mcts-paper-metric", env, iterations=300, seed=1)
    assert (p.gain, p.variant, p.planner_name) == ("metric", "paper", "mcts-paper")
    with pytest.raises(InvalidArgumentError, match="variant"):
        hig_env.MCTSPolicy(env, variant="fast")


def test_discrete_mcts_takes_the_heading_nearest_to_its_target():
    env = make()
    policy = hig_env.MCTSPolicy(env, iterations=500, seed=0)
    core = env.unwrapped.core
    obs, info = env.reset(seed=1)
    policy.reset()
    checked, done = 0, False
    while not done:
        a = int(policy(obs, info))
        if policy.target is not None:
            x, y, t_node, _ = policy.target
            assert (a >= 9) == (core.t + 1 == t_node)
            d = np.array([x, y]) - np.array(core.robot)
            move = a % 9
            if np.hypot(*d) < 0.5:
                assert move == 0
            else:
                want = np.degrees(np.arctan2(d[1], d[0])) % 360
                got = (move - 1) * 45.0
                assert min(abs(want - got), 360 - abs(want - got)) <= 22.5 + 1e-9
                checked += 1
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    assert checked > 0


def test_greedy_and_random_policies_act_in_the_action_space():
    for mode in ("discrete", "continuous"):
        env = make(action_mode=mode, t_len=30)
        for policy in (hig_env.GreedyPolicy(env), hig_env.RandomPolicy(env, seed=0)):
            obs, info = env.reset(seed=0)
            policy.reset()
            done = False
            while not done:
                a = policy(obs, info)
                assert env.action_space.contains(a)
                obs, _, term, trunc, info = env.step(a)
                done = term or trunc
    # Greedy heads for the best cell of the gain map and, with threshold 0, senses whenever
    # there is gain: checked on the first states (over seeds and steps) with a gain map above
    # the policy's floor.
    env = make(t_len=30)
    greedy = hig_env.GreedyPolicy(env, sense_threshold=0.0)
    core = env.unwrapped.core
    scene = env.unwrapped.model.scene
    gx, gy = np.meshgrid(np.asarray(scene.grid_x), np.asarray(scene.grid_y))
    active = np.asarray(scene.grid_mask).ravel()
    checked = 0
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        done = False
        while not done and checked < 10:
            g = np.where(active, np.asarray(core.gain_map()).ravel(), 0.0)
            a = int(greedy(obs, info))
            if g.max() > greedy.min_gain:
                best = np.array([gx.ravel()[g.argmax()], gy.ravel()[g.argmax()]])
                d = best - np.array(core.robot)
                assert a >= 9  # threshold 0: always senses while there is gain
                if np.hypot(*d) >= 0.5:
                    want = np.degrees(np.arctan2(d[1], d[0])) % 360
                    got = (a % 9 - 1) * 45.0
                    assert min(abs(want - got), 360 - abs(want - got)) <= 22.5 + 1e-9
                checked += 1
            else:
                assert a < 9  # no gain anywhere: no measurement
            obs, _, term, trunc, info = env.step(a)
            done = term or trunc
    assert checked == 10


def _episode(env, policy, seed, observe):
    """Return, last info and measurements of one episode, with the policy's observation
    reading as given (``observe``: the env writes every step's observation)."""
    policy.reads_observation = observe
    total, info = run_episode(env, policy, seed=seed)
    core = env.unwrapped.core
    return total, {k: v for k, v in info.items() if k != "action_mask"}, core.measurements()


@pytest.mark.parametrize("reward_mode", ["homotopic", "trajectory"])
def test_an_env_that_does_not_write_the_observation_plays_the_same_episode(reward_mode):
    """The steps of a policy that does not read the observation skip it (and its gain map);
    the episode's rewards, info and measurements are those of the observed run, and the
    observation buffer is left as it was."""
    env = make(t_len=40, reward_mode=reward_mode)
    core = env.unwrapped.core
    for policy in (
        hig_env.MCTSPolicy(env, iterations=200),
        hig_env.RandomPolicy(env, seed=3),
    ):
        assert policy.reads_observation is False
        for seed in (0, 7):
            seen = _episode(env, policy, seed, True)
            blind = _episode(env, policy, seed, False)
            assert blind[0] == seen[0]
            assert set(blind[1]) == set(seen[1])
            for k, v in seen[1].items():
                assert np.array_equal(np.asarray(blind[1][k]), np.asarray(v)), k
            assert blind[2] == seen[2]
        assert core.observe is True  # run_episode gives the switch back
    # Off, a step leaves the buffer untouched; on, it writes the observation.
    buf = np.full(env.unwrapped.model.obs_len, 7.0, dtype=np.float32)
    core.reset(0, None, buf)
    core.set_observe(False)
    buf[:] = 7.0
    core.step_discrete(9, buf)
    assert (buf == 7.0).all()
    core.set_observe(True)
    core.step_discrete(9, buf)
    assert not (buf == 7.0).all()
    # A policy on its own observation (the greedy policy on the env's map) keeps reading it.
    assert hig_env.GreedyPolicy(env).reads_observation is True
    assert hig_env.MCTSPolicy(env, heatcube="env").reads_observation is True
