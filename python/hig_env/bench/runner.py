"""Running the benchmark: :func:`run_bench` over every policy (and the learned ones) on the
episodes of :mod:`.episodes`, in this process, on :mod:`.pool`'s processes or as
:mod:`.ray_bench`'s Ray tasks, and its :class:`BenchResult`."""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from .. import params
from ..errors import InvalidArgumentError
from ..observer import EPISODE_KWARGS
from ..policies import Policy
from .episodes import DEFAULT_ENV, EpisodeRecord, episode_plan, make_env
from .learned import (
    RLlibPolicyFactory,
    learned_factory,
    same_env_id,
    train_kwargs,
)
from .payload import env_payload
from .policies import DEFAULT_POLICIES, check_policy, make_policy
from .pool import EpisodeTask, check_workers, iter_records
from .ray_bench import RayEpisodeRunner
from .report import format_intervals, format_table, intervals, summarize
from .stopping import check

__all__ = ["BenchInterrupted", "BenchResult", "run_bench"]


@dataclass
class BenchResult:
    """Episodes of every policy on one env."""

    env_id: str
    env_kwargs: dict[str, Any]
    data_source: str
    n_trajectories: int
    seed: int
    iterations: int
    records: dict[str, list[EpisodeRecord]]
    env: gym.Env | None = field(default=None, repr=False)
    #: The scene (``hig_env.Scene``) and the robot's workspace box, for the plots.
    scene: Any = field(default=None, repr=False)
    workspace: tuple[float, float, float, float] | None = None
    #: The row the others are compared with (None, or a name that is not a row:
    #: ``mcts-trajectory`` if it ran, else the first row).
    reference: str | None = None

    def reference_row(self) -> str:
        """The name of the reference row (see :attr:`reference`)."""
        if self.reference is not None and self.reference in self.records:
            return self.reference
        return "mcts-trajectory" if "mcts-trajectory" in self.records else next(iter(self.records))

    def intervals(self) -> list[dict[str, Any]]:
        """:func:`hig_env.bench.report.intervals` of every row against the reference row."""
        return intervals(self.records, self.reference_row())

    def intervals_table(self) -> str:
        """The intervals as a text table."""
        return format_intervals(self.intervals(), self.reference_row())

    def summary(self) -> list[dict[str, Any]]:
        """:func:`summarize` of every policy, in run order."""
        return [summarize(name, recs) for name, recs in self.records.items()]

    def table(self) -> str:
        """The text table printed by the benchmark."""
        return format_table(self.summary())


def default_learned(env_id: str) -> list[str]:
    """The packaged learned policies trained on ``env_id`` (the bench's default rows)."""
    from ..mlp import load_weights, packaged_policies

    return [
        name
        for name, path in packaged_policies().items()
        if same_env_id(str(load_weights(path).meta.get("env_id", "")), env_id)
    ]


class BenchInterrupted(KeyboardInterrupt):
    """:func:`run_bench` stopped by a signal: ``result`` holds the records that finished
    (each policy's in episode order), ``signal_name`` the signal."""

    def __init__(self, result: BenchResult, signal_name: str = "SIGINT") -> None:
        super().__init__(signal_name)
        self.result = result
        self.signal_name = signal_name


def run_bench(
    env_id: str = DEFAULT_ENV,
    policies: Sequence[str] = DEFAULT_POLICIES,
    episodes: int | None = None,
    seed: int = 0,
    iterations: int = params.default("iterations"),
    model: str | os.PathLike[str] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    deterministic: bool = True,
    model_first: bool = False,
    torch_threads: int | None = 1,
    rllib_checkpoint: str | os.PathLike[str] | None = None,
    ray: str | bool | None = None,
    ray_workers: int | None = None,
    models: Sequence[str | os.PathLike[str]] = (),
    learned: Sequence[str] | None = (),
    workers: int | None = None,
    on_record: Callable[[EpisodeRecord], None] | None = None,
    finished: Sequence[EpisodeRecord] = (),
    note: Callable[[str], None] | None = None,
) -> BenchResult:
    """Run the policies (and the learned ones, if given) on the same test episodes of ``env_id``.

    ``episodes`` None: every test trajectory once. ``models`` (and ``model``) are trained
    policies: stable-baselines3 zips or NumPy MLP ``.npz`` files; ``learned`` names packaged
    policies (None: every packaged policy trained on ``env_id``). A learned policy plays the
    bench's episodes through the observation it was trained on
    (:class:`hig_env.observer.OwnObservation`); one trained on another env id or other episode
    settings than the ones given in ``env_kwargs`` is refused, naming the difference; an episode
    setting not given is the first learned policy's. The packaged policies of ``learned=None``
    never fail the run: one that cannot play this env (its episode settings, or what its
    observation means, differ: :func:`hig_env.observer.meaning_difference`) is left out, and
    ``note`` (default: standard error) gets one line saying why. Rows of learned policies are named
    ``<model>-det`` or ``-stoch`` (``deterministic``). Returns the per-episode records (the
    learned ones first with ``model_first``). ``torch_threads`` sets torch's thread count for
    stable-baselines3 models (one thread is several times faster for these small networks on
    a busy machine; None leaves it). ``rllib_checkpoint`` adds a trained RLlib policy (an
    ``Algorithm.save_to_path`` folder). ``ray`` runs the episodes as Ray tasks
    (:mod:`.ray_bench`): an address, or True for a local cluster (``ray_workers`` tasks
    at once, default all its CPUs); the records are the local run's.

    Without Ray the episodes run on ``workers`` processes (:mod:`.pool`; None: every core
    this process may use, 1: in this process), with the records of the one-core run.
    ``on_record`` is called with each record as it finishes (in finishing order);
    ``finished`` are records of an earlier part of the same run (``--resume``), kept and not
    played again. SIGINT or SIGTERM (with :func:`.stopping.stop_on_signals`) or Ctrl-C stops
    the workers and raises :class:`BenchInterrupted` holding the records that finished.
    """
    kwargs = dict(env_kwargs or {})
    specs: list[str | os.PathLike[str]] = [*([model] if model is not None else []), *models]
    names = [] if learned is None else list(learned)
    factories: list[Any] = [learned_factory(n, deterministic=deterministic) for n in names]
    factories += [learned_factory(s, deterministic, torch_threads) for s in specs]
    optional = [
        learned_factory(n, deterministic=deterministic)
        for n in (default_learned(env_id) if learned is None else [])
    ]
    if rllib_checkpoint is not None:
        rl = RLlibPolicyFactory(
            rllib_checkpoint, deterministic=deterministic, torch_threads=torch_threads
        )
        factories.append(rl)
        train_kwargs(kwargs, rl.env_kwargs)
    _adopt_episode_settings(factories, env_id, kwargs)
    learned_rows: list[tuple[str, Callable[[gym.Env], Policy]]] = [(f.name, f) for f in factories]
    env = make_env(env_id, **kwargs)
    learned_rows += _playable(optional, env, note or _note_stderr)
    check()
    base: Any = env.unwrapped
    n_traj = int(base.model.n_trajectories)
    n_rows = len(policies) + len(learned_rows)
    plan = episode_plan(n_traj if episodes is None else int(episodes), n_traj, seed, n_rows)
    built = _policy_rows(policies, learned_rows, env, iterations, seed, model_first)
    names = [n for n, _ in built]
    workers = check_workers(workers)
    _check_finished(finished, plan)
    done = {(r.policy, r.episode) for r in finished}
    records: dict[str, list[EpisodeRecord]] = {
        name: [r for r in finished if r.policy == name] for name in names
    }

    def result() -> BenchResult:
        for recs in records.values():
            recs.sort(key=lambda r: r.episode)
        return BenchResult(
            env_id=env_id,
            env_kwargs=kwargs,
            data_source=str(base.data_source),
            n_trajectories=n_traj,
            seed=seed,
            iterations=iterations,
            records=records,
            env=env,
            scene=base.model.scene,
            workspace=tuple(base.model.workspace),
        )

    def take(rec: EpisodeRecord, counted: bool = False) -> None:
        records[rec.policy].append(rec)
        if on_record is not None:
            on_record(rec)
        if bar is not None and not counted:
            bar.update(1)

    bar = _progress_bar(env_id, len(plan) * len(built), len(done)) if progress else None
    try:
        if ray is not None and ray is not False:
            for rec in _ray_records(env, env_id, kwargs, built, plan, done, ray, ray_workers, bar):
                take(rec, counted=True)
        else:
            tasks = _pending_tasks(plan, names, done)
            with contextlib.closing(
                iter_records(env, env_id, kwargs, built, tasks, workers)
            ) as stream:
                for rec in stream:
                    take(rec)
    except KeyboardInterrupt as e:
        name = getattr(e, "signal_name", "SIGINT")
        raise BenchInterrupted(result(), name) from None
    finally:
        if bar is not None:
            bar.close()
    return result()


def _note_stderr(line: str) -> None:
    import sys

    print(line, file=sys.stderr, flush=True)


def _playable(
    factories: Sequence[Any], env: gym.Env, note: Callable[[str], None]
) -> list[tuple[str, Callable[[gym.Env], Policy]]]:
    """The rows of the ``factories`` whose policy can play ``env`` as it is (no episode
    setting adopted); each of the others is left out with one ``note`` line saying why."""
    rows = []
    for f in factories:
        try:
            f(env)
        except InvalidArgumentError as e:
            note(f"bench: left out the packaged policy {f.label!r}: {e}")
            continue
        rows.append((f.name, f))
    return rows


def _adopt_episode_settings(factories: Sequence[Any], env_id: str, kwargs: dict[str, Any]) -> None:
    """Check the learned policies ``factories`` against the bench's ``env_id`` and episode
    settings ``kwargs``, and set in ``kwargs`` the episode settings they were trained with.

    A policy trained on another env id is refused. An episode setting (bar the scene) a
    policy was trained with is the bench's unless given: the first policy sets it, and a given
    value or another policy's that differs is refused, naming both."""
    given = dict(kwargs)
    adopted: dict[str, tuple[Any, str]] = {}
    for f in factories:
        trained_id = getattr(f, "env_id", None)
        if trained_id and not same_env_id(str(trained_id), env_id):
            raise InvalidArgumentError(
                f"{f.name} was trained on {trained_id}, the bench runs {env_id} (set --env)"
            )
        trained = dict(getattr(f, "env_kwargs", None) or {})
        for k in EPISODE_KWARGS:
            if k == "scene" or k not in trained:
                continue
            if k in given and given[k] != trained[k]:
                raise InvalidArgumentError(
                    f"{f.name} was trained with {k} = {trained[k]!r}, the bench runs "
                    f"{k} = {given[k]!r}"
                )
            if k in adopted and adopted[k][0] != trained[k]:
                raise InvalidArgumentError(
                    f"{f.name} was trained with {k} = {trained[k]!r}, {adopted[k][1]} with "
                    f"{k} = {adopted[k][0]!r}: bench them apart"
                )
            adopted.setdefault(k, (trained[k], f.name))
            kwargs[k] = trained[k]


def _policy_rows(
    policies: Sequence[str],
    learned_rows: list[tuple[str, Callable[[gym.Env], Policy]]],
    env: gym.Env,
    iterations: int,
    seed: int,
    model_first: bool,
) -> list[tuple[str, Callable[[gym.Env], Policy]]]:
    """``(name, policy factory)`` of every row, the learned ones first with ``model_first``;
    every name and every learned policy's settings are checked here, before any episode."""
    for n in policies:  # fail here, not in a worker
        check_policy(n)
    built: list[tuple[str, Callable[[gym.Env], Policy]]] = [
        (name, functools.partial(make_policy, name, iterations=iterations, seed=seed))
        for name in policies
    ]
    for _, factory in learned_rows:  # a mismatch of episode settings fails here, at once
        factory(env)
    built = learned_rows + built if model_first else built + learned_rows
    if not built:
        raise InvalidArgumentError("no policies to run")
    names = [n for n, _ in built]
    if len(set(names)) != len(names):
        raise InvalidArgumentError(f"policy names repeat: {names}")
    return built


def _check_finished(
    finished: Sequence[EpisodeRecord], plan: Sequence[tuple[int, int, int]]
) -> None:
    """Refuse a finished record (``--resume``) that is not an episode of ``plan``: its episode
    number, reset seed and trajectory must be the plan's."""
    planned = {episode: (ep_seed, trajectory) for episode, ep_seed, trajectory in plan}
    for r in finished:
        if planned.get(r.episode) != (r.seed, r.trajectory):
            raise InvalidArgumentError(
                f"the finished record of {r.policy} episode {r.episode} (seed {r.seed}, "
                f"trajectory {r.trajectory}) is not an episode of this run's plan of "
                f"{len(plan)} episodes"
            )


def _pending_tasks(
    plan: Sequence[tuple[int, int, int]], names: Sequence[str], done: set[tuple[str, int]]
) -> list[EpisodeTask]:
    """The episodes of ``plan`` with the rows of ``names`` that have no record in ``done``."""
    tasks: list[EpisodeTask] = []
    for episode, ep_seed, trajectory in plan:
        todo = tuple(n for n in names if (n, episode) not in done)
        if todo:
            tasks.append((episode, ep_seed, trajectory, todo))
    return tasks


def _progress_bar(env_id: str, total: int, initial: int) -> Any:
    """A tqdm bar of ``total`` episodes, ``initial`` of them done."""
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="ep", desc=env_id, dynamic_ncols=True)


def _ray_records(
    env: gym.Env,
    env_id: str,
    kwargs: dict[str, Any],
    built: list[tuple[str, Callable[[gym.Env], Policy]]],
    plan: Sequence[tuple[int, int, int]],
    done: set[tuple[str, int]],
    ray: str | bool,
    ray_workers: int | None,
    bar: Any,
) -> list[EpisodeRecord]:
    """The records of the rows ``built`` on the episodes of ``plan`` not in ``done``, played
    as Ray tasks (``ray``: an address, or True for a local cluster); ``bar`` is advanced."""
    runner = RayEpisodeRunner(None if ray is True else str(ray), workers=ray_workers)
    payload = env_payload(env, env_id, kwargs)
    if not done:
        runner.submit(payload, built, plan)
    for name, factory in built if done else ():
        todo_plan = [p for p in plan if (name, p[0]) not in done]
        if todo_plan:
            runner.submit(payload, [(name, factory)], todo_plan)
    return [rec for recs in runner.collect(bar).values() for rec in recs]
