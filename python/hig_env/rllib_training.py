"""Training RLlib agents on a hig-env env (``baselines/rllib_train.py`` and
``baselines/tune_sweep.py``): the algorithm's config, the episode metrics of a
``algo.train()`` result, and the command-line arguments both scripts take.

:func:`algorithm_config` is RLlib's new API stack (``PPOConfig`` / ``DQNConfig``) on an env id
registered by :func:`hig_env.rllib.register`, with :func:`hig_env.rllib.log_episode_metrics`
as the episode-end callback; :func:`runner_metrics` reads those metrics back (means over the
last 100 training episodes, NaN before the first episode ends).
"""

from __future__ import annotations

import argparse
from typing import Any

from . import rllib as hig_rllib
from .cli_types import key_value_pairs

__all__ = [
    "ALGOS",
    "add_training_arguments",
    "algorithm_config",
    "runner_metrics",
    "training_options",
]

#: The RLlib algorithms :func:`algorithm_config` builds.
ALGOS = ("ppo", "dqn")


def algorithm_config(
    algo: str,
    env_id: str,
    env_config: dict[str, Any],
    num_env_runners: int,
    seed: int,
    hyperparams: dict[str, Any] | None = None,
    rollout_fragment_length: int | str = "auto",
    num_envs_per_env_runner: int = 1,
) -> Any:
    """The RLlib ``AlgorithmConfig`` of ``algo`` on ``env_id`` (registered by
    :func:`hig_env.rllib.register`) with ``env_config``, ``hyperparams`` for
    ``config.training(...)``, episode metrics logged by
    :func:`hig_env.rllib.log_episode_metrics`."""
    if algo == "ppo":
        from ray.rllib.algorithms.ppo import PPOConfig

        config: Any = PPOConfig()
    elif algo == "dqn":
        from ray.rllib.algorithms.dqn import DQNConfig

        config = DQNConfig()
    else:
        raise SystemExit(f"--algo must be one of {ALGOS}, got {algo!r}")
    return (
        config.environment(env_id, env_config=env_config)
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            rollout_fragment_length=rollout_fragment_length,
        )
        .training(**(hyperparams or {}))
        .callbacks(on_episode_end=hig_rllib.log_episode_metrics)
        .debugging(seed=seed)
    )


def runner_metrics(result: dict[str, Any]) -> dict[str, float]:
    """From an ``algo.train()`` result (or a Tune trial's metrics): the env steps sampled so
    far (``env_steps``), the episodes so far (``episodes``), and the mean return, success rate
    and measurements per episode of the last 100 training episodes (``return_mean``,
    ``success_rate``, ``measurements_mean``; NaN when not logged yet)."""
    runners = result.get("env_runners", {})

    def get(key: str) -> float:
        v = runners.get(key)
        return float(v) if v is not None else float("nan")

    return {
        "env_steps": int(result.get("num_env_steps_sampled_lifetime", 0)),
        "episodes": int(runners.get("num_episodes_lifetime", 0)),
        "return_mean": get("episode_return_mean"),
        "success_rate": get("success"),
        "measurements_mean": get("n_measurements"),
    }


def add_training_arguments(
    p: argparse.ArgumentParser, iterations_help: str, num_env_runners: int, runners_help: str
) -> None:
    """The arguments of an RLlib training command: ``--env``, ``--algo``, ``--iterations``
    (``algo.train()`` calls), ``--num-env-runners`` (default ``num_env_runners``),
    ``--rollout-fragment-length``, ``--address``, ``--num-cpus``, ``--out``, ``--seed``,
    ``--env-kwargs`` and ``--hyperparams`` (key=value, YAML values); see
    :func:`training_options`."""
    p.add_argument("--env", default="HomotopicTracking-Sim3-v0", help="env id")
    p.add_argument("--algo", default="ppo", choices=ALGOS)
    p.add_argument("--iterations", type=int, default=10, help=iterations_help)
    p.add_argument("--num-env-runners", type=int, default=num_env_runners, help=runners_help)
    p.add_argument("--rollout-fragment-length", default="auto", help="'auto' or an int")
    p.add_argument("--address", default=None, help="Ray cluster address (default: local)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray instance")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env-kwargs", nargs="*", help="env arguments, key=value (YAML values)")
    p.add_argument("--hyperparams", nargs="*", help="config.training() arguments, key=value")


def training_options(a: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of a training function from the arguments of
    :func:`add_training_arguments`."""
    frag: int | str = a.rollout_fragment_length
    if frag != "auto":
        frag = int(frag)
    return {
        "algo": a.algo,
        "iterations": a.iterations,
        "num_env_runners": a.num_env_runners,
        "out": a.out,
        "address": a.address,
        "num_cpus": a.num_cpus,
        "seed": a.seed,
        "env_kwargs": key_value_pairs(a.env_kwargs, "--env-kwargs"),
        "hyperparams": key_value_pairs(a.hyperparams, "--hyperparams"),
        "rollout_fragment_length": frag,
    }
