"""The team planners of ``bench --multi``: choose their settings, and regenerate the results.

    python baselines/multi_team.py select --data-dir ../shared/data [--episodes 50]
    python baselines/multi_team.py results --data-dir ../shared/data [--episodes 200] [--write]

``select`` plays candidate team policies on the *training* split of the scene's real data
(reset seeds ``--seed`` (1000) ..) and on the synthetic ATC dataset (its training split), 2
robots and 3 targets, and prints per-target success, median measurements per target, mean ADE
over all targets and sensing actions per episode for each: the settings of the default team
policy are chosen from these tables, never from the test split. Candidates are
``POLICY[@unseen=U][@floor=F]`` (``--candidates``, comma-separated; ``floor`` is the keeping
planner's ``keep_floor`` for a ``*-keep-*`` row; a planner row may carry a
weighted gain: ``team-keep-trajectory:1:0.05``).

``results`` runs ``bench --multi``'s default rows
(:data:`hig_env.bench.multi.DEFAULT_MULTI_POLICIES`) on the *test* split for 2 robots x 3
targets and 3 robots x 5 targets (reset seeds 0 ..), then the trade curve of the default team
policy's allocation (target success against sensing actions, the trajectory gain's cost ``c``
varied: ``--curve-costs 0.05,0.2``), and prints every table with the bootstrap intervals and
paired tests against the default team policy; ``--jobs`` runs them as processes at once.
``--write`` puts them into the "Several robots" section of ``docs/RESULTS.md`` (between its
markers).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from hig_env import params
from hig_env.bench.multi import DEFAULT_MULTI_POLICIES, MultiBenchResult, run_multi_bench
from hig_env.bench.report import update_markdown_section

REPO = Path(__file__).resolve().parents[1]

HEADS = (
    "policy",
    "target success %",
    "median meas./target",
    "mean_ade [m]",
    "mean_ade_all [m]",
    "team return",
    "sensing actions / episode",
)


def rows_markdown(result: MultiBenchResult, labels: dict[str, str] | None = None) -> list[str]:
    """The summary of ``result`` as Markdown table rows (``labels`` renames rows)."""
    out = []
    for s in result.summary():
        name = (labels or {}).get(s["policy"], s["policy"])
        out.append(
            f"| {name} | {s['success_pct']:.1f} | {s['median_measurements']:.1f} "
            f"| {s['mean_ade']:.2f} | {s['mean_ade_all']:.2f} | {s['mean_team_return']:.3f} "
            f"| {s['mean_sensing_actions']:.1f} |"
        )
    return out


def table(result: MultiBenchResult, labels: dict[str, str] | None = None) -> str:
    """A Markdown table of ``result``'s summary."""
    lines = ["| " + " | ".join(HEADS) + " |", "|" + "---|" * len(HEADS)]
    return "\n".join(lines + rows_markdown(result, labels))


def parse_candidate(text: str) -> tuple[str, dict[str, Any]]:
    """``POLICY[@unseen=U][@floor=F]`` -> (policy name, run_multi_bench arguments)."""
    name, *opts = text.split("@")
    kw: dict[str, Any] = {}
    for o in opts:
        key, _, value = o.partition("=")
        if key not in ("unseen", "floor"):
            raise SystemExit(f"candidate {text!r}: unknown setting {key!r}")
        if key == "floor" and "-keep-" in name:
            key = "keep_floor"
        kw[key] = float(value)
    return name, kw


def run_one(
    scene: str,
    robots: int,
    targets: int,
    policies: tuple[str, ...],
    episodes: int,
    seed: int,
    split: str,
    env_kwargs: dict[str, Any],
    iterations: int,
    **kw: Any,
) -> MultiBenchResult:
    """One ``run_multi_bench`` call without a progress bar."""
    return run_multi_bench(
        scene,
        robots,
        targets,
        policies=policies,
        episodes=episodes,
        seed=seed,
        iterations=iterations,
        env_kwargs=env_kwargs,
        progress=False,
        split=split,
        **kw,
    )


def select(a: argparse.Namespace) -> None:
    """Candidate team policies on the training splits of the real and the synthetic data."""
    sources: list[tuple[str, dict[str, Any]]] = []
    if a.data_dir:
        sources.append(("real", {"data_dir": a.data_dir}))
    sources.append(("synthetic", {}))
    for label, data in sources:
        kw = {**data, "reward_mode": a.reward_mode, "measurement_cost": a.measurement_cost}
        print(f"\n{a.scene} {label} data, training split, {a.episodes} episodes, seeds {a.seed}..")
        print("| candidate | target success % | median meas./target | mean_ade_all [m] | sensing |")
        print("|---|---|---|---|---|")
        for cand in a.candidates.split(","):
            text = cand.strip()
            name, opts = parse_candidate(text)
            t0 = time.perf_counter()
            r = run_one(
                a.scene, 2, 3, (name,), a.episodes, a.seed, "train", kw, a.iterations, **opts
            )
            (s,) = r.summary()
            print(
                f"| {text} | {s['success_pct']:.1f} | {s['median_measurements']:.1f} "
                f"| {s['mean_ade_all']:.2f} | {s['mean_sensing_actions']:.1f} |"
                f"  ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )


def config_text(
    a: argparse.Namespace, robots: int, targets: int, kw: dict[str, Any]
) -> tuple[str, float, float]:
    """One configuration of the test-split tables: its Markdown text, the default team
    policy's target success (%) and sensing actions per episode."""
    t0 = time.perf_counter()
    r = run_one(
        a.scene, robots, targets, DEFAULT_MULTI_POLICIES, a.episodes, a.seed, "test", kw,
        a.iterations,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    default = DEFAULT_MULTI_POLICIES[0]
    rate = r.rates.get("random-at-rate", ("", float("nan")))[1]
    s = r.summary()[0]
    text = (
        f"### {robots} robots x {targets} targets\n\n"
        f"{a.episodes} episodes of the test split ({r.data_source} data), reset seeds "
        f"{a.seed}..{a.seed + a.episodes - 1}, {wall:.0f} s; random-at-rate senses with "
        f"probability {rate:.4f} per robot and step (the rate of {default}).\n\n"
        f"{table(r)}\n\n```\n{r.intervals_table()}\n```"
    )
    return text, float(s["success_pct"]), float(s["mean_sensing_actions"])


def curve_line(a: argparse.Namespace, cost: str, kw: dict[str, Any]) -> str:
    """One point of the trade curve: the default team policy's allocation on the trajectory
    gain with the cost ``cost``, 2 robots x 3 targets, the test split."""
    prefix = DEFAULT_MULTI_POLICIES[0].split("trajectory")[0]
    name = f"{prefix}trajectory:1:{cost}"
    r = run_one(a.scene, 2, 3, (name,), a.episodes, a.seed, "test", kw, a.iterations)
    (s,) = r.summary()
    return (
        f"| {name} | {s['success_pct']:.1f} | {s['mean_ade_all']:.2f} "
        f"| {s['mean_sensing_actions']:.1f} |"
    )


def results(a: argparse.Namespace) -> None:
    """The test-split tables, the trade curve and (``--write``) the RESULTS section; the
    configurations and the curve's points run as ``--jobs`` processes at once."""
    from concurrent.futures import ProcessPoolExecutor

    kw: dict[str, Any] = {"reward_mode": a.reward_mode, "measurement_cost": a.measurement_cost}
    if a.data_dir:
        kw["data_dir"] = a.data_dir
    costs = [c for c in a.curve_costs.split(",") if c]
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        configs = [pool.submit(config_text, a, r, t, kw) for r, t in ((2, 3), (3, 5))]
        points = [pool.submit(curve_line, a, c, kw) for c in costs]
        parts = []
        for f in configs:
            text, _, _ = f.result()
            print(text + "\n", flush=True)
            parts.append(text)
        if points:
            curve = [
                "| team policy | target success % | mean_ade_all [m] | sensing actions |",
                "|---|---|---|---|",
                *(p.result() for p in points),
            ]
            text = "### Trade curve (2 robots x 3 targets, test split)\n\n" + "\n".join(curve)
            print(text, flush=True)
            parts.append(text)
    command = (
        f"python baselines/multi_team.py results --data-dir {a.data_dir or '<none>'} "
        f"--episodes {a.episodes}"
        + (f" --curve-costs {a.curve_costs}" if costs else "")
        + f" --jobs {a.jobs} --write"
    )
    body = f"Command:\n\n```\n{command}\n```\n\n" + "\n\n".join(parts)
    if a.write:
        update_markdown_section(
            REPO / "docs" / "RESULTS.md", "several-robots", "Several robots", body
        )
        print("\nwrote the several-robots section of docs/RESULTS.md")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("select", "results"):
        q = sub.add_parser(name)
        q.add_argument("--data-dir", default=None)
        q.add_argument("--scene", default="atc")
        q.add_argument("--iterations", type=int, default=params.default("iterations"))
        q.add_argument("--reward-mode", default=params.default("eval_reward_mode"))
        q.add_argument(
            "--measurement-cost", type=float, default=params.default("eval_measurement_cost")
        )
    s = sub.choices["select"]
    s.add_argument("--episodes", type=int, default=50)
    s.add_argument("--seed", type=int, default=1000)
    s.add_argument(
        "--candidates",
        default="team-keep-trajectory,team-mcts-trajectory,independent-mcts-trajectory",
    )
    r = sub.choices["results"]
    r.add_argument("--episodes", type=int, default=200)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--curve-costs", default="")
    r.add_argument("--jobs", type=int, default=1, help="processes at once (default 1)")
    r.add_argument("--write", action="store_true")
    a = p.parse_args()
    select(a) if a.command == "select" else results(a)


if __name__ == "__main__":
    main()
