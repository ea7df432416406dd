"""The gain kinds: planner gains (``gain=``), env reward modes (``reward_mode=``) and bench
policies (``mcts-<gain>``) share one list, the Rust core's (docs/DESIGN.md section 8.4).

* ``"homotopic"``: the homotopic information gain (paper eqs. 6-8);
* ``"metric"``: the metric information gain (eq. 14);
* ``"hybrid"``: ``homotopic + lambda * metric`` with the weight ``lambda`` chosen on the
  training hours of the ATC validation protocol (:data:`HYBRID_WEIGHT`); ``"hybrid:0.3"`` sets
  it;
* ``"gated"``: the hybrid gain while a crossing can still change the class belief, 0 once the
  class is settled (``"gated:0.3"`` sets the weight).
"""

from __future__ import annotations

from typing import Any

from ._core import GAINS as _CORE_GAINS
from ._core import HYBRID_WEIGHT
from .errors import InvalidArgumentError

__all__ = ["GAINS", "HYBRID_WEIGHT", "check_gain"]

#: Names of the gain kinds.
GAINS: tuple[str, ...] = tuple(_CORE_GAINS)
_WEIGHTED = ("hybrid", "gated")


def check_gain(field: str, value: Any) -> str:
    """``value`` if it names a gain kind (a name of :data:`GAINS`, or ``"hybrid:<weight>"`` /
    ``"gated:<weight>"`` with a finite weight >= 0), else an :class:`InvalidArgumentError`
    naming ``field``."""
    if isinstance(value, str):
        name, sep, weight = value.partition(":")
        if name in GAINS and not sep:
            return value
        if name in _WEIGHTED and sep:
            try:
                w = float(weight)
            except ValueError:
                w = float("nan")
            if w >= 0 and w != float("inf"):
                return value
    raise InvalidArgumentError(
        f"{field} must be one of {GAINS}, 'hybrid:<weight>' or 'gated:<weight>' with a finite "
        "weight >= 0, "
        f"got {value!r}"
    )
