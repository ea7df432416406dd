"""Ray: the RLlib env registry and its flat observation, RLlib PPO training with checkpoints
evaluated by ``bench``, the Tune sweep, and the benchmark's episodes as Ray tasks giving the
local run's records bit for bit.

One local Ray instance with 2 CPUs serves the whole module (``ray_local``). The flat-observation
tests need no Ray."""

from __future__ import annotations

import importlib.util
import os
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import hig_env
from hig_env import bench
from hig_env import rllib as hig_rllib
from hig_env.errors import InvalidArgumentError, SyntheticDataWarning
from hig_env.rllib_training import algorithm_config

REPO = Path(__file__).resolve().parents[2]
SIM3 = "HomotopicTracking-Sim3-v0"
HAS_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(
    not HAS_RAY, reason="ray is not installed (pip install '.[ray]' or '.[test]')"
)


def _fields(records: list[bench.EpisodeRecord]) -> list[tuple]:
    """Every field of the records but the measured wall time, arrays as bytes."""
    out = []
    for r in records:
        row = r.row()
        row.pop("wall_time")
        out.append((tuple(row.items()), r.de.tobytes(), repr(r.measurements)))
    return out


def _assert_same_records(a: bench.BenchResult, b: bench.BenchResult) -> None:
    assert list(a.records) == list(b.records)
    for name in a.records:
        assert [r.episode for r in b.records[name]] == [r.episode for r in a.records[name]]
        assert _fields(a.records[name]) == _fields(b.records[name]), name


@pytest.fixture(scope="module")
def sim3_env() -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(SIM3, t_len=30)
    yield env
    env.close()


# -- the flat observation (no Ray needed) --------------------------------------------------


def test_flat_observation_is_the_flattened_dict_and_info_has_the_mask(sim3_env):
    flat_env = hig_rllib.make_env(SIM3, {"t_len": 30})
    assert isinstance(flat_env.observation_space, spaces.Box)
    assert flat_env.observation_space.dtype == np.float32
    n = sum(int(np.prod(s.shape)) for s in sim3_env.observation_space.spaces.values())
    assert flat_env.observation_space.shape == (n,)
    obs_d, _ = sim3_env.reset(seed=5)
    obs_f, info = flat_env.reset(seed=5)
    layout = hig_rllib.flat_layout(flat_env)
    assert [k for k, _ in layout] == sorted(obs_d)  # Gymnasium's sorted key order
    for key, sl in layout:
        np.testing.assert_array_equal(obs_f[sl], obs_d[key])
    assert flat_env.observation_space.contains(obs_f)
    rng = np.random.default_rng(0)
    for _ in range(12):
        a = int(rng.integers(18))
        obs_d, r_d, *_ = sim3_env.step(a)
        obs_f, r_f, term, trunc, info = flat_env.step(a)
        assert r_f == r_d
        np.testing.assert_array_equal(obs_f, spaces.flatten(sim3_env.observation_space, obs_d))
        np.testing.assert_array_equal(info["action_mask"], flat_env.unwrapped.action_masks())
    flat_env.close()


def test_action_mask_in_the_observation_and_its_errors():
    env = hig_rllib.make_env(SIM3, {"t_len": 30, "action_mask": True})
    assert set(env.observation_space.spaces) == {"action_mask", "observations"}
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    # The robot starts at a pedestrian's first position: near the edge some moves are masked.
    np.testing.assert_array_equal(obs["action_mask"], info["action_mask"].astype(np.float32))
    with pytest.raises(InvalidArgumentError, match="action_mode='discrete'"):
        hig_rllib.make_env(SIM3, {"t_len": 30, "action_mode": "continuous", "action_mask": True})
    with pytest.raises(InvalidArgumentError, match="action_mask"):
        hig_rllib.make_env(SIM3, {"action_mask": "yes"})
    cont = hig_rllib.make_env(SIM3, {"t_len": 30, "action_mode": "continuous"})
    obs, info = cont.reset(seed=0)
    assert "action_mask" not in info and cont.observation_space.contains(obs)


def test_action_mask_allows_staying_and_does_not_depend_on_sensing():
    env = hig_rllib.make_env(SIM3, {"t_len": 30})
    masks = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        masks.append(info["action_mask"])
        np.testing.assert_array_equal(info["action_mask"], env.unwrapped.core.action_mask())
    m = np.array(masks)
    assert m.dtype == bool and m.shape == (20, 18)
    assert m[:, 0].all() and m[:, 9].all()  # staying never leaves the workspace
    np.testing.assert_array_equal(m[:, :9], m[:, 9:])


def test_rl_module_path_rejects_other_folders(tmp_path):
    with pytest.raises(InvalidArgumentError, match="not a folder"):
        hig_rllib.rl_module_path(tmp_path / "absent")
    with pytest.raises(InvalidArgumentError, match="not an RLlib algorithm"):
        hig_rllib.rl_module_path(tmp_path)


# -- Ray ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray instance with 2 CPUs for the module."""
    if not HAS_RAY:
        pytest.skip("ray is not installed (pip install '.[ray]' or '.[test]')")
    import ray

    from hig_env.bench.ray_bench import connect

    assert connect(None, num_cpus=2)["CPU"] == 2
    yield ray
    ray.shutdown()


@needs_ray
def test_register_puts_every_env_id_in_rays_registry(ray_local):
    from ray.tune.registry import ENV_CREATOR, _global_registry

    ids = hig_rllib.register()
    assert ids == hig_env.ENV_IDS
    for env_id in ids:
        assert _global_registry.contains(ENV_CREATOR, env_id), env_id
    creator = _global_registry.get(ENV_CREATOR, SIM3)
    env = creator({"t_len": 30, "split": "test"})
    assert isinstance(env, hig_rllib.FlatObservation)
    assert env.unwrapped.settings.split == "test" and env.unwrapped.settings.t_len == 30


def _load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "baselines" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


TINY_PPO = {"train_batch_size_per_learner": 128, "minibatch_size": 64, "num_epochs": 1}


@needs_ray
@pytest.mark.timeout(300)
def test_ppo_trains_checkpoints_restores_and_bench_evaluates_it(ray_local, tmp_path):
    train = _load_script("rllib_train")
    out = tmp_path / "ppo"
    res = train.train(
        SIM3,
        algo="ppo",
        iterations=2,
        num_env_runners=2,
        out=out,
        seed=1,
        env_kwargs={"t_len": 30},
        hyperparams=TINY_PPO,
        rollout_fragment_length=64,
        checkpoint_freq=1,
        eval_episodes=4,
        eval_policies=("mcts-metric",),
        mcts_iterations=100,
        verbose=False,
    )
    rows = res["progress"]
    assert [r["iteration"] for r in rows] == [1, 2]
    assert [r["env_steps"] for r in rows] == [128, 256]
    assert (out / "progress.csv").read_text().count("\n") == 3
    assert (out / "learning_curve.png").stat().st_size > 10_000
    for ck in ("checkpoint", "checkpoints/iter_0001", "checkpoints/iter_0002"):
        assert (out / ck / "rllib_checkpoint.json").is_file(), ck
        assert (out / ck / hig_rllib.ENV_CONFIG_FILE).is_file(), ck
    assert [s["policy"] for s in res["summary"]] == ["rllib-ppo-det", "mcts-metric"]
    assert (out / "eval" / "episodes.csv").read_text().count("\n") == 1 + 2 * 4

    # Restoring the algorithm (here without env runner actors) gives the trained weights,
    # which the bench policy plays.
    config = algorithm_config("ppo", SIM3, {"t_len": 30}, 0, 1, TINY_PPO)
    algo = config.build_algo()
    try:
        before = {k: np.asarray(v).copy() for k, v in algo.get_module().get_state().items()}
        algo.restore_from_path(os.fspath((out / "checkpoint").resolve()))
        restored = algo.get_module().get_state()
    finally:
        algo.stop()
    saved = hig_rllib.load_rl_module(out / "checkpoint").get_state()
    assert restored and set(restored) <= set(saved)
    assert any(not np.array_equal(before[k], np.asarray(restored[k])) for k in restored)
    for k in restored:
        np.testing.assert_array_equal(np.asarray(saved[k]), np.asarray(restored[k]), err_msg=k)

    kw = dict(episodes=4, seed=1, iterations=100, progress=False, model_first=True)
    args = dict(policies=["mcts-metric"], rllib_checkpoint=out / "checkpoint", **kw)
    local = bench.run_bench(SIM3, **args)
    assert local.env_kwargs["t_len"] == 30  # the env arguments it was trained with
    on_ray = bench.run_bench(SIM3, ray=True, **args)
    _assert_same_records(local, on_ray)
    # ... and the training's own evaluation played the same episodes.
    import csv

    with open(out / "eval" / "episodes.csv") as f:
        ev = [r for r in csv.DictReader(f) if r["policy"] == "rllib-ppo-det"]
    assert [int(r["n_measurements"]) for r in ev] == [
        r.n_measurements for r in local.records["rllib-ppo-det"]
    ]
    evaluate = _load_script("evaluate")
    res = evaluate.evaluate(
        None, SIM3, rllib_checkpoint=out / "checkpoint", progress=False, **{
            k: kw[k] for k in ("episodes", "seed", "iterations")}, policies=["mcts-metric"]
    )  # fmt: skip
    # evaluate.py also takes the measurement cost the policy was trained with (0.01):
    # the same episodes, each return lower by the cost of its sensing actions.
    for name in ("rllib-ppo-det", "mcts-metric"):
        for a, b in zip(local.records[name], res.records[name], strict=True):
            assert (a.n_measurements, a.ade, a.map_signature) == (
                b.n_measurements, b.ade, b.map_signature)  # fmt: skip
            assert b.ret == pytest.approx(a.ret - 0.01 * (a.n_measurements - 1), abs=1e-9)


@needs_ray
def test_bench_on_ray_gives_the_local_records_bit_for_bit(ray_local):
    args = dict(
        policies=["mcts-metric", "greedy", "random"],
        episodes=10,
        seed=3,
        iterations=200,
        env_kwargs={"t_len": 40},
        progress=False,
    )
    local = bench.run_bench(SIM3, **args)
    on_ray = bench.run_bench(SIM3, ray=True, ray_workers=2, **args)
    _assert_same_records(local, on_ray)
    assert [s["success_pct"] for s in local.summary()] == [
        s["success_pct"] for s in on_ray.summary()
    ]
    # One policy alone (so its episodes run first, in another process) gives the same too.
    once = bench.run_bench(SIM3, **{**args, "policies": ["random"]})
    assert _fields(once.records["random"]) == _fields(on_ray.records["random"])


@needs_ray
def test_bench_command_with_ray_writes_the_local_table(ray_local, tmp_path, capsys):
    from hig_env.__main__ import main

    common = ["bench", "--env", SIM3, "--episodes", "6", "--policies", "mcts-homotopic"]
    common += ["--iterations", "100", "--no-plots", "--no-progress"]
    assert main([*common, "--out", os.fspath(tmp_path / "local")]) == 0
    assert main([*common, "--ray", "--ray-workers", "2", "--out", os.fspath(tmp_path / "ray")]) == 0
    capsys.readouterr()

    def strip_wall(path: Path) -> list[list[str]]:
        import csv

        with open(path) as f:
            return [[v for k, v in r.items() if k != "wall_time"] for r in csv.DictReader(f)]

    assert strip_wall(tmp_path / "local" / "episodes.csv") == strip_wall(
        tmp_path / "ray" / "episodes.csv"
    )


@needs_ray
@pytest.mark.timeout(300)
def test_tune_sweep_writes_one_row_per_setting(ray_local, tmp_path):
    sweep = _load_script("tune_sweep")
    rows = sweep.sweep(
        SIM3,
        iterations=1,
        measurement_costs=(0.0, 0.5),
        lrs=(3e-4,),
        num_env_runners=0,
        max_concurrent=2,
        out=tmp_path,
        env_kwargs={"t_len": 30},
        hyperparams=TINY_PPO,
        rollout_fragment_length=128,
        verbose=False,
    )
    assert sorted(r["measurement_cost"] for r in rows) == [0.0, 0.5]
    assert all(r["env_steps"] == 128 for r in rows)
    # The same policy senses as often at both costs in one iteration; the cost shows in the
    # return: sum of rewards - cost x sensing actions.
    by_cost = {r["measurement_cost"]: r for r in rows}
    assert by_cost[0.5]["return_mean"] < by_cost[0.0]["return_mean"]
    text = (tmp_path / "results.md").read_text()
    assert text.count("\n| ") == 1 + 2 and "measurement cost" in text
    assert (tmp_path / "results.csv").read_text().count("\n") == 3


@needs_ray
def test_reproduce_paper_env_runner_on_ray_gives_the_local_rows(ray_local):
    repro = _load_script("reproduce_paper")
    args = dict(seed=2, iterations=100, max_episodes=4, scenes=("Sim3",))
    local = repro.run_env(None, **args)
    on_ray = repro.run_env(None, ray=True, **args)
    assert len(local) == 4  # (no (), with ()) x (Ours, Metric)
    for a, b in zip(local, on_ray, strict=True):
        a, b = dict(a), dict(b)
        a.pop("median_wall_time"), b.pop("median_wall_time")
        assert a == b
