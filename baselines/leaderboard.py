"""Every env id on one leaderboard: the planners, greedy, random and the learned policies on
each id's test split, written to the "Leaderboard" section of ``docs/RESULTS.md``.

    python baselines/leaderboard.py --runs runs --out runs/leaderboard \\
        --atc-dir ../shared/data/atc/online-mod_1hz_20121024 --write

Boards: the seven ids on the data each builds itself (synthetic pedestrians), and with
``--atc-dir`` ``ATC-real`` (``HomotopicTracking-ATC-v0`` trained on the real hours 9-12 and
tested on hours 13-15, linked into folders under ``--out``; the shared files are only read).
On every board each policy plays every test trajectory once (the ``bench`` episodes), every
row on the same episodes, with the recipe's reward (the trajectory gain net of 0.1 per
measurement). Learned rows:

* ``imitation``: the packaged policies of the id (``hig_env/weights/``, trained by
  ``train.py --algo dagger``; on ``ATC-real`` those trained on synthetic ATC whose
  observation means the same on the real data, the ranked view: the bench leaves out the
  others, saying why), and the runs ``<runs>/dagger-<id>-s<seed>/policy.npz``;
* ``imitation + RL``: ``<runs>/finetune-<id>-s<seed>/policy.npz``;
* ``RL alone``: ``<runs>/rl-<id>-s<seed>/final_model.zip``.

A variant's value is the IQM over its seeds with the 95 % stratified bootstrap interval
(:func:`hig_env.stats.iqm_ci`; one seed: the value itself); the bounds checked against
``mcts-trajectory`` on the same episodes are success at least the planner's minus 2 points,
median measurements at most the planner's, mean ADE (successful and all episodes) at most 1.1
times the planner's, and mean return at least the planner's. Each board's bench result is
kept in ``<out>/<board>.json`` and reused unless ``--fresh``, so the boards can be run apart.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from hig_env import bench, stats
from hig_env.bench.learned import same_env_id
from hig_env.bench.report import intervals

REPO = Path(__file__).resolve().parents[1]
IDS = ("ATC", "THOR", "Sim3", "Sim4", "Sim5", "Sim6", "Sim7")
PLANNERS = ("mcts-trajectory", "mcts-homotopic", "mcts-metric", "greedy", "random")
REFERENCE = "mcts-trajectory"
#: ``(summary key, label)`` of the columns.
METRICS = (
    ("success_pct", "success %"),
    ("median_measurements", "median meas."),
    ("mean_ade", "mean_ade [m]"),
    ("mean_ade_all", "mean_ade_all [m]"),
    ("mean_return", "mean return"),
)
VARIANTS = (
    ("imitation", "dagger", "policy.npz"),
    ("imitation + RL", "finetune", "policy.npz"),
    ("RL alone", "rl", "final_model.zip"),
)
REWARD = {"reward_mode": "trajectory", "measurement_cost": 0.1}


def hour_folders(atc_dir: Path, root: Path) -> dict[str, str]:
    """The env arguments of the real-ATC board: links to hours 9-12 (training) and 13-15."""
    from hig_env.atc_hours import hour_files, link_folder

    train, test = root / "atc-hours" / "train" / "atc", root / "atc-hours" / "test" / "atc"
    if not train.is_dir():
        link_folder(hour_files(atc_dir, range(9, 13)), train)
    if not test.is_dir():
        link_folder(hour_files(atc_dir, range(13, 16)), test)
    return {"data_dir": os.fspath(train.parent), "test_data_dir": os.fspath(test.parent)}


def learned_models(board: str, runs: Path) -> dict[str, list[Path | str]]:
    """The learned policies of a board by variant (a packaged policy by its name)."""
    from hig_env.mlp import load_weights, packaged_policies

    scene = board.removesuffix("-real")
    env_id = f"HomotopicTracking-{scene}-v0"
    out: dict[str, list[Path | str]] = {}
    for label, prefix, file in VARIANTS:
        paths: list[Path | str] = sorted(
            p / file for p in runs.glob(f"{prefix}-{board.lower()}-s*") if (p / file).is_file()
        )
        if label == "imitation":
            for name, path in packaged_policies().items():
                if same_env_id(str(load_weights(path).meta.get("env_id", "")), env_id):
                    out[f"imitation, packaged {name}"] = [name]
        if paths:
            out[label] = paths
    return out


def run_board(
    board: str, runs: Path, data: dict[str, str], workers: int | None, episodes: int | None
) -> dict:
    """The bench of one board: summary rows, intervals and the rows of each variant."""
    scene = board.removesuffix("-real")
    env_id = f"HomotopicTracking-{scene}-v0"
    models = learned_models(board, runs)
    files = [m for ms in models.values() for m in ms if not isinstance(m, str)]
    t0 = time.perf_counter()
    res = bench.run_bench(
        env_id,
        policies=PLANNERS,
        episodes=episodes,
        models=files,
        learned=None,  # every packaged policy of the id that can play the board's data
        env_kwargs={**REWARD, **data},
        progress=False,
        workers=workers,
    )

    def row(m: Path | str) -> str:  # the bench's name of a learned row
        return f"{m}-det" if isinstance(m, str) else f"{m.resolve().parent.name}/{m.stem}-det"

    variant_rows = {
        label: [row(m) for m in ms if row(m) in res.records] for label, ms in models.items()
    }
    variant_rows = {k: v for k, v in variant_rows.items() if v}
    return {
        "board": board,
        "env_id": env_id,
        "data_source": res.data_source,
        "episodes": len(res.records[REFERENCE]),
        "seconds": time.perf_counter() - t0,
        "summary": {r["policy"]: r for r in res.summary()},
        "intervals": {r["policy"]: r for r in intervals(res.records, REFERENCE)},
        "variants": variant_rows,
    }


def repo_relative(arg: str) -> str:
    """An absolute path as a path relative to the repository (``../x`` beside it)."""
    p = Path(arg)
    if not p.is_absolute():
        return arg
    for base, prefix in ((REPO, ""), (REPO.parent, "../")):
        try:
            return prefix + os.fspath(p.relative_to(base))
        except ValueError:
            continue
    return arg


def _fmt(v: float, key: str) -> str:
    return f"{v:.1f}" if key in ("success_pct", "median_measurements") else f"{v:.3f}"


def bounds(v: dict[str, float], ref: dict[str, float]) -> list[str]:
    """The labels of the bounds ``v`` meets against the planner's ``ref``."""
    ok = {
        "success_pct": v["success_pct"] >= ref["success_pct"] - 2.0,
        "median_measurements": v["median_measurements"] <= ref["median_measurements"],
        "mean_ade": v["mean_ade"] <= 1.1 * ref["mean_ade"],
        "mean_ade_all": v["mean_ade_all"] <= 1.1 * ref["mean_ade_all"],
        "mean_return": v["mean_return"] >= ref["mean_return"],
    }
    return [label for key, label in METRICS if ok[key]]


def board_block(r: dict) -> str:
    """The Markdown of one board."""
    summ, ivs = r["summary"], r["intervals"]
    ref = {k: float(summ[REFERENCE][k]) for k, _ in METRICS}
    head = "| policy | seeds | " + " | ".join(label for _, label in METRICS)
    head += " | return - ref (p) | meas. - ref (p) | bounds met |"
    lines = [
        f"### {r['board']} (`{r['env_id']}`, {r['data_source']} data, {r['episodes']} test "
        "episodes)",
        "",
        head,
        "|---|---|" + "---|" * len(METRICS) + "---|---|---|",
    ]
    for label, rows in r["variants"].items():
        per_seed = [{k: float(summ[n][k]) for k, _ in METRICS} for n in rows]
        agg = {k: stats.iqm_ci(np.array([[s[k]] for s in per_seed]), seed=0) for k, _ in METRICS}
        cells = [
            _fmt(agg[k][0], k)
            if len(rows) == 1
            else f"{_fmt(agg[k][0], k)} [{_fmt(agg[k][1], k)}, {_fmt(agg[k][2], k)}]"
            for k, _ in METRICS
        ]
        met = bounds({k: agg[k][0] for k, _ in METRICS}, ref)
        tests = "-", "-"
        if len(rows) == 1:
            iv = ivs[rows[0]]
            tests = (
                f"{iv['ret_diff']:+.2f} ({iv['ret_p']:.3f})",
                f"{iv['n_measurements_diff']:+.1f} ({iv['n_measurements_p']:.3f})",
            )
        name = f"{label} (`{rows[0]}`)" if len(rows) == 1 else label
        lines.append(
            f"| {name} | {len(rows)} | "
            + " | ".join(cells)
            + f" | {tests[0]} | {tests[1]} | {len(met)}/5: {', '.join(met) or 'none'} |"
        )
    for p in PLANNERS:
        iv = ivs[p]
        cells = [_fmt(float(summ[p][k]), k) for k, _ in METRICS]
        tests = (
            ("-", "-")
            if p == REFERENCE
            else (
                f"{iv['ret_diff']:+.2f} ({iv['ret_p']:.3f})",
                f"{iv['n_measurements_diff']:+.1f} ({iv['n_measurements_p']:.3f})",
            )
        )
        lines.append(f"| {p} | - | " + " | ".join(cells) + f" | {tests[0]} | {tests[1]} | |")
    return "\n".join(lines)


def summary_lines(results: list[dict]) -> list[str]:
    """One generated sentence per board: how each learned variant fares against the planner."""
    lines = []
    for r in results:
        summ, ivs = r["summary"], r["intervals"]
        ref = {k: float(summ[REFERENCE][k]) for k, _ in METRICS}
        for label, rows in r["variants"].items():
            if len(rows) != 1:
                continue
            v = {k: float(summ[rows[0]][k]) for k, _ in METRICS}
            met = bounds(v, ref)
            iv = ivs[rows[0]]
            lines.append(
                f"- {r['board']}, {label} (`{rows[0]}`): {len(met)} of 5 bounds; return "
                f"{v['mean_return']:.2f} against the planner's {ref['mean_return']:.2f} "
                f"(paired p = {iv['ret_p']:.3f}), success {v['success_pct']:.1f} % against "
                f"{ref['success_pct']:.1f} %, median measurements {v['median_measurements']:g} "
                f"against {ref['median_measurements']:g}."
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--runs", type=Path, default=Path("runs"), help="folder of trained runs")
    p.add_argument("--out", type=Path, default=Path("runs/leaderboard"), help="board results")
    p.add_argument("--atc-dir", type=Path, default=None, help="folder of the hourly ATC files")
    p.add_argument("--boards", nargs="+", default=None, help="boards to run (default: all)")
    p.add_argument("--workers", type=int, default=None, help="bench worker processes")
    p.add_argument("--episodes", type=int, default=None, help="episodes (default: every test one)")
    p.add_argument("--fresh", action="store_true", help="rerun boards with a kept result")
    p.add_argument("--write", action="store_true", help="write docs/RESULTS.md")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    boards = [*IDS, *(["ATC-real"] if a.atc_dir else [])]
    chosen = a.boards or boards
    blocks, results = [], []
    for board in boards:
        kept = a.out / f"{board}.json"
        if board in chosen and (a.fresh or not kept.is_file()):
            data = hour_folders(a.atc_dir, a.out) if board == "ATC-real" else {}
            r = run_board(board, a.runs, data, a.workers, a.episodes)
            kept.write_text(json.dumps(r, indent=1, default=float) + "\n")
            print(f"{board}: {r['episodes']} episodes in {r['seconds']:.0f} s", flush=True)
        if kept.is_file():
            results.append(json.loads(kept.read_text()))
            blocks.append(board_block(results[-1]))
            print(blocks[-1], flush=True)
    commit = subprocess.run(
        ["git", "-C", os.fspath(REPO), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    cmd = "python baselines/leaderboard.py " + " ".join(
        map(repo_relative, argv if argv is not None else sys.argv[1:])
    )
    head = (
        f"Generated by `{cmd.strip()}` at commit `{commit}`. Every row of a board plays the same "
        "test episodes; the return is the trajectory reward net of 0.1 per measurement; the "
        "paired tests are against `mcts-trajectory` (return: mean difference, sign-flip test; "
        "measurements: median difference, sign test). The bounds: success >= the planner's - 2 "
        "points, median measurements <= the planner's, both mean ADEs <= 1.1 x the planner's, "
        "return >= the planner's."
    )
    if a.write:
        bench.update_markdown_section(
            REPO / "docs" / "RESULTS.md",
            "leaderboard",
            "Leaderboard",
            "\n\n".join([head, "\n".join(summary_lines(results)), *blocks]),
            bench.RESULTS_PREAMBLE,
        )
        print("updated the 'Leaderboard' section of docs/RESULTS.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
