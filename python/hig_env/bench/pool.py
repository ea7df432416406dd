"""The benchmark's episodes on several cores: a pool of worker processes.

Each task is one planned episode ``(episode, seed, trajectory)`` with the policies still to
play it; a worker plays them one after the other with :func:`hig_env.bench.runner.play_episode`
(so the trajectory's ground truth is computed once per task, as in the one-core run) and
sends the records back as they finish, in whatever order the workers finish them. Every
record is a function of its policy and its planned episode alone (the env's draws depend on
the episode seed and the time step, the planners' on ``(seed, t)``), so the records are those
of the one-core run; the caller puts them in plan order.

The workers are started fresh (the ``spawn`` method: no copy of the parent's threads or
locks), each builds the env once from :func:`.payload.env_payload` (the fitted
model file travels with it, so every worker plays the parent's model) and each policy once
from its picklable factory; they ignore SIGINT, which the parent handles by terminating them.
"""

from __future__ import annotations

import collections
import ctypes
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Generator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

import gymnasium as gym

from ..errors import HigEnvError, InvalidArgumentError
from ..policies import Policy
from .episodes import play_episode
from .payload import env_payload, worker_env
from .stopping import check, interruptible

__all__ = [
    "MAX_ATTEMPTS",
    "EpisodeTask",
    "WorkerLostError",
    "available_cores",
    "check_workers",
    "iter_records",
]

#: ``(episode, reset seed, trajectory, names of the policies to play it)``.
EpisodeTask = tuple[int, int, int, tuple[str, ...]]

PolicyFactory = Callable[[gym.Env], Policy]


def available_cores() -> int:
    """The cores this process may run on (``os.process_cpu_count`` where it exists, else
    the scheduler affinity, else ``os.cpu_count``)."""
    count = getattr(os, "process_cpu_count", None)
    if count is not None:
        n = count()
    elif hasattr(os, "sched_getaffinity"):
        n = len(os.sched_getaffinity(0))
    else:
        n = os.cpu_count()
    return max(1, int(n or 1))


def check_workers(workers: Any) -> int:
    """``workers`` as a number of processes: None gives :func:`available_cores`."""
    if workers is None:
        return available_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidArgumentError(f"workers must be an integer >= 1 or None, got {workers!r}")
    return workers


#: How many times one task is given to a worker before a run whose workers keep dying on it
#: stops.
MAX_ATTEMPTS = 3


class WorkerLostError(HigEnvError, RuntimeError):
    """A worker process died (killed by a signal, e.g. the out-of-memory killer) on the same
    episode :data:`MAX_ATTEMPTS` times; the message names the episode and how it died."""


_WORKER: dict[str, Any] = {}


def _exit_with_parent(parent: int) -> None:
    """End this worker when its parent dies: the parent death signal (Linux), and a thread
    that watches the parent's id (elsewhere, and should the signal be missed)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _init_worker(payload: Any, factories: dict[str, PolicyFactory]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("RAYON_NUM_THREADS", "1")
    _WORKER["payload"] = payload
    _WORKER["factories"] = factories
    _WORKER["policies"] = {}


def _play(task: EpisodeTask) -> Generator[Any, None, None]:
    """The records of ``task``, one policy after the other."""
    episode, seed, trajectory, names = task
    env = worker_env(_WORKER["payload"])
    policies = _WORKER["policies"]
    for name in names:
        if name not in policies:
            policies[name] = _WORKER["factories"][name](env)
        yield play_episode(env, policies[name], name, episode, seed, trajectory)


def _worker_main(
    conn: Connection, parent: int, payload: Any, factories: dict[str, PolicyFactory]
) -> None:
    """A worker: take tasks from ``conn`` until ``None`` (or the parent is gone), send back
    ``("record", record)`` per policy and ``("done", None)`` per task, or ``("error", exc)``."""
    _exit_with_parent(parent)
    _init_worker(payload, factories)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        try:
            for rec in _play(task):
                conn.send(("record", rec))
            conn.send(("done", None))
        except Exception as e:  # sent to the parent, which raises it
            try:
                conn.send(("error", e))
            except Exception:
                conn.send(("error", RuntimeError(f"{type(e).__name__}: {e}")))
            return


class _Worker:
    """One worker process, its end of the pipe and the task it is playing."""

    def __init__(self, ctx: Any, payload: Any, factories: dict[str, PolicyFactory]) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(
            target=_worker_main,
            args=(child, os.getpid(), payload, factories),
            daemon=True,
            name="hig-bench-worker",
        )
        self.proc.start()
        child.close()
        self.task: EpisodeTask | None = None
        self.sent: list[str] = []  # the policies of ``task`` whose records came back

    def give(self, task: EpisodeTask) -> None:
        self.task, self.sent = task, []
        self.conn.send(task)

    def left(self) -> EpisodeTask | None:
        """What of the current task has not come back, as a task (None: nothing)."""
        if self.task is None:
            return None
        episode, seed, trajectory, names = self.task
        rest = tuple(n for n in names if n not in self.sent)
        return (episode, seed, trajectory, rest) if rest else None

    def stop(self) -> None:
        if self.proc.is_alive():
            self.proc.terminate()
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout=5)
        self.conn.close()


def _death(proc: Any) -> str:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


def _pooled_records(
    payload: Any,
    factories: Sequence[tuple[str, PolicyFactory]],
    tasks: Sequence[EpisodeTask],
    workers: int,
) -> Generator[Any, None, None]:
    """The records of ``tasks`` on ``workers`` processes, replaying what a dead worker lost."""
    ctx = multiprocessing.get_context("spawn")
    by_name = dict(factories)
    todo: collections.deque[EpisodeTask] = collections.deque(tasks)
    attempts: dict[int, int] = collections.Counter()
    pool: list[_Worker] = []
    try:
        pool = [_Worker(ctx, payload, by_name) for _ in range(workers)]
        for w in list(pool):
            try:
                _give_next(w, todo, attempts)
            except OSError:  # it died at its start
                _take(w, todo, attempts, pool, ctx, payload, by_name, dead=True)
        while any(w.task is not None for w in pool):
            busy = [w for w in pool if w.task is not None]
            waits: list[Any] = [w.conn for w in busy] + [w.proc.sentinel for w in busy]
            with interruptible():
                ready = set(wait(waits))
            out: list[Any] = []
            for w in busy:
                if w.conn in ready or w.proc.sentinel in ready:
                    out += _take(w, todo, attempts, pool, ctx, payload, by_name)
            yield from out
        for w in pool:
            try:
                w.conn.send(None)
            except OSError:
                pass
    finally:
        for w in pool:
            w.stop()


def _take(
    w: _Worker,
    todo: collections.deque[EpisodeTask],
    attempts: dict[int, int],
    pool: list[_Worker],
    ctx: Any,
    payload: Any,
    by_name: dict[str, PolicyFactory],
    dead: bool = False,
) -> list[Any]:
    """The messages waiting from ``w`` (its records); a dead ``w`` is replaced and what it
    lost put back first in ``todo``; the next task given to a worker that is free."""
    out: list[Any] = []
    error: BaseException | None = None
    try:
        while error is None and w.conn.poll():
            kind, value = w.conn.recv()
            if kind == "record":
                w.sent.append(value.policy)
                out.append(value)
            elif kind == "done":
                w.task, w.sent = None, []
            else:
                error = value
    except (EOFError, OSError):
        dead = True
    if error is not None:
        raise error
    if not dead and w.task is not None and not w.proc.is_alive():
        dead = True
    while True:
        if dead:
            w.proc.join(timeout=5)
            lost = w.left()
            how = _death(w.proc)
            w.stop()
            if lost is not None:
                if attempts[lost[0]] >= MAX_ATTEMPTS:
                    raise WorkerLostError(
                        f"a worker process {how} {MAX_ATTEMPTS} times while playing episode "
                        f"{lost[0]} ({', '.join(lost[3])}); the run stops"
                    )
                todo.appendleft(lost)
            fresh = _Worker(ctx, payload, by_name)
            pool[pool.index(w)] = fresh
            w = fresh
        if w.task is not None:
            return out
        try:
            _give_next(w, todo, attempts)
            return out
        except OSError:  # it died after its last task
            dead = True


def _give_next(w: _Worker, todo: collections.deque[EpisodeTask], attempts: dict[int, int]) -> None:
    """Give ``w`` the next task of ``todo``, if any."""
    if todo:
        task = todo.popleft()
        attempts[task[0]] += 1
        try:
            w.give(task)
        except OSError:
            todo.appendleft(task)
            attempts[task[0]] -= 1
            w.task = None
            raise


def iter_records(
    env: gym.Env,
    env_id: str,
    env_kwargs: dict[str, Any],
    factories: Sequence[tuple[str, PolicyFactory]],
    tasks: Sequence[EpisodeTask],
    workers: int = 1,
) -> Generator[Any, None, None]:
    """The records of ``tasks`` as they finish: in this process on ``env`` with one worker,
    else on ``workers`` processes (at most one per task). Closing the iterator early, or an
    exception in it (a signal), terminates the workers. A signal noted by
    :func:`.stopping.stop_on_signals` stops it before the next episode (one worker) or at
    once (the workers ignore SIGINT and are terminated). A dead worker's lost episodes are
    played again (:class:`WorkerLostError` after :data:`MAX_ATTEMPTS` deaths on one)."""
    workers = min(check_workers(workers), max(1, len(tasks)))
    if workers == 1:
        built: dict[str, Policy] = {}
        by_name = dict(factories)
        for episode, seed, trajectory, names in tasks:
            for name in names:
                check()
                if name not in built:
                    built[name] = by_name[name](env)
                yield play_episode(env, built[name], name, episode, seed, trajectory)
        return
    payload = env_payload(env, env_id, env_kwargs)
    yield from _pooled_records(payload, factories, tasks, workers)
