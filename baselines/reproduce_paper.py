"""Reproduce the paper's evaluation: both planners on every scene, with and without ``()``.

    python baselines/reproduce_paper.py --data-dir ../shared/data

For each scene (Sim-3 .. Sim-7, ATC, THÖR), with the empty class ``()`` left out and kept,
MCTS with the homotopic gain ("Ours") and with the metric gain ("Metric") track every test
trajectory once (``--repeats R``: R times, with other seeds) with the paper's protocol (plan,
travel straight to the first node, sense at its time, update, replan; 5000 iterations per
replanning, node threshold 0.8). ``--runner experiment`` (the default where present) runs it
with :func:`hig_env.run_experiment`; ``--runner env`` drives the env with
:class:`hig_env.MCTSPolicy` (``action_mode="continuous"``, so the robot travels to each node
in a straight line; episode ``i`` has reset seed ``seed + i``, trajectory ``i mod N``);
``--ray [ADDR]`` runs those episodes as Ray tasks on a cluster (a local one without ADDR;
see ``docs/SCALING.md``), with the same rows.

With ``--data-dir``, ATC and THÖR use the real data there and are also run on the built-in
synthetic data; the simulated scenes always use the synthetic generator (the Implicit-Crowds
outputs of the paper's scenarios are not available). The results (success rates next to the
paper's Table III, median measurements next to the numbers quoted in its text, mean ADE, mean
weight KLD and wall time) replace the "Paper reproduction" section of ``docs/RESULTS.md``
(between its markers); the rest of the file is left as it is.

``--n-components paper,auto`` (the default) runs every case with the paper's fixed number of
Gaussian components per class (ATC 3, THÖR 4, sim 1; relative ridge 1e-6) and with the
cross-validated choice (``n_components="auto"``, ridge chosen the same way), side by side;
a single value (``paper``, ``auto`` or an integer) runs only that model.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Iterable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import hig_env
from hig_env import bench
from hig_env.provenance import describe_commit, machine

REPO = Path(__file__).resolve().parents[1]
SCENES = ("Sim3", "Sim4", "Sim5", "Sim6", "Sim7", "ATC", "THOR")
LABELS = {
    "Sim3": "Sim-3",
    "Sim4": "Sim-4",
    "Sim5": "Sim-5",
    "Sim6": "Sim-6",
    "Sim7": "Sim-7",
    "ATC": "ATC",
    "THOR": "THÖR",
}
PLANNERS = (("Ours", "mcts-homotopic"), ("Metric", "mcts-metric"))

#: Table III of the paper: success rates (%), per scene, without and with the class ().
PAPER_SUCCESS = {
    (False, "Ours"): dict(Sim3=100, Sim4=100, Sim5=100, Sim6=99, Sim7=91, ATC=81, THOR=100),
    (False, "Metric"): dict(Sim3=100, Sim4=100, Sim5=100, Sim6=99, Sim7=98, ATC=95, THOR=100),
    (True, "Ours"): dict(Sim3=96.67, Sim4=100, Sim5=98.9, Sim6=90, Sim7=91, ATC=85, THOR=81),
    (True, "Metric"): dict(Sim3=100, Sim4=100, Sim5=100, Sim6=99, Sim7=98, ATC=94, THOR=99),
}
#: Median measurements per tracking experiment quoted in the paper's text (without ()).
PAPER_MEDIAN_MEAS = {"Ours": dict(Sim3=4, ATC=4, THOR=3), "Metric": dict(Sim3=7, ATC=9, THOR=22)}
#: Homotopy classes H of the paper's Table I.
PAPER_H = dict(Sim3=4, Sim4=6, Sim5=7, Sim6=11, Sim7=12, ATC=13, THOR=6)


def _cases(scenes: tuple[str, ...], data_dir: str | None) -> list[tuple[str, str | None, bool]]:
    """(scene, real data folder or None for synthetic, empty class kept) in table order."""
    cases = []
    for scene in scenes:
        sources: list[str | None] = [None]
        if data_dir and scene in ("ATC", "THOR"):
            sources = [data_dir, None]
        for src in sources:
            for empty in (False, True):
                cases.append((scene, src, empty))
    return cases


def parse_n_components(text: str) -> list[int | str]:
    """``"paper,auto"`` -> ``["paper", "auto"]``; integers are converted."""
    out: list[int | str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if part in ("paper", "auto"):
            out.append(part)
        elif part.isdigit() and int(part) >= 1:
            out.append(int(part))
        else:
            raise SystemExit(f"--n-components: {part!r} is not 'paper', 'auto' or an integer >= 1")
    if not out:
        raise SystemExit("--n-components needs at least one value")
    return out


def model_kwargs(n_components: int | str) -> dict[str, Any]:
    """Model settings of one ``--n-components`` value: a fixed count keeps the paper's ridge."""
    if n_components == "auto":
        return {"n_components": "auto", "reg_covar": "auto"}
    return {"n_components": n_components, "reg_covar": 1e-6}


def run_env(
    data_dir: str | None,
    seed: int = 0,
    iterations: int = 5000,
    max_episodes: int | None = None,
    scenes: tuple[str, ...] = SCENES,
    repeats: int = 1,
    n_components: tuple[int | str, ...] = ("paper",),
    ray: str | bool | None = None,
) -> list[dict[str, Any]]:
    """One row per (scene, data source, empty class in or out, planner), driving the env with
    :class:`hig_env.MCTSPolicy` (continuous actions). Every test trajectory is tracked
    ``repeats`` times (episode i: reset seed ``seed + i``, trajectory ``i mod N``), at most
    ``max_episodes`` episodes per scene. ``ray``: the episodes as Ray tasks on the cluster at
    that address (True: a local one), with the same rows."""
    import functools

    envs = []
    for scene, src, empty in _cases(scenes, data_dir):
        for nc in n_components:
            kw: dict[str, Any] = {"action_mode": "continuous", "include_empty": empty}
            kw.update(model_kwargs(nc))
            if src is not None:
                kw["data_dir"] = src
            env_id = f"HomotopicTracking-{scene}-v0"
            env = bench.make_env(env_id, **kw)
            n = int(env.unwrapped.model.n_trajectories) * repeats
            cap = n if max_episodes is None else min(n, max_episodes)
            plan = bench.episode_plan(cap, int(env.unwrapped.model.n_trajectories), seed)
            envs.append((scene, empty, nc, env_id, kw, env, plan))
    from tqdm.auto import tqdm

    total = sum(len(PLANNERS) * len(plan) for *_, plan in envs)
    records: dict[tuple[int, str], list[bench.EpisodeRecord]] = {}
    with tqdm(total=total, unit="ep", desc="paper reproduction", dynamic_ncols=True) as bar:
        if ray is not None and ray is not False:
            from hig_env.bench.payload import env_payload
            from hig_env.bench.ray_bench import RayEpisodeRunner

            runner = RayEpisodeRunner(None if ray is True else str(ray))
            make = functools.partial(bench.make_policy, iterations=iterations, seed=seed)
            planners = [(name, functools.partial(make, name)) for _, name in PLANNERS]
            for k, (_, _, _, env_id, kw, env, plan) in enumerate(envs):
                runner.submit(env_payload(env, env_id, kw), planners, plan, key=k)
            records = runner.collect(bar)
        else:
            for k, (scene, empty, _, _, _, env, plan) in enumerate(envs):
                for label, name in PLANNERS:
                    bar.set_postfix_str(f"{scene} {'with ()' if empty else 'no ()'} {label}")
                    policy = bench.make_policy(name, env, iterations=iterations, seed=seed)
                    records[(k, name)] = bench.run_policy(env, policy, name, plan, bar)
    rows = []
    for k, (scene, empty, nc, _, _, env, _) in enumerate(envs):
        base = env.unwrapped
        for label, name in PLANNERS:
            s = bench.summarize(name, records[(k, name)])
            s.update(
                scene=scene,
                source=str(base.data_source),
                include_empty=empty,
                planner=label,
                n_components=str(nc),
                n_test=int(base.model.n_trajectories),
                n_classes=len(base.model.class_names),
            )
            rows.append(s)
    return rows


def run_with_experiment(
    data_dir: str | None,
    seed: int = 0,
    iterations: int = 5000,
    max_episodes: int | None = None,
    scenes: tuple[str, ...] = SCENES,
    repeats: int = 1,
    n_components: tuple[int | str, ...] = ("paper",),
) -> list[dict[str, Any]]:
    """The same rows from :func:`hig_env.run_experiment` (the paper's protocol run on the
    belief directly): repeat ``k`` is ``run_experiment(..., seed=seed + k)`` over every test
    trajectory (or a seeded subset of ``max_episodes // repeats``); a row's ``policy`` is the
    experiment's method name (``mcts-homotopic@experiment``)."""
    from tqdm.auto import tqdm

    from hig_env import datasets, run_experiment
    from hig_env.experiment_cli import method_name
    from hig_env.summary import summarize

    cases = _cases(scenes, data_dir)
    rows = []
    total = len(cases) * len(PLANNERS) * repeats * len(n_components)
    with tqdm(total=total, unit="run", desc="paper reproduction") as bar:
        for (scene, src, empty), nc in ((c, nc) for c in cases for nc in n_components):
            test = datasets.load(scene.lower(), "test", data_dir=src, include_empty=empty)
            n = len(test)
            per_run = None if max_episodes is None else max(1, min(n, max_episodes // repeats))
            for label, name in PLANNERS:
                bar.set_postfix_str(f"{scene} {'with ()' if empty else 'no ()'} {label}")
                gain = name.split("-")[1]
                res: list[dict[str, Any]] = []
                for k in range(repeats):
                    res += run_experiment(
                        scene.lower(),
                        gain=gain,
                        episodes=per_run,
                        seed=seed + k,
                        data_dir=src,
                        iterations=iterations,
                        include_empty=empty,
                        **model_kwargs(nc),
                    )
                    bar.update(1)
                rows.append(
                    {
                        "policy": method_name(gain, "mcts"),
                        **summarize(res),
                        "scene": scene,
                        "source": str(test.source),
                        "include_empty": empty,
                        "planner": label,
                        "n_components": str(nc),
                        "n_test": n,
                        "n_classes": len(test.classes),
                    }
                )
    return rows


RUNNERS = {"experiment": run_with_experiment, "env": run_env}


def _fmt(v: float, digits: int = 1) -> str:
    if v != v:  # NaN
        return "-"
    return f"{v:.{digits}f}".rstrip("0").rstrip(".") if digits else f"{v:.0f}"


def _columns(rows: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """(scene, source) pairs in table order."""
    seen: list[tuple[str, str]] = []
    for r in rows:
        key = (r["scene"], r["source"])
        if key not in seen:
            seen.append(key)
    return seen


def _head(cols: list[tuple[str, str]], empty: bool) -> str:
    names = []
    for scene, src in cols:
        name = LABELS[scene] + ("∅" if empty else "")
        if scene in ("ATC", "THOR"):
            name += f" ({src})"
        names.append(name)
    return "| | " + " | ".join(names) + " |\n|---|" + "---|" * len(cols)


def _variants(rows: list[dict[str, Any]]) -> list[str]:
    """The ``--n-components`` values of the rows, in run order."""
    seen: list[str] = []
    for r in rows:
        if r.get("n_components", "paper") not in seen:
            seen.append(r.get("n_components", "paper"))
    return seen


def _get(
    rows: list[dict[str, Any]],
    scene: str,
    src: str,
    empty: bool,
    planner: str,
    nc: str | None = None,
) -> dict:
    for r in rows:
        if (r["scene"], r["source"], r["include_empty"], r["planner"]) == (
            scene,
            src,
            empty,
            planner,
        ) and (nc is None or r.get("n_components", "paper") == nc):
            return r
    raise KeyError((scene, src, empty, planner, nc))


def _row(label: str, cells: Iterable[str]) -> str:
    """One Markdown table row: the label, then the cells."""
    return f"| {label} | " + " | ".join(cells) + " |"


def render(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """The Markdown body of the "Paper reproduction" section."""
    cols = _columns(rows)
    variants = _variants(rows)

    def tag(nc: str) -> str:
        return "" if len(variants) == 1 else f" (N_C {nc})"

    out = [
        f"Generated by `{meta['command']}` on {meta['date']} (commit `{meta['commit']}`), "
        f"{meta['machine']}; {meta['seconds']:.0f} s in total.",
        "",
        f"Protocol: each test trajectory of a scene tracked {meta['repeats']} time(s) by MCTS "
        "with the homotopic gain (Ours) and with the metric gain (Metric), "
        f"{meta['iterations']} iterations per replanning, node threshold 0.8: plan, travel "
        "straight to the first node, sense at its time, update, replan. "
        + RUNNER_TEXT[meta["runner"]].format(seed=meta["seed"])
        + " The initial measurement at t = 0 is counted. Success: a detection after t = 0. The "
        "simulated scenes use the built-in synthetic generator (the paper's Implicit-Crowds "
        "outputs are not available); ATC and THÖR are run on the real data (`real`) and on the "
        "synthetic data (`synthetic`). Columns marked ∅ keep the class () of paths crossing no "
        "ray. Paper numbers are from its Table III and its text; they are not tuned for.",
        "",
        "Episodes, test trajectories N and homotopy classes H per scene (paper's H in brackets; "
        "the paper tracks every test trajectory once):",
        "",
        _head(cols, False),
    ]
    for label, empty in (("episodes (N), no ()", False), ("episodes (N), with ()", True)):
        cells = [
            f"{int(r['episodes'])} ({r['n_test']})"
            for r in (_get(rows, s, src, empty, "Ours") for s, src in cols)
        ]
        out.append(_row(label, cells))
    cells = [f"{_get(rows, s, src, False, 'Ours')['n_classes']} ({PAPER_H[s]})" for s, src in cols]
    out.append(_row("H, no ()", cells))
    cells = [str(_get(rows, s, src, True, "Ours")["n_classes"]) for s, src in cols]
    out.append(_row("H, with ()", cells))
    for empty in (False, True):
        title = "with h=()" if empty else "without h=()"
        out += ["", f"**Success rate (%), datasets {title}** (paper Table III)", ""]
        out.append(_head(cols, empty))
        for label, _ in PLANNERS:
            paper = PAPER_SUCCESS[(empty, label)]
            out.append(_row(f"{label}, paper", (_fmt(paper[s], 2) for s, _ in cols)))
            for nc in variants:
                ours = [
                    _fmt(_get(rows, s, src, empty, label, nc)["success_pct"]) for s, src in cols
                ]
                out.append(_row(f"{label}{tag(nc)}, hig-env", ours))
    for empty in (False, True):
        title = "with h=()" if empty else "without h=()"
        out += ["", f"**Median measurements per episode, {title}**", ""]
        out.append(_head(cols, empty))
        for label, _ in PLANNERS:
            if not empty:
                paper = PAPER_MEDIAN_MEAS[label]
                cells = [_fmt(paper[s], 0) if s in paper else "-" for s, _ in cols]
                out.append(_row(f"{label}, paper", cells))
            for nc in variants:
                ours = [
                    _fmt(_get(rows, s, src, empty, label, nc)["median_measurements"], 1)
                    for s, src in cols
                ]
                out.append(_row(f"{label}{tag(nc)}, hig-env", ours))
    for empty in (False, True):
        title = "with h=()" if empty else "without h=()"
        out += [
            "",
            f"**mean_ade_all [m] over all episodes (mean_ade over the successful ones), mean "
            f"final weight KLD (eq. 15), final class accuracy (%), median wall time per "
            f"episode [ms], coverage of the nominal 95 % posterior-predictive region of the MAP "
            f"component and of the mixture (%) and prior predictive log-likelihood per point "
            f"of the test tracks [nats], {title}**",
            "",
            _head(cols, empty),
        ]
        for what, cell in (
            ("ADE", lambda r: f"{r['mean_ade_all']:.2f} ({r['mean_ade']:.2f})"),
            ("KLD", lambda r: f"{r['mean_weight_kld']:.2f}"),
            ("class acc.", lambda r: f"{r['class_accuracy_pct']:.1f}"),
            ("wall", lambda r: f"{1000 * r['median_wall_time']:.1f}"),
            ("coverage MAP %", lambda r: _fmt(r.get("coverage_map_pct", float("nan")))),
            ("coverage mix. %", lambda r: _fmt(r.get("coverage_mix_pct", float("nan")))),
            ("pred. loglik", lambda r: _fmt(r.get("pred_loglik", float("nan")), 2)),
        ):
            for label, _ in PLANNERS:
                for nc in variants:
                    cells = [cell(_get(rows, s, src, empty, label, nc)) for s, src in cols]
                    out.append(_row(f"{label}{tag(nc)}, {what}", cells))
    out += [
        "",
        "The paper reports ADE and wall time only as figures (its Figs. 5-9: metric ADE "
        "slightly lower, homotopic runtime far lower, about a minute per trajectory in the "
        "authors' code).",
    ]
    return "\n".join(out)


RUNNER_TEXT = {
    "experiment": "Runner: `hig_env.run_experiment` (the protocol on the belief directly; "
    "repeat k uses experiment seed {seed} + k; the wall time is the episode's own, without the "
    "ground-truth metrics).",
    "env": "Runner: `hig_env.MCTSPolicy` through the env with continuous actions (episode i: "
    "reset seed {seed} + i, trajectory i mod N; the wall time includes the env's Python layer).",
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--data-dir", default=None, help="real ATC/THÖR data (also run synthetic)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--iterations", type=int, default=5000)
    p.add_argument("--repeats", type=int, default=1, help="episodes per test trajectory")
    p.add_argument("--max-episodes", type=int, default=None, help="cap per scene (default: all)")
    p.add_argument("--scenes", default=",".join(SCENES))
    p.add_argument("--results", default=os.fspath(REPO / "docs" / "RESULTS.md"))
    p.add_argument("--json", default=None, help="also write the rows as JSON here")
    p.add_argument(
        "--n-components",
        default="paper,auto",
        help="components per class, comma-separated: 'paper' (fixed, the paper's), 'auto' "
        "(cross-validated) or an integer; several run side by side (default: paper,auto)",
    )
    p.add_argument(
        "--runner",
        choices=tuple(RUNNERS),
        default=None,
        help="hig_env.run_experiment (default where present, and without --ray) or "
        "MCTSPolicy through the env",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const=True,
        default=None,
        metavar="ADDR",
        help="the env runner's episodes as Ray tasks on the cluster at ADDR (no ADDR: local)",
    )
    a = p.parse_args(argv)
    if a.runner is None:
        with_experiment = a.ray is None and hasattr(hig_env, "run_experiment")
        a.runner = "experiment" if with_experiment else "env"
    extra: dict[str, Any] = {}
    if a.ray is not None:
        if a.runner != "env":
            p.error("--ray runs the env runner's episodes as tasks: use it with --runner env")
        extra["ray"] = a.ray
    t0 = time.perf_counter()
    rows = RUNNERS[a.runner](
        a.data_dir,
        seed=a.seed,
        iterations=a.iterations,
        max_episodes=a.max_episodes,
        repeats=a.repeats,
        scenes=tuple(s.strip() for s in a.scenes.split(",") if s.strip()),
        n_components=tuple(parse_n_components(a.n_components)),
        **extra,
    )
    meta = {
        "command": " ".join(
            [
                "python",
                "baselines/reproduce_paper.py",
                *(argv if argv is not None else sys.argv[1:]),
            ]
        ),
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": describe_commit(REPO),
        "machine": machine(),
        "seconds": time.perf_counter() - t0,
        "seed": a.seed,
        "iterations": a.iterations,
        "repeats": a.repeats,
        "runner": a.runner,
    }
    body = render(rows, meta)
    bench.update_markdown_section(
        a.results, "paper-reproduction", "Paper reproduction", body, bench.RESULTS_PREAMBLE
    )
    if a.json:
        Path(a.json).write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    print(body)
    print(f"\nupdated the 'Paper reproduction' section of {a.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
