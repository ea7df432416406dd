"""Learning from the planner: the node view, the planner as an expert on it, demonstrations
(Minari), the NumPy MLP against torch, learned policies in the bench (their own observation,
refusals), the interval statistics on hand-computed cases, and a short seeded training run."""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats as sps

import hig_env
from hig_env import stats
from hig_env.errors import InvalidArgumentError, ModelFileError, SyntheticDataWarning
from hig_env.mlp import MLPPolicy, MLPWeights, load_weights, packaged_policies, save_weights
from hig_env.policies import MCTSPolicy, RandomPolicy, run_episode

pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

SIM3 = "HomotopicTracking-Sim3-v0"
VIEW = {"node_map": True, "reward_mode": "trajectory", "measurement_cost": 0.1}


def make(env_id: str = SIM3, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, **kw)


# ---- the node view -----------------------------------------------------------------------


def test_node_view_fields_bounds_and_checker():
    env = make(split="test", **VIEW)
    obs, info = env.reset(seed=3)
    n = env.unwrapped.model.scene.grid_mask.size
    assert obs["node_value"].shape == obs["node_wait"].shape == (n,)
    saw_node = False
    for _ in range(30):
        obs, *_ = env.step(env.action_space.sample(info["action_mask"].astype(np.int8)))
        assert env.observation_space.contains(obs)
        saw_node |= bool(obs["node_value"].max() > 0)
        # A reachable node has value >= the threshold and a wait in (0, 1]; else (0, 1).
        on = obs["node_value"] > 0
        assert np.all(obs["node_value"][on] >= 0.8 - 1e-6)
        assert np.all(obs["node_wait"][~on] == 1.0)
    assert saw_node
    from gymnasium.utils.env_checker import check_env

    check_env(make(**VIEW).unwrapped, skip_render_check=True)


def test_node_view_leaves_every_other_field_unchanged():
    a = make(split="test", **VIEW)
    b = make(split="test", reward_mode="trajectory", measurement_cost=0.1)
    oa, ia = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(40):
        for k in ob:
            np.testing.assert_array_equal(oa[k], ob[k], err_msg=k)
        act = rng.choice(np.flatnonzero(ia["action_mask"]))
        oa, ra, *_, ia = a.step(act)
        ob, rb, *_ = b.step(act)
        assert ra == rb


def test_planning_on_the_view_equals_planning_afresh():
    env = make(split="test", **VIEW)
    core = env.unwrapped.core
    obs, info = env.reset(seed=2)
    rng = np.random.default_rng(1)
    compared = 0
    for _ in range(25):
        fresh = core.plan("trajectory", "mcts", 400, 0, 0.8)
        view = core.plan_on_view("trajectory", "mcts", 400, 0, 0.8)
        assert (fresh is None) == (view is None)
        if fresh is not None:
            np.testing.assert_allclose(fresh, view, rtol=1e-9)
            compared += 1
        obs, _, term, trunc, info = env.step(rng.choice(np.flatnonzero(info["action_mask"])))
        if term or trunc:
            break
    assert compared > 5
    with pytest.raises(InvalidArgumentError, match="reward kind"):
        core.plan_on_view("homotopic", "mcts", 100, 0, 0.8)
    plain = make(split="test").unwrapped
    plain.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match="node_map"):
        plain.core.plan_on_view("homotopic", "mcts", 100, 0, 0.8)


def test_step_replanning_expert_is_a_function_of_the_state():
    env = make(split="test", **VIEW)
    expert = MCTSPolicy(env, gain="trajectory", iterations=300, replan="step", heatcube="env")
    obs, info = env.reset(seed=4)
    expert.reset()
    for _ in range(12):
        a = expert(obs, info)
        fresh = MCTSPolicy(env, gain="trajectory", iterations=300, replan="step", heatcube="env")
        assert fresh(obs, info) == a  # a new expert at the same state acts the same
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    with pytest.raises(InvalidArgumentError, match="replan"):
        MCTSPolicy(env, replan="sometimes")


# ---- demonstrations ----------------------------------------------------------------------


def test_demonstrations_round_trip(tmp_path):
    minari = pytest.importorskip("minari")
    from hig_env.demos import record_demonstrations, replay_returns

    ds = record_demonstrations(
        "hig/sim3-mcts-trajectory-v0", SIM3, "mcts-trajectory", 3, iterations=300, root=tmp_path
    )
    assert ds.total_episodes == 3
    loaded = None
    import os

    os.environ["MINARI_DATASETS_PATH"] = str(tmp_path)
    try:
        loaded = minari.load_dataset("hig/sim3-mcts-trajectory-v0")
        ep = next(loaded.iterate_episodes())
    finally:
        del os.environ["MINARI_DATASETS_PATH"]
    assert set(ep.observations) == set(make().observation_space.spaces)
    assert ep.infos["action_mask"].shape == (len(ep.actions) + 1, 18)
    assert ep.terminations[-1] and not ep.truncations.any()
    pairs = replay_returns("hig/sim3-mcts-trajectory-v0", root=tmp_path)
    assert len(pairs) == 3
    for stored, replayed in pairs:
        np.testing.assert_array_equal(stored, replayed)  # bit for bit
        assert stored.sum() > 0
    with pytest.raises(InvalidArgumentError, match="exists"):
        record_demonstrations("hig/sim3-mcts-trajectory-v0", SIM3, episodes=1, root=tmp_path)


# ---- the NumPy MLP -----------------------------------------------------------------------


def _weights(rng, sizes, activation="tanh", **meta):
    layers = [
        (rng.normal(size=(o, i)) / np.sqrt(i), rng.normal(size=o) * 0.1)
        for i, o in zip(sizes[:-1], sizes[1:], strict=True)
    ]
    return MLPWeights(layers, {"activation": activation, **meta})


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_numpy_forward_pass_picks_the_torch_policys_actions(activation):
    torch = pytest.importorskip("torch")
    from hig_env.imitation import ImitationConfig, _network, to_weights

    cfg = ImitationConfig(net_arch=(32, 16), activation=activation, seed=3)
    net = _network(20, 18, cfg)
    w = to_weights(net, cfg, {})
    x = np.random.default_rng(0).normal(size=(200, 20)).astype(np.float32)
    mask = np.random.default_rng(1).random((200, 18)) > 0.3
    mask[:, 0] = True
    with torch.no_grad():
        zt = net(torch.from_numpy(x)).masked_fill(~torch.from_numpy(mask), -1e9).numpy()
    zn = np.where(mask, w.logits(x), -1e9)
    np.testing.assert_allclose(zn, zt, rtol=1e-4, atol=1e-4)
    np.testing.assert_array_equal(zn.argmax(axis=1), zt.argmax(axis=1))


def test_weights_file_round_trip_and_refusals(tmp_path):
    w = _weights(np.random.default_rng(0), [5, 4, 18], env_id=SIM3, seed=1)
    path = save_weights(tmp_path / "p.npz", w)
    back = load_weights(path)
    x = np.random.default_rng(2).normal(size=(7, 5))
    np.testing.assert_allclose(back.logits(x), w.logits(x), rtol=1e-5, atol=1e-5)
    assert back.meta["env_id"] == SIM3 and back.meta["seed"] == 1
    with pytest.raises(InvalidArgumentError, match="exists"):
        save_weights(path, w)
    with np.load(path, allow_pickle=False) as z:  # no pickle inside
        assert json.loads(str(z["meta"]))["format"] == 1
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="not an MLP weights file"):
        load_weights(tmp_path / "bad.npz")
    with pytest.raises(InvalidArgumentError, match="do not fit"):
        MLPWeights([(np.zeros((3, 2)), np.zeros(2))], {"activation": "tanh"})


def test_packaged_policies_have_provenance_and_act():
    pkg = packaged_policies()
    assert {"dagger-atc", "dagger-sim3"} <= set(pkg)
    for name, path in pkg.items():
        w = load_weights(path)
        for key in ("command", "seed", "commit", "data", "env_id", "env_kwargs", "recipe"):
            assert key in w.meta, (name, key)
        env = make(w.meta["env_id"], split="test")
        pol = MLPPolicy(env, w, name=name)
        _, info = run_episode(env, pol, seed=0, options={"trajectory": 0})
        assert info["n_measurements"] >= 1


# ---- learned policies in the bench ---------------------------------------------------------


def test_policy_observes_through_its_training_observation():
    """A policy trained with the node view and the trajectory reward plays the same episode in
    an env without them (through the twin) as in its own env."""
    rng = np.random.default_rng(4)
    own = make(split="test", **VIEW)
    n = gym.spaces.flatdim(own.observation_space)
    w = _weights(rng, [n, 16, 18], env_id=SIM3, env_kwargs={**VIEW, "obs_mode": "flat"})
    other = make(split="test")  # homotopic reward, no node view
    ra, ia = run_episode(own, MLPPolicy(own, w), seed=7, options={"trajectory": 1})
    rb, ib = run_episode(other, MLPPolicy(other, w), seed=7, options={"trajectory": 1})
    for k in ("n_measurements", "n_detections", "ade", "success"):
        assert ia[k] == ib[k], k
    assert list(own.unwrapped.core.measurements()) == list(other.unwrapped.core.measurements())


def test_bench_refuses_a_policy_trained_on_other_episodes(tmp_path):
    from hig_env.bench import run_bench

    env = make(split="test")
    n = gym.spaces.flatdim(env.observation_space)
    w = _weights(np.random.default_rng(0), [n, 18], env_id=SIM3, env_kwargs={"t_len": 50})
    p = save_weights(tmp_path / "t50.npz", w)
    with pytest.raises(InvalidArgumentError, match="trained with t_len = 50"):
        run_bench(SIM3, ["random"], 1, models=[p], env_kwargs={"t_len": 100}, progress=False)
    # Not given, the model's episode settings are the bench's.
    res = run_bench(SIM3, ["random"], 1, models=[p], workers=1, progress=False)
    assert res.env_kwargs["t_len"] == 50 and len(res.records["random"][0].de) == 50
    w2 = _weights(np.random.default_rng(0), [n, 18], env_id="HomotopicTracking-ATC-v0")
    p2 = save_weights(tmp_path / "atc.npz", w2)
    with pytest.raises(InvalidArgumentError, match="trained on HomotopicTracking-ATC-v0"):
        run_bench(SIM3, policies=["random"], episodes=1, models=[p2], progress=False)


def test_bench_reads_an_sb3_models_config(tmp_path):
    import yaml

    from hig_env.bench.learned import SB3PolicyFactory

    sb3 = pytest.importorskip("stable_baselines3")
    env = make(**VIEW, obs_mode="flat")
    model = sb3.PPO("MlpPolicy", env, n_steps=32, batch_size=32, seed=0, device="cpu")
    model.save(tmp_path / "final_model.zip")
    cfg = {"env_id": SIM3, "env_kwargs": {**VIEW, "obs_mode": "flat"}}
    (tmp_path / "config.yml").write_text(yaml.safe_dump(cfg))
    f = SB3PolicyFactory(tmp_path / "final_model.zip")
    assert f.env_id == SIM3 and f.env_kwargs["node_map"] is True
    assert f.name.endswith("final_model-det")
    bench_env = make(split="test")  # other observation settings: played through the twin
    _, info = run_episode(bench_env, f(bench_env), seed=0, options={"trajectory": 0})
    assert "ade" in info
    (tmp_path / "config.yml").write_text(yaml.safe_dump({**cfg, "env_kwargs": {"t_len": 40}}))
    with pytest.raises(InvalidArgumentError, match="t_len = 40"):
        SB3PolicyFactory(tmp_path / "final_model.zip")(bench_env)


def test_bench_rows_name_det_and_stoch_and_state_the_cost(tmp_path):
    from hig_env.bench import run_bench
    from hig_env.bench.report import write_records

    env = make(split="test")
    n = gym.spaces.flatdim(env.observation_space)
    p = save_weights(tmp_path / "m.npz", _weights(np.random.default_rng(0), [n, 18], env_id=SIM3))
    kw = {"measurement_cost": 0.25}
    det = run_bench(SIM3, ["random"], 3, models=[p], env_kwargs=kw, progress=False)
    sto = run_bench(
        SIM3, ["random"], 3, models=[p], env_kwargs=kw, deterministic=False, progress=False
    )
    row = f"{tmp_path.name}/m"
    assert list(det.records) == ["random", f"{row}-det"]
    assert list(sto.records) == ["random", f"{row}-stoch"]
    files = write_records(det, tmp_path / "out")
    meta = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert meta["measurement_cost"] == 0.25
    assert meta["reference"] == "random"
    assert {r["policy"] for r in meta["intervals"]} == {"random", f"{row}-det"}
    assert files[-1].read_text().count("bootstrap") == 1
    # The return is net of the same cost for every row: without it, each episode's return
    # grows by the cost times its measurements after t = 0.
    free = run_bench(SIM3, ["random"], 3, models=[p], progress=False)
    for name in ("random", f"{row}-det"):
        for a, b in zip(det.records[name], free.records[name], strict=True):
            assert b.ret - a.ret == pytest.approx(0.25 * (a.n_measurements - 1))


# ---- intervals -----------------------------------------------------------------------------


def test_interval_statistics_on_hand_computed_cases():
    # IQM: the middle half by rank; scipy's trimmed mean is the oracle.
    x = np.array([8.0, 1, 7, 2, 6, 3, 5, 4])
    assert stats.iqm(x) == 4.5 == pytest.approx(sps.trim_mean(x, 0.25))
    y = np.random.default_rng(0).normal(size=(5, 3))
    assert stats.iqm(y) == pytest.approx(sps.trim_mean(y.ravel(), 0.25))
    # A constant sample has a degenerate interval.
    assert stats.bootstrap_ci([2.0] * 10) == (2.0, 2.0)
    assert stats.iqm_ci(np.full((3, 2), 0.5)) == (0.5, 0.5, 0.5)
    # Two values 0 and 1: resampled means are k / 2 with P(k) = 1/4, 1/2, 1/4, so the 95 %
    # interval is [0, 1].
    assert stats.bootstrap_ci([0.0, 1.0], n_resamples=4000) == (0.0, 1.0)
    # Paired sign-flip test of three equal differences: |mean(s d)| = |mean d| only when all
    # signs agree, P = 2/8.
    d, p = stats.paired_test([1.0, 1.0, 1.0], [0.0, 0.0, 0.0], n_resamples=20000)
    assert d == 1.0 and p == pytest.approx(0.25, abs=0.015)
    assert stats.paired_test([1.0, 2.0], [1.0, 2.0])[1] == 1.0
    with pytest.raises(InvalidArgumentError, match="length"):
        stats.paired_test([1.0], [1.0, 2.0])
    # The stratified bootstrap covers the IQM and stays inside the data's range.
    m, lo, hi = stats.iqm_ci(np.random.default_rng(1).normal(size=(10, 4)))
    assert lo <= m <= hi


# ---- a short seeded training run -----------------------------------------------------------


def test_short_training_run_beats_random():
    pytest.importorskip("torch")
    from hig_env.imitation import ImitationConfig, train_dagger

    cfg = ImitationConfig(
        env_id=SIM3,
        env_kwargs=dict(VIEW),
        expert_iterations=300,
        demo_episodes=16,
        dagger_rounds=1,
        dagger_episodes=8,
        val_episodes=4,
        epochs=15,
        net_arch=(64,),
        workers=1,
        seed=0,
    )
    w, bc, logs = train_dagger(cfg, log=lambda _: None)
    assert bc.meta["round"] == 0
    assert [x.round for x in logs] == [0, 1]
    assert logs[-1].samples > logs[0].samples
    env = make(split="test", **VIEW)
    learned = MLPPolicy(env, w)
    rand = RandomPolicy(env, seed=0)
    ret_l = [run_episode(env, learned, seed=i, options={"trajectory": i})[0] for i in range(6)]
    ret_r = [run_episode(env, rand, seed=i, options={"trajectory": i})[0] for i in range(6)]
    assert np.mean(ret_l) > np.mean(ret_r)


def test_heldout_evaluation_plays_the_held_out_episodes():
    # The packaged Sim3 policy on the held-out stage's training-split episodes, replayed
    # independently in a gym env: the same returns, successes, measurements and ADE.
    from hig_env.imitation import HELDOUT_SEED, episode_seeds, evaluate_heldout

    w = load_weights(packaged_policies()["dagger-sim3"])
    kw = {k: v for k, v in w.meta["env_kwargs"].items() if k != "obs_mode"}
    rows = evaluate_heldout(SIM3, kw, [w, "planner"], episodes=5, expert_iterations=300, workers=1)
    env = make(split="train", **kw)
    seeds = episode_seeds(HELDOUT_SEED, -1, 5)
    planner = MCTSPolicy(env, gain="trajectory", iterations=300)
    for row, pol in zip(rows, [MLPPolicy(env, w), planner], strict=True):
        eps = [run_episode(env, pol, seed=s) for s in seeds]
        assert row["return"] == pytest.approx(np.mean([r for r, _ in eps]), rel=1e-12)
        assert row["success"] == np.mean([i["success"] for _, i in eps])
        assert row["median_measurements"] == np.median([i["n_measurements"] for _, i in eps])
        ade = [i["ade"] for _, i in eps if i["success"]]
        assert row["ade"] == pytest.approx(np.mean(ade) if ade else np.nan, nan_ok=True)
    with pytest.raises(InvalidArgumentError, match="planner"):
        evaluate_heldout(SIM3, kw, ["expert"], episodes=1, workers=1)
    # The held-out seeds are none of a run's demonstration, DAgger or validation seeds.
    stages = {s for seed in range(3) for st in range(-1, 7) for s in episode_seeds(seed, st, 300)}
    assert not stages & set(episode_seeds(HELDOUT_SEED, -1, 150))


def test_imitation_config_names_a_bad_field():
    from hig_env.imitation import ImitationConfig

    with pytest.raises(InvalidArgumentError, match="epochs"):
        ImitationConfig(epochs=0).check()
    with pytest.raises(InvalidArgumentError, match="activation"):
        ImitationConfig(activation="gelu").check()
    for bad in (0, -1.0, float("nan"), float("inf"), "3", True):
        with pytest.raises(InvalidArgumentError, match="sense_weight"):
            ImitationConfig(sense_weight=bad).check()


def test_sense_weight_weights_the_sensing_labels():
    # Labels where sensing (actions 9..17) is rare and random: the plain fit predicts sensing
    # less often than the labels have it, a sense weight of 4 predicts it more often than the
    # plain fit, and the fit without the weight is bit for bit the default's.
    torch = pytest.importorskip("torch")
    from hig_env.imitation import ImitationConfig, _network, fit

    rng = np.random.default_rng(0)
    x = rng.normal(size=(600, 6)).astype(np.float32)
    y = np.where(rng.random(600) < 0.1, 9, 0) + rng.integers(0, 9, 600)
    mask = np.ones((600, 18), dtype=bool)

    def sensing_share(**kw):
        cfg = ImitationConfig(net_arch=(32,), learning_rate=0.01, **kw)
        net = _network(6, 18, cfg)
        fit(net, x, mask, y, cfg, seed=0, epochs=40)
        with torch.no_grad():
            pred = net(torch.from_numpy(x)).argmax(1).numpy()
        return float(np.mean(pred >= 9)), [p.detach().numpy() for p in net.parameters()]

    plain, params_plain = sensing_share()
    weighted, _ = sensing_share(sense_weight=4.0)
    _, params_one = sensing_share(sense_weight=1.0)
    assert plain < np.mean(y >= 9) < weighted
    assert all(np.array_equal(a, b) for a, b in zip(params_plain, params_one, strict=True))


def test_hig_env_exports():
    assert hig_env.MCTSPolicy is MCTSPolicy
    assert hig_env.MLPPolicy is MLPPolicy


# ---- the bench command line ----------------------------------------------------------------


def _main(argv):
    from hig_env.__main__ import main

    return main(argv)


def test_bench_cli_refuses_multi_with_a_model(tmp_path, capsys):
    p = tmp_path / "m.npz"
    save_weights(p, _weights(np.random.default_rng(0), [4, 18], env_id=SIM3))
    with pytest.raises(SystemExit) as e:
        _main(["bench", "--multi", "2", "2", "--model", str(p), "--no-progress"])
    assert e.value.code == 2
    assert "--multi benchmarks the team planners only" in capsys.readouterr().err


def test_bench_cli_model_globs_and_weighted_gains(tmp_path, capsys):
    from hig_env.bench.cli import model_paths

    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        save_weights(tmp_path / name / "policy.npz", _weights(np.random.default_rng(0), [4, 18]))
    got = model_paths([str(tmp_path / "*" / "policy.npz")])
    assert [p.split("/")[-2] for p in got] == ["a", "b"]
    with pytest.raises(InvalidArgumentError, match="matches no file"):
        model_paths([str(tmp_path / "*.zip")])
    out = tmp_path / "out"
    rc = _main(
        [
            "bench",
            "--env",
            SIM3,
            "--episodes",
            "2",
            "--policies",
            "mcts-trajectory:1:0.2,random",
            "--reward-mode",
            "trajectory:1:0.2",
            "--measurement-cost",
            "0.2",
            "--iterations",
            "100",
            "--learned",
            "none",
            "--no-plots",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "trajectory:1:0.2 reward net of a measurement cost of 0.2" in text
    meta = json.loads((out / "summary.json").read_text())
    assert [r["policy"] for r in meta["summary"]] == ["mcts-trajectory:1:0.2", "random"]
    assert meta["measurement_cost"] == 0.2
    with pytest.raises(SystemExit):
        _main(["bench", "--policies", "mcts-trajectory:x", "--no-progress"])


def test_demos_command_records_a_dataset(tmp_path, capsys):
    pytest.importorskip("minari")
    rc = _main(
        ["demos", "hig/sim3-cli-v0", "--env", SIM3, "--episodes", "2", "--iterations", "100"]
        + ["--root", str(tmp_path), "--no-progress"]
    )
    assert rc == 0
    assert "recorded 2 episodes" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        _main(["demos", "hig/x-v0", "--policy", "mcts-nope", "--root", str(tmp_path)])
    assert e.value.code == 2
