"""Checks of public arguments: each returns the value in the type the core takes or raises
:class:`hig_env.errors.InvalidArgumentError` naming the argument and its value.

No silent coercion: a string or bytes is never read as a number (``"10"``, ``b"0.2"``), a
bool is not an integer, and an int of any size is taken exactly or refused by range (an int
beyond the float range is refused, not an ``OverflowError``)."""

from __future__ import annotations

import math
import numbers
import operator
import os
from typing import Any

import numpy as np

from .errors import InvalidArgumentError

__all__ = ["check_int", "check_number", "check_path"]


def _shown(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 80 else text[:77] + "..."


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int (Python or NumPy integer; not bool, float or str) in
    ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if (
            hasattr(value, "dtype")
            and getattr(value, "shape", None) == ()
            and value.dtype.kind in "iu"
        ):
            value = np.asarray(value).item()
        else:
            raise InvalidArgumentError(f"{name} must be an integer, got {_shown(value)}")
    v = operator.index(value)
    if lo is not None and v < lo:
        raise InvalidArgumentError(f"{name} must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise InvalidArgumentError(f"{name} must be <= {hi}, got {v}")
    return v


def check_number(
    name: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    finite: bool = True,
) -> float:
    """``value`` as a float (a Python or NumPy real number, ints of any size; not bool or
    str), finite unless ``finite=False``, in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        if (
            hasattr(value, "dtype")
            and getattr(value, "shape", None) == ()
            and value.dtype.kind in "iuf"
        ):
            value = np.asarray(value).item()
        else:
            raise InvalidArgumentError(f"{name} must be a number, got {_shown(value)}")
    bounds = "".join(
        [" finite" if finite else "", f" and >= {lo:g}" if lo is not None else ""]
        + [f" and <= {hi:g}" if hi is not None else ""]
    ).removeprefix(" and")
    wanted = f"{name} must be{bounds}" if bounds else f"{name} must be a number"
    try:
        v = float(value)
    except OverflowError:
        raise InvalidArgumentError(f"{wanted}, got {_shown(value)} (out of range)") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise InvalidArgumentError(f"{wanted}, got {_shown(value)}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise InvalidArgumentError(f"{wanted}, got {_shown(value)}")
    return v


def check_path(name: str, value: Any) -> str | None:
    """``value`` as a path string (``str`` or ``os.PathLike``; None stays None); bytes and
    other types are refused."""
    if value is None:
        return None
    if isinstance(value, bytes) or not isinstance(value, (str, os.PathLike)):
        raise InvalidArgumentError(
            f"{name} must be a path, got {_shown(value)} (a str or os.PathLike)"
        )
    path = os.fspath(value)
    if not isinstance(path, str):
        raise InvalidArgumentError(f"{name} must be a text path, got {_shown(value)}")
    if "\0" in path:
        raise InvalidArgumentError(f"{name} must not contain a NUL character, got {_shown(value)}")
    return path
