"""The ``bench`` command: its arguments and :func:`main`."""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

from .. import cli_types as ct
from .. import params
from ..errors import HigEnvError, InvalidArgumentError
from ..gains import GAINS
from .episodes import DEFAULT_ENV, check_plan_size
from .multi import DEFAULT_MULTI_POLICIES, MULTI_POLICIES, planner_row
from .output import EpisodeJournal, RunFolder, claim_out_dir, read_journal, replace_file
from .plots import check_plot_dependencies, write_plots
from .policies import DEFAULT_POLICIES, POLICY_NAMES, check_policy, experiment_method_error
from .pool import WorkerLostError
from .recording import (
    finished_records,
    journal_writer,
    open_journal,
    replace_files,
    run_identity,
    write_summary,
)
from .runner import BenchInterrupted, BenchResult, run_bench
from .stopping import RunInterrupted, check, held_signals, stop_on_signals

__all__ = ["add_arguments", "default_out_dir", "env_kwargs_from", "main"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``bench`` command's arguments (bad values are argparse errors, exit code 2)."""
    _add_policy_arguments(p)
    _add_run_arguments(p)
    _add_env_arguments(p)
    p.add_argument(
        "--multi",
        nargs=2,
        type=ct.positive_int,
        default=None,
        metavar=("N_ROBOTS", "N_TARGETS"),
        help="benchmark the team planners on the multi-robot env of --env's scene instead "
        "(coordinated vs independent planners vs random; --policies from the multi list)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_policy_arguments(p: argparse.ArgumentParser) -> None:
    """The env, the episodes and the rows: the policies and the learned ones."""
    p.add_argument(
        "--env", default=DEFAULT_ENV, type=ct.env_id, help="env id (default %(default)s)"
    )
    p.add_argument(
        "--episodes",
        type=ct.positive_int,
        default=None,
        help="episodes per policy (default: every test trajectory once)",
    )
    p.add_argument(
        "--policies",
        default=None,
        type=_policy_list,
        help=f"comma-separated, from {', '.join(POLICY_NAMES)}, or a planner with a weighted "
        f"gain such as mcts-trajectory:1:0.1 (default {','.join(DEFAULT_POLICIES)})",
    )
    p.add_argument(
        "--model",
        action="append",
        default=None,
        metavar="PATH",
        help="a trained policy to add: a NumPy MLP .npz (hig_env.mlp) or a stable-baselines3 "
        "PPO, A2C, DQN or MaskablePPO zip (the train extra); repeat it, or give a glob "
        "('runs/*/final_model.zip'), for several. Its env id and env arguments come from its "
        "metadata or the config.yml beside it",
    )
    p.add_argument(
        "--learned",
        default="auto",
        help="packaged learned policies to add, comma-separated (hig_env.mlp.packaged_policies), "
        "'auto' (default: those trained on --env) or 'none'",
    )
    p.add_argument(
        "--stochastic",
        action="store_true",
        help="learned policies sample their action distribution (rows named -stoch) instead "
        "of taking its mode (-det)",
    )
    p.add_argument(
        "--reference",
        default=None,
        help="the row the others are compared with, episode by episode (paired test; default "
        "mcts-trajectory when it runs, else the first row)",
    )
    p.add_argument(
        "--rllib-checkpoint",
        default=None,
        type=ct.existing_dir,
        metavar="PATH",
        help="a trained RLlib policy to add (an Algorithm.save_to_path folder; needs the ray "
        "extra: pip install 'hig-env[ray]')",
    )


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """Where the episodes run and where their records go."""
    p.add_argument(
        "--ray",
        nargs="?",
        const=True,
        default=None,
        metavar="ADDR",
        help="run the episodes as Ray tasks on the cluster at ADDR (no ADDR: a local cluster)",
    )
    p.add_argument(
        "--ray-workers",
        type=ct.positive_int,
        default=None,
        help="Ray tasks at once (default: all the cluster's CPUs)",
    )
    p.add_argument(
        "--workers",
        type=ct.positive_int,
        default=None,
        help="processes playing episodes at once (default: every core this process may use; "
        "1: in this process)",
    )
    p.add_argument(
        "--out",
        default=None,
        help="output folder (default hig-bench/<env>-<time>); each finished episode is "
        "appended to its episodes.csv and episodes.jsonl at once",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in --out (same options): play only the episodes "
        "it has not finished",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run already in --out (otherwise a used folder is refused)",
    )


def _add_env_arguments(p: argparse.ArgumentParser) -> None:
    """The env's settings, the same for every row."""
    p.add_argument(
        "--seed", type=ct.non_negative_int, default=0, help="seed of episode 0 (default 0)"
    )
    p.add_argument(
        "--iterations",
        type=ct.positive_int,
        default=params.default("iterations"),
        help="MCTS iterations per replanning (default %(default)s)",
    )
    p.add_argument(
        "--include-empty", action="store_true", help="keep the class () (the paper's ablation)"
    )
    p.add_argument(
        "--reward-mode",
        default=BENCH_REWARD,
        type=_gain,
        help=f"the env's reward, the return of every row: a gain of {', '.join(GAINS)}, with "
        "weights such as trajectory:1:0.1 (default %(default)s, the learned policies' training "
        "reward)",
    )
    p.add_argument(
        "--measurement-cost",
        default=BENCH_COST,
        type=_cost,
        help="subtracted from the return for every measurement, the same for every row "
        "(default %(default)s, the trajectory gain's own cost per measurement)",
    )
    p.add_argument(
        "--action-mode",
        default="discrete",
        choices=("discrete", "continuous"),
        help="the env's action space (default %(default)s)",
    )
    p.add_argument(
        "--obs-mode",
        default=None,
        choices=params.choices("obs_mode"),
        help="the env's observation layout (default dict, or the model's)",
    )
    ct.add_data_dir_arguments(p)


#: The bench's reward and cost per measurement: the recipe's training reward
#: (``baselines/configs/dagger.yml``) and the planner's objective, the trajectory gain net of
#: its cost ``c`` (:data:`hig_env.gains.TRAJECTORY_COST`).
BENCH_REWARD = params.default("eval_reward_mode")
BENCH_COST = params.default("eval_measurement_cost")


def _gain(text: str) -> str:
    return ct.gain_spec(text)


def _cost(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text}")
    return v


def _policy_list(text: str) -> list[str]:
    """``--policies``: names of the single-robot or the ``--multi`` bench, or a planner with a
    weighted gain (``mcts-trajectory:1:0.1``, ``team-keep-trajectory:1:0.05``)."""
    try:
        return ct.policy_list(POLICY_NAMES, MULTI_POLICIES)(text)
    except argparse.ArgumentTypeError as unknown:
        items = [x.strip() for x in text.split(",") if x.strip()]
        if not items:
            raise
        try:
            for x in items:
                if x not in POLICY_NAMES and x not in MULTI_POLICIES and planner_row(x) is None:
                    check_policy(x)
        except InvalidArgumentError:
            wrong_command = experiment_method_error(x)
            if wrong_command is not None:
                raise argparse.ArgumentTypeError(wrong_command) from None
            raise unknown from None
        if len(set(items)) != len(items):
            raise
        return items


def model_paths(specs: list[str] | None) -> list[str]:
    """The ``--model`` values with globs expanded (in sorted order); a value that matches no
    file is an :class:`InvalidArgumentError` naming it."""
    out: list[str] = []
    for spec in specs or []:
        if any(c in spec for c in "*?["):
            hits = sorted(glob.glob(spec))
            if not hits:
                raise InvalidArgumentError(f"--model {spec!r} matches no file")
            out += hits
        elif os.path.isfile(spec) or os.path.isfile(spec + ".zip"):
            out.append(spec)
        elif os.path.lexists(spec):
            from ..readers import regular_file

            regular_file(spec, "--model")  # a folder, FIFO or device: named as such
        else:
            raise InvalidArgumentError(f"--model: file {spec!r} does not exist")
    return out


def learned_names(text: str) -> list[str] | None:
    """``--learned``: None for ``auto``, [] for ``none``, else the packaged names (checked)."""
    from ..mlp import packaged_policies

    if text == "auto":
        return None
    if text == "none":
        return []
    names = [x.strip() for x in text.split(",") if x.strip()]
    known = packaged_policies()
    bad = [n for n in names if n not in known]
    if bad:
        raise InvalidArgumentError(
            f"--learned: unknown packaged policy {bad[0]!r}; known: {', '.join(known)}"
        )
    return names


def default_out_dir(env_id: str) -> Path:
    """``hig-bench/<scene>-<YYYYmmdd-HHMMSS>`` in the working directory."""
    name = env_id.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    return Path("hig-bench") / f"{name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def env_kwargs_from(args: argparse.Namespace) -> dict[str, Any]:
    """Env keyword arguments from the command line."""
    kw: dict[str, Any] = {
        "include_empty": bool(args.include_empty),
        "reward_mode": args.reward_mode,
        "action_mode": args.action_mode,
        "measurement_cost": float(args.measurement_cost),
    }
    if args.data_dir:
        kw["data_dir"] = args.data_dir
    if getattr(args, "test_data_dir", None):
        kw["test_data_dir"] = args.test_data_dir
    if getattr(args, "obs_mode", None):
        kw["obs_mode"] = args.obs_mode
    return kw


def check_before_work(args: argparse.Namespace, rows: int) -> None:
    """What can be known wrong before any work: the missing ``bench`` extra (unless
    ``--no-plots``) and a plan of ``--episodes`` of ``rows`` policies larger than memory."""
    if args.episodes is not None:
        check_plan_size(args.episodes, rows, what="--episodes")
    if not args.no_plots:
        check_plot_dependencies()


def main(args: argparse.Namespace) -> int:
    """Run the benchmark from parsed arguments; print the table and where the files went."""
    if getattr(args, "multi", None):
        return multi_main(args)
    policies = list(args.policies or DEFAULT_POLICIES)
    bad = [p for p in policies if p in MULTI_POLICIES and p not in POLICY_NAMES]
    if bad:
        raise InvalidArgumentError(f"policies {bad} are multi-robot policies (use --multi)")
    check_before_work(args, len(policies) + len(args.model or []))
    t0 = time.perf_counter()
    out = Path(args.out) if args.out else default_out_dir(args.env)
    run = run_identity("bench", args)
    folder: RunFolder | None = None
    result: BenchResult | None = None
    files: list[Path] = []
    with stop_on_signals():
        try:
            folder = claim_out_dir(out, run, resume=args.resume, overwrite=args.overwrite)
            out = folder.path
            finished = finished_records(out) if args.resume else []
            _check_resumed(finished, args)
            check()
            with open_journal(out, finished) as journal:
                result = run_bench(
                    args.env,
                    policies=policies,
                    episodes=args.episodes,
                    seed=args.seed,
                    iterations=args.iterations,
                    models=model_paths(args.model),
                    learned=learned_names(args.learned),
                    deterministic=not args.stochastic,
                    env_kwargs=env_kwargs_from(args),
                    progress=not args.no_progress,
                    rllib_checkpoint=args.rllib_checkpoint,
                    ray=args.ray,
                    ray_workers=args.ray_workers,
                    workers=args.workers,
                    on_record=journal_writer(journal),
                    finished=finished,
                )
                result.reference = args.reference
            with held_signals():
                files = write_summary(result, out)
            if not args.no_plots:
                files += write_plots(result, out)
        except BenchInterrupted as e:
            e.result.reference = args.reference
            return stopped("bench", e.signal_name, out, _summary(e.result, out), e.result)
        except RunInterrupted as e:
            return stopped("bench", e.signal_name, out, files, result)
        except (HigEnvError, OSError) as e:
            return failed("bench", e, folder)
        finally:
            if folder is not None:
                folder.release()
    assert result is not None
    n = len(next(iter(result.records.values())))
    print(
        f"\n{result.env_id}: {n} test episodes per policy ({result.n_trajectories} test "
        f"trajectories, {result.data_source} data), seeds {args.seed}..{args.seed + n - 1}, "
        f"MCTS {args.iterations} iterations per replanning; return = {args.reward_mode} reward "
        f"net of a measurement cost of {args.measurement_cost:g} per measurement\n"
    )
    print(result.table())
    print(f"\n{result.intervals_table()}")
    took = time.perf_counter() - t0
    print(f"\nwrote {len(files)} files to {shown(out.resolve())}/ in {took:.1f} s:")
    for f in files:
        print(f"  {shown(f.name)}")
    return 0


def _check_resumed(finished: list[Any], args: argparse.Namespace) -> None:
    """Refuse, before the journal is touched, a finished record that cannot be an episode of
    this run: episode ``i`` has the reset seed ``--seed + i`` and ``i < --episodes``."""
    for r in finished:
        beyond = args.episodes is not None and r.episode >= args.episodes
        if beyond or r.seed != args.seed + r.episode:
            n = f"{args.episodes} episodes" if args.episodes is not None else "episodes"
            raise InvalidArgumentError(
                f"the finished record of {r.policy} episode {r.episode} (seed {r.seed}) is not "
                f"an episode of this run's plan of {n}"
            )


def shown(path: str | os.PathLike[str]) -> str:
    """A path as printable text (bytes that are not UTF-8 as ``\\xff`` escapes)."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def _summary(result: Any, out: Path) -> list[Path]:
    """The summary files of a stopped run's ``result`` (none if they cannot be written)."""
    try:
        with held_signals():
            return write_summary(result, out)
    except OSError:
        return []


def describe(error: BaseException) -> str:
    """One line for an error: a project error's message, an ``OSError``'s file and reason."""
    if isinstance(error, HigEnvError):
        return " ".join(str(error).split())
    if isinstance(error, OSError):
        where = f"{shown(error.filename)}: " if error.filename else ""
        return f"{where}{error.strerror or error}"
    return " ".join(str(error).split())


def failed(command: str, error: BaseException, folder: RunFolder | None) -> int:
    """A run that failed: what it created is discarded when it wrote no record (and a project
    error is raised again, for the program's one line and status 2); else one line naming the
    error and the finished episodes kept in the folder, status 1 (2 for a project error of
    the input)."""
    from ..cli_parser import program_name

    n = folder.records() if folder is not None else 0
    if folder is None or n <= folder.initial_records:  # this run wrote no record
        if folder is not None:
            folder.discard()
        if isinstance(error, HigEnvError):
            raise error
    message = describe(error)
    if n and folder is not None:
        where = shown(folder.path)
        message += (
            f"; the {n} finished episode records are kept in {where}/ (continue with --resume "
            f"--out {where})"
        )
    print(f"{program_name()} {command}: error: {message}", file=sys.stderr, flush=True)
    own_input = isinstance(error, HigEnvError) and not isinstance(error, (OSError, WorkerLostError))
    return 2 if own_input else 1


def stopped(
    command: str, signal_name: str, out: Path, files: list[Path], result: BenchResult | None
) -> int:
    """Report a run stopped by a signal in one line (stderr); the exit status 128 + the
    signal's number."""
    n = 0 if result is None else sum(len(r) for r in result.records.values())
    where = shown(out.resolve())
    if files:
        what = f"wrote the summary of the {n} finished episodes to {where}/"
    elif n:
        what = f"the {n} finished episodes are in {where}/episodes.jsonl (no summary written)"
    else:
        what = f"no episode had finished ({where}/ holds no records)"
    print(
        f"{command}: stopped by {signal_name}; {what}; continue with --resume --out {shown(out)}",
        file=sys.stderr,
        flush=True,
    )
    return 128 + int(getattr(signal, signal_name))


def multi_main(args: argparse.Namespace) -> int:
    """``bench --multi N_ROBOTS N_TARGETS``: the team policies on the multi env of the scene of
    ``--env``; prints the table and writes ``episodes.csv``, ``episodes.jsonl`` (each finished
    episode's rows appended at once), ``summary.json`` and ``table.txt``. SIGINT or SIGTERM
    stops it before the next episode with one line and the summary of what finished;
    ``--resume`` plays the rest, as for the single-robot bench."""
    from .multi import MULTI_ROW_FIELDS, MultiBenchInterrupted, run_multi_bench

    n_robots, n_targets = args.multi
    if args.model or args.rllib_checkpoint:
        raise InvalidArgumentError(
            "--multi benchmarks the team planners only; --model and --rllib-checkpoint are for "
            "the single-robot bench"
        )
    policies = list(args.policies or DEFAULT_MULTI_POLICIES)
    bad = [p for p in policies if p not in MULTI_POLICIES and planner_row(p) is None]
    if bad:
        known = ", ".join(MULTI_POLICIES)
        raise SystemExit(f"bench --multi: unknown policies {bad}; known: {known}")
    episodes = args.episodes or 50
    check_plan_size(episodes, len(policies) * n_targets, what="--episodes")
    scene = args.env.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    kw = env_kwargs_from(args)
    kw.pop("obs_mode", None)
    kw.pop("test_data_dir", None)
    t0 = time.perf_counter()
    name = f"Multi-{scene}-{n_robots}x{n_targets}"
    out = (
        Path(args.out)
        if args.out
        else Path("hig-bench") / (f"{name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    )
    folder: RunFolder | None = None
    files: list[Path] = []
    with stop_on_signals():
        try:
            folder = claim_out_dir(
                out, run_identity("bench", args), resume=args.resume, overwrite=args.overwrite
            )
            out = folder.path
            finished = _multi_finished(out) if args.resume else []
            check()
            with EpisodeJournal(out, MULTI_ROW_FIELDS, rows=finished, lines=finished) as journal:
                result = run_multi_bench(
                    scene.lower(),
                    n_robots,
                    n_targets,
                    policies=policies,
                    episodes=episodes,
                    seed=args.seed,
                    iterations=args.iterations,
                    env_kwargs=kw,
                    progress=not args.no_progress,
                    reference=args.reference,
                    on_rows=lambda rows: journal.append_many(rows, rows),
                    finished=finished,
                )
            with held_signals():
                files = _write_multi(result, out)
        except MultiBenchInterrupted as e:
            try:
                with held_signals():
                    files = _write_multi(e.result, out) if e.result.rows else []
            except OSError:
                files = []
            n = sum(len({r["episode"] for r in rows}) for rows in e.result.rows.values())
            return _stopped_multi(e.signal_name, out, files, n)
        except RunInterrupted as e:
            return _stopped_multi(e.signal_name, out, files, 0)
        except (HigEnvError, OSError) as e:
            return failed("bench", e, folder)
        finally:
            if folder is not None:
                folder.release()
    print(
        f"\n{name}: {episodes} test episodes per policy ({result.data_source} data), seeds "
        f"{args.seed}..{args.seed + episodes - 1}, MCTS {args.iterations} iterations per "
        f"replanning; team return = {args.reward_mode} reward net of a measurement cost of "
        f"{args.measurement_cost:g} per sensing robot\n"
    )
    print(result.table())
    print(f"\n{result.intervals_table()}")
    took = time.perf_counter() - t0
    print(f"\nwrote {len(files)} files to {shown(out.resolve())}/ in {took:.1f} s")
    return 0


def _stopped_multi(signal_name: str, out: Path, files: list[Path], n: int) -> int:
    """A multi bench stopped by a signal: one line (``n`` finished policy episodes)."""
    where = shown(out.resolve())
    what = (
        f"wrote the summary of the {n} finished episodes to {where}/"
        if files
        else f"no episode had finished ({where}/ holds no records)"
    )
    print(
        f"bench: stopped by {signal_name}; {what}; continue with --resume --out {shown(out)}",
        file=sys.stderr,
        flush=True,
    )
    return 128 + int(getattr(signal, signal_name))


def _multi_finished(out: Path) -> list[dict[str, Any]]:
    """The rows of a multi bench journal, every line checked first (file and line named)."""
    from .recording import check_line

    path = out / "episodes.jsonl"
    rows = read_journal(out)
    for k, obj in enumerate(rows, 1):
        check_line(obj, f"{path}, line {k}", MULTI_ROW_CHECKS)
    return rows


def _write_multi(result: Any, out: Path) -> list[Path]:
    """``episodes.csv``, ``summary.json``, ``table.txt`` and ``episodes.jsonl`` (the rows in
    plan order) of a multi bench, each replacing the old file in one rename."""
    rows = [r for rs in result.rows.values() for r in rs]

    def write(tmp: Path) -> list[Path]:
        files = result.write(tmp)
        replace_file(tmp / "episodes.jsonl", "".join(json.dumps(r) + "\n" for r in rows))
        return [*files, tmp / "episodes.jsonl"]

    return replace_files(out, write)


def _whole(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _number(v: Any) -> bool:
    if isinstance(v, float):
        return True
    return isinstance(v, int) and not isinstance(v, bool) and abs(v) < 2**1024


#: The fields of a multi bench journal line, each with its check and what it must be.
MULTI_ROW_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "policy": (lambda v: isinstance(v, str) and bool(v), "a --multi policy name"),
    "episode": (_whole, "an integer >= 0"),
    "seed": (_whole, "an integer >= 0"),
    "target": (_whole, "an integer >= 0"),
    "trajectory": (_whole, "an integer >= 0"),
    "success": (lambda v: isinstance(v, bool), "true or false"),
    "n_measurements": (_whole, "an integer >= 0"),
    "n_detections": (_whole, "an integer >= 0"),
    "ade": (_number, "a number"),
    "weight_kld": (_number, "a number"),
    "team_return": (_number, "a number"),
    "sensing_actions": (_whole, "an integer >= 0"),
    "robot_steps": (_whole, "an integer >= 0"),
    "wall": (_number, "a number"),
}
