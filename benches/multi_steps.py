"""Multi-robot env throughput: agent steps per second (one robot acting for one step) of the
PettingZoo ParallelEnv, of its core alone, and of the batched core and SB3 adapter.

    python benches/multi_steps.py [--scene atc] [--robots 2] [--targets 3] [--seconds 2]
                                  [--repeats 3] [--num-envs 16] [--data-dir DIR]

Rows (each the median of ``--repeats`` runs of ``--seconds`` seconds, random Discrete(18)
actions, gain map on, T = 100, resets counted):

* ``parallel env``: ``MultiTrackingEnv.step`` with a dict of random actions;
* ``multi core``: ``MultiCore.step_discrete`` alone on the same episodes;
* ``batched core``: ``MultiBatchCore.step_discrete`` over ``--num-envs`` envs (rayon);
* ``SB3 VecEnv``: :class:`hig_env.multi_sb3.MultiAgentVecEnv` (one slot per robot).

The load average is printed first: on the shared 2-core machine the batched rows can only be
as much faster as there are free cores.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from collections.abc import Callable

import numpy as np

from hig_env import _core, multi
from hig_env.errors import SyntheticDataWarning


def rate(fn: Callable[[], int], seconds: float, repeats: int) -> float:
    """Median over ``repeats`` of agent steps per second of calling ``fn`` (which returns how
    many agent steps it made) for ``seconds``."""
    out = []
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            n += fn()
        out.append(n / (time.perf_counter() - t0))
    return statistics.median(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="atc")
    p.add_argument("--robots", type=int, default=2)
    p.add_argument("--targets", type=int, default=3)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--data-dir", default=None)
    a = p.parse_args()
    kw = {"split": "test", **({"data_dir": a.data_dir} if a.data_dir else {})}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = multi.parallel_env(a.scene, a.robots, a.targets, **kw)
    env.model.prepare_ground_truth()
    print(f"load average {os.getloadavg()}, {os.cpu_count()} cores")
    print(f"{a.scene}: {a.robots} robots, {a.targets} targets, {env.data_source} data, T = 100")
    rng = np.random.default_rng(0)
    r = a.robots
    state = {"seed": 0}

    env.reset(seed=0)

    def parallel() -> int:
        if not env.agents:
            state["seed"] += 1
            env.reset(seed=state["seed"])
        env.step({ag: int(rng.integers(18)) for ag in env.agents})
        return r

    core = env.core
    obs = np.zeros((r, core.obs_len), np.float32)
    rew = np.zeros(r, np.float64)
    core.reset(0, None, obs)

    def core_step() -> int:
        if core.t >= env.model.t_len - 1:
            state["seed"] += 1
            core.reset(state["seed"], None, obs)
        core.step_discrete(rng.integers(18, size=r).astype(np.int64), obs, rew)
        return r

    n = a.num_envs
    batch = _core.MultiBatchCore(env.model, r, a.targets, n)
    bo = np.zeros((n, r, core.obs_len), np.float32)
    bf = np.zeros_like(bo)
    br = np.zeros((n, r), np.float64)
    bt = np.zeros(n, bool)
    seeds = np.arange(n, dtype=np.uint64)
    batch.reset(seeds, bo)

    def batch_step() -> int:
        acts = rng.integers(18, size=(n, r)).astype(np.int64)
        batch.step_discrete(acts, seeds, bo, br, bt, bf)
        return n * r

    from hig_env.multi_sb3 import MultiAgentVecEnv

    vec = MultiAgentVecEnv(n, scene=a.scene, n_robots=r, n_targets=a.targets, **kw)
    vec.reset()

    def vec_step() -> int:
        vec.step(rng.integers(18, size=vec.num_envs))
        return vec.num_envs

    rows = [
        ("parallel env", parallel),
        ("multi core", core_step),
        (f"batched core ({n} envs)", batch_step),
        (f"SB3 VecEnv ({n} envs)", vec_step),
    ]
    print(f"{'row':<26}{'agent steps/s':>14}")
    for name, fn in rows:
        print(f"{name:<26}{rate(fn, a.seconds, a.repeats):>14.0f}")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
