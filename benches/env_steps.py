"""Environment throughput: steps per second of the single and the batched env, and what the
Python layer costs per step.

    python benches/env_steps.py [--scene atc] [--seconds 2] [--repeats 3] [--num-envs 64]
                                [--data-dir DIR] [--reward-mode homotopic]

Rows (each the median of ``--repeats`` runs of ``--seconds`` seconds, random Discrete(18)
actions, gain map on, resets counted):

* ``single env``: ``gymnasium.utils.performance.benchmark_step`` on ``gymnasium.make(id)``
  (the registered wrappers included);
* ``single core``: the same episodes stepped through ``TrackingCore.step_discrete`` alone
  (the Rust call with its PyO3 argument handling, no Gymnasium layer);
* ``batched env``: ``gymnasium.make_vec(id, num_envs, vectorization_mode="vector_entry_point")``
  stepped with random actions, counting sub-env steps (``num_envs`` per call);
* ``batched core``: ``BatchCore.step`` alone on the same batch;
* ``SB3 VecEnv``: :class:`hig_env.sb3.HigVecEnv` (``step`` with its per-env info dicts).

The ground-truth mixtures of the evaluation metrics are computed for every trajectory first
(``EnvModel.prepare_ground_truth``), so the rates are those of a long run, where each
trajectory's one-off ground truth (T belief updates, tens of ms on ATC) has been paid.

The Python overhead per step is the difference of the inverse rates. The machine's load
average and a measurement of how much parallel CPU is free right now (two busy processes
against one) are printed first: on a shared machine the batched env can only be as much
faster than the single env as there are free cores.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time
import warnings
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_step

import hig_env
from hig_env import _core
from hig_env.errors import SyntheticDataWarning


def ids() -> dict[str, str]:
    return {i.split("-")[1].lower(): i for i in hig_env.ENV_IDS}


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t0


def parallel_capacity(n: int = 5_000_000) -> float:
    """How many times more work two processes get done than one in the same wall time (2.0 on
    two free cores, about 1.0 when only one core is free)."""
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1, 1])  # the workers are up
        one = _spin(n)
        t0 = time.perf_counter()
        pool.map(_spin, [n, n], chunksize=1)
        two = time.perf_counter() - t0
    return 2 * one / two


def rates(
    runs: dict[str, Callable[[float], float]], seconds: float, repeats: int
) -> dict[str, float]:
    """Median over `repeats` of the steps per second of every `run(seconds)`, the runs taken
    in turn (so a change of the machine's load hits all of them alike)."""
    got: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for k, run in runs.items():
            got[k].append(run(seconds))
    return {k: statistics.median(v) for k, v in got.items()}


def batch_run(
    step: Callable[[np.ndarray], object], actions: np.ndarray
) -> Callable[[float], float]:
    """A run: ``step`` called 16 times per clock check with rows of ``actions`` (256 rows of
    ``num_envs`` actions, in turn) for ``seconds``; returns sub-env steps per second."""
    n = actions.shape[1]

    def run(seconds: float) -> float:
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for k in range(16):
                step(actions[(steps + k) & 255])
            steps += 16
        return steps * n / (time.perf_counter() - t0)

    return run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="atc")
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--data-dir", default=os.environ.get("HIG_ENV_DATA"))
    p.add_argument("--reward-mode", default="homotopic")
    args = p.parse_args()
    env_id = ids()[args.scene]
    kw = {"reward_mode": args.reward_mode}
    if args.data_dir:
        kw["data_dir"] = args.data_dir
    warnings.simplefilter("ignore", SyntheticDataWarning)
    n = args.num_envs
    print(f"load average {os.getloadavg()[0]:.2f}, cores {os.cpu_count()}")
    print(f"parallel capacity now: {parallel_capacity():.2f}x (2.00 = two free cores)")

    # -- single env ----------------------------------------------------------------------
    env = gym.make(env_id, **kw)
    # The evaluation's ground truth of every trajectory (otherwise computed, then cached, at
    # the end of the first episode on each trajectory: a one-off cost of long runs).
    env.unwrapped.model.prepare_ground_truth()
    env.reset(seed=0)
    benchmark_step(env, target_duration=0.5, seed=0)  # warm-up
    core = _core.TrackingCore(env.unwrapped.model)  # its own core: the env's is not disturbed
    buf = np.empty(env.unwrapped.model.obs_len, dtype=np.float32)
    acts = [int(a) for a in np.random.default_rng(0).integers(0, 18, 4096)]

    def core_run(seconds: float) -> float:
        core.reset(1, None, buf)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for k in range(256):
                if core.step_discrete(acts[(steps + k) & 4095], buf)[1]:
                    core.reset(steps + k, None, buf)
            steps += 256
        return steps / (time.perf_counter() - t0)

    # -- batched env ---------------------------------------------------------------------
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    vec.reset(seed=0)
    bacts = np.random.default_rng(0).integers(0, 18, size=(256, n))
    for k in range(64):
        vec.step(bacts[k])

    bcore = _core.BatchCore(vec.unwrapped.model, n, "next_step", None)
    seeds = np.arange(n, dtype=np.uint64)
    obs = np.empty((n, vec.unwrapped._d), dtype=np.float32)
    rew = np.zeros(n)
    term, trunc, reset = (np.zeros(n, dtype=np.bool_) for _ in range(3))
    bcore.reset(seeds, obs)

    runs: dict[str, Callable[[float], float]] = {
        "single": lambda s: benchmark_step(env, target_duration=s, seed=1),
        "single_core": core_run,
        "batched": batch_run(vec.step, bacts),
        "batched_core": batch_run(
            lambda a: bcore.step(a, seeds, obs, rew, term, trunc, reset), bacts
        ),
    }

    # -- SB3 -----------------------------------------------------------------------------
    try:
        from hig_env.sb3 import HigVecEnv
    except ImportError:  # stable-baselines3 is optional
        HigVecEnv = None  # noqa: N806
    sb = None
    if HigVecEnv is not None:
        sb = HigVecEnv(n, env_id=env_id, **kw)
        sb.reset()
        runs["sb3"] = batch_run(sb.step, bacts)

    r = rates(runs, args.seconds, args.repeats)
    single, single_core, batched, batched_core = (
        r["single"],
        r["single_core"],
        r["batched"],
        r["batched_core"],
    )
    sb3_rate = r.get("sb3", float("nan"))
    heap = vec.core.heap_bytes_per_env
    env.close()
    vec.close()
    if sb is not None:
        sb.close()

    over_single = 1e6 / single - 1e6 / single_core
    over_batch = 1e6 / batched - 1e6 / batched_core
    over_sb3 = 1e6 / sb3_rate - 1e6 / batched_core
    print(f"{env_id}, median of {args.repeats} x {args.seconds:g} s (taken in turn)")
    print("| what | steps/s | us/step |")
    print("|---|---|---|")
    rows = [
        ("single env (benchmark_step)", single),
        ("single core (TrackingCore.step_discrete)", single_core),
        (f"batched env, {n} envs (sub-env steps)", batched),
        (f"batched core, {n} envs (BatchCore.step)", batched_core),
        (f"SB3 HigVecEnv, {n} envs", sb3_rate),
    ]
    for name, r in rows:
        print(f"| {name} | {r:,.0f} | {1e6 / r:.2f} |")
    print(f"batched env / single env: {batched / single:.2f}x")
    print(
        f"Python overhead per step: single {over_single:.2f} us, batched {over_batch:.2f} us "
        f"per sub-env step, SB3 {over_sb3:.2f} us per sub-env step"
    )
    print(f"heap per env after the run: {heap / 1024:.0f} KiB")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
