"""Command line: ``python -m hig_env <command>``."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from types import FrameType

import numpy as np

from . import params
from ._core import Scene, format_word
from .errors import HigEnvError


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


def _demos_arguments(p: argparse.ArgumentParser) -> None:
    from . import cli_types as ct
    from .bench.episodes import DEFAULT_ENV

    p.add_argument("dataset_id", help="the Minari dataset id, e.g. hig/atc-mcts-trajectory-v0")
    p.add_argument(
        "--env", default=DEFAULT_ENV, type=ct.env_id, help="env id (default %(default)s)"
    )
    p.add_argument(
        "--policy", default="mcts-trajectory", help="a bench policy (default %(default)s)"
    )
    p.add_argument("--episodes", type=ct.positive_int, default=100, help="default %(default)s")
    p.add_argument("--seed", type=ct.non_negative_int, default=0, help="seed of episode 0")
    p.add_argument(
        "--iterations",
        type=ct.positive_int,
        default=params.default("iterations"),
        help="MCTS iterations (default %(default)s)",
    )
    p.add_argument(
        "--split",
        default=params.default("split"),
        choices=params.choices("split"),
        help="default %(default)s",
    )
    p.add_argument("--root", default=None, help="datasets folder (default $MINARI_DATASETS_PATH)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _demos(args: argparse.Namespace) -> int:
    from .bench.policies import check_policy
    from .demos import record_demonstrations

    check_policy(args.policy)
    ds = record_demonstrations(
        args.dataset_id,
        args.env,
        args.policy,
        args.episodes,
        env_kwargs={"split": args.split},
        seed=args.seed,
        iterations=args.iterations,
        root=args.root,
        progress=not args.no_progress,
    )
    print(f"recorded {ds.total_episodes} episodes, {ds.total_steps} steps as {args.dataset_id!r}")
    return 0


def _bench_arguments(p: argparse.ArgumentParser) -> None:
    from .bench import add_arguments

    add_arguments(p)


def _bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    return bench_main(args)


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The ``python -m hig_env`` parser with its three commands (``prog``: the program name in
    messages, by default the one the user typed: ``hig-env`` or ``python -m hig_env``)."""
    from .cli_parser import CommandParser, add_version, program_name
    from .experiment_cli import add_arguments as experiment_arguments

    parser = CommandParser(prog=prog or program_name(), description=__doc__)
    add_version(parser)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "demo",
        help="print the built-in scenes and sample h-signatures",
        description="Print the built-in scenes and the h-signatures of a few straight walks.",
    )
    add_version(p)
    p.set_defaults(func=_demo)
    e = sub.add_parser(
        "experiment",
        help="run the paper's tracking experiment, print a summary and write a folder",
        description="Run the paper's tracking experiment (section VI) on every test "
        "trajectory for each gain and planner asked for; print the summary table and write "
        "episodes.csv, episodes.jsonl, summary.json, table.txt and plots to an output folder.",
    )
    experiment_arguments(e)
    add_version(e)
    e.set_defaults(func=_experiment)
    p = sub.add_parser(
        "bench",
        help="benchmark MCTS, greedy, random and learned policies on the same test episodes",
        description="Run MCTS (homotopic, metric and trajectory gain), the packaged learned "
        "policy, greedy, random and optionally trained models on the same test episodes; print "
        "a table with intervals and write plots to an output folder.",
    )
    _bench_arguments(p)
    add_version(p)
    p.set_defaults(func=_bench)
    d = sub.add_parser(
        "demos",
        help="record a planner's episodes as a Minari dataset (expert demonstrations)",
        description="Play a bench policy (default the MCTS planner with the trajectory gain) "
        "on seeded episodes and store them as a Minari dataset (needs the train extra).",
    )
    _demos_arguments(d)
    add_version(d)
    d.set_defaults(func=_demos)
    return parser


def _ignore_late_signals() -> None:
    """The command's output is complete: SIGINT or SIGTERM from now until the process exits
    must not turn a finished run into a crash (status -2 or -15 and no message)."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)


class _Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM outside a run's own handling (``signal_name``)."""

    def __init__(self, signal_name: str) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


def _raise_at_once(signum: int, _frame: FrameType | None) -> None:
    raise _Interrupted(signal.Signals(signum).name)


def _quiet_stdout() -> None:
    """Point standard output at ``/dev/null`` (its reader is gone: nothing more to say, and
    the interpreter's last flush must not fail too)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    """Run a command; a bad option or a failing run prints one ``error:`` line and exits
    with status 2 (argparse's convention; 1 for a file that could not be written). A signal
    outside a run's own handling prints one ``interrupted`` line and gives 128 + its number
    (130, 143). Run as the program (``argv`` None) SIGINT and SIGTERM are handled from the
    first line on, and a signal after the run's block has ended (its records complete: the
    table prints) or after the command has finished is ignored: the process exits with the
    command's status. A closed standard output (``| head``) ends the command quietly."""
    program = argv is None and threading.current_thread() is threading.main_thread()
    if program:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, _raise_at_once)
    prog, command = "python -m hig_env", None
    try:
        try:
            parser = build_parser()
            prog = parser.prog
            args = parser.parse_args(argv)
            command = args.command
            if program:
                from .bench.stopping import ignore_signals_after_runs

                ignore_signals_after_runs()
            status = int(args.func(args))
            sys.stdout.flush()  # here, where a closed pipe is caught, not at the exit
            return status
        finally:
            if program:
                _ignore_late_signals()
    except KeyboardInterrupt as e:  # a signal outside a run's own handling (e.g. while loading)
        name = getattr(e, "signal_name", "SIGINT")
        print(f"{prog}{f' {command}' if command else ''}: interrupted", file=sys.stderr)
        return 128 + int(getattr(signal, name))
    except BrokenPipeError:
        _quiet_stdout()
        return 141  # 128 + SIGPIPE, the status of a program the closed pipe would have ended
    except HigEnvError as e:
        message = " ".join(str(e).split())
        sys.stderr.write(f"{prog} {command}: error: {message}\n")
        raise SystemExit(2) from None
    except OSError as e:
        where = f"{e.filename}: " if e.filename else ""
        print(f"{prog} {command}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
