"""``bench --multi N_ROBOTS N_TARGETS``: the team planners and random robots on the multi env.

Policies (:data:`MULTI_POLICIES`):

* ``team-mcts-<gain>``: the coordinated reference, one MCTS planner per robot on the joint
  heatcube with sequential allocation (``MultiCore.plan(coordinated=True)``, formula in
  docs/DESIGN.md, "Several robots");
* ``independent-mcts-<gain>``: every robot runs the single-target planner on the summed
  heatcube of all targets, without coordination (``coordinated=False``);
* ``random``: uniformly random actions of every robot.

Every policy travels straight to its next node and senses only at the node's time, like
:class:`hig_env.policies.MCTSPolicy`; all robots replan after any robot measured. The report
has, per policy, the core's summary of the (episode, target) pairs (:func:`summarize_targets`):
per-target success (% of pairs with a detection after t = 0), median measurements per target
(t = 0 included; a sensing robot measures every target), ``mean_ade`` over the successful
pairs and ``mean_ade_all`` over all; and per episode the mean team return, sensing actions and
wall time.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _core, params
from ..errors import InvalidArgumentError, SyntheticDataWarning
from ..gains import GAINS
from ..summary import COLUMNS
from .report import write_results

__all__ = [
    "DEFAULT_MULTI_POLICIES",
    "MULTI_POLICIES",
    "MultiBenchResult",
    "TeamPlannerPolicy",
    "TeamRandomPolicy",
    "make_team_policy",
    "run_multi_bench",
    "summarize_targets",
]

#: Names :func:`make_team_policy` accepts.
MULTI_POLICIES = (
    *(f"team-mcts-{g}" for g in GAINS),
    *(f"independent-mcts-{g}" for g in GAINS),
    "random",
)

#: The policies ``bench --multi`` runs by default.
DEFAULT_MULTI_POLICIES = ("team-mcts-homotopic", "independent-mcts-homotopic", "random")


class TeamPlannerPolicy:
    """One receding-horizon planner per robot (``coordinated``: sequential allocation on the
    joint heatcube, later robots' nodes above ``floor`` of the joint maximum; otherwise each on
    the summed heatcube alone), acting through the env."""

    def __init__(
        self,
        env: Any,
        coordinated: bool = True,
        gain: str = "homotopic",
        iterations: int = params.default("iterations"),
        threshold: float = params.default("threshold"),
        seed: int = 0,
        floor: float = params.default("floor"),
    ) -> None:
        self.env, self.core = env, env.core
        self.floor = float(floor)
        self.coordinated, self.gain = bool(coordinated), gain
        self.iterations, self.threshold, self.seed = int(iterations), float(threshold), int(seed)
        self.discrete = env.model.action_mode == "discrete"
        self.speed = float(env.model.robot_speed)
        self.reset()

    def reset(self) -> None:
        """Forget the previous episode (call after ``env.reset``)."""
        self.nodes: list[tuple[float, float, int, float] | None] = [None] * self.env.n_robots
        self._replan = True

    def _move(self, robot: tuple[float, float], node: Any, sense: bool) -> Any:
        delta = np.zeros(2) if node is None else np.array([node[0] - robot[0], node[1] - robot[1]])
        if self.discrete:
            m = _core.nearest_heading(float(delta[0]), float(delta[1]), 0.5 * self.speed)
            return int(_core.encode_action(m, bool(sense)))
        v = delta / self.speed
        n = float(np.hypot(*v))
        if n > 1.0:
            v = v / n
        return np.array([v[0], v[1], 1.0 if sense else -1.0], dtype=np.float32)

    def act(self) -> dict[str, Any]:
        """Every robot's action for the current state."""
        t = self.core.t
        stale = any(n is not None and n[2] <= t for n in self.nodes)
        if self._replan or stale:
            self.nodes = self.core.plan(
                self.gain,
                "mcts",
                self.iterations,
                self.seed,
                self.threshold,
                self.coordinated,
                self.floor,
            )
            self._replan = False
        actions = {}
        for agent, robot, node in zip(
            self.env.possible_agents, self.core.robots, self.nodes, strict=True
        ):
            sense = node is not None and t + 1 == node[2]
            self._replan |= sense
            actions[agent] = self._move(robot, node, sense)
        return actions


class TeamRandomPolicy:
    """Uniformly random actions for every robot, reseeded per episode from ``(seed, episode
    seed)``."""

    def __init__(self, env: Any, seed: int = 0) -> None:
        self.env, self.seed = env, int(seed)
        self.reset()

    def reset(self) -> None:
        """Reseed from the env's episode seed."""
        ss = np.random.SeedSequence([self.seed, int(self.env.core.episode_seed)])
        for k, a in enumerate(self.env.possible_agents):
            self.env.action_space(a).seed(int(ss.generate_state(k + 1, np.uint64)[k]))

    def act(self) -> dict[str, Any]:
        """A random action per robot."""
        return {a: self.env.action_space(a).sample() for a in self.env.possible_agents}


def make_team_policy(
    name: str,
    env: Any,
    *,
    iterations: int = params.default("iterations"),
    seed: int = 0,
    floor: float = params.default("floor"),
) -> Any:
    """A team policy by name (:data:`MULTI_POLICIES`); ``floor`` is the coordinated planner's
    allocation floor ``f``."""
    for prefix, coordinated in (("team-mcts-", True), ("independent-mcts-", False)):
        if name in MULTI_POLICIES and name.startswith(prefix):
            gain = name.removeprefix(prefix)
            return TeamPlannerPolicy(
                env,
                coordinated=coordinated,
                gain=gain,
                iterations=iterations,
                seed=seed,
                floor=floor,
            )
    if name == "random":
        return TeamRandomPolicy(env, seed=seed)
    raise InvalidArgumentError(f"unknown policy {name!r}; known: {', '.join(MULTI_POLICIES)}")


#: The core's summary columns of a multi bench row (per (episode, target) pair).
TARGET_COLUMNS = (
    "success_pct",
    "median_measurements",
    "mean_detections",
    "mean_ade",
    "mean_ade_all",
    "mean_weight_kld",
)

#: Those of them in the printed table.
TABLE_COLUMNS = ("success_pct", "median_measurements", "mean_ade", "mean_ade_all")


def summarize_targets(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """The core's summary (:func:`hig_env.summary.summarize`, ``_core.summarize``) of
    (episode, target) rows of :func:`run_multi_bench`, each pair counted as an episode:
    ``success_pct`` the share of pairs with a detection after t = 0, ``mean_ade`` over the
    successful pairs and ``mean_ade_all`` over all, ``median_measurements`` per target (a
    sensing robot measures every target). The multi env does not report a target's true
    class, so ``class_accuracy_pct`` is NaN; the return and the wall time are the episode's,
    see :meth:`MultiBenchResult.summary`."""
    if not rows:
        raise InvalidArgumentError("summarize_targets needs at least one row")
    s = dict(
        _core.summarize(
            success=[bool(r["success"]) for r in rows],
            n_measurements=[int(r["n_measurements"]) for r in rows],
            n_detections=[int(r["n_detections"]) for r in rows],
            ade=[float(r["ade"]) for r in rows],
            wall_time=[float(r["wall"]) for r in rows],
            class_correct=[False] * len(rows),
            weight_kld=[float(r["weight_kld"]) for r in rows],
            ret=[float(r["team_return"]) for r in rows],
        )
    )
    s["class_accuracy_pct"] = float("nan")
    return s


@dataclass
class MultiBenchResult:
    """Episodes of every team policy on one multi env: one row per (episode, target)."""

    env_id: str
    n_robots: int
    n_targets: int
    data_source: str
    seed: int
    iterations: int
    rows: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def summary(self) -> list[dict[str, Any]]:
        """Per policy: ``episodes``, ``targets`` (the (episode, target) pairs), the core's
        summary columns of the pairs (:func:`summarize_targets`: ``success_pct``,
        ``median_measurements``, ``mean_detections``, ``mean_ade`` over the successful pairs,
        ``mean_ade_all`` over all, ``mean_weight_kld``), and per episode the mean team return,
        the mean sensing actions and the median wall time (ms)."""
        out = []
        for name, rows in self.rows.items():
            episodes = {r["episode"]: r for r in rows}
            core = summarize_targets(rows)
            out.append(
                {
                    "policy": name,
                    "episodes": len(episodes),
                    "targets": len(rows),
                    **{k: core[k] for k in TARGET_COLUMNS},
                    "mean_team_return": float(
                        np.mean([e["team_return"] for e in episodes.values()])
                    ),
                    "mean_sensing_actions": float(
                        np.mean([e["sensing_actions"] for e in episodes.values()])
                    ),
                    "median_wall_ms": 1e3
                    * float(np.median([e["wall"] for e in episodes.values()])),
                }
            )
        return out

    def table(self, markdown: bool = False) -> str:
        """The summary as an aligned text table (or Markdown); the columns of the core's
        summary have its headers and decimals (:data:`hig_env.summary.COLUMNS`)."""
        core = {c["key"]: c for c in COLUMNS}
        cols = [
            ("policy", "policy", "{}"),
            ("episodes", "episodes", "{}"),
            *(
                (k, str(core[k]["header"]), f"{{:.{int(core[k]['decimals'])}f}}")
                for k in TABLE_COLUMNS
            ),
            ("mean_team_return", "team return", "{:.3f}"),
            ("mean_sensing_actions", "sensing actions", "{:.1f}"),
            ("median_wall_ms", "median wall [ms]", "{:.0f}"),
        ]
        body = [[fmt.format(r[k]) for k, _, fmt in cols] for r in self.summary()]
        heads = [h for _, h, _ in cols]
        if markdown:
            lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
            return "\n".join(lines + ["| " + " | ".join(b) + " |" for b in body])
        w = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(heads)]
        lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(heads))]
        lines.append("  ".join("-" * x for x in w))
        lines += [
            "  ".join(c.rjust(w[i]) if i else c.ljust(w[i]) for i, c in enumerate(b)) for b in body
        ]
        return "\n".join(lines)

    def write(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """``episodes.csv`` (one row per episode and target), ``summary.json``, ``table.txt``."""
        meta = {
            "env_id": self.env_id,
            "n_robots": self.n_robots,
            "n_targets": self.n_targets,
            "data_source": self.data_source,
            "seed": self.seed,
            "iterations": self.iterations,
            "summary": self.summary(),
        }
        rows = [r for rs in self.rows.values() for r in rs]
        return write_results(out_dir, rows, meta, self.table())


def run_multi_bench(
    scene: str,
    n_robots: int,
    n_targets: int,
    policies: Sequence[str] = DEFAULT_MULTI_POLICIES,
    episodes: int = 50,
    seed: int = 0,
    iterations: int = params.default("iterations"),
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    split: str = params.default("eval_split"),
    floor: float = params.default("floor"),
) -> MultiBenchResult:
    """Run every policy on the same ``episodes`` episodes (reset seeds ``seed + i``, targets
    chosen by the seed) of the multi env of ``scene`` (the ``split`` split: the benchmark's is
    the test split; design choices are validated on the training split)."""
    from .. import multi

    unknown = [p for p in policies if p not in MULTI_POLICIES]
    if unknown:
        raise InvalidArgumentError(
            f"unknown policies {unknown}; known: {', '.join(MULTI_POLICIES)}"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = multi.parallel_env(scene, n_robots, n_targets, split=split, **(env_kwargs or {}))
    result = MultiBenchResult(
        env_id=f"{scene}:multi-{n_robots}x{n_targets}",
        n_robots=n_robots,
        n_targets=n_targets,
        data_source=env.data_source,
        seed=seed,
        iterations=iterations,
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes * len(policies), desc="multi bench", unit="ep")
    for name in policies:
        policy = None
        rows: list[dict[str, Any]] = []
        for ep in range(episodes):
            t0 = time.perf_counter()
            env.reset(seed=seed + ep)
            if policy is None:
                policy = make_team_policy(name, env, iterations=iterations, seed=seed, floor=floor)
            policy.reset()
            team_return, sensing = 0.0, 0
            infos: dict[str, Any] = {}
            while env.agents:
                actions = policy.act()
                if env.model.action_mode == "discrete":
                    sensing += sum(int(a) >= _core.N_MOVES for a in actions.values())
                else:
                    sensing += sum(float(a[2]) > 0 for a in actions.values())
                _, rewards, _, _, infos = env.step(actions)
                own = [infos[a]["own_reward"] for a in rewards]
                team_return += float(sum(own))
            wall = time.perf_counter() - t0
            info = next(iter(infos.values()))
            for j, m in enumerate(info["targets_metrics"]):
                rows.append(
                    {
                        "policy": name,
                        "episode": ep,
                        "seed": seed + ep,
                        "target": j,
                        "trajectory": info["targets"][j],
                        "success": bool(m["success"]),
                        "n_measurements": int(m["n_measurements"]),
                        "n_detections": int(m["n_detections"]),
                        "ade": float(m["ade"]),
                        "weight_kld": float(m["weight_kld"]),
                        "team_return": team_return,
                        "sensing_actions": sensing,
                        "wall": wall,
                    }
                )
            if bar is not None:
                bar.update(1)
        result.rows[name] = rows
    if bar is not None:
        bar.close()
    return result
