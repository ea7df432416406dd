"""Benchmark episodes on Ray against the local run, and RLlib's sampling throughput.

    python benches/ray_scaling.py [--env HomotopicTracking-ATC-v0] [--policy mcts-metric]
        [--episodes 200] [--workers 1 2] [--address ADDR] [--rllib-runners 2]

Prints, with the machine's load average and free parallel capacity (as ``env_steps.py``):

* ``local``: ``hig_env.bench.run_bench`` of ``--episodes`` episodes of ``--policy`` in this
  process;
* ``ray, W workers``: the same episodes as Ray tasks (:mod:`hig_env.ray_bench`), at most W at
  once, on a running cluster (``--address``; without it a local one with max(``--workers``)
  CPUs is started first, not timed).

Each configuration runs once untimed (env built, model cached, worker processes up), then
``--repeats`` times in turn. Each row: the median wall time of the whole ``run_bench`` call
(env construction in the driver included), the median ratio to the local run of the same
round, the mean cost of one episode (the episodes' own wall times) and the overhead beyond
``summed episode time / W``. The records are checked to equal the local ones (all fields but
the wall time).

``rllib sampling``: env steps per second of ``EnvRunnerGroup`` sampling with
``--rllib-runners`` env runners (PPO's default RLModule, flat observation, ``n`` envs per
runner for each ``--rllib-envs-per-runner``), timed over ``--rllib-steps`` steps per runner
after a warm-up, beside the flat-observation env stepped in this process.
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
    from hig_env.ray_bench import connect

    local = bench.run_bench(args.env, **kw)  # env built, model cached, ground truth computed
    recs = local.records[args.policy]
    connect(args.address, num_cpus=max(args.workers))
    for w in args.workers:  # each worker process builds its env once
        got = bench.run_bench(args.env, ray=args.address or True, ray_workers=w, **kw)
        assert _same(recs, got.records[args.policy]), "the Ray records differ from the local ones"
    runs = ["local", *args.workers]
    wall: dict[Any, list[float]] = {r: [] for r in runs}
    summed: dict[Any, list[float]] = {r: [] for r in runs}
    for _ in range(args.repeats):  # taken in turn, so a change of load hits all alike
        for r in runs:
            extra = {} if r == "local" else {"ray": args.address or True, "ray_workers": r}
            t0 = time.perf_counter()
            res = bench.run_bench(args.env, **kw, **extra)
            wall[r].append(time.perf_counter() - t0)
            got = res.records[args.policy]
            summed[r].append(float(sum(x.wall_time for x in got)))
            assert _same(recs, got), "the records differ from the first run's"
    steps = (int(local.env.unwrapped.model.t_len) - 1) * len(recs)
    med = {r: float(np.median(v)) for r, v in wall.items()}
    print(
        f"{args.env}, {args.episodes} episodes of {args.policy}, {args.iterations} iterations; "
        f"median of {args.repeats} runs taken in turn (after a warm-up run of each)"
    )
    print(
        "| run | wall [s] (min) | ratio to local | episode cost [ms] | overhead [s] |\n"
        "|---|---|---|---|---|"
    )
    for r in runs:
        w = 1 if r == "local" else int(r)
        ratio = float(np.median(np.array(wall[r]) / np.array(wall["local"])))
        cost = 1e3 * float(np.median(summed[r])) / len(recs)
        over = float(np.median(np.array(wall[r]) - np.array(summed[r]) / w))
        name = "local, 1 process" if r == "local" else f"ray, {w} worker{'s' if w > 1 else ''}"
        print(
            f"| {name} | {med[r]:.2f} ({min(wall[r]):.2f}) | {ratio:.2f} | {cost:.2f} | "
            f"{over:.2f} |"
        )
    per_step = 1e6 * float(np.median(summed["local"])) / steps
    print(
        f"local: {per_step:.0f} us per env step ({steps // len(recs)} steps per episode); "
        "records identical on Ray (all fields but the wall time)"
    )


def rllib_rows(args: argparse.Namespace) -> None:
    from ray.rllib.algorithms.ppo import PPOConfig

    hig_rllib.register()
    r, n = args.rllib_runners, args.rllib_steps
    rates = {}
    for n_envs in args.rllib_envs_per_runner:
        config = (
            PPOConfig()
            .environment(args.env, env_config={})
            .env_runners(num_env_runners=r, num_envs_per_env_runner=n_envs)
        )
        algo = config.build_algo()
        group = algo.env_runner_group
        group.foreach_env_runner(lambda e: e.sample(num_timesteps=200), local_env_runner=False)
        t0 = time.perf_counter()
        out = group.foreach_env_runner(
            lambda e: sum(len(x) for x in e.sample(num_timesteps=n)), local_env_runner=False
        )
        rates[n_envs] = sum(out) / (time.perf_counter() - t0)
        algo.stop()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = hig_rllib.make_env(args.env, {})
    env.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 18, 4096)
    t0, k = time.perf_counter(), 0
    while time.perf_counter() - t0 < 2.0:
        _, _, term, trunc, _ = env.step(int(acts[k & 4095]))
        k += 1
        if term or trunc:
            env.reset()
    single = k / (time.perf_counter() - t0)
    print(f"\nRLlib sampling, {args.env}, {r} env runners x {n} steps (after 200 warm-up)")
    print("| what | env steps/s |")
    print("|---|---|")
    for n_envs, rate in rates.items():
        print(
            f"| RLlib, {r} env runners x {n_envs} env{'s' if n_envs > 1 else ''}, PPO's "
            f"default RLModule | {rate:,.0f} |"
        )
    print(f"| flat-observation env in this process, random actions | {single:,.0f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default=bench.DEFAULT_ENV)
    p.add_argument("--policy", default="mcts-metric")
    p.add_argument("--episodes", type=int, default=200, help="0: skip the bench rows")
    p.add_argument("--iterations", type=int, default=5000)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--address", default=None)
    p.add_argument("--rllib-runners", type=int, default=2, help="0: skip the RLlib rows")
    p.add_argument("--rllib-steps", type=int, default=2000, help="per env runner")
    p.add_argument("--rllib-envs-per-runner", type=int, nargs="+", default=[1, 8])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    warnings.simplefilter("ignore", SyntheticDataWarning)
    print(f"load average {os.getloadavg()[0]:.2f}, cores {os.cpu_count()}")
    print(f"parallel capacity now: {parallel_capacity():.2f}x (2.00 = two free cores)")
    if args.episodes:
        bench_rows(args)
    else:
        from hig_env.ray_bench import connect

        connect(args.address, num_cpus=max(args.workers))
    if args.rllib_runners:
        rllib_rows(args)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
