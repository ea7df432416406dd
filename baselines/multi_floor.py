"""Choose the team planner's allocation floor ``f`` on the training split.

    python baselines/multi_floor.py --data-dir ../shared/data [--scene atc] [--episodes 200]
                                    [--floors 0,0.25,0.5,1] [--seed 1000]

Runs the coordinated planner (``team-mcts-homotopic``) with every floor and the independent
planners on the same episodes of the *training* split (reset seeds ``seed ..``), 2 robots and
3 targets, and prints per-target success, median measurements per target, mean ADE over all
targets (``mean_ade_all``) and sensing actions per episode (docs/RESULTS.md, "Several
robots"). The benchmark itself runs on the test split with the floor kept here.
"""

from __future__ import annotations

import argparse

from hig_env.bench.multi import run_multi_bench


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data-dir", default=None)
    p.add_argument("--scene", default="atc")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--floors", default="0,0.25,0.5,1")
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--robots", type=int, default=2)
    p.add_argument("--targets", type=int, default=3)
    a = p.parse_args()
    kw = {"data_dir": a.data_dir} if a.data_dir else {}
    heads = (
        "policy",
        "f",
        "target success %",
        "median meas./target",
        "mean_ade_all [m]",
        "sensing",
    )
    print("| " + " | ".join(heads) + " |")
    print("|---|---|---|---|---|---|")
    runs = [("team-mcts-homotopic", float(f)) for f in a.floors.split(",")]
    runs.append(("independent-mcts-homotopic", 0.0))
    for name, floor in runs:
        r = run_multi_bench(
            a.scene,
            a.robots,
            a.targets,
            policies=(name,),
            episodes=a.episodes,
            seed=a.seed,
            env_kwargs=kw,
            progress=False,
            split="train",
            floor=floor,
        )
        (s,) = r.summary()
        f = f"{floor:g}" if name.startswith("team") else "-"
        print(
            f"| {name} | {f} | {s['success_pct']:.1f} | {s['median_measurements']:.1f} "
            f"| {s['mean_ade_all']:.2f} | {s['mean_sensing_actions']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
