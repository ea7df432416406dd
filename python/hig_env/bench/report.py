"""The benchmark's report: the summary rows (the core's summary, :mod:`hig_env.summary`), the
text and Markdown tables, the record files (``episodes.csv``, ``summary.json``,
``table.txt``) and the replacement of one section of a Markdown file."""

from __future__ import annotations

import csv
import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import stats, summary

if TYPE_CHECKING:
    from .episodes import EpisodeRecord
    from .runner import BenchResult

__all__ = [
    "INTERVAL_METRICS",
    "RESULTS_PREAMBLE",
    "format_intervals",
    "format_table",
    "intervals",
    "markdown_table",
    "summarize",
    "update_markdown_section",
    "write_records",
    "write_results",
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


#: The per-episode metrics given with an interval: ``(key, label, episode value, statistic)``;
#: the statistic over the episodes is the table's (a rate in %, a median or a mean).
INTERVAL_METRICS: tuple[tuple[str, str, str, str], ...] = (
    ("success", "success %", "success", "rate"),
    ("n_measurements", "median meas.", "n_measurements", "median"),
    ("ade", "mean_ade [m]", "ade", "mean_success"),
    ("ade_all", "mean_ade_all [m]", "ade", "mean"),
    ("ret", "mean return", "ret", "mean"),
)


def _episode_values(recs: Sequence[EpisodeRecord], key: str, stat: str) -> np.ndarray:
    v = np.array([float(getattr(r, key)) for r in recs], dtype=np.float64)
    if stat == "mean_success":  # mean ADE over the successful episodes, as the table's
        ok = np.array([bool(r.success) for r in recs])
        v = np.where(ok, v, np.nan)
    return v


def _stat(stat: str) -> Any:
    if stat == "rate":
        return lambda a: 100.0 * float(np.mean(a))
    if stat == "median":
        return lambda a: float(np.median(a))
    return lambda a: float(np.mean(a))


def intervals(
    records: Mapping[str, Sequence[EpisodeRecord]], reference: str, seed: int = 0
) -> list[dict[str, Any]]:
    """For every row and metric of :data:`INTERVAL_METRICS`: the statistic, its 95 % percentile
    bootstrap interval over the episodes, and the paired comparison with the ``reference``
    row on the same episodes (:mod:`hig_env.stats`): for a median (the measurement count) the
    median per-episode difference and the sign test's p-value, else the mean per-episode
    difference and the sign-flip test's p-value."""
    ref = records[reference]
    out = []
    for name, recs in records.items():
        row: dict[str, Any] = {"policy": name}
        for key, _, attr, stat in INTERVAL_METRICS:
            v = _episode_values(recs, attr, stat)
            f = _stat(stat)
            finite = v[~np.isnan(v)]
            row[key] = f(finite) if finite.size else float("nan")
            row[f"{key}_ci"] = stats.bootstrap_ci(v, f, seed=seed)
            if name != reference and len(recs) == len(ref):
                w = _episode_values(ref, attr, stat)
                scale = 100.0 if stat == "rate" else 1.0
                if stat == "median":
                    d, p = stats.sign_test(v, w)
                else:
                    d, p = stats.paired_test(v, w, seed=seed)
                row[f"{key}_diff"] = scale * d
                row[f"{key}_p"] = p
        out.append(row)
    return out


def format_intervals(rows: Sequence[dict[str, Any]], reference: str) -> str:
    """The intervals as a text table: ``value [low, high]`` per metric, then the paired
    difference from the reference row and its p-value."""
    head = ["policy", *(label for _, label, _, _ in INTERVAL_METRICS)]
    head += [f"{label} - ref (p)" for _, label, _, _ in INTERVAL_METRICS]
    lines = []
    for r in rows:
        cells = [str(r["policy"])]
        for key, _, _, _ in INTERVAL_METRICS:
            lo, hi = r[f"{key}_ci"]
            cells.append(f"{r[key]:.2f} [{lo:.2f}, {hi:.2f}]")
        for key, _, _, _ in INTERVAL_METRICS:
            cells.append(
                f"{r[f'{key}_diff']:+.2f} ({r[f'{key}_p']:.3f})" if f"{key}_diff" in r else "-"
            )
        lines.append(cells)
    widths = [max(len(x[i]) for x in [head, *lines]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    title = (
        f"95 % bootstrap intervals over episodes; differences from {reference} on the same "
        "episodes with a two-sided p-value: the median per episode and the sign test for the "
        "measurements, the mean per episode and the sign-flip test for the others"
    )
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([title, fmt.format(*head), rule, *(fmt.format(*x) for x in lines)])


def write_records(result: BenchResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``episodes.csv`` (one row per episode), ``summary.json`` and ``table.txt``."""
    meta = {
        "env_id": result.env_id,
        "env_kwargs": result.env_kwargs,
        "data_source": result.data_source,
        "n_trajectories": result.n_trajectories,
        "seed": result.seed,
        "iterations": result.iterations,
        "reward_mode": result.env_kwargs.get("reward_mode"),
        "measurement_cost": result.env_kwargs.get("measurement_cost", 0.0),
        "summary": result.summary(),
        "reference": result.reference_row(),
        "intervals": result.intervals(),
    }
    rows = [r.row() for recs in result.records.values() for r in recs]
    table = result.table() + "\n\n" + result.intervals_table()
    return write_results(out_dir, rows, meta, table)


def write_results(
    out_dir: str | os.PathLike[str],
    rows: Sequence[dict[str, Any]],
    meta: dict[str, Any],
    table: str,
) -> list[Path]:
    """Write ``rows`` to ``episodes.csv`` (the columns of the first row), ``meta`` to
    ``summary.json`` and ``table`` to ``table.txt`` in ``out_dir`` (created); their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "summary.json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    (out / "table.txt").write_text(table + "\n")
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
