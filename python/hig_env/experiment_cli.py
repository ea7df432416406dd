"""The ``experiment`` command: ``python -m hig_env experiment``.

Runs :func:`hig_env.run_experiment` for every (gain, planner) asked for, with a progress bar,
prints the summary table and writes an output folder like ``bench``'s
(``hig-experiment/<scene>-<date>-<time>/``): ``episodes.csv`` (one row per episode, the
``bench`` column names), ``episodes.jsonl`` (every field of every episode, one JSON object a
line), ``summary.json``, ``table.txt`` and the plots ``measurements.png``, ``de_t.png`` and
``sensing_heatmap.png``. Each method is named by :func:`method_name`: the ``bench`` policy
name of its planner, gain and variant followed by ``@experiment`` (``mcts-homotopic@experiment``,
``exact-metric@experiment``, ``mcts-paper-homotopic@experiment`` for the paper's MCTS variant),
because this protocol's episodes are not ``bench``'s (docs/DESIGN.md section 11.1).
"""

from __future__ import annotations

import argparse
import json
import os
import stat
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from . import cli_types as ct
from . import params

__all__ = ["PROTOCOL_SUFFIX", "add_arguments", "bench_name", "main", "method_name", "records"]

#: What follows the ``bench`` policy name in the name of an experiment method.
PROTOCOL_SUFFIX = "@experiment"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``experiment`` command's arguments (bad values are argparse errors, exit code 2)."""
    p.add_argument(
        "--scene",
        default=params.default("scene"),
        type=ct.scene_name,
        help="built-in scene, any case: atc, thor, sim3 .. sim7 (default %(default)s)",
    )
    p.add_argument(
        "--gain",
        nargs="+",
        default=[params.default("gain")],
        type=ct.gain_spec,
        help="information gain(s) of the heatcube, names of hig_env.GAINS (homotopic, metric, "
        "hybrid, gated, trajectory; hybrid:<weight> / gated:<weight> set the weight, "
        "trajectory:<mu>:<cost> the weight and cost; default homotopic)",
    )
    p.add_argument(
        "--planner",
        nargs="+",
        default=[params.default("planner")],
        choices=params.choices("planner"),
        help="planner(s): MCTS or the exact longest path (default mcts)",
    )
    p.add_argument(
        "--variant",
        default=params.default("variant"),
        choices=params.choices("variant"),
        help="MCTS settings: tuned (default) or paper (Algorithm 1 as published)",
    )
    p.add_argument(
        "--episodes",
        type=ct.positive_int,
        default=None,
        help="number of test trajectories, a seeded subset (default all)",
    )
    p.add_argument(
        "--seed", type=ct.non_negative_int, default=0, help="experiment seed (default 0)"
    )
    ct.add_data_dir_arguments(p)
    p.add_argument(
        "--iterations",
        type=ct.positive_int,
        default=params.default("iterations"),
        help="MCTS iterations per replanning (default %(default)s)",
    )
    p.add_argument(
        "--threshold",
        type=ct.unit_fraction,
        default=params.default("threshold"),
        help="node threshold, a fraction of the heatcube's maximum in [0, 1] (default %(default)s)",
    )
    p.add_argument(
        "--include-empty", action="store_true", help="keep the class () (the paper's ablation)"
    )
    p.add_argument(
        "--detection",
        default=None,
        choices=["gaussian", "hard_disc"],
        help="simulated detection: gaussian (paper eq. 9, default) or hard_disc",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="also run exact and both MCTS variants at every replanning and report the ratios",
    )
    p.add_argument(
        "--out", default=None, help="output folder (default hig-experiment/<scene>-<time>)"
    )
    p.add_argument(
        "--json",
        default=None,
        help="also write every episode's result to this file (JSON Lines, one episode a "
        "line) at the end; a FIFO, device or folder is refused, an existing file kept unless "
        "--overwrite or --resume",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in --out (same options): run only the episodes "
        "it has not finished",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run already in --out (otherwise a used folder is refused)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def method_name(gain: str, planner: str, variant: str = params.default("variant")) -> str:
    """The name of an experiment method: ``<planner>[-paper]-<gain>@experiment``, the ``bench``
    policy name of the same planner, gain and variant followed by :data:`PROTOCOL_SUFFIX`.
    The two commands run a planner under different protocols (straight travel to the node
    against the env's actions, other draws of the detections: docs/DESIGN.md section 11.1), so
    their results never share a name."""
    base = f"{params.planner_name(planner, variant)}-{gain}"
    return base + PROTOCOL_SUFFIX


def bench_name(name: str) -> str | None:
    """The ``bench`` policy name of the experiment method ``name`` (``mcts-homotopic`` for
    ``mcts-homotopic@experiment``); ``None`` if ``name`` is not an experiment method's."""
    if name.endswith(PROTOCOL_SUFFIX) and len(name) > len(PROTOCOL_SUFFIX):
        return name.removesuffix(PROTOCOL_SUFFIX)
    return None


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "f":
            return np.where(np.isnan(v), None, v).tolist()  # type: ignore[call-overload]
        return v.tolist()
    if isinstance(v, (np.integer, np.floating, np.bool_)):
        return v.item()
    if isinstance(v, tuple):
        return list(v)
    return v


def records(name: str, results: list[dict[str, Any]], seed: int) -> list[Any]:
    """``bench`` episode records of experiment results (the weight KLD the final one).

    The return is NaN: ``mean_return`` is the env's reward net of its measurement cost
    wherever it appears, and the experiment runs no env (its realised gain per measurement
    stays in the ``kl_reward`` array of ``--json``)."""
    from ._core import episode_seed
    from .bench import EpisodeRecord

    out = []
    for k, r in enumerate(results):
        ts = np.asarray(r["measurement_t"]).astype(int)
        rob = np.asarray(r["measurement_robot"], dtype=float).reshape(-1, 2)
        zs = np.asarray(r["measurement_z"], dtype=float).reshape(-1, 2)
        meas = [
            (
                int(t),
                (float(p[0]), float(p[1])),
                None if np.isnan(z).any() else (float(z[0]), float(z[1])),
            )
            for t, p, z in zip(ts, rob, zs, strict=True)
        ]
        kld = np.asarray(r["weight_kld"], dtype=float)
        out.append(
            EpisodeRecord(
                policy=name,
                episode=int(r.get("episode", k)),
                seed=int(episode_seed(seed, int(r["index"]))),
                trajectory=int(r["index"]),
                ret=float("nan"),
                success=bool(r["success"]),
                n_measurements=int(r["n_measurements"]),
                n_detections=int(r["n_detections"]),
                ade=float(r["ade"]),
                weight_kld=float(kld[-1]) if kld.size else float("nan"),
                wall_time=float(r["wall_time"]),
                true_signature=str(r["true_signature_str"]),
                map_signature=str(r["map_signature_str"]),
                de=np.asarray(r["de"], dtype=float),
                measurements=meas,
            )
        )
    return out


def check_json_target(path: str, replace: bool) -> Path:
    """The ``--json`` file, checked before any work: not a FIFO, device or folder, in a
    writable folder, and not an existing file unless ``replace``."""
    from .bench.output import OutputFolderError

    target = Path(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputFolderError(f"--json {target} cannot be used: {e.strerror}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise OutputFolderError(f"--json {target} is {kind}")
        if not replace:
            raise OutputFolderError(
                f"--json {target} exists: pass --overwrite to replace it, or another file"
            )
    parent = target.absolute().parent
    if not parent.is_dir():
        raise OutputFolderError(f"--json {target}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or (
        st is not None and not os.access(target, os.W_OK)
    ):
        raise OutputFolderError(f"--json {target} is not writable")
    return target


def _line(r: dict[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps({k: _jsonable(v) for k, v in r.items()}))


def main(args: argparse.Namespace) -> int:
    """Run the experiment from parsed arguments; print the table and where the files went.

    Each finished episode is appended to ``episodes.csv`` and ``episodes.jsonl`` in ``--out``
    at once; SIGINT or SIGTERM stops the run with one line and the summary of what finished;
    ``--resume`` runs the rest."""
    from .bench import write_plots
    from .bench.cli import check_before_work, failed, shown, stopped
    from .bench.episodes import ROW_FIELDS
    from .bench.output import EpisodeJournal, RunFolder, claim_out_dir
    from .bench.recording import run_identity
    from .bench.stopping import RunInterrupted, held_signals, stop_on_signals
    from .errors import HigEnvError

    check_before_work(args, len(args.gain) * len(args.planner))
    t0 = time.perf_counter()
    out = Path(args.out) if args.out else default_out_dir(args.scene)
    json_target = check_json_target(args.json, args.overwrite or args.resume) if args.json else None
    methods = [(g, p) for g in args.gain for p in args.planner]
    raw: dict[str, list[dict[str, Any]]] = {method_name(g, p, args.variant): [] for g, p in methods}
    folder: RunFolder | None = None
    result: Any = None
    files: list[Path] = []
    with stop_on_signals():
        try:
            folder = claim_out_dir(
                out, run_identity("experiment", args), resume=args.resume, overwrite=args.overwrite
            )
            out = folder.path
            previous = _finished_lines(out, raw, args.seed) if args.resume else []
            rows = [row for _, _, row in previous]
            lines = [r for _, r, _ in previous]
            with EpisodeJournal(out, ROW_FIELDS, rows=rows, lines=lines) as journal:
                _run_methods(args, methods, raw, journal)
            with held_signals():
                result, files = _write_results(args, raw, out, json_target)
            if files and not args.no_plots:
                files += write_plots(result, out)
        except RunInterrupted as e:
            try:
                with held_signals():
                    result, files = _write_results(args, raw, out, json_target)
            except OSError:
                files = []
            return stopped("experiment", e.signal_name, out, files, result)
        except (HigEnvError, OSError) as e:
            return failed("experiment", e, folder)
        finally:
            if folder is not None:
                folder.release()
    n = len(next(iter(result.records.values())))
    print(
        f"\nscene {args.scene} ({result.data_source} data): {n} test episodes per method, "
        f"seed {args.seed}, MCTS {args.iterations} iterations per replanning ({args.variant})\n"
    )
    print(result.table())
    print(
        f"\nwrote {len(files)} files to {shown(out.resolve())}/ in "
        f"{time.perf_counter() - t0:.1f} s:"
    )
    for f in files:
        print(f"  {shown(f.name)}")
    return 0


#: The fields of an experiment journal line that name its method and episode.
_LINE_KEYS = ("gain", "planner", "variant", "index")


def _finished_lines(
    out: Path, raw: dict[str, list[dict[str, Any]]], seed: int
) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """The journal of ``out`` for ``--resume``: every line checked as an experiment record
    before any work (an :class:`OutputFolderError` naming the file and the line), the lines
    of this run's methods put into ``raw`` (the last of any repeated episode); returns
    ``(method, line, CSV row)`` of each."""
    from .bench.output import OutputFolderError, read_journal

    path = out / "episodes.jsonl"
    for k, r in enumerate(read_journal(out), 1):
        where = f"{path}, line {k}"
        for key in _LINE_KEYS:
            if key not in r:
                raise OutputFolderError(f"{where}: not a record of this run: no field {key!r}")
        if not all(isinstance(r[key], str) for key in _LINE_KEYS[:3]):
            raise OutputFolderError(f"{where}: not a record of this run: gain, planner, variant")
        if not isinstance(r["index"], int) or isinstance(r["index"], bool) or r["index"] < 0:
            raise OutputFolderError(
                f"{where}: not a record of this run: index = {r['index']!r:.60}, expected an "
                "integer >= 0"
            )
        try:
            name = method_name(r["gain"], r["planner"], r["variant"])
            records(name, [r], seed)
        except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as e:
            what = f"no field {e}" if isinstance(e, KeyError) else " ".join(str(e).split())[:200]
            raise OutputFolderError(f"{where}: not a record of this run: {what}") from None
        if name in raw:
            raw[name] = [q for q in raw[name] if q["index"] != r["index"]] + [r]
    previous = [(n, r) for n, rs in raw.items() for r in rs]
    return [(n, r, records(n, [r], seed)[0].row()) for n, r in previous]


def _run_methods(
    args: argparse.Namespace,
    methods: list[tuple[str, str]],
    raw: dict[str, list[dict[str, Any]]],
    journal: Any,
) -> None:
    """Run every method's episodes not in ``raw`` yet, appending each to ``raw`` and
    ``journal`` as it finishes."""
    from .bench.stopping import check
    from .experiment import planner_ratios, run_experiment

    compare = ["exact", "mcts", "mcts-paper"] if args.compare else []
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=None, unit="ep", desc=f"experiment {args.scene}", dynamic_ncols=True)
    try:
        for gain, planner in methods:
            name = method_name(gain, planner, args.variant)
            check()
            if bar is not None:
                bar.set_postfix_str(name)

            def keep(results: list[dict[str, Any]], name: str = name) -> None:
                for r in results:
                    line = _line(r)
                    raw[name].append(line)
                    journal.append(records(name, [line], args.seed)[0].row(), line)
                check()

            run_experiment(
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
                progress=bar,
                skip=[int(r["index"]) for r in raw[name]],
                on_results=keep,
            )
    finally:
        if bar is not None:
            bar.close()
    if args.compare:
        for name, res in raw.items():
            for other, q in planner_ratios(res).items():
                print(
                    f"{name}: {other} / exact over {int(q['replannings'])} replannings: "
                    f"mean {q['mean']:.4f}, min {q['min']:.3f}, >= 95 % in "
                    f"{q['share_95']:.1f} %, optimal in {q['share_optimal']:.1f} %"
                )


def _write_results(
    args: argparse.Namespace,
    raw: dict[str, list[dict[str, Any]]],
    out: Path,
    json_target: Path | None,
) -> tuple[Any, list[Path]]:
    """The summary files of the finished episodes (each method's in test-split order) and
    the ``--json`` copy."""
    from ._core import Scene
    from .bench import BenchResult
    from .bench.output import replace_file
    from .bench.recording import write_summary

    for res in raw.values():
        res.sort(key=lambda r: int(r["index"]))
    by_method = {name: records(name, res, args.seed) for name, res in raw.items()}
    sources = {str(r["data_source"]) for res in raw.values() for r in res}
    scene = Scene.builtin(args.scene)
    result = BenchResult(
        env_id=f"experiment {args.scene}",
        env_kwargs={"include_empty": args.include_empty, "variant": args.variant},
        data_source=", ".join(sorted(sources)),
        n_trajectories=max((len(r) for r in raw.values()), default=0),
        seed=args.seed,
        iterations=args.iterations,
        records=by_method,
        scene=scene,
        workspace=scene.workspace,
    )
    lines = [r for res in raw.values() for r in res]
    files = write_summary(result, out, extra_lines=lines)
    if files and json_target is not None:
        replace_file(json_target, "".join(json.dumps(r) + "\n" for r in lines))
    return result, files


def default_out_dir(scene: str) -> Path:
    """``hig-experiment/<scene>-<YYYYmmdd-HHMMSS>`` in the working directory."""
    return Path("hig-experiment") / f"{scene}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
