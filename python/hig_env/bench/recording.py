"""A benchmark run's folder from start to end: its identity from the command line, the journal
of finished episodes (with what an earlier part of the run left, for ``--resume``), and the
summary files of whatever finished, in plan order whatever order the episodes finished in."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .output import EpisodeJournal, OutputFolderError, read_journal, replace_file

if TYPE_CHECKING:
    from .episodes import EpisodeRecord
    from .runner import BenchResult

__all__ = [
    "RUN_ONLY_OPTIONS",
    "check_line",
    "finished_records",
    "record_from_line",
    "replace_files",
    "run_identity",
    "write_summary",
]

#: Options that change how a run goes but not a record (left out of its identity).
RUN_ONLY_OPTIONS = frozenset(
    {
        "command",
        "func",
        "out",
        "resume",
        "overwrite",
        "workers",
        "ray",
        "ray_workers",
        "no_plots",
        "no_progress",
        "json",
    }
)


def run_identity(command: str, args: argparse.Namespace) -> dict[str, Any]:
    """What makes two runs the same run: the command, the package version and every option
    that is not in :data:`RUN_ONLY_OPTIONS` (paths made absolute)."""
    from .. import __version__

    ident: dict[str, Any] = {"command": command, "version": __version__}
    for key, value in sorted(vars(args).items()):
        if key in RUN_ONLY_OPTIONS:
            continue
        if key in ("data_dir", "test_data_dir", "model", "rllib_checkpoint") and value:
            value = (
                [os.path.abspath(v) for v in value]
                if isinstance(value, list)
                else os.path.abspath(value)
            )
        ident[key] = value
    return json.loads(json.dumps(ident, default=str))


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    """A JSON number that is a float (NaN and infinities included: records hold them), an int
    within the float range included."""
    if isinstance(v, float):
        return True
    return isinstance(v, int) and not isinstance(v, bool) and abs(v) < 2**1024


def _is_point(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)


def _is_measurement(v: Any) -> bool:
    return (
        isinstance(v, list)
        and len(v) == 3
        and _is_int(v[0])
        and v[0] >= 0
        and _is_point(v[1])
        and (v[2] is None or _is_point(v[2]))
    )


#: The fields of a record's JSON line, each with its check and what it must be.
_RECORD_FIELDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "policy": (lambda v: isinstance(v, str) and bool(v), "a policy name"),
    "episode": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "seed": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "trajectory": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "ret": (_is_number, "a number"),
    "success": (lambda v: isinstance(v, bool), "true or false"),
    "n_measurements": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "n_detections": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "ade": (_is_number, "a number"),
    "weight_kld": (_is_number, "a number"),
    "wall_time": (_is_number, "a number"),
    "true_signature": (lambda v: isinstance(v, str), "a string"),
    "map_signature": (lambda v: isinstance(v, str), "a string"),
    "de": (lambda v: isinstance(v, list) and all(_is_number(x) for x in v), "a list of numbers"),
    "measurements": (
        lambda v: isinstance(v, list) and all(_is_measurement(m) for m in v),
        "a list of [t, [x, y], [zx, zy] or null]",
    ),
}

#: Fields a record's line may leave out (records of older runs).
_OPTIONAL_FIELDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "coverage_pairs": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "coverage_map_inside": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "coverage_mix_inside": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "pred_loglik": (_is_number, "a number"),
}


def check_line(
    obj: dict[str, Any],
    where: str,
    required: dict[str, tuple[Callable[[Any], bool], str]],
    optional: dict[str, tuple[Callable[[Any], bool], str]] | None = None,
) -> None:
    """Check a journal line ``obj`` against the fields ``required`` (and ``optional``, when
    present): an :class:`OutputFolderError` ``<where>: not a record of this run: ...``
    naming the first missing or wrong field."""
    for key, (ok, expected) in required.items():
        if key not in obj:
            raise OutputFolderError(f"{where}: not a record of this run: no field {key!r}")
        if not ok(obj[key]):
            raise OutputFolderError(
                f"{where}: not a record of this run: {key} = {_shown(obj[key])}, expected "
                f"{expected}"
            )
    for key, (ok, expected) in (optional or {}).items():
        if key in obj and not ok(obj[key]):
            raise OutputFolderError(
                f"{where}: not a record of this run: {key} = {_shown(obj[key])}, expected "
                f"{expected}"
            )


def record_from_line(obj: dict[str, Any], where: str) -> EpisodeRecord:
    """The :class:`EpisodeRecord` of a journal line, checked field by field first
    (:func:`check_line`; ``where`` names the file and the line)."""
    from .episodes import EpisodeRecord

    check_line(obj, where, _RECORD_FIELDS, _OPTIONAL_FIELDS)
    try:
        return EpisodeRecord.from_json(obj)
    except (OverflowError, ValueError, TypeError) as e:  # e.g. a coordinate beyond a float
        raise OutputFolderError(f"{where}: not a record of this run: {e}") from None


def finished_records(folder: Path) -> list[EpisodeRecord]:
    """The records in ``folder/episodes.jsonl`` (the last of any repeated episode), every
    line checked before any is used: a line that is not a record is an
    :class:`OutputFolderError` naming the file and the line."""
    path = Path(folder) / "episodes.jsonl"
    by_key: dict[tuple[str, int], EpisodeRecord] = {}
    for k, obj in enumerate(read_journal(folder), 1):
        rec = record_from_line(obj, f"{path}, line {k}")
        by_key[(rec.policy, rec.episode)] = rec
    return list(by_key.values())


def open_journal(folder: Path, finished: Iterable[EpisodeRecord]) -> EpisodeJournal:
    """The journal of ``folder``, holding ``finished`` first."""
    from .episodes import ROW_FIELDS

    finished = list(finished)
    return EpisodeJournal(
        folder,
        ROW_FIELDS,
        rows=[r.row() for r in finished],
        lines=[r.to_json() for r in finished],
    )


def journal_writer(journal: EpisodeJournal) -> Callable[[EpisodeRecord], None]:
    """``on_record`` of :func:`hig_env.bench.run_bench` appending to ``journal``."""

    def write(rec: EpisodeRecord) -> None:
        journal.append(rec.row(), rec.to_json())

    return write


def write_summary(
    result: BenchResult,
    folder: Path,
    extra_lines: Sequence[dict[str, Any]] | None = None,
) -> list[Path]:
    """``episodes.csv``, ``summary.json`` and ``table.txt`` of ``result`` (its records in
    plan order) and ``episodes.jsonl`` (each record's :meth:`to_json`, or ``extra_lines``),
    each replacing the old file in one rename. Nothing is written without records."""
    from .report import write_records

    recs = [r for rs in result.records.values() for r in rs]
    if not recs:
        return []
    # A policy a stopped run had not reached yet has no summary row.
    result = dataclasses.replace(result, records={k: v for k, v in result.records.items() if v})
    lines = [r.to_json() for r in recs] if extra_lines is None else list(extra_lines)

    def write(tmp: Path) -> list[Path]:
        files = write_records(result, tmp)
        replace_file(tmp / "episodes.jsonl", "".join(json.dumps(o) + "\n" for o in lines))
        return [*files, tmp / "episodes.jsonl"]

    return replace_files(folder, write)


def replace_files(folder: Path, write: Callable[[Path], list[Path]]) -> list[Path]:
    """Files ``write`` puts into a temporary folder in ``folder`` (``.summary-<pid>``), each
    then renamed over its namesake in ``folder``; their new paths. The temporary folder is
    removed whatever happens."""
    tmp = folder / f".summary-{os.getpid()}"
    tmp.mkdir(exist_ok=True)
    try:
        out = []
        for f in write(tmp):
            os.replace(f, folder / f.name)
            out.append(folder / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out
