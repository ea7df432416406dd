"""Every argument a user can pass is checked: each bad value raises the named exception with
a message that says what was wrong (actions in both modes and in the vector env, env and
dataset keyword arguments, planner arguments, Belief.update arguments, scene queries)."""

from __future__ import annotations

import re
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hig_env
from hig_env import _core
from hig_env.errors import (
    InvalidActionError,
    InvalidArgumentError,
    ResetNeededError,
    SyntheticDataWarning,
    UnknownSceneError,
)

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

T = 10
ENV_ID = "HomotopicTracking-Sim3-v0"


def quiet_make(env_id: str = ENV_ID, **kw: Any) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, **{"t_len": T, **kw}).unwrapped


def quiet_vec(n: int = 3, **kw: Any) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make_vec(
            ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **{"t_len": T, **kw}
        )


@pytest.fixture(scope="module")
def disc():
    env = quiet_make()
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def cont():
    env = quiet_make(action_mode="continuous")
    env.reset(seed=0)
    return env


# -- actions, single env ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("action", "pattern"),
    [
        (18, "invalid action 18: discrete actions are 0..17"),
        (-1, "invalid action -1: discrete actions are 0..17"),
        (2**70, f"invalid action {2**70}: discrete actions are 0..17"),
        (np.uint8(200), "invalid action 200: discrete actions are 0..17"),
        (float("nan"), r"invalid action nan: expected an integer in 0..17 \(Discrete\(18\)\)"),
        (float("inf"), r"invalid action inf: expected an integer in 0..17"),
        (3.0, r"invalid action 3.0: expected an integer in 0..17"),
        (np.float32(2.0), r"invalid action .*2.0.*: expected an integer in 0..17"),
        (np.array([1, 2]), r"invalid action array\(\[1, 2\]\): expected an integer"),
        (True, r"invalid action True: expected an integer"),
        (None, r"invalid action None: expected an integer"),
        ("3", r"invalid action '3': expected an integer"),
    ],
)
def test_bad_discrete_action(disc, action, pattern):
    with pytest.raises(InvalidActionError, match=pattern):
        disc.step(action)


@pytest.mark.parametrize(
    ("action", "pattern"),
    [
        (np.array([np.nan, 0, 0], np.float32), r"component .* is not a finite value in"),
        (np.array([0, np.inf, 0], np.float32), r"component .* is not a finite value in"),
        (np.array([0, 0, -np.inf]), r"component .* is not a finite value in"),
        (np.array([1.5, 0, 0], np.float32), r"component 1.5 is not a finite value in \[-1, 1\]"),
        (
            np.zeros(2, np.float32),
            r"expected a float array of shape \(3,\), got dtype float32 and "
            r"shape \(2,\)",
        ),
        (np.zeros((1, 3), np.float32), r"got dtype float32 and shape \(1, 3\)"),
        (np.zeros(3, np.int64), r"got dtype int64 and shape \(3,\)"),
        (np.zeros(3, bool), r"got dtype bool and shape \(3,\)"),
        (3, r"got dtype int64 and shape \(\)"),
        ("abc", r"got dtype <U3 and shape \(\)"),
    ],
)
def test_bad_continuous_action(cont, action, pattern):
    with pytest.raises(InvalidActionError, match=r"invalid action .*" + pattern):
        cont.step(action)


def test_core_rejects_bad_actions_without_the_python_checks(disc, cont):
    # The Rust core validates too: the checks do not rely on the Python layer.
    buf = np.empty(disc.model.obs_len, np.float32)
    with pytest.raises(InvalidActionError, match="invalid action 99: discrete actions are 0..17"):
        disc.core.step_discrete(99, buf)
    cbuf = np.empty(cont.model.obs_len, np.float32)
    with pytest.raises(
        InvalidActionError, match=r"component NaN is not a finite value in \[-1, 1\]"
    ):
        cont.core.step_continuous(np.array([np.nan, 0, 0], np.float32), cbuf)
    with pytest.raises(
        InvalidActionError, match=r"continuous actions have shape \(3,\), got length 4"
    ):
        cont.core.step_continuous(np.zeros(4, np.float32), cbuf)
    with pytest.raises(InvalidArgumentError, match=r"buffer .* has length 3, expected"):
        disc.core.step_discrete(0, np.empty(3, np.float32))


def test_step_before_reset_and_after_the_end():
    env = quiet_make()
    with pytest.raises(ResetNeededError, match="step called before reset"):
        env.core.step_discrete(0, np.empty(env.model.obs_len, np.float32))
    env.reset(seed=1)
    for _ in range(T - 1):
        env.step(0)
    with pytest.raises(
        ResetNeededError, match=f"step called after the episode ended at t = {T - 1}"
    ):
        env.step(0)


def test_reset_trajectory_out_of_range(disc):
    n = disc.model.n_trajectories
    with pytest.raises(InvalidArgumentError, match=f"trajectory'] = {n} is out of range"):
        disc.reset(options={"trajectory": n})
    with pytest.raises(InvalidArgumentError, match=r"options\['trajectory'\] must be an int"):
        disc.reset(options={"trajectory": 1.5})
    buf = np.empty(disc.model.obs_len, np.float32)
    with pytest.raises(
        InvalidArgumentError, match=f"trajectory index {n} is out of range: the split has {n}"
    ):
        disc.core.reset(0, n, buf)


# -- actions, vector env ---------------------------------------------------------------------


def test_bad_vector_actions_discrete():
    vec = quiet_vec(3)
    vec.reset(seed=0)
    cases = [
        (np.array([0, 18, 0]), r"invalid action 18 \(env 1\): discrete actions are 0..17"),
        (np.array([-1, 0, 0]), r"invalid action -1 \(env 0\): discrete actions are 0..17"),
        (np.array([0, 1]), r"expected integers of shape \(3,\), got dtype int64 and shape \(2,\)"),
        (
            np.array([0.0, 1.0, np.nan]),
            r"expected integers of shape \(3,\), got dtype float64 and shape \(3,\)",
        ),
        (
            np.zeros((3, 3), np.int64),
            r"expected integers of shape \(3,\), got dtype int64 and shape \(3, 3\)",
        ),
    ]
    for acts, pattern in cases:
        with pytest.raises(InvalidActionError, match=pattern):
            vec.step(acts)
    # The batch core checks too: float64 (N,) is neither int64 (N,) nor float32 (N, 3).
    n, d = 3, vec.model.obs_len
    args = (
        np.zeros(n, np.uint64),
        np.empty((n, d), np.float32),
        np.zeros(n),
        np.zeros(n, bool),
        np.zeros(n, bool),
        np.zeros(n, bool),
    )
    with pytest.raises(InvalidActionError, match=r"actions must be an int64 array of shape \(N,\)"):
        vec.core.step(np.zeros(n), *args)
    with pytest.raises(InvalidActionError, match="invalid action 40"):
        vec.core.step(np.array([0, 40, 0], np.int64), *args)
    vec.step(np.array([0, 9, 17]))  # still usable
    vec.close()


def test_bad_vector_actions_continuous():
    vec = quiet_vec(3, action_mode="continuous")
    vec.reset(seed=0)
    good = np.zeros((3, 3), np.float32)
    for i, bad in [(2, np.nan), (0, np.inf), (1, -1.01)]:
        a = good.copy()
        a[i, 1] = bad
        with pytest.raises(
            InvalidActionError,
            match=rf"invalid action .* \(env {i}\): component .* is not a finite value in \[-1, 1",
        ):
            vec.step(a)
    with pytest.raises(
        InvalidActionError,
        match=r"expected floats of shape \(3, 3\), got dtype float32 and shape \(3, 2\)",
    ):
        vec.step(np.zeros((3, 2), np.float32))
    with pytest.raises(
        InvalidActionError, match=r"expected floats of shape \(3, 3\), got dtype int64"
    ):
        vec.step(np.zeros((3, 3), np.int64))
    vec.step(good)
    vec.close()


# -- constructor keyword arguments -----------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "cls", "pattern"),
    [
        (
            {"scene": "mars"},
            InvalidArgumentError,
            r"scene must be one of \('atc', 'thor'.*got 'mars'",
        ),
        ({"scene": 3}, InvalidArgumentError, "scene must be one of .* got 3"),
        ({"t_len": 2}, InvalidArgumentError, "t_len must be an integer >= 3, got 2"),
        ({"t_len": 1}, InvalidArgumentError, "t_len must be an integer >= 3, got 1"),
        ({"t_len": -5}, InvalidArgumentError, "t_len must be an integer >= 3, got -5"),
        ({"t_len": 10.0}, InvalidArgumentError, r"t_len must be an integer >= 3, got 10.0"),
        (
            {"measurement_cost": -0.1},
            InvalidArgumentError,
            r"measurement_cost must be a finite number in \[0, 1000000000000\]",
        ),
        (
            {"measurement_cost": float("nan")},
            InvalidArgumentError,
            "measurement_cost must be a finite number",
        ),
        (
            {"measurement_cost": "1"},
            InvalidArgumentError,
            r"measurement_cost must be a finite number in \[0, 1000000000000\], got '1'",
        ),
        ({"reward_mode": "kl"}, InvalidArgumentError, r"reward_mode must be one of \('homotopic'"),
        ({"action_mode": "box"}, InvalidArgumentError, r"action_mode must be one of \('discrete'"),
        ({"split": "val"}, InvalidArgumentError, r"split must be one of \('train', 'test'\)"),
        ({"gain_map": "yes"}, InvalidArgumentError, "gain_map must be a bool, got 'yes'"),
        ({"include_empty": 1}, InvalidArgumentError, "include_empty must be a bool, got 1"),
        (
            {"seed_dataset": -1},
            InvalidArgumentError,
            r"seed_dataset must be an integer in \[0, 18446744073709551615\], got -1",
        ),
        (
            {"data_dir": "/nonexistent/folder"},
            hig_env.errors.DataNotFoundError,
            "/nonexistent/folder: no such file or folder",
        ),
    ],
)
def test_bad_env_kwargs(kw, cls, pattern):
    with pytest.raises(cls, match=pattern):
        quiet_make(**kw)


def test_bad_render_mode():
    from hig_env.envs.tracking import HomotopicTrackingEnv

    with pytest.raises(InvalidArgumentError, match=r"render_mode must be one of \['human', 'rgb_"):
        HomotopicTrackingEnv(scene="sim3", t_len=T, render_mode="ansi")


@pytest.mark.parametrize(
    ("kw", "pattern"),
    [
        ({"num_envs": 0}, "num_envs must be an int >= 1, got 0"),
        ({"num_envs": 2.0}, "num_envs must be an int >= 1, got 2.0"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps must be an int >= 1 or None"),
        ({"num_envs": 2, "max_episode_steps": True}, "max_episode_steps must be an int >= 1"),
        ({"num_envs": 2, "t_len": 2}, "t_len must be an integer >= 3, got 2"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, "the vector env does not render"),
    ],
)
def test_bad_vector_kwargs(kw, pattern):
    from hig_env.envs.vector import HomotopicTrackingVectorEnv

    with pytest.raises(InvalidArgumentError, match=pattern):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            HomotopicTrackingVectorEnv(scene="sim3", **{"t_len": T, **kw})


def test_batch_core_rejects_fortran_ordered_buffers(disc):
    n, d = 2, disc.model.obs_len
    core = _core.BatchCore(disc.model, n)
    seeds = np.zeros(n, np.uint64)
    with pytest.raises(InvalidArgumentError, match="obs must be a C-contiguous array"):
        core.reset(seeds, np.zeros((d, n), np.float32).T)
    core.reset(seeds, np.zeros((n, d), np.float32))
    flags = [np.zeros(n, bool) for _ in range(3)]
    with pytest.raises(InvalidArgumentError, match="actions must be a C-contiguous array"):
        core.step(
            np.zeros((3, n), np.float32).T, seeds, np.zeros((n, d), np.float32), np.zeros(n), *flags
        )


def test_batch_core_rejects_zero_envs_and_bad_autoreset(disc):
    with pytest.raises(InvalidArgumentError, match="num_envs"):
        _core.BatchCore(disc.model, 0)
    with pytest.raises(InvalidArgumentError, match='autoreset must be "next_step" or "same_step"'):
        _core.BatchCore(disc.model, 2, "never")


def test_unknown_scene_in_the_core():
    with pytest.raises(UnknownSceneError, match='unknown scene "mars"; built-in scenes are atc'):
        _core.Scene.builtin("mars")
    with pytest.raises(UnknownSceneError, match='unknown scene "mars"'):
        hig_env.datasets.load("mars")


# -- datasets given to the env core ----------------------------------------------------------


@pytest.fixture(scope="module")
def sim3_train():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return hig_env.datasets.load("sim3", "train", t_len=T)


def build(ds, trajs, idx, classes, split=None, **kw):
    st, si = (trajs, idx) if split is None else split
    return _core.EnvModel.build(
        ds.scene,
        classes,
        np.ascontiguousarray(trajs, np.float64),
        np.ascontiguousarray(idx, np.int64),
        np.ascontiguousarray(st, np.float64),
        np.ascontiguousarray(si, np.int64),
        None,
        **kw,
    )


def test_empty_dataset_is_a_clear_error(sim3_train):
    ds = sim3_train
    classes = [list(c) for c in ds.classes]
    with pytest.raises(
        InvalidArgumentError, match="cannot fit a model: the dataset has no trajectory"
    ):
        build(ds, ds.trajectories[:0], ds.class_index[:0], classes)
    with pytest.raises(
        InvalidArgumentError, match="dataset does not match the model: the split has no trajectory"
    ):
        build(
            ds,
            ds.trajectories,
            ds.class_index,
            classes,
            split=(ds.trajectories[:0], ds.class_index[:0]),
        )


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (lambda x, i: (x[:, :1], i), "t_len = 1, need 2 ..= 1000 samples per trajectory"),
        (lambda x, i: (x[..., :1], i), r"train trajectories must have shape \(N, T, 2\)"),
        (lambda x, i: (x, i[:-1]), "train: .* class indices for .* trajectories"),
        (lambda x, i: (x, i + 100), "train: class index 10[0-3] of trajectory 0 is out of range"),
        (
            lambda x, i: (np.where(np.arange(x.size).reshape(x.shape) == 5, np.nan, x), i),
            r"trajectory 0 has a non-finite coordinate at sample 2: \[.*NaN\]",
        ),
    ],
)
def test_malformed_datasets_are_clear_errors(sim3_train, mutate, pattern):
    ds = sim3_train
    x, i = mutate(ds.trajectories.copy(), ds.class_index.copy())
    with pytest.raises(InvalidArgumentError, match=pattern):
        build(ds, x, i, [list(c) for c in ds.classes])


def test_single_class_dataset_is_a_working_degenerate_env(sim3_train):
    # Decision: one class is allowed. The homotopic belief is then 1 for that class at every
    # step, so the homotopic reward is 0 (minus the measurement cost); the metric reward and
    # the observations work as usual.
    ds = sim3_train
    keep = ds.class_index == 0
    x, i = ds.trajectories[keep], np.zeros(keep.sum(), np.int64)
    for mode in ("homotopic", "metric"):
        m = build(ds, x, i, [list(ds.classes[0])], reward_mode=mode, measurement_cost=0.25)
        core = _core.TrackingCore(m)
        buf = np.empty(m.obs_len, np.float32)
        core.reset(0, None, buf)
        rewards = []
        for _ in range(T - 1):
            rewards.append(core.step_discrete(9, buf)[0])
            assert np.isfinite(buf).all()
            assert core.homotopic_belief().tolist() == [1.0]
        if mode == "homotopic":
            assert rewards == [-0.25] * (T - 1)
        else:
            assert all(np.isfinite(rewards)) and max(rewards) > -0.25
    with pytest.raises(InvalidArgumentError, match="cannot parse signature word"):
        build(ds, x, i, [[0]])


# -- dataset keyword arguments ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "pattern"),
    [
        ({"split": "val"}, r"split must be one of \('train', 'test'\), got 'val'"),
        ({"t_len": 1}, "t_len must be an integer >= 3, got 1"),
        ({"t_len": "10"}, "t_len must be an integer >= 3, got '10'"),
        ({"test_fraction": 1.0}, r"test_fraction must be a finite number in \[0, 1\), got 1.0"),
        ({"test_fraction": float("nan")}, "test_fraction must be a finite number"),
        ({"resampling": "cubic"}, r"resampling must be one of \('index', 'time'\), got 'cubic'"),
        ({"seed": -1}, r"seed must be an integer in \[0, 18446744073709551615\], got -1"),
        ({"seed": 2**64}, r"seed must be an integer in \[0, 18446744073709551615\], got"),
        ({"max_test_per_class": 0}, r"max_test_per_class must be an integer >= 1, None"),
        ({"max_train_per_class": "all"}, r"max_train_per_class must be .* or \"scene\""),
        ({"min_class_count": None}, r"min_class_count must be an integer >= 1 or \"scene\""),
        ({"cache": 3}, "cache must be True, False or a folder path, got 3"),
        ({"strict": "yes"}, "strict must be a bool, got 'yes'"),
        ({"warn": 0}, "warn must be a bool, got 0"),
        ({"include_empty": "no"}, "include_empty must be a bool, got 'no'"),
        ({"data_dir": 5}, "data_dir must be a path, got 5"),
    ],
)
def test_bad_dataset_kwargs(kw, pattern):
    with pytest.raises(InvalidArgumentError, match=pattern):
        hig_env.datasets.load("sim3", **kw)


# -- planner arguments -----------------------------------------------------------------------

CELLS = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
CUBE = np.array([[0.1, 0.5, 1.0], [0.2, 0.9, 0.3]])


def plan(**kw: Any) -> Any:
    args: dict[str, Any] = {
        "values": CUBE,
        "cells": CELLS,
        "t_first": 1,
        "robot": (0.0, 0.0),
        "t_now": 0,
        "iterations": 50,
    }
    args.update(kw)
    return _core.plan_heatcube(**args)


@pytest.mark.parametrize(
    ("kw", "pattern"),
    [
        (
            {"values": np.array([[0.1, np.nan, 1.0], [0.2, 0.9, 0.3]])},
            r"heatcube value at time 1 \(row 0\), cell 1 is NaN; values must be finite and >= 0",
        ),
        (
            {"values": np.array([[0.1, 0.5, 1.0], [0.2, -0.9, 0.3]])},
            r"heatcube value at time 2 \(row 1\), cell 1 is -0.9",
        ),
        (
            {"values": np.ones((2, 4))},
            r"values must have shape \(n_times, n_cells\) with n_cells = 3",
        ),
        ({"cells": np.array([[0.0, 0.0], [np.inf, 0.0], [0.0, 4.0]])}, r"cells\[1\] is not finite"),
        ({"cells": np.zeros((3, 3))}, r"cells must have shape \(N, 2\), got \[3, 3\]"),
        ({"threshold": 1.5}, r"threshold must be a finite number in \[0, 1\], got 1.5"),
        ({"threshold": float("nan")}, r"threshold must be a finite number in \[0, 1\], got NaN"),
        (
            {"planner": "astar"},
            'unknown planner "astar"; known planners are "mcts", "mcts-paper" and "exact"',
        ),
        ({"variant": "fast"}, 'invalid planner setting variant = fast: must be "tuned" or "paper"'),
        ({"iterations": 0}, "invalid planner setting iterations = 0"),
        ({"kappa": -1.0}, "invalid planner setting kappa = -1"),
        ({"kappa": float("inf")}, "invalid planner setting kappa = inf"),
        ({"rollout_epsilon": 1.5}, "invalid planner setting"),
        ({"speed": -1.0}, "speed"),
        ({"speed": 0.0}, "speed"),
        ({"robot": (np.nan, 0.0)}, r"robot position \[NaN, 0.0\] is not finite"),
    ],
)
def test_bad_planner_arguments(kw, pattern):
    with pytest.raises(InvalidArgumentError, match=pattern):
        plan(**kw)


def test_planner_with_good_arguments_still_plans():
    out = plan(speed=5.0)
    assert out is not None and out["first"][2] >= 1
    with pytest.raises(
        InvalidArgumentError, match=r"threshold must be a finite number in \[0, 1\]"
    ):
        _core.heatcube_nodes(CUBE, CELLS, 1, threshold=-0.1)


def test_bad_env_plan_arguments(disc):
    with pytest.raises(InvalidArgumentError, match="gain"):
        disc.core.plan(gain="kl")
    with pytest.raises(InvalidArgumentError, match="planner"):
        disc.core.plan(planner="astar")
    with pytest.raises(InvalidArgumentError, match="threshold"):
        disc.core.plan(threshold=2.0)


# -- Belief.update ---------------------------------------------------------------------------


@pytest.fixture()
def belief(disc):
    rng = np.random.default_rng(0)
    xs = np.linspace(-9, 9, 5)
    scene = _core.Scene.builtin("sim3")
    trajs = np.array(
        [
            np.stack([xs, y + 0.1 * rng.standard_normal(5)], 1)
            for y in (-6.0, -6.0, -6.0, -1.0, -1.0, -1.0)
        ]
    )
    m = _core.HomotopicModel.fit(trajs, [scene.signature(t) for t in trajs], "sim3")
    return _core.Belief(m)


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (((0.0, 0.0), 5), r"t = 5 is out of range 0..5"),
        (((0.0, 0.0), -1), r"t = -1 is out of range 0..5"),
        (((np.nan, 0.0), 1), r"x is not finite: \[NaN, 0.0\]"),
        (((0.0, np.inf), 1), r"x is not finite: \[0.0, inf\]"),
        (((0.0, 0.0), 1, (1.0, -np.inf)), r"z is not finite: \[1.0, -inf\]"),
        (((0.0, 0.0, 0.0), 1), r"x must be a point \(x, y\), got 3 numbers"),
        (((0.0, 0.0), 1, (1.0,)), r"z must be a point \(x, y\), got 1 number"),
    ],
)
def test_bad_belief_update(belief, args, pattern):
    with pytest.raises(InvalidArgumentError, match=pattern):
        belief.update(*args)
    assert belief.n_measurements == 0


def test_belief_update_out_of_order(belief):
    belief.update((0.0, 0.0), 3)
    with pytest.raises(
        InvalidArgumentError,
        match=re.escape(
            "measurement at time 1 arrives after one at time 3; measurements must "
            "come in non-decreasing time"
        ),
    ):
        belief.update((0.0, 0.0), 1)
    with pytest.raises(InvalidArgumentError, match=r"measurement 7 does not exist \(1 so far\)"):
        belief.gammas(7)
    with pytest.raises(InvalidArgumentError, match=r"t = 9 is out of range 0..5"):
        belief.marginal(9)
    with pytest.raises(InvalidArgumentError, match="kind"):
        belief.heatcube(kind="entropy")


def test_bad_word_arguments():
    with pytest.raises(InvalidArgumentError, match="letter 0 is not allowed"):
        hig_env.format_word([1, 0])
    with pytest.raises(InvalidArgumentError, match=r"expected parentheses, e.g. \(\+1,-2\)"):
        hig_env.parse_word("+1,-2")
    with pytest.raises(InvalidArgumentError, match="cannot parse signature word"):
        hig_env.parse_word("(+1,x)")


def test_bad_scene_queries():
    s = _core.Scene.builtin("sim3")
    for f in (s.is_free, s.obstacle_at, s.distance_to_boundary, s.distance_to_obstacles):
        with pytest.raises(InvalidArgumentError, match=r"point \(NaN, 0\) is not finite"):
            f(float("nan"), 0.0)
        with pytest.raises(InvalidArgumentError, match=r"point \(0, inf\) is not finite"):
            f(0.0, float("inf"))
    assert s.is_free(0.0, -9.0)


def test_bad_crossing_probability_arguments():
    with pytest.raises(InvalidArgumentError, match=r"mean must have shape \(4,\) and cov \(4, 4\)"):
        hig_env.crossing_probabilities(np.zeros(3), np.eye(4), 0.0, 0.0)
    nan = np.eye(4)
    nan[1, 1] = np.nan
    with pytest.raises(InvalidArgumentError, match=r"cov\[1\]\[1\] = NaN: not finite"):
        hig_env.crossing_probabilities(np.zeros(4), nan, 0.0, 0.0)
    with pytest.raises(InvalidArgumentError, match=r"mean\[2\] = inf: not finite"):
        hig_env.crossing_probabilities(np.array([0, 0, np.inf, 0]), np.eye(4), 0.0, 0.0)
    with pytest.raises(InvalidArgumentError, match=r"x = NaN: not finite"):
        hig_env.crossing_probabilities(np.zeros(4), np.eye(4), float("nan"), 0.0)
    with pytest.raises(InvalidArgumentError, match=r"top = -1: must be at least y0 = 0"):
        hig_env.crossing_probabilities(np.zeros(4), np.eye(4), 0.0, 0.0, -1.0)


@pytest.mark.parametrize(
    ("cov", "message"),
    [
        (np.zeros((4, 4)), r"cov\[0\]\[0\] = 0: a variance must be > 0"),
        (np.diag([1.0, 1.0, -2.0, 1.0]), r"cov\[2\]\[2\] = -2: a variance must be > 0"),
        (
            np.eye(4) + np.diag([0.3, 0.0], 2),
            r"cov\[0\]\[2\] = 0.3: cov is not symmetric: cov\[2\]\[0\] = 0",
        ),
        (
            np.eye(4) + np.diag([2.0, 0.0], 2) + np.diag([2.0, 0.0], -2),
            r"smallest eigenvalue of cov = -1(\.0*\d*)?: cov is not positive semi-definite",
        ),
    ],
)
def test_crossing_probabilities_refuse_bad_covariances(cov, message):
    with pytest.raises(InvalidArgumentError, match=message):
        hig_env.crossing_probabilities(np.zeros(4), cov, 0.0, 0.0)
    # A valid covariance of the same shape works.
    right, left = hig_env.crossing_probabilities(np.zeros(4), np.eye(4), 0.0, 0.0)
    assert 0.0 <= right <= 1.0 and 0.0 <= left <= 1.0


# -- experiment runner -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_model(sim3_train):
    ds = sim3_train
    return _core.HomotopicModel.fit(
        np.ascontiguousarray(ds.trajectories), [list(ds.classes[k]) for k in ds.class_index], "sim3"
    )


@pytest.mark.parametrize(
    ("kw", "pattern"),
    [
        (
            {"gain": "kl"},
            r'unknown gain kind "kl"; expected one of "homotopic", "metric", "hybrid\[:<weight>\]"',
        ),
        ({"planner": "astar"}, "astar"),
        ({"detection": "cone"}, 'detection must be "gaussian" or "hard_disc", got "cone"'),
        ({"sensor_range": -1.0}, "sensor.range = -1: must be finite and > 0"),
        ({"speed": -1.0}, "invalid planner setting speed = -1: must be finite and > 0"),
        ({"threshold": 2.0}, "threshold"),
        (
            {"indices": [0, 10**6]},
            "invalid experiment setting indices = 1000000: only 3 trajectories",
        ),
    ],
)
def test_bad_experiment_arguments(sim3_train, small_model, kw, pattern):
    trajs = np.ascontiguousarray(sim3_train.trajectories[:3])
    with pytest.raises(InvalidArgumentError, match=pattern):
        _core.run_episodes(small_model, trajs, iterations=20, **kw)


def test_bad_experiment_trajectories(sim3_train, small_model):
    trajs = np.ascontiguousarray(sim3_train.trajectories[:2])
    with pytest.raises(InvalidArgumentError, match=r"trajectories must have shape \(N, T, 2\)"):
        _core.run_episodes(small_model, np.ascontiguousarray(trajs[..., :1]), iterations=20)
    bad = trajs.copy()
    bad[1, 3, 0] = np.nan
    with pytest.raises(InvalidArgumentError, match="test trajectory 1: "):
        _core.run_episodes(small_model, bad, iterations=20)
    with pytest.raises(InvalidArgumentError, match="test trajectory 0: "):
        _core.run_episodes(small_model, np.ascontiguousarray(trajs[:, :5]), iterations=20)
