"""The parameter table of the core (``hig_env::params``, docs/DESIGN.md section 2.3).

Every user-facing parameter has one row: name, type, default, check and a one-line doc. The
envs, :class:`~hig_env.envs.EnvSettings`, both command lines and the planning calls take their
defaults from :func:`default` and check their arguments with :func:`check`, which asks the
core; nothing here holds a default or a rule of its own. NumPy scalars are taken as the Python
numbers they hold and ``os.PathLike`` paths as their strings before the core's check.

>>> from hig_env import params
>>> params.default("iterations")
5000
>>> params.check("scene", "ATC")
'atc'
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core

__all__ = [
    "PARAMETERS",
    "Parameter",
    "check",
    "check_all",
    "choices",
    "default",
    "doc_table",
    "planner_name",
]


@dataclass(frozen=True)
class Parameter:
    """One row of the table."""

    name: str
    #: The Python type it accepts (``"int"``, ``"str | None"``, ...).
    type: str
    default: Any
    #: What it accepts, as ``must be ...``.
    check: str
    #: The accepted strings of a choice (None for other types).
    choices: tuple[str, ...] | None
    #: The calls that take it: ``env``, ``multi``, ``planner``, ``evaluation``, ``dataset``,
    #: ``policy``.
    scopes: tuple[str, ...]
    doc: str


#: Every parameter by name, in the core's order.
PARAMETERS: dict[str, Parameter] = {
    row["name"]: Parameter(
        **{
            **row,
            "scopes": tuple(row["scopes"]),
            "choices": None if row["choices"] is None else tuple(row["choices"]),
        }
    )
    for row in _core.parameters_table()
}


def default(name: str) -> Any:
    """The default of the parameter ``name``."""
    return PARAMETERS[name].default


def check(name: str, value: Any, *, argument: str | None = None) -> Any:
    """``value`` checked by the core for the parameter ``name`` (see the module docstring);
    a refused value raises :class:`~hig_env.errors.InvalidArgumentError` naming ``name``, or
    ``argument``: another argument that takes the rule of ``name``'s row (a required path
    takes ``data_dir``'s)."""
    if isinstance(value, np.generic):
        value = value.item()
    elif "os.PathLike" in PARAMETERS[name].type and isinstance(value, os.PathLike):
        value = os.fspath(value)
    return _core.check_parameter(name, value, argument)


def check_all(**values: Any) -> dict[str, Any]:
    """:func:`check` of every keyword argument."""
    return {name: check(name, v) for name, v in values.items()}


def choices(name: str) -> tuple[str, ...]:
    """The accepted strings of the choice parameter ``name``."""
    c = PARAMETERS[name].choices
    if c is None:
        raise KeyError(f"{name} is not a choice")
    return c


def planner_name(planner: str, variant: str) -> str:
    """The core's name of the ``planner`` and ``variant`` rows' choice: ``"exact"``, ``"mcts"``
    (tuned) or ``"mcts-paper"`` (the paper's Algorithm 1); the bench's policy names and the
    experiment's method names begin with it."""
    planner, variant = check("planner", planner), check("variant", variant)
    return "mcts-paper" if planner == "mcts" and variant == "paper" else planner


def doc_table(scope: str) -> str:
    """A Markdown table (argument, type, default, meaning) of the parameters of ``scope``."""
    lines = ["| argument | type | default | meaning |", "|---|---|---|---|"]
    for p in PARAMETERS.values():
        if scope in p.scopes:
            lines.append(f"| ``{p.name}`` | {p.type} | ``{p.default!r}`` | {p.doc} |")
    return "\n".join(lines)
