"""How the cost of a step and of an episode grows, with the fitted growth exponent of each.

    python benches/cost_growth.py [--data-dir DIR] [--seconds 1] [--episodes 5]

Five sweeps, each on the core alone (no Gymnasium layer), random Discrete(18) actions, gain
map on, ground truth prepared first:

* classes: the scenes sim3 .. sim7 and ATC (``t_len=100``): microseconds per env step
  (``TrackingCore.step_discrete``) and milliseconds per paper-protocol episode (the exact
  planner, ``reference_episode``, median of ``--episodes`` trajectories);
* horizon: ``t_len`` 25, 50, 100, 200 on sim5, the same two costs;
* ``num_envs``: 1, 4, 16, 64 envs of ``BatchCore`` (ATC): microseconds per sub-env step;
* robots: 1, 2, 4 robots on 3 targets, and targets: 1, 3, 6 on 2 robots (``MultiCore``, ATC):
  microseconds per env step (all robots acting).

A row's exponent ``b`` is the least-squares slope of ``log(cost)`` on ``log(x)``
(``cost ~ x^b``): 1 is linear growth, below 1 sub-linear. The rates are wall time, so a
loaded machine scales every row alike; the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import hig_env
from hig_env import _core
from hig_env.errors import SyntheticDataWarning

IDS = {i.split("-")[1].lower(): i for i in hig_env.ENV_IDS}


def model_of(scene: str, t_len: int, data_dir: str | None) -> _core.EnvModel:
    kw = {"data_dir": data_dir} if data_dir and scene in ("atc", "thor") else {}
    env = gym.make(IDS[scene], t_len=t_len, **kw)
    model = env.unwrapped.model
    model.prepare_ground_truth()
    return model


def per_call(fn: Callable[[], int], seconds: float) -> float:
    """Microseconds per unit of work: ``fn`` returns the units it did (steps)."""
    fn()  # warm-up
    units, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        units += fn()
    return 1e6 * (time.perf_counter() - t0) / units


def step_cost(model: _core.EnvModel, seconds: float) -> float:
    core = _core.TrackingCore(model)
    buf = np.empty(model.obs_len, dtype=np.float32)
    acts = [int(a) for a in np.random.default_rng(0).integers(0, 18, 4096)]
    state = {"k": 0}
    core.reset(0, None, buf)

    def run() -> int:
        for _ in range(64):
            k = state["k"] = state["k"] + 1
            if core.step_discrete(acts[k & 4095], buf)[1]:
                core.reset(k, None, buf)
        return 64

    return per_call(run, seconds)


def episode_cost(model: _core.EnvModel, episodes: int) -> float:
    """Median wall milliseconds of a paper-protocol episode (exact planner)."""
    n = min(episodes, model.n_trajectories)
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        _core.reference_episode(model, i, i, planner="exact")
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times)


def batch_cost(model: _core.EnvModel, n: int, seconds: float) -> float:
    core = _core.BatchCore(model, n, "next_step", None)
    seeds = np.arange(n, dtype=np.uint64)
    obs = np.empty((n, model.obs_len), dtype=np.float32)
    rew = np.zeros(n)
    term, trunc, reset = (np.zeros(n, dtype=np.bool_) for _ in range(3))
    core.reset(seeds, obs)
    acts = np.random.default_rng(0).integers(0, 18, size=(256, n))
    state = {"k": 0}

    def run() -> int:
        state["k"] += 1
        core.step(acts[state["k"] & 255], seeds, obs, rew, term, trunc, reset)
        return n

    return per_call(run, seconds)


def multi_cost(model: _core.EnvModel, robots: int, targets: int, seconds: float) -> float:
    core = _core.MultiCore(model, robots, targets)
    obs = np.zeros((robots, core.obs_len), np.float32)
    rew = np.zeros(robots, np.float64)
    rng = np.random.default_rng(0)
    state = {"seed": 0}
    core.reset(0, None, obs)

    def run() -> int:
        if core.t >= model.t_len - 1:
            state["seed"] += 1
            core.reset(state["seed"], None, obs)
        core.step_discrete(rng.integers(18, size=robots).astype(np.int64), obs, rew)
        return 1

    return per_call(run, seconds)


def exponent(xs: list[float], ys: list[float]) -> float:
    """The least-squares slope of log(y) on log(x)."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def table(title: str, what: str, rows: list[tuple[str, float, list[float]]], cols: list[str]):
    print(f"\n### {title}\n")
    print(f"| {what} | x | " + " | ".join(cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for label, x, values in rows:
        print(f"| {label} | {x:g} | " + " | ".join(f"{v:,.1f}" for v in values) + " |")
    xs = [r[1] for r in rows]
    fitted = [exponent(xs, [r[2][k] for r in rows]) for k in range(len(cols))]
    print("| **exponent b** (cost ~ x^b) | | " + " | ".join(f"**{b:.2f}**" for b in fitted) + " |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-dir", default=os.environ.get("HIG_ENV_DATA"))
    p.add_argument("--seconds", type=float, default=1.0)
    p.add_argument("--episodes", type=int, default=5)
    a = p.parse_args()
    warnings.simplefilter("ignore", SyntheticDataWarning)
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")

    rows = []
    for scene in ("sim3", "sim4", "sim5", "sim6", "sim7", "atc"):
        m = model_of(scene, 100, a.data_dir)
        classes = len(m.class_names)
        label = f"{scene} ({m.total_components} components)"
        rows.append((label, classes, [step_cost(m, a.seconds), episode_cost(m, a.episodes)]))
    table("Classes (t_len = 100)", "scene", rows, ["us / step", "ms / episode (exact)"])

    rows = []
    for t_len in (25, 50, 100, 200):
        m = model_of("sim5", t_len, a.data_dir)
        cost = [step_cost(m, a.seconds), episode_cost(m, a.episodes)]
        rows.append((f"sim5, t_len = {t_len}", t_len, cost))
    table("Horizon", "setting", rows, ["us / step", "ms / episode (exact)"])

    atc = model_of("atc", 100, a.data_dir)
    rows = [(f"{n} envs", n, [batch_cost(atc, n, a.seconds)]) for n in (1, 4, 16, 64)]
    table("num_envs (ATC, BatchCore)", "batch", rows, ["us / sub-env step"])

    rows = [(f"{r} robots, 3 targets", r, [multi_cost(atc, r, 3, a.seconds)]) for r in (1, 2, 4)]
    table("Robots (ATC, MultiCore)", "team", rows, ["us / env step"])
    rows = [(f"2 robots, {j} targets", j, [multi_cost(atc, 2, j, a.seconds)]) for j in (1, 3, 6)]
    table("Targets (ATC, MultiCore)", "team", rows, ["us / env step"])
    print(f"\nload average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
