"""A small Ray Tune sweep of RLlib PPO (or DQN) on a hig-env env: measurement cost x learning
rate, a results table.

    python baselines/tune_sweep.py --env HomotopicTracking-Sim3-v0 --iterations 20 \\
        --measurement-cost 0 0.01 0.05 --lr 0.0001 0.0003 --out runs/sweep-sim3 [--address ADDR]

Every combination of ``--measurement-cost`` and ``--lr`` (a grid search, ``--samples`` seeds
each) trains for ``--iterations`` ``algo.train()`` calls as one Tune trial, with
``--num-env-runners`` env runners per trial and at most ``--max-concurrent`` trials at once.
Writes ``results.csv`` and ``results.md`` into ``--out``: per trial its settings, the env
steps sampled, and the last iteration's mean return, success rate and measurements per
episode over the last 100 training episodes, best return first; Tune's own trial folders go to
``--out/tune``. The env is registered by :func:`hig_env.rllib.register` (flat observation);
``--env-kwargs`` sets the other env arguments.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from hig_env import rllib as hig_rllib
from hig_env.rllib_training import (
    add_training_arguments,
    algorithm_config,
    runner_metrics,
    training_options,
)

COLUMNS = (
    ("trial", "trial", "{}"),
    ("measurement cost", "measurement_cost", "{:g}"),
    ("lr", "lr", "{:g}"),
    ("seed", "seed", "{:d}"),
    ("env steps", "env_steps", "{:d}"),
    ("mean return", "return_mean", "{:.3f}"),
    ("success %", "success_pct", "{:.1f}"),
    ("measurements", "measurements_mean", "{:.1f}"),
    ("time [s]", "time_s", "{:.0f}"),
)


def _cell(fmt: str, v: Any) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "-"
    return fmt.format(v)


def markdown(rows: list[dict[str, Any]]) -> str:
    """The results as a Markdown table."""
    lines = [
        "| " + " | ".join(c[0] for c in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for r in rows:
        lines.append("| " + " | ".join(_cell(f, r[k]) for _, k, f in COLUMNS) + " |")
    return "\n".join(lines)


def sweep(
    env_id: str,
    algo: str = "ppo",
    iterations: int = 10,
    measurement_costs: tuple[float, ...] = (0.0, 0.01),
    lrs: tuple[float, ...] = (1e-4, 3e-4),
    samples: int = 1,
    num_env_runners: int = 0,
    max_concurrent: int = 1,
    out: str | os.PathLike[str] = "runs/sweep",
    address: str | None = None,
    num_cpus: int | None = None,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    rollout_fragment_length: int | str = "auto",
    verbose: bool = True,
) -> list[dict[str, Any]]:
    """Run the sweep (see the module docstring); returns the table rows, best return first."""
    from ray import tune

    from hig_env.bench.ray_bench import connect

    if iterations < 1:
        raise SystemExit(f"--iterations must be >= 1, got {iterations}")
    if not measurement_costs or not lrs:
        raise SystemExit("give at least one --measurement-cost and one --lr")
    out_dir = Path(out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    connect(address, num_cpus=num_cpus)
    hig_rllib.register()
    env_config = {k: v for k, v in (env_kwargs or {}).items() if k != "measurement_cost"}
    env_config["measurement_cost"] = tune.grid_search([float(c) for c in measurement_costs])
    hp = {k: v for k, v in (hyperparams or {}).items() if k != "lr"}
    hp["lr"] = tune.grid_search([float(x) for x in lrs])
    config = algorithm_config(
        algo,
        env_id,
        env_config,
        num_env_runners,
        seed,
        hp,
        rollout_fragment_length,
    )
    if samples > 1:
        config.debugging(seed=tune.grid_search([seed + k for k in range(samples)]))
    tuner = tune.Tuner(
        config.algo_class,
        param_space=config,
        tune_config=tune.TuneConfig(max_concurrent_trials=max_concurrent),
        run_config=tune.RunConfig(
            name="tune",
            storage_path=os.fspath(out_dir),
            stop={"training_iteration": iterations},
            verbose=1 if verbose else 0,
        ),
    )
    t0 = time.perf_counter()
    results = tuner.fit()
    rows = []
    for k, res in enumerate(results):
        if res.error is not None:
            raise RuntimeError(f"trial {k} failed: {res.error}")
        cfg, m = res.config, res.metrics or {}
        got = runner_metrics(m)
        rows.append(
            {
                "trial": k,
                "measurement_cost": float(cfg["env_config"]["measurement_cost"]),
                "lr": float(cfg["lr"]),
                "seed": int(cfg.get("seed") or seed),
                "env_steps": got["env_steps"],
                "return_mean": got["return_mean"],
                "success_pct": 100 * got["success_rate"],
                "measurements_mean": got["measurements_mean"],
                "time_s": float(m.get("time_total_s", float("nan"))),
            }
        )
    rows.sort(key=lambda r: -r["return_mean"] if not math.isnan(r["return_mean"]) else math.inf)
    with open(out_dir / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[c[1] for c in COLUMNS])
        w.writeheader()
        w.writerows(rows)
    head = (
        f"RLlib {algo.upper()} on {env_id}, {iterations} iterations per trial, "
        f"{num_env_runners} env runners; last iteration's means over the last 100 training "
        f"episodes; {time.perf_counter() - t0:.0f} s in total.\n\n"
    )
    (out_dir / "results.md").write_text(head + markdown(rows) + "\n")
    if verbose:
        print(head + markdown(rows))
        print(f"\nwrote {out_dir / 'results.csv'} and {out_dir / 'results.md'}")
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    add_training_arguments(p, "algo.train() calls per trial", 0, "env runners per trial")
    p.add_argument("--measurement-cost", type=float, nargs="+", default=[0.0, 0.01])
    p.add_argument("--lr", type=float, nargs="+", default=[1e-4, 3e-4])
    p.add_argument("--samples", type=int, default=1, help="seeds per combination")
    p.add_argument("--max-concurrent", type=int, default=1, help="trials at once")
    a = p.parse_args(argv)
    sweep(
        a.env,
        **training_options(a),
        measurement_costs=tuple(a.measurement_cost),
        lrs=tuple(a.lr),
        samples=a.samples,
        max_concurrent=a.max_concurrent,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
