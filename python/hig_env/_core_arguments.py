"""Argument errors of the compiled core as :class:`hig_env.errors.InvalidArgumentError`.

PyO3 converts the arguments of a ``_core`` call before the Rust code runs: a negative or huge
int for an unsigned parameter raises ``OverflowError``, an array of the wrong dtype or an
object of the wrong type raises ``TypeError``. :func:`install` wraps every public function,
method and static method of ``_core`` in place (once, when ``hig_env`` is imported, so
``hig_env._core`` itself is wrapped), turning those two into ``InvalidArgumentError`` (a
``ValueError``) that names the callable, the argument and its value. The constructors, which
cannot be wrapped from Python, convert their arguments in Rust with the same errors
(``src/python/convert.rs``, ``arg``). Importing this module installs the wrappers
(``hig_env/__init__.py`` imports it first). Calls with the wrong number of arguments or an
unknown keyword keep Python's ``TypeError``. The wrapper adds one Python frame and a ``try``
to a call.
"""

from __future__ import annotations

import functools
import inspect
import re
from collections.abc import Callable
from types import ModuleType
from typing import Any

from . import _core
from .errors import InvalidArgumentError, short_repr

_ARITY = re.compile(
    r"missing \d+ required|takes \d+ positional|takes no arguments|"
    r"got an unexpected keyword|got multiple values|positional arguments? but"
)
_ARG = re.compile(r"^argument '(\w+)': ")
_DTYPE = re.compile(r"from=(\S+?),")
_TYPE = re.compile(r"'(\w+)' object")
_NOT_TYPE = re.compile(r"\bnot (\w+)$")
_INSTALLED = "_hig_env_arguments_checked"


def _value_text(v: Any) -> str:
    """A short description of an argument's value for a message."""
    dtype = getattr(v, "dtype", None)
    if dtype is not None and hasattr(v, "shape"):
        return f"an array of dtype {dtype} and shape {tuple(v.shape)}"
    return short_repr(v)


def _bound(f: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> dict[str, Any]:
    """The call's arguments by parameter name (empty when the signature is unknown)."""
    try:
        return dict(inspect.signature(f).bind_partial(*args, **kwargs).arguments)
    except (TypeError, ValueError):
        return {}


def _convert(e: Exception, name: str, f: Callable[..., Any], args: Any, kwargs: Any) -> Exception:
    """The ``InvalidArgumentError`` for the extraction error ``e`` of the call ``name``."""
    bound = _bound(f, args, kwargs)
    msg = str(e)
    m = _ARG.match(msg)
    if m is not None and m.group(1) in bound:
        arg = m.group(1)
        return InvalidArgumentError(
            f"{name}: argument {arg!r} = {_value_text(bound[arg])}: {msg[m.end() :]}"
        )
    msg = " ".join(msg.split())
    suspect = _suspect(e, msg, bound, f)
    if suspect is not None:
        arg, v = suspect
        if isinstance(e, OverflowError):
            return InvalidArgumentError(
                f"{name}: argument {arg!r} = {short_repr(v)}: out of range, must be a non-negative "
                f"integer of at most 64 bits ({msg})"
            )
        return InvalidArgumentError(f"{name}: argument {arg!r} = {_value_text(v)}: {msg}")
    return InvalidArgumentError(f"{name}: {msg}")


def _suspect(
    e: Exception, msg: str, bound: dict[str, Any], f: Callable[..., Any]
) -> tuple[str, Any] | None:
    """The argument the extraction error ``e`` is most likely about: for an overflow the
    first int that is negative or needs more than 63 bits, for a NumPy dtype mismatch the
    first array of the dtype named, for "must be real number, not str" the first argument of
    that type whose default is a number (else the first of that type), else the first
    argument of the type named."""
    items = [(k, v) for k, v in bound.items() if k != "self"]
    if isinstance(e, OverflowError):
        return next(
            (
                (k, v)
                for k, v in items
                if isinstance(v, int) and not isinstance(v, bool) and not 0 <= v < 2**63
            ),
            None,
        )
    m = _DTYPE.search(msg)
    if m is not None:
        return next(((k, v) for k, v in items if str(getattr(v, "dtype", "")) == m[1]), None)
    m = _TYPE.search(msg) or _NOT_TYPE.search(msg)
    if m is None:
        return None
    typed = [(k, v) for k, v in items if type(v).__name__ == m[1]]
    try:
        defaults = {k: p.default for k, p in inspect.signature(f).parameters.items()}
    except (TypeError, ValueError):
        defaults = {}
    numeric = [
        (k, v)
        for k, v in typed
        if isinstance(defaults.get(k), (int, float)) and not isinstance(defaults.get(k), bool)
    ]
    return next(iter(numeric or typed), None)


def _wrap(f: Callable[..., Any], name: str) -> Callable[..., Any]:
    @functools.wraps(f)
    def checked(*args: Any, **kwargs: Any) -> Any:
        try:
            return f(*args, **kwargs)
        except OverflowError as e:
            raise _convert(e, name, f, args, kwargs) from e
        except TypeError as e:
            if _ARITY.search(str(e)):
                raise
            raise _convert(e, name, f, args, kwargs) from e

    return checked


def _wrap_class(cls: type) -> None:
    for attr, raw in list(vars(cls).items()):
        if attr.startswith("__"):
            continue
        elif isinstance(raw, staticmethod):
            setattr(cls, attr, staticmethod(_wrap(raw.__func__, f"{cls.__name__}.{attr}")))
        elif isinstance(raw, classmethod):
            setattr(cls, attr, classmethod(_wrap(raw.__func__, f"{cls.__name__}.{attr}")))
        elif type(raw).__name__ == "method_descriptor":
            setattr(cls, attr, _wrap(raw, f"{cls.__name__}.{attr}"))


def install(core: ModuleType) -> None:
    """Wrap the public callables of ``core`` (the ``_core`` module) in place, once."""
    if getattr(core, _INSTALLED, False):
        return
    for attr, obj in list(vars(core).items()):
        if attr.startswith("__"):
            continue
        if isinstance(obj, type):
            _wrap_class(obj)
        elif type(obj).__name__ == "builtin_function_or_method":
            setattr(core, attr, _wrap(obj, attr))
    setattr(core, _INSTALLED, True)


install(_core)
