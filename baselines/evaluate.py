"""Evaluate a trained stable-baselines3 model or RLlib policy against MCTS and random on the
same test episodes.

    python baselines/evaluate.py --model runs/ppo-sim3/final_model.zip \\
        --env HomotopicTracking-Sim3-v0 --episodes 48 --seed 0
    python baselines/evaluate.py --rllib-checkpoint runs/rllib-ppo-sim3/checkpoint \\
        --env HomotopicTracking-Sim3-v0 --episodes 48 --seed 0

The model (PPO, A2C, DQN or MaskablePPO; the algorithm is found by loading) and the reference
policies play the same episodes of the test split through the env's own action interface,
exactly as ``python -m hig_env bench --model ...`` does (this script is that benchmark with
the model required and the learned policy listed first). The env takes all the arguments the
model was trained with (``config.yml`` next to the model, written by ``train.py``: the same
measurement cost too, so the returns compare) unless ``--env-kwargs`` overrides them;
an RLlib checkpoint (``baselines/rllib_train.py``'s ``checkpoint/``) brings its env arguments
in ``hig_env_config.json``. ``--out`` also writes the benchmark's plots.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hig_env import bench
from hig_env.cli_types import key_value_pairs

DEFAULT_POLICIES = ("mcts-homotopic", "mcts-metric", "random")


def evaluate(
    model: str | None,
    env_id: str,
    episodes: int | None = None,
    seed: int = 0,
    policies: tuple[str, ...] | list[str] = DEFAULT_POLICIES,
    iterations: int = 5000,
    env_kwargs: dict[str, Any] | None = None,
    out: str | None = None,
    progress: bool = True,
    deterministic: bool = True,
    rllib_checkpoint: str | None = None,
) -> bench.BenchResult:
    """Run the model (an SB3 zip, or the RLlib checkpoint) and ``policies`` on the same test
    episodes; print the bench table."""
    if (model is None) == (rllib_checkpoint is None):
        raise SystemExit("give exactly one of --model and --rllib-checkpoint")
    if model is not None:
        trained = bench.model_env_kwargs(model)
    else:
        from hig_env import rllib

        trained = rllib.trained_env_kwargs(rllib_checkpoint)
    kw = {**trained, **(env_kwargs or {})}
    result = bench.run_bench(
        env_id,
        policies=list(policies),
        episodes=episodes,
        seed=seed,
        iterations=iterations,
        model=model,
        env_kwargs=kw,
        progress=progress,
        deterministic=deterministic,
        model_first=True,
        rllib_checkpoint=rllib_checkpoint,
    )
    n = len(next(iter(result.records.values())))
    print(
        f"\n{env_id}: {n} test episodes ({result.n_trajectories} test trajectories, "
        f"{result.data_source} data), seeds {seed}..{seed + n - 1}, env {kw or 'defaults'}, "
        f"model {model or rllib_checkpoint}\n"
    )
    print(result.table())
    if out is not None:
        files = bench.write_records(result, out) + bench.write_plots(result, out)
        print(f"\nwrote {len(files)} files to {Path(out).resolve()}/")
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--model", default=None, help="SB3 model zip")
    p.add_argument("--rllib-checkpoint", default=None, help="RLlib checkpoint folder")
    p.add_argument("--env", default=bench.DEFAULT_ENV, help="env id")
    p.add_argument("--episodes", type=int, default=None, help="default: every test trajectory")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policies", default=",".join(DEFAULT_POLICIES), help="reference policies")
    p.add_argument("--iterations", type=int, default=5000, help="MCTS iterations per replanning")
    p.add_argument("--env-kwargs", nargs="*", help="env arguments, key=value (YAML values)")
    p.add_argument("--stochastic", action="store_true", help="sample the model's actions")
    p.add_argument("--out", default=None, help="also write records and plots here")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    kw = key_value_pairs(a.env_kwargs, "--env-kwargs")
    evaluate(
        a.model,
        a.env,
        episodes=a.episodes,
        seed=a.seed,
        policies=[x.strip() for x in a.policies.split(",") if x.strip()],
        iterations=a.iterations,
        env_kwargs=kw,
        out=a.out,
        progress=not a.no_progress,
        deterministic=not a.stochastic,
        rllib_checkpoint=a.rllib_checkpoint,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
