"""What the default (heavy-tailed, calibrated) model costs against Gaussian components, measured
back to back in one run on one machine.

    python benches/model_cost.py [--data-dir DIR] [--seconds 2] [--repeats 3] [--num-envs 64]
                                 [--episodes 40]

Two models of the ATC scene: the default (``n_components="auto"``, ``reg_covar="auto"``: the
shrunk covariances with their tails) and Gaussian components (``reg_covar=1e-6``, the
paper's ridge, ``N_C`` chosen per class the same way). For each:

* ``single env``: steps per second of ``gymnasium.make("HomotopicTracking-ATC-v0")``
  (``gymnasium.utils.performance.benchmark_step``: random actions, resets counted, gain map
  on, the ground truth of every trajectory prepared first);
* ``batched env``: sub-env steps per second of ``gymnasium.make_vec(..., num_envs,
  vectorization_mode="vector_entry_point")`` with random actions;
* ``experiment, exact`` and ``experiment, MCTS``: the median ``wall_time`` of
  :func:`hig_env.experiment.run_experiment` over ``--episodes`` test trajectories (the
  planner's episode), and the whole wait per episode: the call's own time divided by its
  episodes (the ground truth and the calibration records included; the model is fitted,
  or read from the cache, before the clock starts).

The rates of the two models are taken in turn, ``--repeats`` times (medians), so a change of the
machine's load hits both alike. The last table gives each ratio with the target it is
held to. The real ATC data is read from ``--data-dir`` (default ``$HIG_ENV_SHARED_DATA/atc``
or ``../shared/data/atc``); without it the script says so and uses the synthetic data.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_step

from hig_env.errors import SyntheticDataWarning
from hig_env.experiment import run_experiment

ENV_ID = "HomotopicTracking-ATC-v0"
MODELS = {"default": {}, "gaussian": {"reg_covar": 1e-6}}


def default_data_dir() -> str | None:
    root = os.environ.get("HIG_ENV_SHARED_DATA") or str(
        Path(__file__).resolve().parents[2] / "shared" / "data"
    )
    atc = Path(root) / "atc"
    return str(atc) if atc.is_dir() else None


def env_runs(kw: dict[str, Any], n: int) -> dict[str, Callable[[float], float]]:
    """The single and the batched env of the model ``kw``: runs of ``seconds`` seconds that
    return steps per second."""
    env = gym.make(ENV_ID, **kw)
    env.unwrapped.model.prepare_ground_truth()
    env.reset(seed=0)
    benchmark_step(env, target_duration=0.5, seed=0)  # warm-up
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    vec.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 18, size=(256, n))
    for k in range(64):
        vec.step(acts[k])

    def batched(seconds: float) -> float:
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for k in range(16):
                vec.step(acts[(steps + k) & 255])
            steps += 16
        return steps * n / (time.perf_counter() - t0)

    return {
        "single": lambda s: benchmark_step(env, target_duration=s, seed=1),
        "batched": batched,
    }


def experiment(kw: dict[str, Any], planner: str, episodes: int) -> tuple[float, float]:
    """``(median wall_time, wait per episode)`` in seconds of ``run_experiment`` on ATC."""
    args = dict(planner=planner, episodes=episodes, seed=0, **kw)
    run_experiment("atc", **{**args, "episodes": 1})  # the model fit (or cache read) and warm-up
    t0 = time.perf_counter()
    records = run_experiment("atc", **args)
    total = time.perf_counter() - t0
    return statistics.median(r["wall_time"] for r in records), total / len(records)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-dir", default=default_data_dir())
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--episodes", type=int, default=40)
    args = p.parse_args()
    warnings.simplefilter("ignore", SyntheticDataWarning)
    data = {"data_dir": args.data_dir} if args.data_dir else {}
    print(f"load average {os.getloadavg()[0]:.2f}, cores {os.cpu_count()}")
    print(f"data: {args.data_dir or 'synthetic (no real ATC data found)'}")
    runs = {m: env_runs({**kw, **data}, args.num_envs) for m, kw in MODELS.items()}
    got: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeats):
        for m, rs in runs.items():
            for what, run in rs.items():
                got.setdefault((m, what), []).append(run(args.seconds))
    rate = {k: statistics.median(v) for k, v in got.items()}
    exp = {
        (m, planner): experiment({**kw, **data}, planner, args.episodes)
        for planner in ("exact", "mcts")
        for m, kw in MODELS.items()
    }
    print("\n| what | default model | Gaussian components | default / Gaussian |")
    print("|---|---|---|---|")
    for what in ("single", "batched"):
        a, b = rate[("default", what)], rate[("gaussian", what)]
        print(f"| {what} env [steps/s] | {a:,.0f} | {b:,.0f} | {a / b:.2f} |")
    for planner in ("exact", "mcts"):
        (wa, ta), (wb, tb) = exp[("default", planner)], exp[("gaussian", planner)]
        print(
            f"| experiment, {planner}: median wall_time [ms] | {1e3 * wa:.1f} | "
            f"{1e3 * wb:.1f} | {wa / wb:.2f} |"
        )
        print(
            f"| experiment, {planner}: wait per episode [ms] | {1e3 * ta:.1f} | "
            f"{1e3 * tb:.1f} | {ta / tb:.2f} |"
        )
    print("\n| ratio | measured | target |")
    print("|---|---|---|")
    for what in ("single", "batched"):
        r = rate[("default", what)] / rate[("gaussian", what)]
        print(f"| {what} env rate, default / Gaussian | {r:.2f} | >= 0.9 |")
    for planner in ("exact", "mcts"):
        (wa, ta), (wb, tb) = exp[("default", planner)], exp[("gaussian", planner)]
        print(f"| experiment {planner} wall_time, default / Gaussian | {wa / wb:.2f} | <= 1.2 |")
        print(
            f"| experiment {planner} wait per episode, default / Gaussian | {ta / tb:.2f} "
            "| <= 1.2 |"
        )
    for m in MODELS:
        r = rate[(m, "batched")] / rate[(m, "single")]
        print(
            f"| batched {args.num_envs} / single env, {m} model | {r:.2f} "
            "| >= 1.8 (two free cores) |"
        )
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
