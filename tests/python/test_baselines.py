"""The training and evaluation pipeline: ``baselines/train.py`` then ``baselines/evaluate.py``,
and the benchmark's building blocks (tables, sections of RESULTS.md, model loading).

The pipeline test trains PPO for a few thousand steps on Sim3 and checks the files and the
printed table, not a score."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import skip_without_data

import hig_env
from hig_env import bench
from hig_env.errors import DataNotFoundError, InvalidArgumentError, SyntheticDataWarning

REPO = Path(__file__).resolve().parents[2]
SIM3 = "HomotopicTracking-Sim3-v0"


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.pop("HIG_ENV_DATA", None)  # Sim3 data is synthetic in any case
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=240
    )


@pytest.fixture(scope="module")
def sim3_available() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        try:
            bench.make_env(SIM3).close()
        except DataNotFoundError as e:
            skip_without_data(f"no Sim3 data ({e})")


@pytest.mark.timeout(120)
def test_train_then_evaluate_ppo_on_sim3(tmp_path, sim3_available):
    out = tmp_path / "ppo-sim3"
    r = _run(
        [
            os.fspath(REPO / "baselines" / "train.py"),
            "--algo", "ppo",
            "--env", SIM3,
            "--timesteps", "2048",
            "--n-envs", "4",
            "--hyperparams", "n_steps=256", "batch_size=128", "n_epochs=2",
            "--eval-freq", "1024",
            "--eval-episodes", "4",
            "--save-freq", "1024",
            "--seed", "3",
            "--out", os.fspath(out),
        ],
        tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("final_model.zip", "best_model.zip", "evaluations.npz", "config.yml"):
        assert (out / name).is_file(), name
    assert (out / "learning_curve.png").stat().st_size > 10_000
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == [
        "ppo_1024_steps.zip",
        "ppo_2048_steps.zip",
    ]
    ev = np.load(out / "evaluations.npz")
    assert list(ev["timesteps"]) == [1024, 2048] and ev["results"].shape == (2, 4)
    # Monitor rows carry the env's end-of-episode metrics.
    lines = (out / "train.monitor.csv").read_text().splitlines()
    assert lines[1].split(",") == ["r", "l", "t", *bench.EPISODE_METRICS]
    assert len(lines) - 2 == 4 * (2048 // 4 // 99)  # complete 99-step episodes of 4 envs
    cfg = yaml.safe_load((out / "config.yml").read_text())
    assert cfg["hyperparams"]["n_envs"] == 4 and cfg["hyperparams"]["n_steps"] == 256
    assert cfg["seed"] == 3 and cfg["env_kwargs"]["measurement_cost"] == 0.01

    r = _run(
        [
            os.fspath(REPO / "baselines" / "evaluate.py"),
            "--model", os.fspath(out / "final_model.zip"),
            "--env", SIM3,
            "--episodes", "4",
            "--iterations", "300",
            "--no-progress",
        ],
        tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    rows = {line.split()[0]: line.split() for line in r.stdout.splitlines() if line.strip()}
    assert "success" in rows["policy"]
    model_row = f"{out.name}/final_model-det"  # the run folder and file, deterministic
    for name in (model_row, "mcts-homotopic", "mcts-metric", "random"):
        cells = rows[name]
        assert cells[1] == "4", cells  # episodes
        assert 0.0 <= float(cells[2]) <= 100.0  # success %
        assert float(cells[3]) >= 1  # median measurements (t = 0 counts)
    order = [k for k in rows if k in (model_row, "mcts-homotopic", "mcts-metric", "random")]
    assert order[0] == model_row


def test_bench_runs_every_policy_on_the_same_episodes(tmp_path, sim3_available):
    result = bench.run_bench(
        SIM3, policies=["mcts-homotopic", "random"], episodes=3, seed=5, iterations=200,
        progress=False,
    )  # fmt: skip
    a, b = result.records["mcts-homotopic"], result.records["random"]
    assert [(r.seed, r.trajectory) for r in a] == [(5, 0), (6, 1), (7, 2)]
    assert [(r.seed, r.trajectory) for r in b] == [(5, 0), (6, 1), (7, 2)]
    for ra, rb in zip(a, b, strict=True):
        assert ra.true_signature == rb.true_signature
        # The initial measurement at t = 0 is the same for every policy.
        assert ra.measurements[0] == rb.measurements[0] and ra.measurements[0][0] == 0
        # DE(t) read from the final posterior averages to the env's reported ADE.
        assert ra.de.mean() == pytest.approx(ra.ade, rel=1e-9)
        assert len(ra.measurements) == ra.n_measurements
        assert ra.success == any(m[0] > 0 and m[2] is not None for m in ra.measurements)
    paths = bench.write_plots(result, tmp_path) + bench.write_records(result, tmp_path)
    names = {p.name for p in paths}
    assert {"measurements.png", "de_t.png", "sensing_heatmap.png", "heatcube.png"} <= names
    for p in paths:
        assert p.stat().st_size > 0
    assert len((tmp_path / "episodes.csv").read_text().splitlines()) == 1 + 6


def _record(policy, success, n_meas, ade, wall, ret):
    return bench.EpisodeRecord(
        policy=policy,
        episode=0,
        seed=0,
        trajectory=0,
        ret=ret,
        success=success,
        n_measurements=n_meas,
        n_detections=1,
        ade=ade,
        weight_kld=0.0,
        wall_time=wall,
        true_signature="(+1)",
        map_signature="(+1)",
        de=np.zeros(3),
        measurements=[],
    )


def test_summary_against_numpy():
    rng = np.random.default_rng(0)
    n = 25
    succ = rng.random(n) < 0.7
    meas = rng.integers(1, 20, n)
    ade = rng.gamma(2.0, 0.5, n)
    wall = rng.gamma(2.0, 0.01, n)
    ret = rng.normal(size=n)
    recs = [
        _record("p", bool(s), int(m), float(a), float(w), float(r))
        for s, m, a, w, r in zip(succ, meas, ade, wall, ret, strict=True)
    ]
    s = bench.summarize("p", recs)
    assert s["policy"] == "p"
    assert s["episodes"] == n
    assert s["success_pct"] == pytest.approx(100 * succ.sum() / n)
    assert s["median_measurements"] == np.median(meas)
    assert s["mean_ade"] == pytest.approx(ade[succ].mean())
    assert s["mean_ade_all"] == pytest.approx(ade.mean())
    assert s["median_wall_time"] == pytest.approx(np.median(wall))
    assert s["mean_return"] == pytest.approx(ret.mean())
    assert s["class_accuracy_pct"] == pytest.approx(100.0)
    table = bench.format_table([s])
    head, rule, row = table.splitlines()
    assert head.split()[0] == "policy" and set(rule.replace(" ", "")) == {"-"}
    # The header cells are separated by two spaces at least; one cell per column.
    heads = [h.strip() for h in head.split("  ") if h.strip()]
    cells = dict(zip(heads, row.split(), strict=True))
    assert cells["policy"] == "p" and cells["episodes"] == str(n)
    assert float(cells["success %"]) == pytest.approx(100 * succ.sum() / n, abs=0.05)
    assert float(cells["median wall [ms]"]) == pytest.approx(1000 * np.median(wall), abs=0.05)
    assert float(cells["mean_ade [m]"]) == pytest.approx(ade[succ].mean(), abs=0.005)
    assert float(cells["mean_ade_all [m]"]) == pytest.approx(ade.mean(), abs=0.005)
    md = bench.markdown_table([s]).splitlines()
    assert md[0].startswith("| policy |") and md[1].startswith("|---|") and len(md) == 3


def test_episode_plan_covers_every_trajectory_before_repeating():
    plan = bench.episode_plan(7, 3, seed=10)
    assert [p[1] for p in plan] == list(range(10, 17))
    assert [p[2] for p in plan] == [0, 1, 2, 0, 1, 2, 0]
    with pytest.raises(InvalidArgumentError):
        bench.episode_plan(0, 3)


def test_markdown_section_is_replaced_in_place(tmp_path):
    p = tmp_path / "RESULTS.md"
    bench.update_markdown_section(p, "paper-reproduction", "Paper reproduction", "one", "# R\n")
    bench.update_markdown_section(p, "learned-policies", "Learned policies", "two")
    before = p.read_text()
    assert before.startswith("# R\n") and before.index("one") < before.index("two")
    # Someone else's section in between stays as it is.
    p.write_text(before + "\n## Other\n\nhand-written text\n")
    bench.update_markdown_section(p, "paper-reproduction", "Paper reproduction", "uno\nmore")
    text = p.read_text()
    assert "one" not in text and "uno\nmore" in text and "two" in text
    assert "## Other\n\nhand-written text" in text
    assert text.count("## Paper reproduction") == 1
    assert re.search(
        r"<!-- paper-reproduction:begin -->\nuno\nmore\n<!-- paper-reproduction:end", text
    )


def test_policy_names_and_bad_model(tmp_path, sim3_available):
    env = bench.make_env(SIM3)
    assert {f"mcts-{g}" for g in hig_env.GAINS} <= set(bench.POLICY_NAMES)
    for name in bench.POLICY_NAMES:
        assert bench.make_policy(name, env, iterations=10).env is env
    with pytest.raises(InvalidArgumentError, match="unknown policy"):
        bench.make_policy("mcts", env)
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InvalidArgumentError, match="not a PPO"):
        bench.load_model(bad)
    with pytest.raises(InvalidArgumentError, match="does not exist"):
        bench.load_model(tmp_path / "missing.zip")
