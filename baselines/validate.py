"""Validate the gains on real ATC data split by hour: train on some hours, test on others.

    python baselines/validate.py --atc-dir ../shared/data/atc/online-mod_1hz_20121024

The protocol used for every modelling choice of the gains (docs/DESIGN.md section 8.4): the
model is fitted on the tracks of the training hours (default 9-12) and every track of the test
hours (default 13-15) is tracked once with the paper's protocol, with the empty class ``()``
left out and kept. Each hour's files (``atc-1024-<hour>_test.csv`` and, where present,
``atc-1024-<hour>_train.csv``) are linked into a temporary folder outside the repository, one
for the training and one for the test hours, which :func:`hig_env.run_experiment` reads as
``data_dir`` and ``test_data_dir``; the shared files are only read.

Hyperparameters (the weight of the hybrid and gated gains, ``--cv``; the weight and cost of the
trajectory gain, ``--cv-trajectory``) are chosen by two folds within the training hours (fit on
9-10, test on 11-12, and the reverse), never on the reported test hours. The selection rule:
among the weights whose mean over the folds reaches >= 95 % success at <= 6 median
measurements, the lowest mean ADE over all episodes; if none does, the highest success.
``--write`` puts the table (and the cross-validation table) into the "Gain validation" section
of ``docs/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import hig_env
from hig_env import bench
from hig_env.atc_hours import hour_files, hours_label, link_folder, parse_hours

REPO = Path(__file__).resolve().parents[1]


def summary_row(
    config: tuple[str, Any, bool], planner: str, iterations: int, seed: int, **data: Any
) -> dict[str, Any]:
    """The summary of the ATC experiment of ``config`` = ``(gain, n_components,
    include_empty)`` without the ground truth, labelled with ``config``; ``data`` are the data
    arguments of :func:`hig_env.run_experiment` (none: the default synthetic data)."""
    gain, n_c, empty = config
    res = hig_env.run_experiment(
        "atc",
        gain=gain,
        planner=planner,
        iterations=iterations,
        seed=seed,
        include_empty=empty,
        n_components=n_c,
        ground_truth=False,
        **data,
    )
    s = hig_env.summarize(res)
    s.update(gain=gain, n_components=n_c, include_empty=empty)
    return s


def run_split(
    atc_dir: Path,
    train_hours: Sequence[int],
    test_hours: Sequence[int],
    configs: Sequence[tuple[str, int, bool]],
    planner: str,
    iterations: int,
    seed: int,
) -> list[dict[str, Any]]:
    """One row per ``(gain, n_components, include_empty)`` of ``configs``: the summary of
    tracking every test-hour track once with a model of the training hours."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="hig-validate-") as tmp:
        train = link_folder(hour_files(atc_dir, train_hours), Path(tmp) / "train")
        test = link_folder(hour_files(atc_dir, test_hours), Path(tmp) / "test")
        for gain, n_c, empty in configs:
            t0 = time.perf_counter()
            s = summary_row(
                (gain, n_c, empty),
                planner,
                iterations,
                seed,
                data_dir=train,
                test_data_dir=test,
                max_test_per_class=None,
            )
            rows.append(s)
            print(
                f"  train {hours_label(train_hours)} test {hours_label(test_hours)} {gain:>14} "
                f"N_C={n_c} () {'in ' if empty else 'out'}: success {s['success_pct']:5.1f} %, "
                f"median meas. {s['median_measurements']:.1f}, ADE {s['mean_ade']:.2f} / "
                f"{s['mean_ade_all']:.2f} m, class acc. {s['class_accuracy_pct']:.1f} %, "
                f"{int(s['episodes'])} episodes ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    return rows


def choose_weight(cv: list[dict[str, Any]], gain: str, weights: Sequence[str]) -> str:
    """The selection rule of the module documentation over the fold means of ``cv``
    (``weights``: the parameter suffixes, ``"0.3"`` or ``"1:0.1"``)."""
    means = []
    for w in weights:
        rs = [r for r in cv if r["gain"] == _weighted(gain, w)]
        mean = {
            k: sum(r[k] for r in rs) / len(rs)
            for k in ("success_pct", "median_measurements", "mean_ade_all")
        }
        means.append((w, mean))
    ok = [(w, m) for w, m in means if m["success_pct"] >= 95.0 and m["median_measurements"] <= 6.0]
    if ok:
        return min(ok, key=lambda wm: wm[1]["mean_ade_all"])[0]
    return max(means, key=lambda wm: (wm[1]["success_pct"], -wm[1]["median_measurements"]))[0]


_WEIGHTED = ("hybrid", "gated", "trajectory")


def _weighted(gain: str, w: str) -> str:
    return f"{gain}:{w}"


def table(rows: list[dict[str, Any]], fold: bool = False) -> str:
    """A Markdown table of summary rows."""
    head = (
        "| gain | N_C | () | success % | median meas. | mean ADE (successful) "
        "| mean ADE (all) | class acc. % | episodes |"
    )
    if fold:
        head = "| fold (train / test) " + head
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        cells = [
            r["gain"],
            str(r["n_components"]),
            "kept" if r["include_empty"] else "left out",
            f"{r['success_pct']:.1f}",
            f"{r['median_measurements']:.1f}",
            f"{r['mean_ade']:.2f} m",
            f"{r['mean_ade_all']:.2f} m",
            f"{r['class_accuracy_pct']:.1f}",
            str(int(r["episodes"])),
        ]
        if fold:
            cells.insert(0, r["fold"])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--atc-dir", type=Path, required=True, help="folder of the hourly ATC CSV files")
    p.add_argument("--train-hours", default="9-12")
    p.add_argument("--test-hours", default="13-15")
    p.add_argument("--gains", nargs="+", default=list(hig_env.GAINS), help="gains of hig_env.GAINS")
    p.add_argument(
        "--n-components", nargs="+", default=["1", "3"], help="N_C per class (or 'auto')"
    )
    p.add_argument("--empty", choices=("both", "in", "out"), default="both")
    p.add_argument("--planner", choices=("exact", "mcts"), default="exact")
    p.add_argument("--iterations", type=int, default=5000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--cv",
        type=float,
        nargs="*",
        default=None,
        help="weights to cross-validate within the training hours (first half against second "
        "half and the reverse) for the hybrid and gated gains of --gains; the chosen one is used "
        "on the test hours",
    )
    p.add_argument(
        "--cv-trajectory",
        nargs="*",
        default=None,
        metavar="MU:COST",
        help="(weight, cost) pairs of the trajectory gain to cross-validate the same way",
    )
    p.add_argument(
        "--synthetic",
        action="store_true",
        help="also run every row on the default synthetic ATC data (its random split)",
    )
    p.add_argument("--write", action="store_true", help="write the tables into docs/RESULTS.md")
    p.add_argument(
        "--section",
        default="gain-validation",
        help="marker name of the docs/RESULTS.md section --write replaces (default %(default)s)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    train_hours, test_hours = parse_hours(args.train_hours), parse_hours(args.test_hours)
    if set(train_hours) & set(test_hours):
        raise SystemExit("training and test hours overlap")
    empties = {"both": (False, True), "in": (True,), "out": (False,)}[args.empty]
    n_cs = [int(n) if n.isdigit() else n for n in args.n_components]
    gains = list(args.gains)
    cv_rows, chosen = cross_validate(args, train_hours, gains, n_cs, empties)

    def configs_for(n: Any, e: bool) -> list[tuple[str, Any, bool]]:
        return [
            (_weighted(g, chosen[(g, n, e)]) if (g, n, e) in chosen else g, n, e) for g in gains
        ]

    rows = []
    for n in n_cs:
        for e in empties:
            rows.extend(
                run_split(
                    args.atc_dir,
                    train_hours,
                    test_hours,
                    configs_for(n, e),
                    args.planner,
                    args.iterations,
                    args.seed,
                )
            )
    print(table(rows))
    syn_rows = []
    if args.synthetic:
        for n in n_cs:
            for e in empties:
                syn_rows.extend(
                    run_synthetic(configs_for(n, e), args.planner, args.iterations, args.seed)
                )
        print(table(syn_rows))
    if args.write:
        cmd = "python baselines/validate.py " + " ".join(argv if argv is not None else sys.argv[1:])
        body = results_section(
            cmd, args, train_hours, test_hours, (rows, syn_rows, cv_rows), chosen
        )
        bench.update_markdown_section(
            REPO / "docs" / "RESULTS.md",
            args.section,
            f"Gain validation (ATC, split by hour; planner {args.planner})",
            body,
        )
    return 0


def cross_validate(
    args: argparse.Namespace,
    train_hours: Sequence[int],
    gains: Sequence[str],
    n_cs: Sequence[Any],
    empties: Sequence[bool],
) -> tuple[list[dict[str, Any]], dict[tuple[str, Any, bool], str]]:
    """The cross-validation rows of the weighted gains of ``gains`` over two folds of the
    training hours, and the weight chosen per ``(gain, n_components, include_empty)``."""
    cv_rows: list[dict[str, Any]] = []
    chosen: dict[tuple[str, Any, bool], str] = {}
    grids = {
        "hybrid": [f"{w:g}" for w in args.cv or []],
        "gated": [f"{w:g}" for w in args.cv or []],
        "trajectory": list(args.cv_trajectory or []),
    }
    weighted = [g for g in gains if grids.get(g)]
    if not weighted:
        return cv_rows, chosen
    half = len(train_hours) // 2
    folds = [(train_hours[:half], train_hours[half:]), (train_hours[half:], train_hours[:half])]
    configs = [
        (_weighted(g, w), n, e) for g in weighted for w in grids[g] for n in n_cs for e in empties
    ]
    for a, b in folds:
        print(f"cross-validation fold: train {hours_label(a)}, test {hours_label(b)}", flush=True)
        for r in run_split(args.atc_dir, a, b, configs, args.planner, args.iterations, args.seed):
            r["fold"] = f"{hours_label(a)} / {hours_label(b)}"
            cv_rows.append(r)
    for g in weighted:
        for n in n_cs:
            for e in empties:
                rs = [r for r in cv_rows if r["n_components"] == n and r["include_empty"] == e]
                chosen[(g, n, e)] = choose_weight(rs, g, grids[g])
    print(f"chosen weights: {chosen}", flush=True)
    return cv_rows, chosen


def results_section(
    cmd: str,
    args: argparse.Namespace,
    train_hours: Sequence[int],
    test_hours: Sequence[int],
    tables: tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]],
    chosen: dict[tuple[str, Any, bool], str],
) -> str:
    """The text of the "Gain validation" section of docs/RESULTS.md: the test-hour rows, the
    synthetic rows and the cross-validation rows of ``tables``, written by ``cmd``."""
    rows, syn_rows, cv_rows = tables
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
    ).stdout.strip()
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body = [
        f"Written by `{cmd}` at commit `{commit}`, {stamp}; planner `{args.planner}`"
        + (f" ({args.iterations} iterations)" if args.planner == "mcts" else "")
        + f", seed {args.seed}. Model fitted on ATC hours {hours_label(train_hours)}, every track "
        f"of hours {hours_label(test_hours)} tracked once. Success: at least one detection after "
        "t = 0; ADE of the final MAP component; N_C: Gaussian components per class.",
        "",
        table(rows),
    ]
    if syn_rows:
        body += [
            "",
            "The same rows on the default synthetic ATC data (its seeded random split, test "
            "caps as the scene's defaults):",
            "",
            table(syn_rows),
        ]
    if cv_rows:
        body += [
            "",
            "Cross-validation of the weights within the training hours (chosen: "
            + "; ".join(
                f"{g}, N_C = {n}, () {'kept' if e else 'left out'}: {w}"
                for (g, n, e), w in chosen.items()
            )
            + "):",
            "",
            table(cv_rows, fold=True),
        ]
    return "\n".join(body)


def run_synthetic(
    configs: Sequence[tuple[str, Any, bool]], planner: str, iterations: int, seed: int
) -> list[dict[str, Any]]:
    """The rows of ``configs`` on the default synthetic ATC data."""
    rows = []
    for gain, n_c, empty in configs:
        s = summary_row((gain, n_c, empty), planner, iterations, seed)
        rows.append(s)
        print(
            f"  synthetic {gain:>14} N_C={n_c} () {'in ' if empty else 'out'}: success "
            f"{s['success_pct']:5.1f} %, median meas. {s['median_measurements']:.1f}, ADE "
            f"{s['mean_ade']:.2f} / {s['mean_ade_all']:.2f} m",
            flush=True,
        )
    return rows


if __name__ == "__main__":
    os.environ.setdefault("RAYON_NUM_THREADS", "2")
    sys.exit(main())
