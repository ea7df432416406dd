"""Train an RLlib PPO or DQN agent on a hig-env env, then evaluate it against MCTS.

    python baselines/rllib_train.py --env HomotopicTracking-Sim3-v0 --algo ppo --iterations 50 \\
        --num-env-runners 2 --out runs/rllib-ppo-sim3 [--address HOST:PORT]

RLlib's new API stack (``PPOConfig`` / ``DQNConfig``, ``algo.train()``); the env is registered
by :func:`hig_env.rllib.register` (flat observation, the action mask in ``info``), built with
``--env-kwargs`` (default ``measurement_cost=0.01`` like ``baselines/train.py``) on the
training split. Without ``--address`` a local Ray instance is started (``--num-cpus``, default
the env runners plus one). Writes into ``--out``:

* ``checkpoints/iter_NNNN/`` every ``--checkpoint-freq`` iterations and ``checkpoint/`` at the
  end (``Algorithm.save_to_path``; ``Algorithm.from_checkpoint`` restores them), each with
  ``hig_env_config.json`` (env id, algorithm, env arguments);
* ``progress.csv``: per iteration the env steps so far, the mean return, success rate and
  measurements of the last 100 training episodes, and the iteration's wall time;
* ``learning_curve.png``: those curves (with the evaluation's returns marked);
* ``eval/``: the checkpoint against MCTS (``--eval-policies``) on ``--eval-episodes`` test
  episodes through :func:`hig_env.bench.run_bench` (the ``bench`` runner, as Ray tasks on the
  same cluster), its ``episodes.csv``, ``summary.json`` and ``table.txt``.

``--hyperparams key=value ...`` go to ``config.training(...)`` (YAML values), e.g.
``lr=0.0003 train_batch_size_per_learner=2000``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hig_env import bench
from hig_env import rllib as hig_rllib
from hig_env.rllib_training import (
    add_training_arguments,
    algorithm_config,
    runner_metrics,
    training_options,
)
from hig_env.training_curve import TrainingProgress, plot_training_curve

DEFAULT_ENV_KWARGS = {"measurement_cost": 0.01}
PROGRESS_FIELDS = (
    "iteration",
    "env_steps",
    "episodes",
    "return_mean",
    "success_rate",
    "measurements_mean",
    "iteration_s",
)


def progress_row(iteration: int, result: dict[str, Any], seconds: float) -> dict[str, Any]:
    """One ``progress.csv`` row from an ``algo.train()`` result."""
    return {"iteration": iteration, **runner_metrics(result), "iteration_s": seconds}


def save_checkpoint(algo: Any, path: Path, meta: dict[str, Any]) -> Path:
    """``algo.save_to_path(path)`` plus :data:`hig_env.rllib.ENV_CONFIG_FILE` in it."""
    path.mkdir(parents=True, exist_ok=True)
    algo.save_to_path(os.fspath(path.resolve()))
    (path / hig_rllib.ENV_CONFIG_FILE).write_text(json.dumps(meta, indent=2) + "\n")
    return path


def plot_learning_curve(
    rows: list[dict[str, Any]],
    path: Path,
    title: str = "",
    eval_returns: dict[str, float] | None = None,
) -> Path:
    """``learning_curve.png``: mean return of the last 100 training episodes against env steps
    (the evaluation's mean returns per policy as horizontal lines), and their success rate
    and measurements per episode."""
    steps = np.array([r["env_steps"] for r in rows], dtype=float)

    def returns(ax: Any) -> None:
        ret = np.array([r["return_mean"] for r in rows], dtype=float)
        ax.plot(steps, ret, "o-", ms=3, color="tab:blue", lw=1.2, label="training (last 100 ep.)")
        for k, (name, value) in enumerate((eval_returns or {}).items()):
            color = ("tab:red", "tab:orange", "tab:green", "tab:purple")[k % 4]
            ax.axhline(value, color=color, ls="--", lw=1, label=f"test: {name}")

    progress = TrainingProgress(
        steps=steps,
        success_pct=100 * np.array([r["success_rate"] for r in rows], dtype=float),
        measurements=np.array([r["measurements_mean"] for r in rows], dtype=float),
        window="last 100 ep.",
        style="o-",
    )
    return plot_training_curve(path, title, returns, progress)


def train(
    env_id: str,
    algo: str = "ppo",
    iterations: int = 10,
    num_env_runners: int = 2,
    out: str | os.PathLike[str] = "runs/rllib",
    address: str | None = None,
    num_cpus: int | None = None,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    rollout_fragment_length: int | str = "auto",
    num_envs_per_env_runner: int = 1,
    checkpoint_freq: int = 0,
    eval_episodes: int | None = None,
    eval_policies: tuple[str, ...] = ("mcts-homotopic", "mcts-metric"),
    mcts_iterations: int = 5000,
    verbose: bool = True,
) -> dict[str, Any]:
    """Train, checkpoint, plot and evaluate (see the module docstring); returns the paths and
    the evaluation summary. ``eval_episodes`` 0 skips the evaluation, None: every test
    trajectory once."""
    import ray

    from hig_env.bench.ray_bench import connect

    if iterations < 1:
        raise SystemExit(f"--iterations must be >= 1, got {iterations}")
    if num_env_runners < 0:
        raise SystemExit(f"--num-env-runners must be >= 0, got {num_env_runners}")
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    env_config = {**DEFAULT_ENV_KWARGS, **(env_kwargs or {})}
    env_config.pop("split", None)
    meta = {"env_id": env_id, "algo": algo, "env_config": env_config, "seed": seed}
    connect(address, num_cpus=num_cpus if num_cpus is not None else num_env_runners + 1)
    hig_rllib.register()
    config = algorithm_config(
        algo,
        env_id,
        env_config,
        num_env_runners,
        seed,
        hyperparams,
        rollout_fragment_length,
        num_envs_per_env_runner,
    )
    t_start = time.perf_counter()
    trainer = config.build_algo()
    rows: list[dict[str, Any]] = []
    with open(out_dir / "progress.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(PROGRESS_FIELDS))
        w.writeheader()
        for it in range(1, iterations + 1):
            t0 = time.perf_counter()
            result = trainer.train()
            row = progress_row(it, result, time.perf_counter() - t0)
            rows.append(row)
            w.writerow(row)
            f.flush()
            if verbose:
                print(
                    f"iteration {it}: {row['env_steps']} env steps, return "
                    f"{row['return_mean']:.3f}, success {100 * row['success_rate']:.0f} %, "
                    f"{row['measurements_mean']:.1f} measurements, {row['iteration_s']:.1f} s"
                )
            if checkpoint_freq and it % checkpoint_freq == 0:
                save_checkpoint(trainer, out_dir / "checkpoints" / f"iter_{it:04d}", meta)
    final = save_checkpoint(trainer, out_dir / "checkpoint", meta)
    train_s = time.perf_counter() - t_start
    trainer.stop()
    (out_dir / "config.yml").write_text(
        yaml.safe_dump(
            {
                **meta,
                "iterations": iterations,
                "num_env_runners": num_env_runners,
                "hyperparams": hyperparams or {},
                "train_seconds": train_s,
                "ray_version": ray.__version__,
            },
            sort_keys=False,
        )
    )
    summary: list[dict[str, Any]] = []
    eval_returns: dict[str, float] = {}
    if eval_episodes != 0:
        result = bench.run_bench(
            env_id,
            policies=list(eval_policies),
            episodes=eval_episodes,
            seed=seed,
            iterations=mcts_iterations,
            env_kwargs=hig_rllib.env_kwargs_of(env_config),
            rllib_checkpoint=final,
            model_first=True,
            progress=verbose,
            ray=address if address else True,
        )
        bench.write_records(result, out_dir / "eval")
        summary = result.summary()
        eval_returns = {s["policy"]: float(s["mean_return"]) for s in summary}
        if verbose:
            print(f"\n{env_id}, test split:\n{result.table()}")
    curve = plot_learning_curve(
        rows, out_dir / "learning_curve.png", f"RLlib {algo.upper()} on {env_id}", eval_returns
    )
    if verbose:
        print(f"trained in {train_s:.0f} s; outputs in {out_dir.resolve()}/")
    return {"checkpoint": final, "curve": curve, "progress": rows, "summary": summary}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    add_training_arguments(p, "algo.train() calls", 2, "env runners")
    p.add_argument("--num-envs-per-env-runner", type=int, default=1)
    p.add_argument("--checkpoint-freq", type=int, default=0, help="iterations (0: end only)")
    p.add_argument(
        "--eval-episodes", type=int, default=None, help="test episodes (default all, 0: none)"
    )
    p.add_argument("--eval-policies", default="mcts-homotopic,mcts-metric")
    p.add_argument("--mcts-iterations", type=int, default=5000)
    a = p.parse_args(argv)
    train(
        a.env,
        **training_options(a),
        num_envs_per_env_runner=a.num_envs_per_env_runner,
        checkpoint_freq=a.checkpoint_freq,
        eval_episodes=a.eval_episodes,
        eval_policies=tuple(x.strip() for x in a.eval_policies.split(",") if x.strip()),
        mcts_iterations=a.mcts_iterations,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
