"""Benchmark episodes on Ray against the local run, and RLlib's sampling throughput.

    python benches/ray_scaling.py [--env HomotopicTracking-ATC-v0] [--policy mcts-metric]
        [--episodes 200] [--workers 1 2] [--address ADDR] [--rllib-runners 2]

Prints, with the machine's load average and free parallel capacity (as ``env_steps.py``):

* ``local``: ``hig_env.bench.run_bench`` of ``--episodes`` episodes of ``--policy`` in this
  process (env built and warmed up first, so only the episodes are timed), with the mean cost
  per episode and per env step;
* ``ray, W workers``: the same episodes as Ray tasks (:mod:`hig_env.ray_bench`) on a running
  cluster (``--address``; without it a local one with max(``--workers``) CPUs is started
  first and not timed); the first run after connecting includes each worker's env build, the
  second ("warm") is the steady state. Each row gives the wall time, its ratio to the local
  run, the episodes' own summed time in the workers and the overhead beyond
  ``summed / W``; the records are checked to equal the local ones (all but the wall time);
* ``rllib sampling``: env steps per second of ``EnvRunnerGroup`` sampling with
  ``--rllib-runners`` env runners (PPO's default RLModule, flat observation), timed over
  ``--rllib-steps`` steps per runner after a warm-up, beside the single env in this process.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from hig_env import bench
from hig_env import rllib as hig_rllib
from hig_env.errors import SyntheticDataWarning

sys.path.insert(0, os.fspath(Path(__file__).resolve().parent))
from env_steps import parallel_capacity  # noqa: E402


def _same(a: list[bench.EpisodeRecord], b: list[bench.EpisodeRecord]) -> bool:
    def key(r: bench.EpisodeRecord) -> Any:
        row = r.row()
        row.pop("wall_time")
        return (tuple(row.items()), r.de.tobytes(), repr(r.measurements))

    return [key(r) for r in a] == [key(r) for r in b]


def bench_rows(args: argparse.Namespace) -> None:
    kw: dict[str, Any] = dict(
        policies=[args.policy],
        episodes=args.episodes,
        iterations=args.iterations,
        progress=False,
    )
    bench.run_bench(args.env, **{**kw, "episodes": 2})  # env built, model cached, warm
    t0 = time.perf_counter()
    local = bench.run_bench(args.env, **kw)
    local_s = time.perf_counter() - t0
    recs = local.records[args.policy]
    steps = sum(int(local.env.unwrapped.model.t_len) - 1 for _ in recs)
    per_ep = float(np.mean([r.wall_time for r in recs]))
    print(f"{args.env}, {args.episodes} episodes of {args.policy}, {args.iterations} iterations")
    print("| run | wall [s] | ratio to local | summed episode time [s] | overhead [s] |")
    print("|---|---|---|---|---|")
    print(f"| local, 1 process | {local_s:.2f} | 1.00 | {per_ep * len(recs):.2f} | - |")
    from hig_env.ray_bench import connect

    connect(args.address, num_cpus=max(args.workers))
    for w in args.workers:
        for label in ("first", "warm"):
            t0 = time.perf_counter()
            res = bench.run_bench(args.env, ray=args.address or True, ray_workers=w, **kw)
            s = time.perf_counter() - t0
            got = res.records[args.policy]
            summed = float(sum(r.wall_time for r in got))
            assert _same(recs, got), "the Ray records differ from the local ones"
            print(
                f"| ray, {w} worker{'s' if w > 1 else ''} ({label}) | {s:.2f} | "
                f"{s / local_s:.2f} | {summed:.2f} | {s - summed / w:.2f} |"
            )
    print(
        f"local cost: {1e3 * per_ep:.2f} ms per episode, {1e6 * per_ep * len(recs) / steps:.0f} "
        f"us per env step ({steps // len(recs)} steps per episode); records identical on Ray"
    )


def rllib_rows(args: argparse.Namespace) -> None:
    from ray.rllib.algorithms.ppo import PPOConfig

    hig_rllib.register()
    config = (
        PPOConfig()
        .environment(args.env, env_config={})
        .env_runners(num_env_runners=args.rllib_runners, rollout_fragment_length=200)
    )
    algo = config.build_algo()
    group = algo.env_runner_group
    n = args.rllib_steps

    def sample(random_actions: bool) -> float:
        group.foreach_env_runner(
            lambda r: r.sample(num_timesteps=200, random_actions=random_actions),
            local_env_runner=False,
        )
        t0 = time.perf_counter()
        out = group.foreach_env_runner(
            lambda r: sum(len(e) for e in r.sample(num_timesteps=n, random_actions=random_actions)),
            local_env_runner=False,
        )
        return sum(out) / (time.perf_counter() - t0)

    with_module = sample(False)
    random_acts = sample(True)
    algo.stop()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = hig_rllib.make_env(args.env, {})
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 18, 4096)
    t0, k = time.perf_counter(), 0
    while time.perf_counter() - t0 < 2.0:
        _, _, term, trunc, _ = env.step(int(acts[k & 4095]))
        k += 1
        if term or trunc:
            env.reset()
    single = k / (time.perf_counter() - t0)
    r = args.rllib_runners
    print(f"\nRLlib sampling, {args.env}, {r} env runners x {n} steps (after 200 warm-up)")
    print("| what | env steps/s |")
    print("|---|---|")
    print(f"| RLlib, {r} env runners, PPO default RLModule | {with_module:,.0f} |")
    print(f"| RLlib, {r} env runners, random actions | {random_acts:,.0f} |")
    print(f"| flat-observation env in this process, random actions | {single:,.0f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default=bench.DEFAULT_ENV)
    p.add_argument("--policy", default="mcts-metric")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--iterations", type=int, default=5000)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--address", default=None)
    p.add_argument("--rllib-runners", type=int, default=2, help="0: skip the RLlib rows")
    p.add_argument("--rllib-steps", type=int, default=2000)
    args = p.parse_args()
    warnings.simplefilter("ignore", SyntheticDataWarning)
    print(f"load average {os.getloadavg()[0]:.2f}, cores {os.cpu_count()}")
    print(f"parallel capacity now: {parallel_capacity():.2f}x (2.00 = two free cores)")
    bench_rows(args)
    if args.rllib_runners:
        rllib_rows(args)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
