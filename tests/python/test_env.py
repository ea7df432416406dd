"""The Gymnasium env, its vector forms and SB3 adapter: conventions, determinism, oracles."""

from __future__ import annotations

import doctest
import functools
import hashlib
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import shared_data_dir, skip_without_data
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hig_env
from hig_env.envs import _build
from hig_env.errors import (
    CacheWarning,
    DataNotFoundError,
    InvalidActionError,
    InvalidArgumentError,
    SyntheticDataWarning,
)

T = 20  # short episodes keep the suite fast


def data_kwargs(env_id: str) -> dict[str, Any]:
    """Real data for ATC and THOR when the shared folder exists; the sims use synthetic data."""
    shared = shared_data_dir()
    if ("ATC" in env_id or "THOR" in env_id) and shared.is_dir():
        return {"data_dir": str(shared)}
    return {}


def only_synthetic_warnings(records: list[warnings.WarningMessage]) -> None:
    others = [r for r in records if not issubclass(r.category, SyntheticDataWarning)]
    assert not others, [f"{r.category.__name__}: {r.message}" for r in others]


def make(env_id: str, **kw: Any) -> gym.Env:
    kw = {**data_kwargs(env_id), "t_len": T, **kw}
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            env = gym.make(env_id, **kw)
        except DataNotFoundError as e:
            skip_without_data(f"{env_id}: no data available ({e})")
    only_synthetic_warnings(rec)
    if env.unwrapped.data_source == "synthetic":
        assert any(issubclass(r.category, SyntheticDataWarning) for r in rec)
    return env


def test_ids_are_registered():
    assert len(hig_env.ENV_IDS) == 7
    for env_id in hig_env.ENV_IDS:
        spec = gym.spec(env_id)
        assert spec.entry_point == "hig_env.envs.wrappers:make_tracking_env"
        assert spec.vector_entry_point == "hig_env.envs.vector:HomotopicTrackingVectorEnv"
        # The step limit is EpisodeEnd's, which follows t_len (no TimeLimit is registered).
        assert spec.max_episode_steps is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        assert gym.make("HomotopicTracking-Sim3-v0", t_len=150).spec.max_episode_steps == 150


@pytest.mark.parametrize("include_empty", [False, True])
@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
@pytest.mark.parametrize("env_id", hig_env.ENV_IDS)
def test_checkers_pass(env_id, action_mode, include_empty):
    env = make(env_id, action_mode=action_mode, include_empty=include_empty)
    # The checkers sample the spaces: seeded, so a run is the same every time.
    env.unwrapped.action_space.seed(0)
    env.unwrapped.observation_space.seed(0)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)
    only_synthetic_warnings(rec)
    expected = gym.spaces.Discrete(18) if action_mode == "discrete" else None
    if expected is not None:
        assert env.action_space == expected
    else:
        assert env.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)


def rollout(env: gym.Env, seed: int, episodes: int = 2) -> list[Any]:
    """Seeded reset, then bare resets; every output of every step."""
    env.action_space.seed(seed)
    out: list[Any] = []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed) if ep == 0 else env.reset()
        out.append((obs, info))
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert isinstance(r, float) and type(term) is bool and type(trunc) is bool
            out.append((obs, r, term, trunc, info))
            done = term or trunc
    return out


def assert_same(a: Any, b: Any, path: str = "") -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b), path
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def digest(out: list[Any]) -> str:
    h = hashlib.sha256()
    for item in out:
        for part in item:
            if (
                isinstance(part, dict)
                and part
                and isinstance(next(iter(part.values())), np.ndarray)
            ):
                for k in sorted(part):
                    h.update(k.encode() + part[k].tobytes())
            else:
                h.update(json.dumps(part, sort_keys=True, default=str).encode())
    return h.hexdigest()


@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
def test_same_seed_same_episodes_single_env(action_mode):
    a = make("HomotopicTracking-ATC-v0", action_mode=action_mode)
    b = make("HomotopicTracking-ATC-v0", action_mode=action_mode)
    ra = rollout(a, 5)
    rollout(b, 6)
    rb = rollout(b, 5)
    assert_same(ra, rb)
    # The second episode is a bare reset after the seeded one: it repeats too, and differs
    # from the first.
    n1 = next(i for i, x in enumerate(ra) if len(x) == 5 and (x[2] or x[3]))
    assert ra[n1 + 1][1]["t"] == 0
    assert not np.array_equal(ra[1][0]["robot"], ra[n1 + 2][0]["robot"]) or (
        ra[0][1]["trajectory"] != ra[n1 + 1][1]["trajectory"]
    )
    last = ra[n1][4]
    for key in ("ade", "weight_kld", "success", "n_detections"):
        assert key in last
    assert last["t"] == T - 1


def test_same_seed_same_episodes_across_processes():
    kw = {**data_kwargs("HomotopicTracking-ATC-v0"), "t_len": T}
    here = digest(rollout(make("HomotopicTracking-ATC-v0"), 11))
    code = (
        "import sys, json, warnings, gymnasium as gym\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from test_env import rollout, digest\n"
        "warnings.simplefilter('ignore')\n"
        "env = gym.make('hig_env:HomotopicTracking-ATC-v0', **json.loads(sys.argv[2]))\n"
        "print(digest(rollout(env, 11)))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent), json.dumps(kw)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parent)},
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == here


@pytest.mark.parametrize("action_mode", ["discrete", "continuous"])
def test_vector_env_matches_single_envs(action_mode):
    n, seed = 3, 7
    kw = {**data_kwargs("HomotopicTracking-ATC-v0"), "t_len": T, "action_mode": action_mode}
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            vec = gym.make_vec(
                "HomotopicTracking-ATC-v0",
                num_envs=n,
                vectorization_mode="vector_entry_point",
                **kw,
            )
        except DataNotFoundError as e:
            skip_without_data(f"no data available ({e})")
    only_synthetic_warnings(rec)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    singles = [make("HomotopicTracking-ATC-v0", action_mode=action_mode) for _ in range(n)]
    obs, infos = vec.reset(seed=seed)
    for i, s in enumerate(singles):
        s.reset(seed=seed + i)
    rng = np.random.default_rng(0)
    done = np.zeros(n, dtype=bool)
    for step in range(2 * T + 3):
        if action_mode == "discrete":
            acts = rng.integers(0, 18, size=n)
        else:
            acts = rng.uniform(-1, 1, size=(n, 3)).astype(np.float32)
        obs, rew, term, trunc, infos = vec.step(acts)
        for i, s in enumerate(singles):
            if done[i]:
                o, info = s.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = s.step(acts[i])
            for k in o:
                assert np.array_equal(obs[k][i], o[k]), (step, i, k)
            assert rew[i] == r and term[i] == te and trunc[i] == tr, (step, i)
            assert infos["t"][i] == info["t"]
            assert infos["true_signature"][i] == info["true_signature"]
            assert infos["map_signature"][i] == info["map_signature"]
            if te:
                assert infos["_ade"][i] and infos["ade"][i] == info["ade"]
            done[i] = te or tr
    # The model is shared: each extra env holds only its belief and buffers.
    assert vec.core.heap_bytes_per_env < 1 << 20
    # reset_mask resets only the masked sub-envs.
    before = {k: v.copy() for k, v in obs.items()}
    obs2, _ = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert np.array_equal(obs2["robot"][0], before["robot"][0])
    assert obs2["robot"][1][2] == 0.0
    vec.close()


def test_sb3_vector_adapters_agree_and_work_in_subprocesses():
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from hig_env.sb3 import HigVecEnv

    kw = {**data_kwargs("HomotopicTracking-ATC-v0"), "t_len": T}
    make("HomotopicTracking-ATC-v0")  # skips when no data is available
    fn = functools.partial(gym.make, "hig_env:HomotopicTracking-ATC-v0", max_episode_steps=12, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        dummy = DummyVecEnv([fn, fn])
        batch = HigVecEnv(2, env_id="HomotopicTracking-ATC-v0", max_episode_steps=12, **kw)
    sub = SubprocVecEnv([fn, fn], start_method="forkserver")
    try:
        envs = [dummy, batch, sub]
        for v in envs:
            v.seed(3)
        first = [v.reset() for v in envs]
        for o in first[1:]:
            assert_same(first[0], o)
        rng = np.random.default_rng(1)
        for step in range(26):
            acts = rng.integers(0, 18, size=2)
            outs = [v.step(acts) for v in envs]
            ref_obs, ref_r, ref_d, ref_i = outs[0]
            for obs, r, d, infos in outs[1:]:
                assert_same(ref_obs, obs)
                # DummyVecEnv keeps float32 rewards, SubprocVecEnv stacks the Python floats.
                assert np.array_equal(ref_r, r.astype(np.float32)), step
                assert np.array_equal(ref_d, d), step
                for i in range(2):
                    assert infos[i]["t"] == ref_i[i]["t"]
                    if d[i]:
                        assert_same(
                            ref_i[i]["terminal_observation"], infos[i]["terminal_observation"]
                        )
                        assert infos[i]["TimeLimit.truncated"] == ref_i[i]["TimeLimit.truncated"]
            if ref_d.any():
                assert any(ref_i[i]["TimeLimit.truncated"] for i in range(2) if ref_d[i])
        masks = batch.env_method("action_masks")
        assert len(masks) == 2 and masks[0].shape == (18,)
    finally:
        for v in (dummy, batch, sub):
            v.close()


@pytest.mark.parametrize(
    "action",
    [-1, 18, 3.5, np.float32(2.0), True, "a", np.array([1]), None, float("nan")],
)
def test_invalid_discrete_actions(action):
    env = make("HomotopicTracking-ATC-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(InvalidActionError, match="invalid action"):
        env.step(action)


@pytest.mark.parametrize(
    "action",
    [
        np.array([np.nan, 0, 0], np.float32),
        np.array([np.inf, 0, 0], np.float32),
        np.array([1.5, 0, 0], np.float32),
        np.zeros(2, np.float32),
        np.zeros(3, np.int64),
        "abc",
        3,
    ],
)
def test_invalid_continuous_actions(action):
    env = make("HomotopicTracking-ATC-v0", action_mode="continuous").unwrapped
    env.reset(seed=0)
    with pytest.raises(InvalidActionError, match="invalid action"):
        env.step(action)
    # float64 in range is accepted, and list input too.
    env.step(np.array([0.5, -0.5, 1.0]))
    env.step([0.0, 0.0, -1.0])


def test_bad_arguments_and_options():
    with pytest.raises(InvalidArgumentError, match="reward_mode"):
        make("HomotopicTracking-ATC-v0", reward_mode="kl")
    with pytest.raises(InvalidArgumentError, match="measurement_cost"):
        make("HomotopicTracking-ATC-v0", measurement_cost=-1.0)
    with pytest.raises(InvalidArgumentError, match="split"):
        make("HomotopicTracking-ATC-v0", split="val")
    env = make("HomotopicTracking-ATC-v0").unwrapped
    with pytest.raises(InvalidArgumentError, match="trajectory"):
        env.reset(options={"trajectory": 10**6})
    with pytest.raises(InvalidArgumentError, match="unknown reset options"):
        env.reset(options={"foo": 1})
    _, info = env.reset(seed=1, options={"trajectory": 3})
    assert info["trajectory"] == 3
    assert np.array_equal(env.core.trajectory(), env.model.trajectories()[3])


def test_observation_matches_a_numpy_oracle():
    env = make("HomotopicTracking-ATC-v0").unwrapped
    core, scene = env.core, env.model.scene
    x0, x1, y0, y1 = env.model.workspace
    cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    mask = np.asarray(scene.grid_mask).ravel()
    obs, info = env.reset(seed=2)
    rng = np.random.default_rng(3)
    for _ in range(T - 1):
        assert env.observation_space.contains(obs)
        rx, ry = core.robot
        t = info["t"]
        np.testing.assert_allclose(
            obs["robot"], np.clip([(rx - cx) / hx, (ry - cy) / hy, t / (T - 1)], -1, 1), atol=1e-6
        )
        np.testing.assert_allclose(obs["class_belief"], core.class_belief(), atol=1e-6)
        np.testing.assert_allclose(obs["homotopic_belief"], core.homotopic_belief(), atol=1e-6)
        w = core.weights()
        np.testing.assert_allclose(obs["weights"], w, atol=1e-6)
        assert abs(w.sum() - 1) < 1e-9
        g = core.gain_map().ravel()
        want = g / g.max() if g.max() > 0 else np.zeros_like(g)
        np.testing.assert_allclose(obs["gain_map"], want, atol=1e-6)
        assert np.all(obs["gain_map"][~mask] == 0)
        meas = core.measurements()
        assert obs["n_measurements"][0] == pytest.approx(len(meas) / T)
        assert obs["detected"][0] == float(meas[-1][2] is not None)
        c = int(np.argmax(w))
        mu = core.component_means(c)
        t1 = min(t + 1, T - 1)
        pm = [
            (mu[t, 0] - cx) / hx,
            (mu[t, 1] - cy) / hy,
            (mu[t1, 0] - cx) / hx,
            (mu[t1, 1] - cy) / hy,
        ]
        np.testing.assert_allclose(obs["pred_mean"], np.clip(pm, -1, 1), atol=1e-5)
        assert info["map_signature"] == env.model.class_names[int(np.argmax(core.class_belief()))]
        obs, _, term, _, info = env.step(int(rng.integers(18)))
        if term:
            break


def test_homotopic_reward_is_the_kl_of_the_homotopic_belief():
    env = make("HomotopicTracking-ATC-v0", t_len=100).unwrapped
    total = 0.0
    for seed in range(2):
        env.reset(seed=seed)
        traj = env.core.trajectory()
        term = False
        while not term:
            # Follow the pedestrian (nearest heading to its next position) and always sense,
            # so that detections reveal the rays it crosses.
            d = traj[env.core.t + 1] - np.array(env.core.robot)
            heading = int(np.round(np.arctan2(d[1], d[0]) / (np.pi / 4))) % 8 + 1
            a = 9 + (heading if np.hypot(*d) > 0.5 else 0)
            q = env.core.homotopic_belief()
            _, r, term, _, _ = env.step(a)
            p = env.core.homotopic_belief()
            nz = p > 0
            kl = max(0.0, float(np.sum(p[nz] * np.log(p[nz] / np.maximum(q[nz], 1e-12)))))
            assert r == pytest.approx(kl, abs=1e-12)
            total += r
    assert total > 0


@pytest.mark.parametrize("reward_mode", ["homotopic", "metric", "hybrid", "gated"])
def test_measurement_cost_and_silent_steps(reward_mode):
    a = make("HomotopicTracking-ATC-v0", reward_mode=reward_mode).unwrapped
    b = make("HomotopicTracking-ATC-v0", reward_mode=reward_mode, measurement_cost=0.3).unwrapped
    a.reset(seed=4)
    b.reset(seed=4)
    for k in range(T - 1):
        act = 9 + k % 9 if k % 2 else k % 9
        _, ra, *_ = a.step(act)
        _, rb, *_ = b.step(act)
        if act >= 9:
            assert ra - rb == pytest.approx(0.3, abs=1e-12)
        else:
            assert ra == 0.0 and rb == 0.0


def test_weighted_reward_modes_combine_the_homotopic_and_metric_rewards():
    lam = 0.4
    envs = {
        m: make("HomotopicTracking-ATC-v0", reward_mode=m).unwrapped
        for m in ("homotopic", "metric", f"hybrid:{lam}", f"gated:{lam}")
    }
    assert envs[f"hybrid:{lam}"].model.reward_mode == f"hybrid:{lam}"
    seen_h = seen_m = False
    for seed in range(8):
        for e in envs.values():
            e.reset(seed=seed)
        rewards = {m: [] for m in envs}
        for k in range(T - 1):
            act = 9 + k % 9
            for m, e in envs.items():
                rewards[m].append(e.step(act)[1])
        h, mg = np.array(rewards["homotopic"]), np.array(rewards["metric"])
        seen_h, seen_m = seen_h or h.max() > 0, seen_m or mg.max() > 0
        y = np.array(rewards[f"hybrid:{lam}"])
        np.testing.assert_allclose(y, h + lam * mg, rtol=1e-12, atol=1e-12)
        # gated: the same while the class is open; the homotopic reward alone once settled.
        g = np.array(rewards[f"gated:{lam}"])
        assert np.all((np.abs(g - (h + lam * mg)) <= 1e-12) | (np.abs(g - h) <= 1e-12))
    assert seen_m  # (the homotopic part is checked by the core tests, where it is > 0)


def test_measurements_depend_only_on_seed_and_time():
    a = make("HomotopicTracking-ATC-v0").unwrapped
    b = make("HomotopicTracking-ATC-v0").unwrapped
    a.reset(seed=9)
    b.reset(seed=9)
    for t in range(1, 8):
        a.step(9)  # stay and sense every step
        b.step(9 if t == 7 else 0)  # stay, sense only at t = 7
    ma, mb = a.core.measurements(), b.core.measurements()
    assert len(mb) == 2
    assert ma[7] == mb[1]


def test_action_masks_block_exactly_the_moves_that_leave_the_workspace():
    env = make("HomotopicTracking-ATC-v0", t_len=100).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    blocked = 0
    heading = 1
    for _ in range(99):
        m = env.action_masks()
        assert m.shape == (18,) and m.dtype == np.bool_ and m[0] and m[9]
        assert np.array_equal(m[:9], m[9:])
        if rng.random() < 0.2:
            heading = int(rng.integers(1, 9))
        p0 = np.array(env.core.robot)
        _, _, term, _, _ = env.step(heading)
        p1 = np.array(env.core.robot)
        d = np.linalg.norm(p1 - p0)
        x0, x1, y0, y1 = env.model.workspace
        assert x0 <= p1[0] <= x1 and y0 <= p1[1] <= y1
        if m[heading]:
            assert d == pytest.approx(1.0, abs=1e-9)
        else:
            blocked += 1
            assert d < 1.0
        if term:
            break
    assert blocked > 0


@pytest.mark.parametrize("env_id", hig_env.ENV_IDS)
def test_rendered_frame(env_id, tmp_path):
    import matplotlib.image as mpimg

    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(10)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and min(frame.shape[:2]) >= 200
    assert frame.std() > 0
    mpimg.imsave(tmp_path / "frame.png", frame)
    assert (tmp_path / "frame.png").stat().st_size > 1000
    env.close()
    env.close()
    human = make(env_id, render_mode="human")
    human.reset(seed=0)
    assert human.render() is None
    human.close()


def test_model_is_cached_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("HIG_ENV_CACHE_DIR", str(tmp_path))
    _build._MEMO.clear()
    env = make("HomotopicTracking-ATC-v0", t_len=12)
    assert not env.unwrapped.model.model_cached
    files = list((tmp_path / "models").glob("atc-*.bin"))
    assert len(files) == 1
    _build._MEMO.clear()
    assert make("HomotopicTracking-ATC-v0", t_len=12).unwrapped.model.model_cached
    files[0].write_bytes(b"not a model")
    _build._MEMO.clear()
    with warnings.catch_warnings():
        # Without real data the env also warns that it is synthetic; pytest.warns re-emits
        # that warning on exit, which this filter (outside it) lets pass.
        warnings.simplefilter("ignore", SyntheticDataWarning)
        with pytest.warns(CacheWarning, match=str(files[0])):
            env = gym.make("HomotopicTracking-ATC-v0", t_len=12, **data_kwargs("ATC"))
    assert not env.unwrapped.model.model_cached
    _build._MEMO.clear()
    assert make("HomotopicTracking-ATC-v0", t_len=12).unwrapped.model.model_cached
    _build._MEMO.clear()


def test_docstring_example(monkeypatch):
    shared = shared_data_dir()
    if not shared.is_dir():
        skip_without_data(f"real data folder {shared} is absent (set HIG_ENV_SHARED_DATA)")
    monkeypatch.setenv("HIG_ENV_DATA", str(shared))
    from hig_env.envs import tracking

    res = doctest.testmod(tracking, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


def test_sb3_algorithms_train_and_update_their_policy_on_the_env_and_the_batch():
    """MaskablePPO on the env and on the batch, SAC on the continuous env: each consumes its
    steps and changes its policy's parameters (a training run over our spaces, masks and
    rewards; whether it learns a better policy is the bench's question, docs/RESULTS.md), and
    the masks SB3 reads are the env's own."""
    import torch
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.utils import get_action_masks
    from stable_baselines3 import SAC

    from hig_env.sb3 import HigVecEnv

    env = make("HomotopicTracking-ATC-v0")
    kw = {**data_kwargs("HomotopicTracking-ATC-v0"), "t_len": T}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        batch = HigVecEnv(4, env_id="HomotopicTracking-ATC-v0", **kw)

    def params(model):
        return torch.cat([p.detach().flatten().clone() for p in model.policy.parameters()])

    for venv in (env, batch):
        model = MaskablePPO("MultiInputPolicy", venv, n_steps=8, batch_size=16, n_epochs=1)
        before = params(model)
        model.learn(32)
        assert model.num_timesteps >= 32
        assert not torch.equal(before, params(model)), "the policy was not updated"
        masks = get_action_masks(model.get_env())
        assert masks.shape[1] == 18 and masks.dtype == np.bool_
        own = np.asarray(model.get_env().env_method("action_masks"))
        np.testing.assert_array_equal(masks, own.reshape(masks.shape))
    cont = make("HomotopicTracking-ATC-v0", action_mode="continuous")
    sac = SAC("MultiInputPolicy", cont, learning_starts=8, buffer_size=64, batch_size=8)
    before = params(sac)
    sac.learn(16)
    assert sac.num_timesteps >= 16
    assert not torch.equal(before, params(sac)), "SAC's policy was not updated"


def test_weight_kld_is_against_the_experiments_ground_truth():
    """``info["weight_kld"]`` is eq. 15 against the model conditioned on a detection z_t = y_t
    at every t (the experiment's ground truth), recomputed here with a Python-driven Belief."""
    env = make("HomotopicTracking-Sim3-v0")
    model = env.unwrapped.model.homotopic_model
    rng = np.random.default_rng(3)
    for seed in range(3):
        env.reset(seed=seed)
        done, info = False, {}
        while not done:
            _, _, term, trunc, info = env.step(int(rng.integers(env.action_space.n)))
            done = term or trunc
        core = env.unwrapped.core
        truth = hig_env.Belief(model)
        for t, y in enumerate(np.asarray(core.trajectory())):
            truth.update((float(y[0]), float(y[1])), t, (float(y[0]), float(y[1])))
        p = np.asarray(truth.weights)
        q = np.asarray(core.weights())
        want = float(np.sum(p * (np.log(p + 1e-20) - np.log(q + 1e-20))))
        assert info["weight_kld"] == pytest.approx(want, rel=1e-9, abs=1e-12)
