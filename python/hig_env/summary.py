"""The one summary of a set of tracking episodes, computed by the core
(``hig_env._core.summarize``; docs/DESIGN.md, section "Metrics").

:func:`summarize` reads the per-episode fields of experiment results
(:func:`hig_env.run_experiment`) or benchmark rows (:meth:`hig_env.bench.EpisodeRecord.row`)
and returns one float per column of :data:`COLUMNS`; :func:`format_summary` prints labelled
summaries as a text or Markdown table. Both ADE columns are named for what they average:
``mean_ade`` over the successful episodes (the reference evaluation drops failures) and
``mean_ade_all`` over all episodes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import _core
from .errors import InvalidArgumentError

__all__ = ["COLUMNS", "format_summary", "summarize"]

#: The summary's columns in table order (``key``, ``header``, ``meaning``, ``scale``,
#: ``decimals``), as the core defines them.
COLUMNS: list[dict[str, Any]] = _core.summary_columns()


def _final(v: Any) -> float:
    """An episode's weight KLD: the last of a per-measurement array, or the scalar itself."""
    a = np.asarray(v, dtype=np.float64).ravel()
    return float(a[-1]) if a.size else float("nan")


def summarize(episodes: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """The summary columns (:data:`COLUMNS`) of a list of episodes.

    Each episode needs ``success``, ``n_measurements``, ``n_detections``, ``ade``,
    ``wall_time``, ``true_signature`` and ``map_signature``; ``weight_kld`` (a scalar or the
    per-measurement array, whose last value counts), ``ret`` and the calibration fields
    (``coverage_pairs``, ``coverage_map_inside``, ``coverage_mix_inside``,
    ``pred_loglik``) are used when present.
    """
    if not episodes:
        raise InvalidArgumentError("summarize needs at least one episode")
    kld = [_final(e["weight_kld"]) if "weight_kld" in e else float("nan") for e in episodes]
    ret = [float(e["ret"]) if "ret" in e else float("nan") for e in episodes]
    calib: dict[str, Any] = {}
    if all("coverage_pairs" in e for e in episodes):
        calib = dict(
            coverage_pairs=[int(e["coverage_pairs"]) for e in episodes],
            coverage_map_inside=[int(e["coverage_map_inside"]) for e in episodes],
            coverage_mix_inside=[int(e["coverage_mix_inside"]) for e in episodes],
            pred_loglik=[float(e.get("pred_loglik", np.nan)) for e in episodes],
        )
    return dict(
        _core.summarize(
            success=[bool(e["success"]) for e in episodes],
            n_measurements=[int(e["n_measurements"]) for e in episodes],
            n_detections=[int(e["n_detections"]) for e in episodes],
            ade=[float(e["ade"]) for e in episodes],
            wall_time=[float(e["wall_time"]) for e in episodes],
            class_correct=[
                tuple(e["map_signature"]) == tuple(e["true_signature"]) for e in episodes
            ],
            weight_kld=kld,
            ret=ret,
            **calib,
        )
    )


def format_summary(
    rows: Sequence[tuple[str, Mapping[str, Any]]], label: str = "method", markdown: bool = False
) -> str:
    """A text (or Markdown) table of ``(label, summarize(...))`` rows; columns without a
    finite value in any row are left out."""
    return _core.format_summary(
        [(str(name), {c["key"]: s.get(c["key"]) for c in COLUMNS}) for name, s in rows],
        label=label,
        markdown=markdown,
    )
