"""Benchmark episodes as Ray tasks: ``python -m hig_env bench --ray [ADDR]``.

The benchmark's episodes are independent: episode ``i`` is ``env.reset(seed=seed + i,
options={"trajectory": i % N})`` and every policy's choices within an episode are a function of
that episode alone (the env's draws of the seed and the time step, MCTS's of ``(seed, t)``, the
random policy's of the episode seed). So they can run anywhere, in any order, and give the
records of the local run bit for bit (all but the measured ``wall_time``).

:class:`RayEpisodeRunner` connects to a cluster (``ray.init(address=...)``) or starts a local
one, ships each env's fitted model file once through the object store (:mod:`.payload`: a
node that does not have it in its model cache gets it written there, so every node plays the
same model), and splits the episodes into a few tasks per worker CPU (``tasks_per_worker``;
interleaved, ``plan[k::n_tasks]``, so the tasks cost about the same), each task playing its
episodes with every policy in turn (so a trajectory's ground truth, most of a first episode's
cost, is computed once, as in the local run); each worker process builds an env once and
reuses it for every task of the same env. The records come back per policy in plan order.

Data: synthetic data is generated on the node itself (deterministically); real data must be
readable at the same ``data_dir`` (or ``$HIG_ENV_DATA``) on every node.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym

from ..errors import InvalidArgumentError
from .episodes import run_policy
from .payload import EnvPayload, worker_env

__all__ = ["RayEpisodeRunner", "connect"]

#: A picklable callable building a policy on an env (shipped to the workers).
PolicyFactory = Callable[[gym.Env], Any]


def _run_chunk(
    payload: EnvPayload,
    policies: list[tuple[Any, str, PolicyFactory]],
    chunk: list[tuple[int, int, int]],
) -> list[tuple[Any, list[Any]]]:
    """One task: the planned episodes ``chunk`` of every policy ``(key, name, factory)``, one
    policy after the other (so each trajectory's ground truth is computed once per task)."""
    env = worker_env(payload)
    return [(key, run_policy(env, f(env), name, chunk)) for key, name, f in policies]


def connect(address: str | None = None, num_cpus: int | None = None) -> dict[str, Any]:
    """Connect to the Ray cluster at ``address`` (``"auto"``, ``"HOST:PORT"`` or
    ``"ray://HOST:PORT"``), or start a local one with ``num_cpus`` CPUs (default: all) when
    ``address`` is None, its workers at niceness 0 (for a cluster: ``RAY_worker_niceness=0
    ray start ...``); returns the cluster's resources. Already connected: keeps it."""
    import ray

    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            # "local": a new instance even where a cluster of this machine is running, on the
            # loopback address. Its workers run at the driver's priority (Ray's default
            # niceness 15 would hand the episodes' CPU to any other process on the machine).
            ray.init(
                address="local",
                num_cpus=num_cpus,
                include_dashboard=False,
                log_to_driver=False,
                _system_config={"worker_niceness": 0},
                _node_ip_address="127.0.0.1",
            )
    return dict(ray.cluster_resources())


class RayEpisodeRunner:
    """Runs benchmark episodes as Ray tasks (see the module docstring).

    ``workers``: how many tasks run at once (default: the cluster's CPUs);
    ``tasks_per_worker``: tasks per worker for each policy's episodes. :meth:`submit` queues
    a policy's episodes, :meth:`collect` waits for all of them.
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        tasks_per_worker: int = 4,
        num_cpus: int | None = None,
    ) -> None:
        import ray

        if workers is not None and workers < 1:
            raise InvalidArgumentError(f"workers must be >= 1, got {workers}")
        if tasks_per_worker < 1:
            raise InvalidArgumentError(f"tasks_per_worker must be >= 1, got {tasks_per_worker}")
        resources = connect(address, num_cpus=num_cpus if num_cpus is not None else workers)
        cpus = int(resources.get("CPU", 1))
        self.workers = int(workers) if workers is not None else max(1, cpus)
        self.tasks_per_worker = int(tasks_per_worker)
        self._ray = ray
        # At most ``workers`` tasks at once: each task asks for cpus / workers CPUs.
        self._task = ray.remote(num_cpus=max(cpus, 1) / self.workers)(_run_chunk)
        self._payloads: dict[int, tuple[Any, EnvPayload]] = {}
        self._pending: list[tuple[Any, list[Any], int]] = []
        self.submitted = 0

    def _payload_ref(self, payload: EnvPayload) -> Any:
        """The payload in the object store, put there once (kept with the payload, so its
        ``id`` is not reused while the runner lives)."""
        hit = self._payloads.get(id(payload))
        if hit is None:
            hit = (self._ray.put(payload), payload)
            self._payloads[id(payload)] = hit
        return hit[0]

    def submit(
        self,
        payload: EnvPayload,
        policies: Sequence[tuple[str, PolicyFactory]],
        plan: Sequence[tuple[int, int, int]],
        key: Any = None,
    ) -> None:
        """Queue the episodes ``plan`` of every policy ``(name, factory)`` on the env of
        ``payload``: ``tasks_per_worker x workers`` tasks, each playing its share of the
        episodes with every policy. Each policy's records are collected under its name, or
        ``(key, name)`` with a ``key``."""
        plan = list(plan)
        n_tasks = max(1, min(len(plan), self.workers * self.tasks_per_worker))
        env_ref = self._payload_ref(payload)
        keyed = [(name if key is None else (key, name), name, f) for name, f in policies]
        pol_ref = self._ray.put(keyed)
        for k in range(n_tasks):
            chunk = plan[k::n_tasks]
            ref = self._task.remote(env_ref, pol_ref, chunk)
            self._pending.append((ref, [kk for kk, _, _ in keyed], len(chunk) * len(keyed)))
        self.submitted += len(plan) * len(keyed)

    def collect(self, progress: Any = None) -> dict[Any, list[Any]]:
        """Wait for every queued task; the records under each key, in episode order (keys in
        submission order). ``progress`` (a tqdm bar or None) is advanced by each finished
        task's episodes."""
        ray = self._ray
        pending = {p[0]: p for p in self._pending}
        self._pending = []
        out: dict[Any, list[Any]] = {}
        for _, keys, _ in pending.values():
            for key in keys:
                out.setdefault(key, [])
        remaining = list(pending)
        while remaining:
            done, remaining = ray.wait(remaining, num_returns=1)
            for ref in done:
                for key, records in ray.get(ref):
                    out[key].extend(records)
                if progress is not None:
                    progress.update(pending[ref][2])
        for key in out:
            out[key].sort(key=lambda r: r.episode)
        return out
