"""Expert demonstrations: planner rollouts recorded as a Minari dataset (the offline-RL format:
observations, actions, rewards, terminations, truncations and infos per episode).

:func:`record_demonstrations` plays a reference policy of the benchmark (``mcts-<gain>``,
``exact-<gain>``, ``greedy``, ... on any env id) on episodes seeded ``seed, seed + 1, ...`` and
stores them with ``minari.create_dataset_from_buffers``; the step infos are reduced to what
every step has, ``action_mask``, so that their structure is the same in every step as Minari
requires.
Every draw of an episode is a function of its reset seed and time step, so replaying the stored
actions in an env reset with the stored seed gives the stored rewards bit for bit
(:func:`replay_returns`). The command line is ``python -m hig_env demos`` (``--help``).

Minari keeps datasets under ``$MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``); the
``root`` argument sets that folder for the call.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from . import params
from .errors import InvalidArgumentError, MissingDependencyError, SyntheticDataWarning

__all__ = ["record_demonstrations", "replay_returns"]


class _StepInfo(gym.Wrapper):
    """Infos reduced to the keys every step has (Minari needs one structure for all steps)."""

    @staticmethod
    def _reduce(info: dict[str, Any]) -> dict[str, Any]:
        return {"action_mask": np.asarray(info["action_mask"], dtype=bool)}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs, self._reduce(info)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = self.env.step(action)
        return obs, r, term, trunc, self._reduce(info)


def _minari() -> Any:
    try:
        import minari
    except ImportError as e:
        raise MissingDependencyError(
            "demonstrations need minari: pip install '.[train]' (or 'hig-env[train]')"
        ) from e
    return minari


@contextlib.contextmanager
def _datasets_root(root: str | os.PathLike[str] | None) -> Iterator[None]:
    if root is None:
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = os.fspath(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _make(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, **env_kwargs)


def _stack(items: list[Any]) -> Any:
    """A list of (possibly Dict) values as one array per key."""
    if isinstance(items[0], dict):
        return {k: np.stack([np.asarray(x[k]) for x in items]) for k in items[0]}
    return np.stack([np.asarray(x) for x in items])


def _rollout(env: gym.Env, agent: Any, seed: int) -> dict[str, Any]:
    """One episode of ``agent``: the arrays of a Minari episode (T + 1 observations and
    infos, T actions, rewards, terminations and truncations)."""
    obs, info = env.reset(seed=seed)
    agent.reset()
    observations, infos, actions, rewards, terms, truncs = [obs], [info], [], [], [], []
    done = False
    while not done:
        action = agent(obs, info)
        obs, r, term, trunc, info = env.step(action)
        observations.append(obs)
        infos.append(info)
        actions.append(action)
        rewards.append(float(r))
        terms.append(bool(term))
        truncs.append(bool(trunc))
        done = term or trunc
    return {
        "observations": _stack(observations),
        "actions": np.asarray(actions),
        "rewards": rewards,
        "terminations": terms,
        "truncations": truncs,
        "infos": _stack(infos),
    }


def record_demonstrations(
    dataset_id: str,
    env_id: str = "HomotopicTracking-ATC-v0",
    policy: str = "mcts-trajectory",
    episodes: int = 100,
    *,
    env_kwargs: dict[str, Any] | None = None,
    seed: int = 0,
    iterations: int = params.default("iterations"),
    root: str | os.PathLike[str] | None = None,
    progress: bool = False,
) -> Any:
    """Record ``episodes`` episodes of the benchmark policy ``policy`` in ``env_id`` (the
    training split unless ``env_kwargs`` says otherwise) as the Minari dataset ``dataset_id``
    (for example ``"hig/atc-mcts-trajectory-v0"``; an existing one is refused). Returns the
    ``minari.MinariDataset``."""
    minari = _minari()
    from .bench.policies import make_policy

    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise InvalidArgumentError(f"episodes must be an integer >= 1, got {episodes!r}")
    kwargs = {"split": "train", **(env_kwargs or {})}
    with _datasets_root(root):
        if dataset_id in minari.list_local_datasets():
            raise InvalidArgumentError(
                f"dataset {dataset_id!r} exists; delete it (minari.delete_dataset) or pick "
                "another id"
            )
        env = _StepInfo(_make(env_id, kwargs))
        agent = make_policy(policy, env, iterations=iterations, seed=seed)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=episodes, unit="ep", desc=dataset_id)
        buffers = []
        for i in range(episodes):
            steps = _rollout(env, agent, seed + i)
            buffers.append(minari.data_collector.EpisodeBuffer(id=i, seed=seed + i, **steps))
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        with warnings.catch_warnings():
            # Minari asks for a code link and an author; the description names the package, the
            # planner and its settings.
            warnings.filterwarnings("ignore", message=".* is set to None", category=UserWarning)
            return minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env.unwrapped.spec if env.unwrapped.spec is not None else env_id,
                algorithm_name=f"hig_env {policy} (iterations={iterations}, seed={seed})",
                description=(
                    f"{episodes} episodes of the {policy} planner in {env_id} with env "
                    f"arguments {kwargs}; episode i was reset with seed {seed} + i."
                ),
                observation_space=env.observation_space,
                action_space=env.action_space,
                data_format="arrow",
            )


def replay_returns(
    dataset_id: str,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    root: str | os.PathLike[str] | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """For every episode of the dataset: ``(stored rewards, rewards of its actions replayed in
    a fresh env reset with the episode's seed)``. ``env_id`` None: the dataset's env spec."""
    minari = _minari()
    with _datasets_root(root):
        ds = minari.load_dataset(dataset_id)
        if env_id is None:
            env = ds.recover_environment()
        else:
            env = _make(env_id, {"split": "train", **(env_kwargs or {})})
        out = []
        ids = [int(i) for i in ds.episode_indices]
        metas = list(ds.storage.get_episode_metadata(ids))
        for ep, meta in zip(ds.iterate_episodes(ids), metas, strict=True):
            seed = meta.get("seed")
            if seed is None:
                raise InvalidArgumentError(f"episode {ep.id} of {dataset_id!r} has no seed")
            env.reset(seed=int(seed))
            got = [float(env.step(a)[1]) for a in ep.actions]
            out.append((np.asarray(ep.rewards, dtype=np.float64), np.asarray(got)))
        return out
