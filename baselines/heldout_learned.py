"""Compare trained runs of the recipe on held-out training-split episodes.

    python baselines/heldout_learned.py runs/learned/atc-s0 runs/learned/atc-s1 \\
        runs/variant/atc-s0 --episodes 150

Every run's kept policy (``policy.npz``), the benchmark's planner (``mcts-<gain>``, the
reference of the recipe's bounds) and the re-planning expert play the same episodes of
the held-out stage (:func:`hig_env.imitation.evaluate_heldout`): training-split episodes that
no stage of a training run plays, so recipe variants are chosen without the test split. The
env id, env arguments and expert are the first run's; every run must share them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hig_env.imitation import evaluate_heldout
from hig_env.mlp import load_weights


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("runs", type=Path, nargs="+", help="training run folders (with policy.npz)")
    p.add_argument("--episodes", type=int, default=150)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args(argv)
    weights = [load_weights(r / "policy.npz") for r in a.runs]
    env_id = weights[0].meta["env_id"]
    kw = {k: v for k, v in weights[0].meta["env_kwargs"].items() if k != "obs_mode"}
    for r, w in zip(a.runs, weights, strict=True):
        if (w.meta["env_id"], w.meta["env_kwargs"]) != (env_id, weights[0].meta["env_kwargs"]):
            p.error(f"{r} was trained on other env settings than {a.runs[0]}")
    recipe = weights[0].meta["recipe"]
    rows = evaluate_heldout(
        env_id,
        kw,
        ["planner", None, *weights],
        a.episodes,
        expert_gain=recipe["expert_gain"],
        expert_iterations=recipe["expert_iterations"],
        workers=a.workers,
    )
    print(f"{env_id}, {a.episodes} held-out training-split episodes, deterministic policies\n")
    print("| policy | mean return | success % | median meas. | mean_ade [m] |")
    print("|---|---|---|---|---|")
    names = [f"mcts-{recipe['expert_gain']} (the benchmark's planner)", "expert (re-planning)"]
    for name, r in zip([*names, *map(str, a.runs)], rows, strict=True):
        print(
            f"| {name} | {r['return']:.3f} | {100 * r['success']:.1f} | "
            f"{r['median_measurements']:g} | {r['ade']:.3f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
