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
