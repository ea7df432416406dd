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

from .output import EpisodeJournal, read_journal, replace_file

if TYPE_CHECKING:
    from .episodes import EpisodeRecord
    from .runner import BenchResult

__all__ = ["RUN_ONLY_OPTIONS", "finished_records", "run_identity", "write_summary"]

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


def finished_records(folder: Path) -> list[EpisodeRecord]:
    """The records in ``folder/episodes.jsonl`` (the last of any repeated episode)."""
    from .episodes import EpisodeRecord

    by_key: dict[tuple[str, int], EpisodeRecord] = {}
    for obj in read_journal(folder):
        rec = EpisodeRecord.from_json(obj)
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
    tmp = folder / f".summary-{os.getpid()}"
    tmp.mkdir(exist_ok=True)
    try:
        files = write_records(result, tmp)
        lines = [r.to_json() for r in recs] if extra_lines is None else list(extra_lines)
        replace_file(tmp / "episodes.jsonl", "".join(json.dumps(o) + "\n" for o in lines))
        files.append(tmp / "episodes.jsonl")
        out = []
        for f in files:
            os.replace(f, folder / f.name)
            out.append(folder / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out
