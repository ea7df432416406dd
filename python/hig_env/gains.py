"""The gain kinds: planner gains (``gain=``), env reward modes (``reward_mode=``) and bench
policies (``mcts-<gain>``) share one list, the Rust core's (docs/DESIGN.md section 8.4).

* ``"homotopic"``: the homotopic information gain (paper eqs. 6-8);
* ``"metric"``: the metric information gain (eq. 14);
* ``"hybrid"``: ``homotopic + lambda * metric`` with the weight ``lambda`` chosen on the
  training hours of the ATC validation protocol (:data:`HYBRID_WEIGHT`); ``"hybrid:0.3"`` sets
  it;
* ``"gated"``: the hybrid gain while a crossing can still change the class belief, 0 once the
  class is settled (``"gated:0.3"`` sets the weight);
* ``"trajectory"``: ``max(0, homotopic + mu * D - c)``, the class information plus ``mu`` nats
  per m^2 of expected reduction of the trajectory's mean squared error ``D``, net of a cost of
  ``c`` nats per measurement (:data:`TRAJECTORY_WEIGHT`, :data:`TRAJECTORY_COST`);
  ``"trajectory:2"`` sets ``mu``, ``"trajectory:2:0.05"`` both.
"""

from __future__ import annotations

from typing import Any

from . import params
from ._core import GAINS as _CORE_GAINS
from ._core import HYBRID_WEIGHT, TRAJECTORY_COST, TRAJECTORY_WEIGHT

__all__ = ["GAINS", "HYBRID_WEIGHT", "TRAJECTORY_COST", "TRAJECTORY_WEIGHT", "check_gain"]

#: Names of the gain kinds.
GAINS: tuple[str, ...] = tuple(_CORE_GAINS)


def check_gain(field: str, value: Any) -> str:
    """``value`` if it names a gain kind as the core reads it (a name of :data:`GAINS`,
    ``"hybrid:<weight>"``, ``"gated:<weight>"``, ``"trajectory:<mu>[:<cost>]"`` with numbers
    in ``[0, 1e12]`` and no whitespace), else an :class:`InvalidArgumentError` naming ``field``:
    the check of the parameter table's ``gain`` row."""
    checked: str = params.check("gain", value, argument=field)
    return checked
