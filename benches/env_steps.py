"""Environment throughput: steps per second of the single env and of the batched env.

    python benches/env_steps.py [--scene atc] [--seconds 5] [--num-envs 64] [--data-dir DIR]

Single env: ``gymnasium.utils.performance.benchmark_step`` on ``gymnasium.make(id)`` (random
discrete actions, gain map on, resets counted as Gymnasium does). Batched env: the vector env
of the same id with ``num_envs`` sub-envs stepped with random discrete actions; the rate counts
sub-env steps (``num_envs`` per call). Also reports the memory held per extra env.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_step

import hig_env
from hig_env.errors import SyntheticDataWarning


def ids() -> dict[str, str]:
    return {i.split("-")[1].lower(): i for i in hig_env.ENV_IDS}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="atc")
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--data-dir", default=os.environ.get("HIG_ENV_DATA"))
    p.add_argument("--reward-mode", default="homotopic")
    args = p.parse_args()
    env_id = ids()[args.scene]
    kw = {"reward_mode": args.reward_mode}
    if args.data_dir:
        kw["data_dir"] = args.data_dir
    warnings.simplefilter("ignore", SyntheticDataWarning)

    env = gym.make(env_id, **kw)
    env.reset(seed=0)
    benchmark_step(env, target_duration=0.5, seed=0)  # warm-up (ground-truth caches)
    single = benchmark_step(env, target_duration=args.seconds, seed=1)
    print(f"{env_id} single env (benchmark_step): {single:,.0f} steps/s")

    vec = gym.make_vec(
        env_id, num_envs=args.num_envs, vectorization_mode="vector_entry_point", **kw
    )
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 18, size=(256, args.num_envs))
    for k in range(64):
        vec.step(acts[k % 256])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < args.seconds:
        for k in range(16):
            vec.step(acts[k])
        steps += 16 * args.num_envs
    batched = steps / (time.perf_counter() - t0)
    print(
        f"{env_id} batched env, {args.num_envs} envs: {batched:,.0f} steps/s "
        f"({batched / single:.2f}x single)"
    )
    print(f"heap per env after the run: {vec.core.heap_bytes_per_env / 1024:.0f} KiB")


if __name__ == "__main__":
    main()
