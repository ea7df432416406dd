"""Exceptions raised by hig_env.

Every error the library raises on purpose derives from :class:`HigEnvError`. Errors about a
bad argument are also :class:`ValueError`, errors about a missing file are also
:class:`FileNotFoundError`, a file that exists but cannot be read is an :class:`OSError`, so
ordinary ``except`` clauses keep working. No panic of the Rust core reaches Python: a bug
inside the core surfaces as :class:`InternalError`.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

__all__ = [
    "HigEnvError",
    "InvalidArgumentError",
    "UnknownSceneError",
    "DataFormatError",
    "DataNotFoundError",
    "FileAccessError",
    "ModelFileError",
    "InvalidActionError",
    "ResetNeededError",
    "MissingDependencyError",
    "InternalError",
    "SyntheticDataWarning",
    "CacheWarning",
    "DataFileWarning",
    "warn_synthetic_data",
    "short_repr",
]


class HigEnvError(Exception):
    """Base class of every hig_env error."""


class InvalidArgumentError(HigEnvError, ValueError):
    """An argument has a bad value, type or shape; the message names it."""


class UnknownSceneError(InvalidArgumentError):
    """A scene name that is not built in."""


class DataFormatError(HigEnvError, ValueError):
    """A data file is malformed; the message names the file and line."""


class DataNotFoundError(HigEnvError, FileNotFoundError):
    """A data file or folder does not exist."""


class FileAccessError(HigEnvError, OSError):
    """A file or folder exists but cannot be read or written (permissions, a folder where a
    file is expected, a failing disk); the message names the path and the system's reason."""


class ModelFileError(HigEnvError, ValueError):
    """A model file is corrupt, truncated or of another format version."""


class InvalidActionError(InvalidArgumentError):
    """An action outside the action space (NaN, out of range, wrong shape)."""


class ResetNeededError(HigEnvError, RuntimeError):
    """``step`` before ``reset``, or after the episode ended."""


class MissingDependencyError(HigEnvError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""


class InternalError(HigEnvError, RuntimeError):
    """A bug inside the core; please report it with the message."""


class SyntheticDataWarning(UserWarning):
    """An env or dataset fell back to the built-in synthetic data (no real data configured)."""


def warn_synthetic_data(scene: str, stacklevel: int = 2) -> None:
    """Issue the one :class:`SyntheticDataWarning` of a dataset or env of ``scene`` that fell
    back to the built-in synthetic data; ``stacklevel`` counts from the caller of this
    function (2: the line that called the caller).

    Without ``HIG_ENV_DATA`` it says that no real data is configured; with it (a folder that
    holds no data for this scene, e.g. one without Implicit-Crowds output for a simulated
    scene) it names the folder and what the scene reads, as the error of ``data_dir=`` at the
    same folder does."""
    folder = os.environ.get("HIG_ENV_DATA")
    if folder:
        message = (
            f"hig_env: HIG_ENV_DATA = {folder} holds no data for scene {scene!r}: "
            f"{_missing_data(scene, folder)}; using the built-in synthetic dataset"
        )
    else:
        message = (
            f"hig_env: no real data configured for scene {scene!r}; using the built-in "
            "synthetic dataset (set data_dir= or HIG_ENV_DATA for real data)"
        )
    warnings.warn(message, SyntheticDataWarning, stacklevel=stacklevel + 1)


def _missing_data(scene: str, folder: str) -> str:
    """Why ``folder`` has no data for ``scene``: the reason of the ``DataNotFoundError`` that
    ``data_dir=folder`` raises (the files the scene reads and where they were looked for)."""
    from . import _core

    try:
        _core.load_dataset(scene, data_dir=folder, cache="")
    except DataNotFoundError as e:
        return str(e).removeprefix(f"no data for scene {scene}: ")
    return "its files hold no usable tracks"


class DataFileWarning(UserWarning):
    """A file of a data folder that looks like data but fits no format (a header only, ``;``
    separators, words) was not read; the message names the file and why."""


class CacheWarning(UserWarning):
    """A damaged cache file (dataset, synthetic tracks or model) was rebuilt; the message
    names the file and what was wrong with it."""


#: The longest value a message shows (:func:`short_repr`).
SHOWN_CHARS = 80

_CONTAINERS = (list, tuple, set, frozenset, dict)


def short_repr(value: Any, limit: int = SHOWN_CHARS) -> str:
    """A repr of ``value`` for a message, at most ``limit`` characters however the value is
    built: containers (lists, tuples, sets, dicts and their subclasses) are shown to a depth of
    3 and their first 6 items, strings and bytes by their first ``limit`` characters, ints of
    more than 40 digits by their digit count, NumPy arrays of more than 8 numbers (or of other
    kinds) by dtype and shape; any other object
    by its own ``repr`` cut to ``limit``. A repr that raises shows the type's name."""
    budget = [limit + 1]  # characters still to produce before the text is cut

    def show(v: Any, depth: int) -> str:
        if budget[0] <= 0:
            return "..."
        if isinstance(v, (str, bytes, bytearray)):
            text = repr(v[: limit + 1])
        elif isinstance(v, bool) or v is None or isinstance(v, float):
            text = repr(v)
        elif isinstance(v, int):
            text = _int_text(v)
        elif isinstance(v, _CONTAINERS):
            text = _container(v, depth)
        elif hasattr(v, "dtype") and hasattr(v, "shape") and not isinstance(v, type):
            if getattr(v, "size", None) is not None and v.size <= 8 and v.dtype.kind in "biufc":
                text = repr(v)[: limit + 1]  # a NumPy scalar or a few numbers: as they are
            else:
                text = f"<array of dtype {v.dtype} and shape {tuple(v.shape)}>"
        else:
            try:
                text = repr(v)[: limit + 1]
            except Exception:  # noqa: BLE001 - a failing repr is shown by the type's name
                text = f"<{type(v).__name__}>"
        budget[0] -= len(text)
        return text

    def _container(v: Any, depth: int) -> str:
        if isinstance(v, dict):
            opening, closing = "{", "}"
        elif isinstance(v, tuple):
            opening, closing = "(", ",)" if len(v) == 1 else ")"
        elif isinstance(v, list):
            opening, closing = "[", "]"
        elif type(v) is set:
            opening, closing = "{", "}"
        else:
            opening, closing = f"{type(v).__name__}({{", "})"
        if not v:
            return repr(type(v)()) if type(v) in _CONTAINERS else f"{type(v).__name__}()"
        if depth >= 3:
            return opening + "..." + closing
        parts: list[str] = []
        items = v.items() if isinstance(v, dict) else v
        for i, item in enumerate(items):
            if i >= 6 or budget[0] <= 0:
                parts.append("...")
                break
            if isinstance(v, dict):
                parts.append(f"{show(item[0], depth + 1)}: {show(item[1], depth + 1)}")
            else:
                parts.append(show(item, depth + 1))
        return opening + ", ".join(parts) + closing

    try:
        text = show(value, 0)
    except Exception:  # noqa: BLE001 - e.g. a container changed while it is shown
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _int_text(v: int) -> str:
    """An int's repr, or for more than 40 digits its sign, leading digits and digit count."""
    digits = (abs(v).bit_length() * 30103) // 100000 + 1  # log10(2) = 0.30103
    if digits <= 41:
        return repr(v)
    sign = "-" if v < 0 else ""
    return f"<{sign}int of about {digits} digits>"
