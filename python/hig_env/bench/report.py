"""The benchmark's report: the summary rows (the core's summary, :mod:`hig_env.summary`), the
text and Markdown tables, the record files (``episodes.csv``, ``summary.json``,
``table.txt``) and the replacement of one section of a Markdown file."""

from __future__ import annotations

import csv
import json
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import summary

if TYPE_CHECKING:
    from .runner import BenchResult, EpisodeRecord

__all__ = [
    "RESULTS_PREAMBLE",
    "format_table",
    "markdown_table",
    "summarize",
    "update_markdown_section",
    "write_records",
]


def summarize(name: str, records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """:func:`hig_env.summary.summarize` of one policy's episodes, with ``policy``: success
    rate (%), median measurements (t = 0 included), ``mean_ade`` over the successful episodes
    and ``mean_ade_all`` over all, mean weight KLD, class accuracy, median wall time per
    episode (s), mean return, and the number of episodes."""
    return {"policy": name, **summary.summarize([r.row() for r in records])}


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """Aligned text table of :func:`summarize` rows."""
    return summary.format_summary([(r["policy"], r) for r in rows], label="policy")


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table of :func:`summarize` rows (same columns as :func:`format_table`)."""
    return summary.format_summary([(r["policy"], r) for r in rows], label="policy", markdown=True)


def write_records(result: BenchResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``episodes.csv`` (one row per episode), ``summary.json`` and ``table.txt``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [r.row() for recs in result.records.values() for r in recs]
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    meta = {
        "env_id": result.env_id,
        "env_kwargs": result.env_kwargs,
        "data_source": result.data_source,
        "n_trajectories": result.n_trajectories,
        "seed": result.seed,
        "iterations": result.iterations,
        "summary": result.summary(),
    }
    (out / "summary.json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    (out / "table.txt").write_text(result.table() + "\n")
    return [out / "episodes.csv", out / "summary.json", out / "table.txt"]


#: The start of a new ``docs/RESULTS.md``.
RESULTS_PREAMBLE = """# Results

Sections of this file are written by scripts; each lies between `<!-- name:begin -->` and
`<!-- name:end -->` markers and is replaced only by its own script.
"""


def update_markdown_section(
    path: str | os.PathLike[str], key: str, title: str, body: str, preamble: str = ""
) -> None:
    """Create or replace one section of a Markdown file, leaving the rest untouched.

    The section is everything between ``<!-- key:begin -->`` and ``<!-- key:end -->``; when the
    markers are absent it is appended (with ``## title`` above it). A new file starts with
    ``preamble``.
    """
    p = Path(path)
    text = p.read_text() if p.exists() else preamble
    begin, end = f"<!-- {key}:begin -->", f"<!-- {key}:end -->"
    block = f"{begin}\n{body.strip()}\n{end}"
    pat = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if pat.search(text):
        text = pat.sub(lambda _: block, text, count=1)
    else:
        text = text.rstrip("\n") + ("\n\n" if text.strip() else "") + f"## {title}\n\n{block}\n"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text if text.endswith("\n") else text + "\n")
