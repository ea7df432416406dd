"""Command line: ``python -m hig_env <command>``."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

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
    from .experiment_cli import main as experiment_main

    return experiment_main(args)


def _bench_arguments(p: argparse.ArgumentParser) -> None:
    from .bench import add_arguments

    add_arguments(p)


def _bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    return bench_main(args)


class _Parser(argparse.ArgumentParser):
    """argparse with its error as one line (``prog: error: message``, exit status 2), without
    the usage block, which ``--help`` prints."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m hig_env`` parser with its three commands."""
    from ._core import __version__
    from .experiment_cli import add_arguments as experiment_arguments

    parser = _Parser(prog="python -m hig_env", description=__doc__)
    parser.add_argument("--version", action="version", version=f"hig-env {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "demo",
        help="print the built-in scenes and sample h-signatures",
        description="Print the built-in scenes and the h-signatures of a few straight walks.",
    )
    p.set_defaults(func=_demo)
    e = sub.add_parser(
        "experiment",
        help="run the paper's tracking experiment, print a summary and write a folder",
        description="Run the paper's tracking experiment (section VI) on every test "
        "trajectory for each gain and planner asked for; print the summary table and write "
        "episodes.csv, episodes.jsonl, summary.json, table.txt and plots to an output folder.",
    )
    experiment_arguments(e)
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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run a command; a bad option or a failing run prints one ``error:`` line and exits
    with status 2 (argparse's convention)."""
    from .errors import HigEnvError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:  # a signal outside a run's own handling (e.g. while loading)
        print(f"{parser.prog} {args.command}: interrupted", file=sys.stderr)
        return 130
    except HigEnvError as e:
        message = " ".join(str(e).split())
        parser.exit(2, f"{parser.prog} {args.command}: error: {message}\n")


if __name__ == "__main__":
    sys.exit(main())
