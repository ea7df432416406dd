"""Readers of user files with bounds: a path that must be a regular file (a folder, FIFO or
device named as such before it is opened), a text read with a size limit, and a model's
``config.yml`` read with PyYAML's safe loader and checked for depth and size, so that a
damaged or hostile file gives one of the project's errors (:mod:`hig_env.errors`) in one line,
never a traceback, a hang or a structure that takes gigabytes to walk or print."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

from .errors import FileAccessError, InvalidArgumentError, ModelFileError, short_repr

__all__ = [
    "CONFIG_MAX_BYTES",
    "CONFIG_MAX_DEPTH",
    "CONFIG_MAX_NODES",
    "check_tree",
    "file_kind",
    "load_config",
    "read_limited",
    "regular_file",
]

#: The largest ``config.yml`` read (bytes).
CONFIG_MAX_BYTES = 1 << 20
#: The deepest nesting of lists and mappings a config may hold.
CONFIG_MAX_DEPTH = 32
#: The most values a config may hold, counting every use of a YAML alias.
CONFIG_MAX_NODES = 100_000


def file_kind(mode: int) -> str:
    """What a file of ``mode`` (``os.stat().st_mode``) is, for a message."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def regular_file(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` as a :class:`Path` when it is a regular file (or a link to one). Missing:
    :class:`InvalidArgumentError` "``<what> '<path>'`` does not exist"; a folder, FIFO, socket
    or device: :class:`FileAccessError` naming what it is (checked without opening it, so a
    FIFO cannot block)."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise InvalidArgumentError(f"{what} {os.fspath(path)!r} does not exist") from None
    except OSError as e:
        raise FileAccessError(f"{what} {os.fspath(path)!r}: {e.strerror or e}") from None
    if not stat.S_ISREG(mode):
        raise FileAccessError(
            f"{what} {os.fspath(path)!r} is {file_kind(mode)}, not a regular file"
        )
    return p


def read_limited(path: Path, limit: int, what: str) -> bytes:
    """The bytes of the regular file ``path`` (see :func:`regular_file`), refused with
    :class:`ModelFileError` when longer than ``limit``; an unreadable file is a
    :class:`FileAccessError`."""
    regular_file(path, what)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise FileAccessError(f"{what} {os.fspath(path)!r}: {e.strerror or e}") from None
    if len(data) > limit:
        raise ModelFileError(f"{what} {os.fspath(path)!r} is larger than {limit} bytes")
    return data


def check_tree(value: Any, where: str, max_depth: int, max_nodes: int) -> None:
    """Refuse (:class:`ModelFileError`) a parsed document nested deeper than ``max_depth`` or
    holding more than ``max_nodes`` values, shared values counted at every use (a YAML alias
    bomb is a few lines that expand to billions of values). Stops at the first excess, so it
    costs at most ``max_nodes`` steps."""
    count = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        v, depth = stack.pop()
        count += 1
        if count > max_nodes:
            raise ModelFileError(
                f"{where}: more than {max_nodes} values (counting every use of an alias)"
            )
        if isinstance(v, (dict, list, tuple, set, frozenset)):
            if depth >= max_depth:
                raise ModelFileError(f"{where}: nested deeper than {max_depth} levels")
            items = [x for kv in v.items() for x in kv] if isinstance(v, dict) else list(v)
            stack.extend((x, depth + 1) for x in items)


def load_config(path: Path) -> Any:
    """The document of the YAML file ``path`` (a model's ``config.yml``): at most
    :data:`CONFIG_MAX_BYTES`, UTF-8, read by ``yaml.safe_load`` (no Python objects built), then
    checked by :func:`check_tree`. A file that is not such YAML is a :class:`ModelFileError`
    naming the file and the line of the problem."""
    import yaml

    where = f"model config {os.fspath(path)!r}"
    data = read_limited(path, CONFIG_MAX_BYTES, "model config")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ModelFileError(f"{where} is not UTF-8 text (byte {e.start})") from None
    depth = _flow_depth(text)
    if depth > CONFIG_MAX_DEPTH:
        # before the parser, which takes seconds over 100,000 brackets
        raise ModelFileError(f"{where}: nested deeper than {CONFIG_MAX_DEPTH} levels")
    try:
        doc = yaml.safe_load(text)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ModelFileError(f"{where} is not valid YAML{line}: {e.problem}") from None
    except yaml.YAMLError as e:
        raise ModelFileError(f"{where} is not valid YAML: {short_repr(str(e), 200)}") from None
    except RecursionError:
        raise ModelFileError(f"{where}: nested too deeply to read") from None
    except (ValueError, TypeError, OverflowError) as e:
        # a value the safe constructor cannot build (a date out of range, a bad timestamp)
        raise ModelFileError(f"{where}: {short_repr(str(e), 200)}") from None
    check_tree(doc, where, CONFIG_MAX_DEPTH, CONFIG_MAX_NODES)
    return doc


def _flow_depth(text: str) -> int:
    """The deepest nesting of YAML flow brackets (``[`` and ``{``) in ``text``, outside quoted
    strings and comments."""
    depth = deepest = 0
    quote = ""
    comment = False
    for c in text:
        if comment:
            comment = c != "\n"
        elif quote:
            if c == quote:
                quote = ""
        elif c in "'\"":
            quote = c
        elif c == "#":
            comment = True
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth = max(depth - 1, 0)
    return deepest
