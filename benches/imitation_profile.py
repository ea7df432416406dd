"""Throughput of the learning recipe's loop and where its time goes.

    python benches/imitation_profile.py [--env HomotopicTracking-ATC-v0] [--episodes 20]

One process plays ``--episodes`` DAgger episodes as a worker of ``hig_env.imitation`` does (the
network acts, the planner labels every state, on the recipe's env arguments of
``baselines/configs/dagger.yml``) with the time of each part measured around its call: the env
step (belief update, gain map, node view), the expert (MCTS on the env's heatcube), the
network's NumPy forward pass. Then one fit pass (``hig_env.imitation.fit``, one epoch) over the
collected states. Prints labelled steps per second and the share of each part.
"""

from __future__ import annotations

import argparse
import time
import warnings

import gymnasium as gym
import numpy as np

import hig_env  # noqa: F401 - registers the env ids
from hig_env.errors import SyntheticDataWarning
from hig_env.imitation import ImitationConfig, _network, fit, to_weights
from hig_env.policies import MCTSPolicy

RECIPE = {"reward_mode": "trajectory", "measurement_cost": 0.1, "node_map": True}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--env", default="HomotopicTracking-ATC-v0")
    p.add_argument("--episodes", type=int, default=20)
    a = p.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(a.env, split="train", obs_mode="flat", **RECIPE).unwrapped
    expert = MCTSPolicy(env, gain="trajectory", replan="step", heatcube="env")
    cfg = ImitationConfig(seed=0)
    import torch

    torch.set_num_threads(1)
    net = _network(env.observation_space.shape[0], 18, cfg)
    weights = to_weights(net, cfg, {})
    t_env = t_exp = t_net = 0.0
    xs, masks, acts = [], [], []
    t_all = time.perf_counter()
    for e in range(a.episodes):
        t0 = time.perf_counter()
        obs, info = env.reset(seed=1000 + e)
        t_env += time.perf_counter() - t0
        expert.reset()
        done = False
        while not done:
            t0 = time.perf_counter()
            label = expert.act(obs, info)
            t1 = time.perf_counter()
            mask = np.asarray(info["action_mask"], dtype=bool)
            act = weights.greedy(obs, mask)
            t2 = time.perf_counter()
            xs.append(obs)
            masks.append(mask)
            acts.append(int(label))
            obs, _, term, trunc, info = env.step(np.int64(act))
            t3 = time.perf_counter()
            t_exp, t_net, t_env = t_exp + t1 - t0, t_net + t2 - t1, t_env + t3 - t2
            done = term or trunc
    total = time.perf_counter() - t_all
    n = len(acts)
    x = np.asarray(xs, dtype=np.float32)
    m = np.asarray(masks, dtype=bool)
    y = np.asarray(acts, dtype=np.int64)
    t0 = time.perf_counter()
    fit(net, x, m, y, cfg, seed=0, epochs=1)
    t_fit = time.perf_counter() - t0
    print(f"{a.env}, recipe env arguments {RECIPE}, {a.episodes} episodes, {n} labelled steps")
    print(f"collection: {n / total:,.0f} labelled steps/s in one process ({total:.1f} s)")
    for name, t in (("env step + reset", t_env), ("expert (MCTS)", t_exp), ("network", t_net)):
        print(f"  {name:<17} {1e3 * t / n:7.3f} ms/step  {100 * t / total:5.1f} %")
    rest = total - t_env - t_exp - t_net
    print(f"  {'other (Python)':<17} {1e3 * rest / n:7.3f} ms/step  {100 * rest / total:5.1f} %")
    print(f"fit: {n / t_fit:,.0f} samples/s (one epoch, batch {cfg.batch_size}, 1 torch thread)")


if __name__ == "__main__":
    main()
