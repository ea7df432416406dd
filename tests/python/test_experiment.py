"""The tracking experiment on real ATC data, checked against independent NumPy/SciPy
recomputations of its metrics from the recorded measurements."""

from __future__ import annotations

import csv
import statistics

import numpy as np
import pytest
from conftest import skip_without_data
from scipy.special import logsumexp

import hig_env
from hig_env import datasets
from hig_env.errors import CacheWarning, InvalidArgumentError
from hig_env.experiment import fit_model, planner_ratios, run_experiment, summarize

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")

COMPARE = ("exact", "mcts", "mcts-paper")
TIMING = ("wall_time", "eval_time", "heatcube_seconds", "plan_seconds")


@pytest.fixture(scope="module")
def atc_dir(shared_data, tmp_path_factory):
    path = shared_data / "atc"
    if not path.is_dir():
        skip_without_data(f"ATC data folder {path} is absent")
    return str(path)


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HIG_ENV_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def atc_runs(atc_dir, tmp_path_factory):
    cache_dir = tmp_path_factory.mktemp("models")
    runs = {
        gain: run_experiment(
            "atc",
            gain=gain,
            planner="mcts",
            episodes=4,
            seed=3,
            data_dir=atc_dir,
            compare=COMPARE,
            cache=cache_dir,
        )
        for gain in ("homotopic", "metric")
    }
    train = datasets.load("atc", split="train", data_dir=atc_dir)
    test = datasets.load("atc", split="test", data_dir=atc_dir)
    model = fit_model(train, cache=cache_dir)
    return runs, model, test


def kl_gauss2(m1, s1, m2, s2):
    inv2 = np.linalg.inv(s2)
    d = m2 - m1
    return 0.5 * (
        np.trace(inv2 @ s1) + d @ inv2 @ d - 2.0 + np.log(np.linalg.det(s2) / np.linalg.det(s1))
    )


def variational(fw, fm, fs, gw, gm, gs):
    """Hershey-Olsen D_var(f || g) of two planar mixtures (eq. 16)."""
    fw = fw / fw.sum()
    gw = gw / gw.sum()
    total = 0.0
    for a in range(len(fw)):
        num = logsumexp(
            [np.log(fw[b]) - kl_gauss2(fm[a], fs[a], fm[b], fs[b]) for b in range(len(fw))]
        )
        den = logsumexp(
            [np.log(gw[b]) - kl_gauss2(fm[a], fs[a], gm[b], gs[b]) for b in range(len(gw))]
        )
        total += fw[a] * (num - den)
    return total


def test_episode_records_and_metrics_match_numpy_oracles(atc_runs):
    runs, model, test = atc_runs
    scene = hig_env.Scene.builtin("atc")
    n_checked = 0
    for gain, results in runs.items():
        assert len(results) == 4
        assert [r["index"] for r in results] == sorted(r["index"] for r in results)
        for r in results:
            assert r["gain"] == gain and r["scene"] == "atc" and r["data_source"] == "real"
            y = test.trajectories[r["index"]]
            t = np.asarray(r["measurement_t"])
            det = np.asarray(r["detected"])
            assert r["n_measurements"] == len(t) == r["n_replans"] + 1
            assert r["n_detections"] == int(det.sum())
            assert r["success"] == bool(det[1:].any())
            assert t[0] == 0 and np.all(np.diff(t) > 0)
            assert r["seed"] == hig_env._core.episode_seed(3, r["index"])
            np.testing.assert_allclose(r["measurement_robot"][0], y[0] + 0.01)
            assert tuple(r["true_signature"]) == tuple(scene.signature(y, reduced=True))
            # Replaying the recorded measurements in a fresh belief gives the recorded weights,
            # and DE(t) from its posterior means.
            b = hig_env.Belief(model)
            for k in range(len(t)):
                z = None if not det[k] else r["measurement_z"][k]
                b.update(r["measurement_robot"][k], int(t[k]), z)
                np.testing.assert_allclose(b.weights, r["weights"][k], rtol=1e-12, atol=1e-300)
            w = b.weights
            c = int(np.argmax(w))
            assert c == r["map_component"]
            cls = model.classes[int(model.component_class[c])]
            assert tuple(r["map_signature"]) == tuple(cls)
            mu = b.posterior_means()
            de = np.linalg.norm(y - mu[c], axis=1)
            np.testing.assert_allclose(r["de"], de, rtol=1e-9, atol=1e-9)
            assert r["ade"] == pytest.approx(de.mean(), rel=1e-9)
            # The ground truth: the model conditioned on every point from on top of the target.
            gt = hig_env.Belief(model)
            for k in range(len(y)):
                gt.update(y[k], k, y[k])
            pw = gt.weights
            kld = [
                float(np.sum(pw * (np.log(pw + 1e-20) - np.log(np.asarray(q) + 1e-20))))
                for q in r["weights"]
            ]
            np.testing.assert_allclose(r["weight_kld"], kld, rtol=1e-9, atol=1e-9)
            assert np.isfinite(r["variational_divergence"])
            n_checked += 1
            # The exact planner's return bounds every MCTS return at every replanning.
            cmp = np.asarray(r["replan_compared"])
            assert cmp.shape == (r["n_replans"], 3)
            if cmp.size:
                assert np.all(cmp[:, 0] >= cmp[:, 1] - 1e-9)
                assert np.all(cmp[:, 0] >= cmp[:, 2] - 1e-9)
                np.testing.assert_allclose(cmp[:, 1], r["replan_value"])
            path = np.asarray(r["robot_path"])
            assert len(path) == t[-1] + 1
            assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= 1.0 + 1e-9)
            np.testing.assert_allclose(path[t], r["measurement_robot"])
    assert n_checked == 8


def test_variational_divergence_matches_numpy(atc_runs):
    runs, model, test = atc_runs
    r = runs["metric"][0]
    y = test.trajectories[r["index"]]
    b = hig_env.Belief(model)
    for k, tk in enumerate(r["measurement_t"]):
        z = r["measurement_z"][k] if r["detected"][k] else None
        b.update(r["measurement_robot"][k], int(tk), z)
    gt = hig_env.Belief(model)
    for k in range(len(y)):
        gt.update(y[k], k, y[k])
    pw, w = gt.weights, b.weights
    gm, gc = gt.posterior_means(), gt.posterior_covariances()
    fm, fc = b.posterior_means(), b.posterior_covariances()
    fk, gk = pw > 0, w > 0
    dv = np.mean(
        [
            variational(pw[fk], gm[fk, s], gc[fk, s], w[gk], fm[gk, s], fc[gk, s])
            for s in range(len(y))
        ]
    )
    assert r["variational_divergence"] == pytest.approx(dv, rel=1e-7)


def test_summary_and_planner_ratios(atc_runs):
    runs, _, _ = atc_runs
    for results in runs.values():
        s = summarize(results)
        ok = [r for r in results if r["success"]]
        assert s["episodes"] == len(results)
        assert s["success_pct"] == pytest.approx(100.0 * len(ok) / len(results))
        assert s["median_measurements"] == statistics.median(r["n_measurements"] for r in results)
        if ok:
            assert s["mean_ade"] == pytest.approx(statistics.fmean(r["ade"] for r in ok))
        assert s["mean_ade_all"] == pytest.approx(statistics.fmean(r["ade"] for r in results))
        assert s["median_wall_time"] == pytest.approx(
            statistics.median(r["wall_time"] for r in results)
        )
        q = planner_ratios(results)
        assert set(q) == {"mcts", "mcts-paper"}
        for v in q.values():
            assert v["min"] <= v["mean"] <= 1.0 + 1e-12
            assert 0.0 <= v["share_95"] <= 100.0
    with pytest.raises(InvalidArgumentError):
        summarize([])


def strip(results):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in results]


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(strip(a), strip(b), strict=True):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], np.ndarray):
                np.testing.assert_array_equal(x[k], y[k])
            else:
                assert x[k] == y[k] or (x[k] != x[k] and y[k] != y[k]), k


def test_runs_are_reproducible_and_subsets_consistent(atc_dir, tmp_path):
    kw = dict(data_dir=atc_dir, cache=tmp_path, ground_truth=False, gain="metric")
    a = run_experiment("atc", episodes=3, seed=8, **kw)
    b = run_experiment("atc", episodes=3, seed=8, **kw)
    same(a, b)
    # The same trajectory run alone, with the experiment's seed, gives the same episode.
    train = datasets.load("atc", split="train", data_dir=atc_dir)
    test = datasets.load("atc", split="test", data_dir=atc_dir)
    model = fit_model(train, cache=tmp_path)
    one = hig_env._core.run_episodes(
        model, test.trajectories, [a[1]["index"]], gain="metric", seed=8, ground_truth=False
    )
    np.testing.assert_array_equal(one[0]["measurement_z"], a[1]["measurement_z"])
    c = run_experiment("atc", episodes=3, seed=9, **kw)
    assert [r["index"] for r in c] != [r["index"] for r in a] or any(
        not np.array_equal(x["measurement_z"], y["measurement_z"], equal_nan=True)
        for x, y in zip(a, c, strict=True)
    )


def test_model_cache_round_trips_and_survives_corruption(atc_dir, tmp_path):
    train = datasets.load("atc", split="train", data_dir=atc_dir)
    m1 = fit_model(train, cache=tmp_path)
    files = list((tmp_path / "models").glob("atc-*.bin"))
    assert len(files) == 1
    m2 = fit_model(train, cache=tmp_path)
    np.testing.assert_array_equal(m1.weights, m2.weights)
    np.testing.assert_array_equal(m1.means, m2.means)
    files[0].write_bytes(b"garbage")
    with pytest.warns(CacheWarning, match=str(files[0])):
        m3 = fit_model(train, cache=tmp_path)
    np.testing.assert_array_equal(m1.means, m3.means)
    # Other settings are another entry.
    fit_model(train, n_components=2, cache=tmp_path)
    assert len(list((tmp_path / "models").glob("atc-*.bin"))) == 2


def test_bad_arguments(atc_dir, tmp_path):
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", gain="entropy", data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", planner="greedy", data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", variant="fast", data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", episodes=0, data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", episodes=10_000, data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", episodes=1, threshold=2.0, data_dir=atc_dir, cache=tmp_path)
    with pytest.raises(InvalidArgumentError):
        run_experiment("atc", episodes=1, compare=("beam",), data_dir=atc_dir, cache=tmp_path)


def test_command_line_prints_the_summary(atc_dir, cache, capsys, tmp_path):
    from hig_env.__main__ import main

    out_json = tmp_path / "res.json"
    rc = main(
        [
            "experiment",
            "--scene",
            "atc",
            "--gain",
            "homotopic",
            "metric",
            "--planner",
            "exact",
            "--episodes",
            "2",
            "--data-dir",
            atc_dir,
            "--compare",
            "--json",
            str(out_json),
            "--out",
            str(tmp_path / "exp"),
            "--no-progress",
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "exact-homotopic@experiment" in out and "exact-metric@experiment" in out
    assert "exact-homotopic@experiment: mcts-paper / exact over" in out
    assert "success %" in out and "median meas." in out
    assert "mcts-paper / exact" in out
    import json

    lines = out_json.read_text().splitlines()  # JSON Lines: one episode a line
    assert len(lines) == 4 and all(json.loads(x)["planner"] == "exact" for x in lines)
    with open(tmp_path / "exp" / "episodes.csv") as f:
        policies = {r["policy"] for r in csv.DictReader(f)}
    assert policies == {"exact-homotopic@experiment", "exact-metric@experiment"}


def test_test_trajectories_from_other_files(atc_dir, tmp_path):
    folder = f"{atc_dir}/online-mod_1hz_20121024"
    train_file, test_file = f"{folder}/atc-1024-10_train.csv", f"{folder}/atc-1024-12_test.csv"
    res = run_experiment(
        "atc",
        episodes=2,
        data_dir=train_file,
        test_data_dir=test_file,
        ground_truth=False,
        cache=tmp_path,
    )
    test = datasets.load("atc", split="test", data_dir=train_file, test_data_dir=test_file)
    for r in res:
        y = test.trajectories[r["index"]]
        np.testing.assert_allclose(r["measurement_robot"][0], y[0] + 0.01)
        assert r["weight_kld"].size == 0 and np.isnan(r["variational_divergence"])
