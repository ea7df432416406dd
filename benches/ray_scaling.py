"""Benchmark episodes on Ray against the local run, and RLlib's sampling throughput.

    python benches/ray_scaling.py [--env HomotopicTracking-ATC-v0] [--policy mcts-metric]
        [--episodes 200] [--workers 1 2] [--repeats 3] [--address ADDR] [--rllib-runners 2]

Prints, with the machine's load average and free parallel capacity (as ``env_steps.py``):

* the ``bench`` command as a user runs it, each run a fresh process (imports, env build, the
  ground truth of every trajectory on its first episode, the episodes, the files; no plots):
  ``python -m hig_env bench --env ENV --policies POLICY --episodes N`` locally, and with
  ``--ray ADDR --ray-workers W`` for each ``--workers`` W against a running cluster
  (``--address``; without it this script starts one on 127.0.0.1 with max(W) CPUs, workers
  at niceness 0, with ``ray start --head --block`` and stops it at the end). The runs are
  taken in turn ``--repeats`` times (so a change of load hits all alike); each row gives the
  median wall time, the median ratio to the local run of the same round, the episodes'
  summed own time (``episodes.csv``) and the overhead beyond ``summed / W``. The Ray runs'
  records are checked to equal the local ones (all fields but the wall time).
* the per-episode cost behind it, in this process: the same episodes' first pass (the
  ground truth of each trajectory computed at its episode's end) and a second pass (cached).
* ``rllib sampling``: env steps per second of ``EnvRunnerGroup`` sampling with
  ``--rllib-runners`` env runners (PPO's default RLModule, flat observation, ``n`` envs per
  runner for each ``--rllib-envs-per-runner``), timed over ``--rllib-steps`` steps per runner
  after a warm-up, beside the flat-observation env stepped in this process.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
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


def start_head(cpus: int, port: int = 6391) -> tuple[subprocess.Popen[bytes], str]:
    """A Ray head on 127.0.0.1 (``ray start --head --block``, workers at niceness 0); returns
    the process (terminate it to stop the cluster) and the address once it answers."""
    ray_bin = shutil.which("ray") or os.path.join(os.path.dirname(sys.executable), "ray")
    cmd = [ray_bin, "start", "--head", f"--port={port}", f"--num-cpus={cpus}"]
    cmd += ["--node-ip-address=127.0.0.1", "--include-dashboard=false"]
    cmd += ["--disable-usage-stats", "--block"]
    env = {**os.environ, "RAY_worker_niceness": "0"}
    head = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    address = f"127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        ok = subprocess.run([ray_bin, "status", f"--address={address}"], capture_output=True)
        if ok.returncode == 0:
            return head, address
        if head.poll() is not None:
            break
        time.sleep(2)
    head.terminate()
    raise RuntimeError(f"the Ray head at {address} did not start")


def run_command(args: list[str], out: Path) -> tuple[float, list[dict[str, str]]]:
    """Wall time of ``python -m hig_env bench ARGS --out OUT`` and its episode rows."""
    cmd = [sys.executable, "-m", "hig_env", "bench", *args, "--out", os.fspath(out)]
    cmd += ["--no-plots", "--no-progress"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    with open(out / "episodes.csv") as f:
        return wall, list(csv.DictReader(f))


def _no_wall(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def bench_rows(args: argparse.Namespace, address: str) -> None:
    common = ["--env", args.env, "--policies", args.policy, "--episodes", str(args.episodes)]
    common += ["--iterations", str(args.iterations)]
    runs: list[Any] = ["local", *args.workers]
    wall: dict[Any, list[float]] = {r: [] for r in runs}
    summed: dict[Any, list[float]] = {r: [] for r in runs}
    reference = None
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            for r in runs:
                extra = [] if r == "local" else ["--ray", address, "--ray-workers", str(r)]
                w, rows = run_command(common + extra, Path(tmp) / f"{r}-{k}")
                if reference is None:
                    reference = _no_wall(rows)
                assert _no_wall(rows) == reference, f"run {r} gave other records"
                wall[r].append(w)
                summed[r].append(sum(float(x["wall_time"]) for x in rows))
    print(
        f"{args.env}, `bench --policies {args.policy} --episodes {args.episodes}` "
        f"({args.iterations} MCTS iterations), a fresh process each run; median of "
        f"{args.repeats} rounds"
    )
    print(
        "| run | wall [s] (min) | ratio to local | summed episode time [s] | overhead [s] |\n"
        "|---|---|---|---|---|"
    )
    for r in runs:
        w = 1 if r == "local" else int(r)
        ratio = float(np.median(np.array(wall[r]) / np.array(wall["local"])))
        over = float(np.median(np.array(wall[r]) - np.array(summed[r]) / w))
        name = "local, 1 process" if r == "local" else f"--ray, {w} worker{'s' if w > 1 else ''}"
        print(
            f"| {name} | {np.median(wall[r]):.2f} ({min(wall[r]):.2f}) | {ratio:.2f} | "
            f"{np.median(summed[r]):.2f} | {over:.2f} |"
        )
    print("records identical in every run (all fields but the wall time)")


def episode_costs(args: argparse.Namespace) -> None:
    """The per-episode cost in this process: first visit of each trajectory, then cached."""
    env = bench.make_env(args.env)
    n = min(args.episodes, 50)
    plan = bench.episode_plan(n, int(env.unwrapped.model.n_trajectories))
    pol = bench.make_policy(args.policy, env, iterations=args.iterations)
    first = bench.run_policy(env, pol, args.policy, plan)
    again = bench.run_policy(env, pol, args.policy, plan)
    c1 = 1e3 * float(np.mean([r.wall_time for r in first]))
    c2 = 1e3 * float(np.mean([r.wall_time for r in again]))
    steps = int(env.unwrapped.model.t_len) - 1
    print(
        f"per episode in one process ({n} episodes): {c1:.1f} ms on the first visit of its "
        f"trajectory, {c2:.1f} ms again (the difference, {c1 - c2:.1f} ms, is the trajectory's "
        f"ground truth); {1e3 * c2 / steps:.0f} us per env step ({steps} steps)"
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
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--address", default=None, help="a running cluster (default: start one)")
    p.add_argument("--rllib-runners", type=int, default=2, help="0: skip the RLlib rows")
    p.add_argument("--rllib-steps", type=int, default=2000, help="per env runner")
    p.add_argument("--rllib-envs-per-runner", type=int, nargs="+", default=[1, 8])
    args = p.parse_args()
    warnings.simplefilter("ignore", SyntheticDataWarning)
    print(f"load average {os.getloadavg()[0]:.2f}, cores {os.cpu_count()}")
    print(f"parallel capacity now: {parallel_capacity():.2f}x (2.00 = two free cores)")
    head = None
    address = args.address
    if address is None and (args.episodes or args.rllib_runners):
        head, address = start_head(max(args.workers + [args.rllib_runners]))
    try:
        if args.episodes:
            bench_rows(args, address)
            episode_costs(args)
        if args.rllib_runners:
            from hig_env.bench.ray_bench import connect

            connect(address)
            rllib_rows(args)
    finally:
        if head is not None:
            import ray

            ray.shutdown()
            head.terminate()
            head.wait(timeout=60)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
