"""The multi-robot PettingZoo env: PettingZoo's API and seed tests on every id, equivalence
with the single env for one robot and one target, team rewards, bad arguments, the batched
core and the SB3 adapter."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import shared_data_dir, skip_without_data

pytest.importorskip("pettingzoo")
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test  # noqa: E402

import hig_env  # noqa: E402, F401
from hig_env import multi, params  # noqa: E402
from hig_env.errors import (  # noqa: E402
    DataNotFoundError,
    InvalidActionError,
    InvalidArgumentError,
    SyntheticDataWarning,
)

T = 12  # short episodes keep the suite fast


def data_kwargs(env_id: str) -> dict[str, Any]:
    """Real data for ATC and THOR when the shared folder exists; the sims use synthetic data."""
    shared = shared_data_dir()
    if ("ATC" in env_id or "THOR" in env_id) and shared.is_dir():
        return {"data_dir": str(shared)}
    return {}


def make(env_id: str, **kw: Any) -> multi.MultiTrackingEnv:
    kw = {**data_kwargs(env_id), "t_len": T, **kw}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        try:
            return multi.make(env_id, **kw)
        except DataNotFoundError as e:
            skip_without_data(f"{env_id}: no data available ({e})")
            raise


def test_every_scene_with_a_single_id_has_a_multi_id():
    singles = {i.removeprefix("HomotopicTracking-") for i in hig_env.ENV_IDS}
    multis = {i.removeprefix("HomotopicTracking-Multi-") for i in multi.MULTI_IDS}
    assert singles == multis
    e = make("HomotopicTracking-Multi-Sim3-v0")
    assert (e.n_robots, e.n_targets) == (multi.DEFAULT_ROBOTS, multi.DEFAULT_TARGETS) == (2, 3)
    assert e.settings.split == params.default("split") == "train"  # as the single env
    with pytest.raises(InvalidArgumentError, match="unknown multi env id"):
        multi.make("HomotopicTracking-Multi-Mars-v0")


@pytest.mark.parametrize("env_id", multi.MULTI_IDS)
def test_pettingzoo_parallel_api_and_seed_tests(env_id):
    kw = {**data_kwargs(env_id), "t_len": T}
    parallel_api_test(make(env_id), num_cycles=T + 2)

    def env_fn() -> multi.MultiTrackingEnv:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            return multi.make(env_id, **kw)

    parallel_seed_test(env_fn, num_cycles=T + 2)


def test_aec_form_passes_the_aec_api_test():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        aec = multi.env("sim3", 2, 2, t_len=T, obs_mode="flat")
    # Flat observations: the AEC test warns about (legitimate) Dict observations.
    api_test(aec, num_cycles=T + 2)


def test_continuous_and_flat_modes_pass_the_api_test():
    e = make("HomotopicTracking-Multi-Sim4-v0", action_mode="continuous", obs_mode="flat")
    assert isinstance(e.observation_space("robot_0"), gym.spaces.Box)
    parallel_api_test(e, num_cycles=T + 2)


@pytest.mark.parametrize("reward_mode", ["homotopic", "metric"])
def test_one_robot_one_target_is_the_single_env_bitwise(reward_mode):
    kw = {**data_kwargs("ATC"), "t_len": T, "split": "test", "reward_mode": reward_mode}
    kw["measurement_cost"] = 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        try:
            single = gym.make("HomotopicTracking-ATC-v0", **kw).unwrapped
        except DataNotFoundError as e:
            skip_without_data(f"ATC: no data available ({e})")
        m = multi.parallel_env("atc", 1, 1, **kw)
    assert set(m.observation_space("robot_0").spaces) == set(single.observation_space.spaces)
    rng = np.random.default_rng(0)
    n_detections = 0
    for seed in (0, 1, 7):
        o1, i1 = single.reset(seed=seed)
        o2, i2 = m.reset(seed=seed)
        assert i2["robot_0"]["targets"] == [i1["trajectory"]]
        for k in o1:
            np.testing.assert_array_equal(o1[k], o2["robot_0"][k], err_msg=k)
        done = False
        while not done:
            a = int(rng.integers(18))
            o1, r1, term, _, i1 = single.step(a)
            o2, r2, terms, _, i2 = m.step({"robot_0": a})
            assert np.float64(r1).tobytes() == np.float64(r2["robot_0"]).tobytes()
            for k in o1:
                np.testing.assert_array_equal(o1[k], o2["robot_0"][k], err_msg=k)
            assert term == terms["robot_0"]
            done = term
        (target,) = i2["robot_0"]["targets_metrics"]
        for key in ("ade", "weight_kld", "success", "n_measurements", "n_detections"):
            assert target[key] == i1[key], key
        n_detections += i1["n_detections"]
    assert n_detections > 0


def test_team_reward_is_the_sum_of_own_rewards_and_agent_mode_pays_each():
    kw = {"t_len": T}
    team = make("HomotopicTracking-Multi-Sim3-v0", reward_mode="metric", **kw)
    own = make("HomotopicTracking-Multi-Sim3-v0", reward_mode="metric", reward="agent", **kw)
    team.reset(seed=3)
    own.reset(seed=3)
    total = 0.0
    for k in range(T - 1):
        acts = {"robot_0": 9 + (k % 9), "robot_1": 9 if k % 2 else 0}
        _, rt, _, _, it = team.step(acts)
        _, ro, _, _, io = own.step(acts)
        assert rt["robot_0"] == rt["robot_1"]
        assert rt["robot_0"] == pytest.approx(ro["robot_0"] + ro["robot_1"], abs=1e-12)
        assert [io[a]["own_reward"] for a in ro] == [ro[a] for a in ro]
        if k % 2 == 0:
            assert ro["robot_1"] == 0.0
        total += rt["robot_0"]
    assert total > 0.0
    assert not team.agents


def test_every_sensing_robot_measures_every_target():
    e = make("HomotopicTracking-Multi-Sim3-v0", n_robots=3, n_targets=2)
    e.reset(seed=5, options={"targets": [4, 1]})
    assert e.core.targets == [4, 1]
    assert [len(e.core.measurements(j)) for j in range(2)] == [3, 3]
    e.step({"robot_0": 9, "robot_1": 0, "robot_2": 10})
    assert [len(e.core.measurements(j)) for j in range(2)] == [5, 5]
    obs, *_ = e.step({"robot_0": 1, "robot_1": 2, "robot_2": 3})
    assert obs["robot_0"]["others"].shape == (4,)
    assert obs["robot_0"]["class_belief"].shape == (2 * len(e.model.class_names),)
    np.testing.assert_array_equal(obs["robot_0"]["others"][:2], obs["robot_2"]["others"][2:])
    np.testing.assert_array_equal(obs["robot_1"]["others"][2:], obs["robot_0"]["others"][2:])


def test_seeds_give_the_same_targets_and_episode():
    a = make("HomotopicTracking-Multi-Sim5-v0")
    b = make("HomotopicTracking-Multi-Sim5-v0")
    oa, ia = a.reset(seed=11)
    ob, ib = b.reset(seed=11)
    assert ia["robot_0"]["targets"] == ib["robot_0"]["targets"]
    assert len(set(ia["robot_0"]["targets"])) == 3
    other = {tuple(a.reset(seed=s)[1]["robot_0"]["targets"]) for s in range(8)}
    assert len(other) > 1


def test_bad_arguments_name_the_field_and_value():
    with pytest.raises(InvalidArgumentError, match="n_robots must be an integer >= 1, got 0"):
        make("HomotopicTracking-Multi-Sim3-v0", n_robots=0)
    with pytest.raises(InvalidArgumentError, match="n_targets = 100000 is larger"):
        make("HomotopicTracking-Multi-Sim3-v0", n_targets=100000)
    with pytest.raises(InvalidArgumentError, match="reward must be"):
        make("HomotopicTracking-Multi-Sim3-v0", reward="shared")
    e = make("HomotopicTracking-Multi-Sim3-v0")
    with pytest.raises(InvalidArgumentError, match="unknown agent 'robot_9'"):
        e.action_space("robot_9")
    e.reset(seed=0)
    with pytest.raises(InvalidActionError, match="unknown agent names \\['robot_7'\\]"):
        e.step({"robot_0": 0, "robot_1": 0, "robot_7": 0})
    with pytest.raises(InvalidActionError, match="no action for agents \\['robot_1'\\]"):
        e.step({"robot_0": 0})
    with pytest.raises(InvalidActionError, match="invalid action 18 of robot_1"):
        e.step({"robot_0": 0, "robot_1": 18})
    with pytest.raises(InvalidArgumentError, match="targets"):
        e.reset(seed=0, options={"targets": [1, 2]})
    with pytest.raises(InvalidArgumentError, match="given twice"):
        e.reset(seed=0, options={"targets": [1, 2, 1]})
    with pytest.raises(InvalidArgumentError, match="must be trajectory indices"):
        e.reset(seed=0, options={"targets": [0.5, 1, 2]})
    c = make("HomotopicTracking-Multi-Sim3-v0", action_mode="continuous")
    c.reset(seed=0)
    with pytest.raises(InvalidActionError, match="shape \\(3,\\)"):
        c.step({"robot_0": np.zeros(2, np.float32), "robot_1": np.zeros(3, np.float32)})


def test_render_modes_pass_pettingzoo_render_test():
    import matplotlib

    matplotlib.use("Agg")  # "human" draws off-screen without a display
    from pettingzoo.test import render_test

    def env_fn(render_mode: str | None = None) -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            return multi.env("sim3", t_len=T, render_mode=render_mode)

    assert multi.MultiTrackingEnv.metadata["render_modes"] == ["human", "rgb_array"]
    render_test(env_fn)
    with pytest.raises(InvalidArgumentError, match="render_mode must be one of"):
        make("HomotopicTracking-Multi-Sim3-v0", render_mode="ansi")


def test_rgb_array_frames_draw_every_robot_target_and_the_team_gain_map():
    e = make("HomotopicTracking-Multi-Sim3-v0", n_robots=3, n_targets=2, render_mode="rgb_array")
    e.reset(seed=4)
    first = e.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    frames = [first]
    for k in range(5):
        e.step({a: (9 if k % 2 else 1 + i) for i, a in enumerate(e.agents)})
        frames.append(e.render())
    assert all(f.shape == first.shape for f in frames)
    assert all((a != b).any() for a, b in zip(frames, frames[1:], strict=False))
    # What is drawn is the env's state: each robot at its position with its sensor circle,
    # each target's path so far and its detections, the team's gain map over its maximum.
    r, core, t = e._renderer, e.core, e.core.t
    assert len(r._robots) == 3 and len(r._paths) == 2
    for i, (x, y) in enumerate(core.robots):
        assert (r._robots[i].get_xdata()[0], r._robots[i].get_ydata()[0]) == (x, y)
        ring = np.c_[r._ranges[i].get_xdata(), r._ranges[i].get_ydata()] - (x, y)
        assert np.allclose(np.hypot(*ring.T), e.model.sensor_range)
    trajectories = e.model.trajectories()
    for j, k in enumerate(core.targets):
        assert np.array_equal(r._paths[j].get_xdata(), trajectories[k][: t + 1, 0])
        n_det = sum(m[2] is not None for m in core.measurements(j))
        assert len(r._dets[j].get_xdata()) == n_det
    g = core.gain_map()
    drawn = r._gain.get_array()
    if g.max() > 0:
        shown = ~np.ma.getmaskarray(drawn)
        assert np.allclose(drawn[shown], (g / g.max())[shown]) and shown.any()
    # Distinct colours for the robots and for the targets.
    colours = [a.get_color() for a in (*r._robots, *r._paths)]
    assert len(set(colours)) == len(colours)
    e.close()
    e.close()


def test_batched_core_steps_like_separate_envs_and_autoresets():
    from hig_env import _core

    e = make("HomotopicTracking-Multi-Sim3-v0", reward_mode="metric")
    n, r, d = 3, e.n_robots, e.core.obs_len
    batch = _core.MultiBatchCore(e.model, r, e.n_targets, n)
    singles = [_core.MultiCore(e.model, r, e.n_targets) for _ in range(n)]
    seeds = np.array([5, 6, 7], dtype=np.uint64)
    obs, final = np.zeros((n, r, d), np.float32), np.zeros((n, r, d), np.float32)
    rew, term = np.zeros((n, r)), np.zeros(n, bool)
    batch.reset(seeds, obs)
    so, sr = np.zeros((r, d), np.float32), np.zeros(r)
    for i, c in enumerate(singles):
        c.reset(int(seeds[i]), None, so)
        np.testing.assert_array_equal(obs[i], so)
    rng = np.random.default_rng(1)
    next_seeds = np.array([50, 60, 70], dtype=np.uint64)
    for _ in range(T - 1):
        acts = rng.integers(18, size=(n, r)).astype(np.int64)
        batch.step_discrete(acts, next_seeds, obs, rew, term, final)
        for i, c in enumerate(singles):
            done = c.step_discrete(acts[i], so, sr)
            np.testing.assert_array_equal(rew[i], sr)
            assert term[i] == done
            np.testing.assert_array_equal(final[i] if done else obs[i], so)
            if done:
                assert batch.finished_metrics(i) == [c.metrics(j) for j in range(e.n_targets)]
                c.reset(int(next_seeds[i]), None, so)
                np.testing.assert_array_equal(obs[i], so)
    assert term.all()
    with pytest.raises(InvalidArgumentError, match="num_envs"):
        _core.MultiBatchCore(e.model, r, e.n_targets, 10**15)
    with pytest.raises(InvalidArgumentError, match="num_envs = 0"):
        _core.MultiBatchCore(e.model, r, e.n_targets, 0)
    with pytest.raises(InvalidArgumentError, match="actions"):
        batch.step_discrete(np.zeros((n, r + 1), np.int64), next_seeds, obs, rew, term, final)


def test_sb3_adapter_shares_one_policy_over_every_robot():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from hig_env.multi_sb3 import MultiAgentVecEnv

    vec = MultiAgentVecEnv(
        2, scene="sim3", n_robots=2, n_targets=2, t_len=T, obs_mode="flat", reward="agent"
    )
    assert vec.num_envs == 4
    vec.seed(3)
    o = vec.reset()
    assert o.shape == (4, vec.observation_space.shape[0])
    dones_seen = False
    for _ in range(T - 1):
        o, r, dones, infos = vec.step(np.array([vec.action_space.sample() for _ in range(4)]))
        assert r.shape == (4,) and o.shape[0] == 4
        if dones.any():
            dones_seen = True
            assert dones.all()
            assert all("terminal_observation" in i and "targets_metrics" in i for i in infos)
    assert dones_seen
    vec.seed(3)
    again = vec.reset()
    vec.seed(3)
    np.testing.assert_array_equal(again, vec.reset())
    PPO("MlpPolicy", vec, n_steps=8, batch_size=16, n_epochs=1, seed=0).learn(32)


def test_team_planners_act_and_coordination_changes_the_plan():
    from hig_env.bench.multi import TeamPlannerPolicy, make_team_policy

    e = make("HomotopicTracking-Multi-Sim3-v0", t_len=20)
    e.reset(seed=2)
    joint = e.core.plan("homotopic", "mcts", 300, 0, 0.8, False)
    coord = e.core.plan("homotopic", "mcts", 300, 0, 0.8, True)
    assert len(joint) == len(coord) == 2
    assert coord[0] == joint[0], "the first robot plans on the whole joint cube"
    for policy in (
        make_team_policy("team-mcts-homotopic", e, iterations=300),
        TeamPlannerPolicy(e, coordinated=False, iterations=300),
    ):
        e.reset(seed=2)
        policy.reset()
        while e.agents:
            e.step(policy.act())
    with pytest.raises(InvalidArgumentError, match="unknown policy"):
        make_team_policy("team-greedy", e)
    with pytest.raises(InvalidArgumentError, match="floor = 2"):
        e.core.plan("homotopic", "mcts", 300, 0, 0.8, True, 2.0)


def test_bench_multi_command_writes_its_records(tmp_path, capsys):
    import json

    from hig_env.__main__ import main

    out = tmp_path / "bench"
    argv = ["bench", "--multi", "2", "2", "--env", "HomotopicTracking-Sim3-v0", "--episodes", "2"]
    argv += ["--iterations", "200", "--no-progress", "--out", str(out)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        assert main(argv) == 0
    text = capsys.readouterr().out
    from hig_env.bench.multi import DEFAULT_MULTI_POLICIES

    for name in DEFAULT_MULTI_POLICIES:
        assert name in text
    assert "bootstrap intervals" in text and "sign-flip" in text
    assert "net of a measurement cost of 0.1 per sensing robot" in text
    meta = json.loads((out / "summary.json").read_text())
    assert (meta["n_robots"], meta["n_targets"]) == (2, 2)
    assert meta["reference"] == DEFAULT_MULTI_POLICIES[0]
    assert [r["policy"] for r in meta["intervals"]] == list(DEFAULT_MULTI_POLICIES)
    assert meta["rates"]["random-at-rate"]["from"] == DEFAULT_MULTI_POLICIES[0]
    rows = (out / "episodes.csv").read_text().splitlines()
    # header, policies x episodes x targets
    assert len(rows) == 1 + len(DEFAULT_MULTI_POLICIES) * 2 * 2
    with pytest.raises(SystemExit):
        main(["bench", "--multi", "2", "2", "--policies", "greedy", "--no-progress"])


def test_multi_bench_summary_is_the_cores():
    from hig_env.bench.multi import TARGET_COLUMNS, run_multi_bench
    from hig_env.summary import summarize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        res = run_multi_bench(
            "sim3", 2, 2, policies=("random",), episodes=4, progress=False, env_kwargs={"t_len": 30}
        )
    (s,) = res.summary()
    rows = res.rows["random"]
    assert (s["episodes"], s["targets"]) == (4, 8)
    ade = np.array([r["ade"] for r in rows])
    ok = np.array([r["success"] for r in rows])
    assert s["success_pct"] == pytest.approx(100 * ok.mean())
    assert s["mean_ade_all"] == pytest.approx(ade.mean())
    # mean_ade is over the successful (episode, target) pairs, as the core's summary
    assert s["mean_ade"] == pytest.approx(ade[ok].mean()) if ok.any() else np.isnan(s["mean_ade"])
    as_episodes = [
        {**r, "wall_time": r["wall"], "true_signature": (), "map_signature": ()} for r in rows
    ]
    core = summarize(as_episodes)
    for key in TARGET_COLUMNS:
        np.testing.assert_equal(s[key], core[key], err_msg=key)
    table = res.table()
    assert "mean_ade [m]" in table and "mean_ade_all [m]" in table


def _reachable(robot: tuple[float, float], node: tuple[float, float, int, float], t: int) -> bool:
    return bool(np.hypot(node[0] - robot[0], node[1] - robot[1]) <= node[2] - t + 1e-9)


def test_keeping_planner_plans_reachable_nodes_and_names_bad_settings():
    e = make("HomotopicTracking-Multi-Sim3-v0", t_len=30, n_targets=3)
    e.reset(seed=4)
    for step in range(12):
        nodes = e.core.plan_keep("trajectory", "mcts", 200, 0, 0.8)
        assert len(nodes) == 2
        for robot, node in zip(e.core.robots, nodes, strict=True):
            if node is not None:
                assert node[2] > e.core.t
                assert _reachable(robot, node, e.core.t), (step, robot, node)
        a = {ag: int(_core_encode(step % 9, step % 3 == 0)) for ag in e.agents}
        e.step(a)
    with pytest.raises(InvalidArgumentError, match="unseen = 0.5"):
        e.core.plan_keep("trajectory", "mcts", 200, 0, 0.8, 0.1, 0.5)
    with pytest.raises(InvalidArgumentError, match="floor = 2"):
        e.core.plan_keep("trajectory", "mcts", 200, 0, 0.8, 2.0)
    with pytest.raises(InvalidArgumentError, match="unseen"):
        from hig_env.bench.multi import TeamPlannerPolicy

        TeamPlannerPolicy(e, allocation="keep", unseen=0.0)


def _core_encode(move: int, sense: bool) -> int:
    from hig_env import _core

    return int(_core.encode_action(move, sense))


def test_keeping_allocation_keeps_more_targets_than_the_sequential_one():
    """Real ATC when the shared data is there (synthetic ATC otherwise): on the same training
    episodes, the keeping allocation detects more (episode, target) pairs after t = 0 than the
    sequential allocation with the same gain, with mean ADE over all targets no worse."""
    from hig_env.bench.multi import run_multi_bench

    kw = data_kwargs("HomotopicTracking-Multi-ATC-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        res = run_multi_bench(
            "atc",
            2,
            3,
            policies=("team-keep-trajectory", "team-mcts-trajectory"),
            episodes=12,  # 36 (episode, target) pairs: 6 episodes tie on synthetic ATC
            seed=2000,
            iterations=500,
            env_kwargs={**kw, "t_len": 60},
            progress=False,
            split="train",
        )
    keep, seq = res.summary()
    assert keep["success_pct"] > seq["success_pct"], (keep, seq)
    assert keep["mean_ade_all"] <= seq["mean_ade_all"], (keep, seq)


def test_random_at_rate_senses_at_the_planner_rate():
    from hig_env.bench.multi import TeamRandomPolicy, run_multi_bench

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        res = run_multi_bench(
            "sim3",
            2,
            2,
            policies=("team-keep-homotopic", "random-at-rate"),
            episodes=3,
            iterations=200,
            env_kwargs={"t_len": 25},
            progress=False,
        )
        steps = 2 * 24 * 3  # robots x steps per episode x episodes
        src, rate = res.rates["random-at-rate"]
        planner = {r["episode"]: r["sensing_actions"] for r in res.rows["team-keep-homotopic"]}
        assert src == "team-keep-homotopic"
        assert rate == pytest.approx(sum(planner.values()) / steps)
        for fixed, want in ((0.0, 0), (1.0, 2 * 24)):
            r = run_multi_bench(
                "sim3",
                2,
                2,
                policies=("random-at-rate",),
                episodes=2,
                env_kwargs={"t_len": 25},
                progress=False,
                rate=fixed,
            )
            assert {x["sensing_actions"] for x in r.rows["random-at-rate"]} == {want}
        with pytest.raises(InvalidArgumentError, match="rate"):
            run_multi_bench("sim3", 2, 2, policies=("random-at-rate",), episodes=1)
    e = make("HomotopicTracking-Multi-Sim3-v0")
    with pytest.raises(InvalidArgumentError, match="rate = 1.5"):
        TeamRandomPolicy(e, rate=1.5)


def test_multi_bench_intervals_match_the_table_and_pair_the_episodes():
    from hig_env import stats
    from hig_env.bench.multi import run_multi_bench

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        res = run_multi_bench(
            "sim3",
            2,
            2,
            policies=("random", "team-keep-homotopic"),
            episodes=5,
            iterations=200,
            env_kwargs={"t_len": 25},
            progress=False,
            reference="team-keep-homotopic",
        )
    assert res.reference_row() == "team-keep-homotopic"
    summary = {s["policy"]: s for s in res.summary()}
    iv = {r["policy"]: r for r in res.intervals()}
    for name, s in summary.items():
        r = iv[name]
        assert r["success"] == pytest.approx(s["success_pct"])
        assert r["ade_all"] == pytest.approx(s["mean_ade_all"])
        assert r["sensing"] == pytest.approx(s["mean_sensing_actions"])
        assert r["ret"] == pytest.approx(s["mean_team_return"])
        for key in ("success", "ade_all", "sensing", "ret"):
            lo, hi = r[f"{key}_ci"]
            assert lo - 1e-9 <= r[key] <= hi + 1e-9, (name, key)
    assert "success_diff" not in iv["team-keep-homotopic"]

    # the paired test is on the per-episode values of the same episodes
    def per_episode(name: str) -> np.ndarray:
        by: dict[int, list[float]] = {}
        for x in res.rows[name]:
            by.setdefault(x["episode"], []).append(x["ade"])
        return np.array([np.mean(by[k]) for k in sorted(by)])

    d, p = stats.paired_test(per_episode("random"), per_episode("team-keep-homotopic"), seed=0)
    assert iv["random"]["ade_all_diff"] == pytest.approx(d)
    assert iv["random"]["ade_all_p"] == pytest.approx(p)
    assert 0.0 < p <= 1.0
    text = res.intervals_table()
    assert "bootstrap" in text and "team-keep-homotopic" in text
    with pytest.raises(InvalidArgumentError, match="reference"):
        from hig_env.bench.multi import multi_intervals

        multi_intervals(res.rows, "greedy")
