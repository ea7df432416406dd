"""Command line: ``python -m hig_env <command>``."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ._core import Scene, format_word


def _demo(_args: argparse.Namespace) -> int:
    """Print the scenes and the h-signatures of a few straight walks through each."""
    for name in Scene.names():
        scene = Scene.builtin(name)
        xmin, xmax, ymin, ymax = scene.bounds
        print(f"{scene!r}  bounds x [{xmin:.2f}, {xmax:.2f}] y [{ymin:.2f}, {ymax:.2f}]")
        for frac in (0.25, 0.5, 0.75):
            y = ymin + frac * (ymax - ymin)
            path = np.array([[xmin, y], [xmax, y]])
            word = format_word(scene.signature(path))
            print(f"  walk left to right at y = {y:7.2f}: {word}")
    return 0


def _experiment(args: argparse.Namespace) -> int:
    """Run the tracking experiment for every (gain, planner) asked for and print the summary."""
    import json

    from .experiment import format_summary, planner_ratios, run_experiment, summarize

    compare = ["exact", "mcts", "mcts-paper"] if args.compare else []
    rows = []
    dumped = []
    sources = set()
    for gain in args.gain:
        for planner in args.planner:
            res = run_experiment(
                args.scene,
                gain=gain,
                planner=planner,
                episodes=args.episodes,
                seed=args.seed,
                data_dir=args.data_dir,
                test_data_dir=args.test_data_dir,
                iterations=args.iterations,
                threshold=args.threshold,
                include_empty=args.include_empty,
                variant=args.variant,
                compare=compare,
                detection=args.detection,
            )
            label = f"{gain} / {planner}" + (f" ({args.variant})" if planner == "mcts" else "")
            rows.append((label, summarize(res)))
            sources.update(str(r["data_source"]) for r in res)
            if args.compare:
                for name, q in planner_ratios(res).items():
                    print(
                        f"{label}: {name} / exact over {int(q['replannings'])} replannings: "
                        f"mean {q['mean']:.4f}, min {q['min']:.3f}, >= 95 % in "
                        f"{q['share_95']:.1f} %, optimal in {q['share_optimal']:.1f} %"
                    )
            if args.json:
                dumped.extend(
                    {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()}
                    for r in res
                )
    print(f"scene {args.scene} ({', '.join(sorted(sources))} data), seed {args.seed}")
    print(format_summary(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dumped, f)
    return 0


def _bench_arguments(p: argparse.ArgumentParser) -> None:
    from .bench import add_arguments

    add_arguments(p)


def _bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    return bench_main(args)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hig_env", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="print the built-in scenes and sample h-signatures")
    p.set_defaults(func=_demo)
    e = sub.add_parser("experiment", help="run the paper's tracking experiment, print a summary")
    e.add_argument("--scene", default="atc")
    e.add_argument(
        "--gain",
        nargs="+",
        default=["homotopic"],
        help="gains of hig_env.GAINS (homotopic, metric, hybrid; hybrid:<weight> sets its weight)",
    )
    e.add_argument("--planner", nargs="+", default=["mcts"], choices=["mcts", "exact"])
    e.add_argument("--variant", default="tuned", choices=["tuned", "paper"])
    e.add_argument("--episodes", type=int, default=None, help="test trajectories (default all)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--data-dir", default=None)
    e.add_argument("--test-data-dir", default=None)
    e.add_argument("--iterations", type=int, default=5000)
    e.add_argument("--threshold", type=float, default=0.8)
    e.add_argument("--include-empty", action="store_true")
    e.add_argument("--detection", default=None, choices=["gaussian", "hard_disc"])
    e.add_argument(
        "--compare",
        action="store_true",
        help="also run exact and both MCTS variants at every replanning and report the ratios",
    )
    e.add_argument("--json", default=None, help="write every episode's result to this file")
    e.set_defaults(func=_experiment)
    p = sub.add_parser(
        "bench",
        help="benchmark MCTS, greedy, random and a trained model on the same test episodes",
        description="Run MCTS (homotopic and metric gain), greedy, random and optionally a "
        "trained stable-baselines3 model on the same test episodes; print a table and write "
        "plots to an output folder.",
    )
    _bench_arguments(p)
    p.set_defaults(func=_bench)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
