"""Stopping a run cleanly on SIGINT or SIGTERM.

Inside :func:`stop_on_signals` a first signal is noted, not raised: the run raises
:class:`RunInterrupted` (a :class:`KeyboardInterrupt` naming the signal) at its next
:func:`check` (between episodes), or at once where it only waits (:func:`interruptible`, e.g.
for a worker's result). So an exception never comes out of the middle of the core's code (a
Python exception raised inside a call from Rust into Python would surface as a panic) nor out
of the middle of a line being written. A second signal raises at once, wherever the run is.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = [
    "RunInterrupted",
    "check",
    "held_signals",
    "ignore_signals_after_runs",
    "interruptible",
    "stop_on_signals",
]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped by a signal; ``signal_name`` is ``"SIGINT"`` or ``"SIGTERM"``."""

    def __init__(self, signal_name: str = "SIGINT") -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


#: ``pending``: the first signal not raised yet; ``waiting``: depth of :func:`interruptible`
#: blocks; ``held``: depth of :func:`held_signals` blocks; ``ignore_after``: see
#: :func:`ignore_signals_after_runs`.
_state: dict[str, Any] = {"pending": None, "waiting": 0, "held": 0, "ignore_after": False}


def ignore_signals_after_runs() -> None:
    """From now on, the end of a :func:`stop_on_signals` block ignores SIGINT and SIGTERM
    instead of giving them back to their old handlers. For the program (``python -m
    hig_env``) only: once its run's block has ended the records are complete, and a signal
    while the table prints must not kill the process with no status of its own."""
    _state["ignore_after"] = True


def _handler(signum: int, _frame: FrameType | None) -> None:
    name = signal.Signals(signum).name
    if _state["pending"] is not None and not _state["held"]:
        raise RunInterrupted(name)  # the second signal
    if _state["pending"] is None:
        _state["pending"] = name
    if _state["waiting"] and not _state["held"]:
        raise RunInterrupted(name)


def check() -> None:
    """Raise :class:`RunInterrupted` if a signal came since the run began."""
    pending = _state["pending"]
    if pending is not None and not _state["held"]:
        raise RunInterrupted(str(pending))


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM stop the run in the block (see the module docstring; main thread
    only, elsewhere the block runs with the handlers as they are). The old handlers come
    back after it (or none: :func:`ignore_signals_after_runs`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _handler) for s in _SIGNALS}
    _state["pending"] = None
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, signal.SIG_IGN if _state["ignore_after"] else h)
        _state["pending"] = None


@contextmanager
def interruptible() -> Iterator[None]:
    """A block that only waits: a signal raises in it at once (and one that came before it,
    on entry)."""
    check()
    _state["waiting"] += 1
    try:
        yield
    finally:
        _state["waiting"] -= 1


@contextmanager
def held_signals() -> Iterator[None]:
    """No signal raises in the block (a line of a record file, a file's replacement)."""
    _state["held"] += 1
    try:
        yield
    finally:
        _state["held"] -= 1
