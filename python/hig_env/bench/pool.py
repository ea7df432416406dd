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

import multiprocessing
import os
import signal
from collections.abc import Callable, Generator, Sequence
from typing import Any

import gymnasium as gym

from ..errors import InvalidArgumentError
from ..policies import Policy
from .episodes import play_episode
from .payload import env_payload, worker_env
from .stopping import check, interruptible

__all__ = ["EpisodeTask", "available_cores", "check_workers", "iter_records"]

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


_WORKER: dict[str, Any] = {}


def _init_worker(payload: Any, factories: dict[str, PolicyFactory]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.setdefault("RAYON_NUM_THREADS", "1")
    _WORKER["payload"] = payload
    _WORKER["factories"] = factories
    _WORKER["policies"] = {}


def _play_task(task: EpisodeTask) -> list[Any]:
    episode, seed, trajectory, names = task
    env = worker_env(_WORKER["payload"])
    policies = _WORKER["policies"]
    out = []
    for name in names:
        if name not in policies:
            policies[name] = _WORKER["factories"][name](env)
        out.append(play_episode(env, policies[name], name, episode, seed, trajectory))
    return out


def iter_records(
    env: gym.Env,
    env_id: str,
    env_kwargs: dict[str, Any],
    factories: Sequence[tuple[str, PolicyFactory]],
    tasks: Sequence[EpisodeTask],
    workers: int = 1,
) -> Generator[Any, None, None]:
    """The records of ``tasks`` as they finish: in this process on ``env`` with one worker,
    else on a pool of ``workers`` processes (at most one per task). Closing the iterator
    early, or an exception in it (a signal), terminates the pool. A signal noted by
    :func:`.stopping.stop_on_signals` stops it before the next episode (one worker) or at
    once (a pool, whose workers ignore SIGINT and are terminated)."""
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
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(workers, initializer=_init_worker, initargs=(payload, dict(factories)))
    try:
        results = pool.imap_unordered(_play_task, tasks, chunksize=1)
        for _ in tasks:
            with interruptible():
                records = results.next()
            yield from records
        pool.close()
    finally:
        pool.terminate()
        pool.join()
