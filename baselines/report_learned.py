"""Train (where missing) and evaluate the learned policies, and write the "Learned policies"
section of ``docs/RESULTS.md``.

    python baselines/report_learned.py --runs runs/learned --seeds 0 1 2 \\
        --atc-dir ../shared/data/atc/online-mod_1hz_20121024 --write

Tasks: ``sim3`` (HomotopicTracking-Sim3-v0, synthetic data), ``atc`` (HomotopicTracking-ATC-v0,
synthetic data) and, with ``--atc-dir``, ``atcreal`` (real ATC, trained on hours 9-12, tested on
hours 13-15, linked into folders under ``--runs``; the shared files are only read). For every
task and seed the recipe (``baselines/configs/dagger.yml``, ``train.py --algo dagger``) is run
into ``<runs>/<task>-s<seed>`` unless ``policy.npz`` is there already; with ``--rl`` the
``maskable-ppo`` runs of ``<runs>/<task>-rl-s<seed>`` are evaluated too (RL alone, trained
with ``train.py --algo maskable-ppo`` and the recipe's env arguments).

Evaluation: every policy plays every test trajectory once (``python -m hig_env bench``'s
episodes), the planners beside them, on the recipe's reward (trajectory gain net of 0.1 per
measurement). A seed's score on a metric is its bench value; the IQM over seeds and its 95 %
stratified bootstrap interval come from :func:`hig_env.stats.iqm_ci`. The bounds checked are
those of the recipe's target: success at least the planner's minus 2 points, median
measurements at most the planner's, mean ADE at most 1.1 times the planner's, mean return at
least the planner's (the planner: ``mcts-trajectory``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from hig_env import bench, stats

REPO = Path(__file__).resolve().parents[1]
PLANNERS = ("mcts-trajectory", "mcts-homotopic", "mcts-metric", "greedy", "random")
REFERENCE = "mcts-trajectory"
TASKS = {
    "sim3": ("HomotopicTracking-Sim3-v0", "synthetic Sim3"),
    "atc": ("HomotopicTracking-ATC-v0", "synthetic ATC"),
    "atcreal": ("HomotopicTracking-ATC-v0", "real ATC, train hours 9-12, test 13-15"),
}
#: ``(summary key, label, better)`` of the metrics reported per seed.
METRICS = (
    ("success_pct", "success %", "max"),
    ("median_measurements", "median meas.", "min"),
    ("mean_ade", "mean_ade [m]", "min"),
    ("mean_return", "mean return", "max"),
)


def hour_folders(atc_dir: Path, root: Path) -> tuple[Path, Path]:
    """Folders of links to the training (9-12) and test (13-15) hour files."""
    from hig_env.atc_hours import hour_files, link_folder

    train, test = root / "atc-hours" / "train", root / "atc-hours" / "test"
    if not train.is_dir():
        link_folder(hour_files(atc_dir, range(9, 13)), train)
    if not test.is_dir():
        link_folder(hour_files(atc_dir, range(13, 16)), test)
    return train, test


def data_kwargs(task: str, folders: tuple[Path, Path] | None) -> dict[str, Any]:
    if task != "atcreal":
        return {}
    assert folders is not None
    return {"data_dir": os.fspath(folders[0]), "test_data_dir": os.fspath(folders[1])}


def train_run(task: str, seed: int, out: Path, data: dict[str, Any]) -> None:
    """``train.py --algo dagger`` into ``out`` (skipped when ``policy.npz`` exists)."""
    if (out / "policy.npz").exists():
        return
    env_id = TASKS[task][0]
    cmd = [sys.executable, os.fspath(REPO / "baselines" / "train.py"), "--algo", "dagger"]
    cmd += ["--env", env_id, "--seed", str(seed), "--out", os.fspath(out)]
    if data:
        cmd += ["--env-kwargs", *(f"{k}={v}" for k, v in data.items())]
    print("running", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def evaluate(task: str, models: list[Path], data: dict[str, Any]) -> bench.BenchResult:
    env_id = TASKS[task][0]
    kw = {"reward_mode": "trajectory", "measurement_cost": 0.1, **data}
    return bench.run_bench(
        env_id, policies=PLANNERS, models=models, learned=[], env_kwargs=kw, progress=False
    )


def _row_values(summary: dict[str, Any]) -> dict[str, float]:
    return {k: float(summary[k]) for k, _, _ in METRICS}


def _fmt(v: float, key: str) -> str:
    return f"{v:.1f}" if key in ("success_pct", "median_measurements") else f"{v:.3f}"


def aggregate(per_seed: list[dict[str, float]]) -> dict[str, tuple[float, float, float]]:
    """IQM over seeds and its stratified bootstrap interval, per metric."""
    return {k: stats.iqm_ci(np.array([[s[k]] for s in per_seed]), seed=0) for k, _, _ in METRICS}


def bounds(agg: dict[str, tuple[float, float, float]], ref: dict[str, float]) -> dict[str, bool]:
    return {
        "success_pct": agg["success_pct"][0] >= ref["success_pct"] - 2.0,
        "median_measurements": agg["median_measurements"][0] <= ref["median_measurements"],
        "mean_ade": agg["mean_ade"][0] <= 1.1 * ref["mean_ade"],
        "mean_return": agg["mean_return"][0] >= ref["mean_return"],
    }


def planner_validation_return(task: str, seed: int, n: int, data: dict[str, Any]) -> float:
    """Mean return of ``mcts-trajectory`` on a training seed's validation episodes (the
    training split, :func:`hig_env.imitation.train_dagger`'s validation seeds)."""
    import warnings

    import gymnasium as gym

    from hig_env.errors import SyntheticDataWarning
    from hig_env.imitation import episode_seeds
    from hig_env.policies import MCTSPolicy, run_episode

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        kw = {"reward_mode": "trajectory", "measurement_cost": 0.1, **data}
        env = gym.make(TASKS[task][0], split="train", **kw)
    pol = MCTSPolicy(env, gain="trajectory")
    return float(np.mean([run_episode(env, pol, seed=s)[0] for s in episode_seeds(seed, -1, n)]))


def learning_curve(task: str, runs: Path, seeds: list[int], data: dict[str, Any]) -> Path | None:
    """``docs/img/learning_curve_dagger_<task>.png``: the validation return after every round
    (labelled states on the x axis), the mean over seeds with the 95 % bootstrap band over
    seeds, and the planner's return on the same validation episodes as a reference line."""
    logs = []
    for s in seeds:
        f = runs / f"{task}-s{s}" / "rounds.json"
        if not f.exists():
            return None
        logs.append(json.loads(f.read_text())["rounds"])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_rounds = min(len(x) for x in logs)
    ret = np.array([[r["val_return"] for r in x[:n_rounds]] for x in logs])
    samples = np.mean([[r["samples"] for r in x[:n_rounds]] for x in logs], axis=0)
    band = np.array([stats.bootstrap_ci(ret[:, k]) for k in range(n_rounds)])
    import yaml

    cfg = yaml.safe_load((runs / f"{task}-s{seeds[0]}" / "config.yml").read_text())
    n_val = int(cfg["hyperparams"]["val_episodes"])
    ref = np.mean([planner_validation_return(task, s, n_val, data) for s in seeds])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(samples, ret.mean(axis=0), "o-", label=f"recipe, mean of {len(seeds)} seeds")
    ax.fill_between(samples, band[:, 0], band[:, 1], alpha=0.25, label="95 % bootstrap band")
    ax.axhline(ref, color="k", ls="--", label="mcts-trajectory")
    ax.set_xlabel("labelled states (round 0: demonstrations; then DAgger rounds)")
    ax.set_ylabel("validation return")
    ax.set_title(TASKS[task][1])
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = REPO / "docs" / "img" / f"learning_curve_dagger_{task}.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def task_block(task: str, runs: Path, seeds: list[int], data: dict[str, Any], rl: bool) -> str:
    variants = {"recipe (BC + DAgger)": "policy.npz", "imitation alone (BC)": "bc.npz"}
    models: dict[str, list[Path]] = {
        name: [runs / f"{task}-s{s}" / f for s in seeds] for name, f in variants.items()
    }
    if rl:
        models["RL alone (MaskablePPO)"] = [
            runs / f"{task}-rl-s{s}" / "final_model.zip" for s in seeds
        ]
    models = {k: v for k, v in models.items() if all(p.exists() for p in v)}
    flat = [p for ps in models.values() for p in ps]
    # Rows are named by file stem or run folder: evaluate each variant's seeds together.
    res = evaluate(task, flat, data)
    summ = {r["policy"]: r for r in res.summary()}
    learned_names = [n for n in res.records if n not in PLANNERS]
    per_variant: dict[str, list[dict[str, float]]] = {}
    i = 0
    for name, paths in models.items():
        per_variant[name] = [_row_values(summ[learned_names[i + j]]) for j in range(len(paths))]
        i += len(paths)
    ref = _row_values(summ[REFERENCE])
    n = len(res.records[REFERENCE])
    lines = [
        f"### {TASKS[task][1]} (`{TASKS[task][0]}`, {res.data_source} data)",
        "",
        f"{n} test episodes (every test trajectory once, seeds 0..{n - 1}), every row on the "
        "same episodes; the return is the trajectory reward net of 0.1 per measurement. "
        "Learned rows: IQM over the seeds with the 95 % stratified bootstrap interval; the "
        "deterministic policy (`-det`).",
        "",
        "| policy | seeds | " + " | ".join(label for _, label, _ in METRICS) + " | bounds met |",
        "|---|---|" + "---|" * len(METRICS) + "---|",
    ]
    for name, vals in per_variant.items():
        agg = aggregate(vals)
        ok = bounds(agg, ref)
        cells = [
            f"{_fmt(agg[k][0], k)} [{_fmt(agg[k][1], k)}, {_fmt(agg[k][2], k)}]"
            for k, _, _ in METRICS
        ]
        met = ", ".join(lab for (k, lab, _) in METRICS if ok[k]) or "none"
        lines.append(f"| {name} | {len(vals)} | " + " | ".join(cells) + f" | {met} |")
        for s, v in zip(seeds, vals, strict=True):
            cells = [_fmt(v[k], k) for k, _, _ in METRICS]
            lines.append(f"| &nbsp; seed {s} | 1 | " + " | ".join(cells) + " | |")
    for p in PLANNERS:
        v = _row_values(summ[p])
        lines.append(f"| {p} | - | " + " | ".join(_fmt(v[k], k) for k, _, _ in METRICS) + " | |")
    times = []
    for s in seeds:
        f = runs / f"{task}-s{s}" / "rounds.json"
        if f.exists():
            times.append(json.loads(f.read_text())["seconds"] / 60)
    if times:
        lines += [
            "",
            f"Training wall time per seed: {', '.join(f'{t:.1f}' for t in times)} min "
            "(two trainings shared the 2 cores).",
        ]
    curve = learning_curve(task, runs, seeds, data)
    if curve is not None:
        lines += ["", f"![learning curve](img/{curve.name})"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--runs", type=Path, default=Path("runs/learned"))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--atc-dir", type=Path, default=None, help="folder of the hourly ATC files")
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    p.add_argument("--rl", action="store_true", help="evaluate the RL-alone runs too")
    p.add_argument("--no-train", action="store_true", help="only evaluate existing runs")
    p.add_argument("--write", action="store_true", help="write docs/RESULTS.md")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    folders = hour_folders(a.atc_dir, a.runs) if a.atc_dir else None
    tasks = [t for t in a.tasks if t != "atcreal" or folders is not None]
    blocks = []
    for task in tasks:
        data = data_kwargs(task, folders)
        if not a.no_train:
            for s in a.seeds:
                train_run(task, s, a.runs / f"{task}-s{s}", data)
        blocks.append(task_block(task, a.runs, a.seeds, data, a.rl))
        print(blocks[-1], flush=True)
    cmd = " ".join(
        ["python", "baselines/report_learned.py", *(argv if argv is not None else sys.argv[1:])]
    )
    commit = subprocess.run(
        ["git", "-C", os.fspath(REPO), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    date = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    head = (
        f"Generated by `{cmd}` at commit `{commit}` on {date} ({os.cpu_count()} cores, "
        f"Python {platform.python_version()}; evaluation {time.perf_counter() - t0:.0f} s)."
    )
    body = "\n\n".join([head, *blocks])
    if a.write:
        bench.update_markdown_section(
            REPO / "docs" / "RESULTS.md",
            "learned-policies",
            "Learned policies",
            body,
            bench.RESULTS_PREAMBLE,
        )
        print("updated the 'Learned policies' section of docs/RESULTS.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
