"""``bench --multi N_ROBOTS N_TARGETS``: the team planners and random robots on the multi env.

Policies (:data:`MULTI_POLICIES`):

* ``team-mcts-<gain>``: the coordinated reference, one MCTS planner per robot on the joint
  heatcube with sequential allocation (``MultiCore.plan(coordinated=True)``, formula in
  docs/DESIGN.md, "Several robots");
* ``independent-mcts-<gain>``: every robot runs the single-target planner on the summed
  heatcube of all targets, without coordination (``coordinated=False``);
* ``team-keep-<gain>``: the allocation that keeps every target (``MultiCore.plan_keep``):
  targets not detected since t = 0 weigh ``unseen`` times more, the gain's cost is paid once
  per measurement, each robot plans on the part of the joint cube it can reach in time and the
  robots are allocated greedily (docs/DESIGN.md, "Several robots");
* ``independent-keep-<gain>``: the same valuation without coordination: every robot plans on
  the whole weighted cube it can reach, no plan discounting another's targets
  (``plan_keep(coordinated=False)``);
* ``random``: uniformly random actions of every robot;
* ``random-at-rate``: uniformly random moves, each robot sensing at each step with the
  probability that makes the team sense as often as the rate row (the first planner row of
  the run unless told otherwise) did: a random sensing schedule at the planner's rate.

Every policy travels straight to its next node and senses only at the node's time, like
:class:`hig_env.policies.MCTSPolicy`; all robots replan after any robot measured. The report
has, per policy, the core's summary of the (episode, target) pairs (:func:`summarize_targets`):
per-target success (% of pairs with a detection after t = 0), median measurements per target
(t = 0 included; a sensing robot measures every target), ``mean_ade`` over the successful
pairs and ``mean_ade_all`` over all; and per episode the mean team return, sensing actions and
wall time. Every row's return is the env's one reward (``reward_mode``) net of its one
``measurement_cost`` per sensing robot. :meth:`MultiBenchResult.intervals` gives 95 % bootstrap
intervals over episodes and paired sign-flip tests against the reference row on the same
episodes (:mod:`hig_env.stats`).
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _core, params, stats
from ..errors import InvalidArgumentError, SyntheticDataWarning
from ..gains import GAINS, check_gain
from ..summary import COLUMNS
from .report import write_results
from .stopping import check

__all__ = [
    "DEFAULT_MULTI_POLICIES",
    "MULTI_INTERVAL_METRICS",
    "MULTI_POLICIES",
    "MULTI_ROW_FIELDS",
    "MultiBenchInterrupted",
    "MultiBenchResult",
    "format_multi_intervals",
    "TeamPlannerPolicy",
    "TeamRandomPolicy",
    "make_team_policy",
    "multi_intervals",
    "planner_row",
    "run_multi_bench",
    "summarize_targets",
]

#: Names :func:`make_team_policy` accepts.
MULTI_POLICIES = (
    *(f"team-keep-{g}" for g in GAINS),
    *(f"independent-keep-{g}" for g in GAINS),
    *(f"team-mcts-{g}" for g in GAINS),
    *(f"independent-mcts-{g}" for g in GAINS),
    "random",
    "random-at-rate",
)

#: The policies ``bench --multi`` runs by default: the default team policy first (the
#: reference row and the rate of ``random-at-rate``; the keeping allocation on the trajectory
#: gain with the cost ``c = 0.05``, chosen on the ATC training splits, docs/RESULTS.md
#: "Several robots"), independent planning with the same gain (the same valuation without
#: coordination, and the single planner on the summed heatcube) and the two random teams.
DEFAULT_MULTI_POLICIES = (
    "team-keep-trajectory:1:0.05",
    "independent-keep-trajectory:1:0.05",
    "independent-mcts-trajectory:1:0.05",
    "random",
    "random-at-rate",
)

#: How a planner row allocates: ``team-keep-`` the keeping allocation, ``independent-keep-``
#: its valuation without coordination, ``team-mcts-`` the sequential allocation,
#: ``independent-mcts-`` none.
_PLANNER_PREFIXES = (
    ("team-keep-", "keep"),
    ("independent-keep-", "independent-keep"),
    ("team-mcts-", "sequential"),
    ("independent-mcts-", "independent"),
)


class TeamPlannerPolicy:
    """One receding-horizon planner per robot, acting through the env. ``allocation``:
    ``"sequential"`` (robots in index order on the joint heatcube, later robots' nodes above
    ``floor`` of the joint maximum; the keeping allocations take ``keep_floor`` instead),
    ``"keep"`` (targets unseen since
    t = 0 weighted ``unseen``, the cost paid once per measurement, each robot on what it can
    reach, robots allocated greedily: ``MultiCore.plan_keep``), ``"independent-keep"`` (the
    same without coordination) or ``"independent"`` (each robot on the summed heatcube
    alone); ``coordinated=False`` is ``"independent"``."""

    def __init__(
        self,
        env: Any,
        coordinated: bool = True,
        gain: str = "homotopic",
        iterations: int = params.default("iterations"),
        threshold: float = params.default("threshold"),
        seed: int = 0,
        floor: float = params.default("floor"),
        allocation: str | None = None,
        unseen: float = params.default("unseen"),
        keep_floor: float = params.default("keep_floor"),
    ) -> None:
        self.env, self.core = env, env.core
        if allocation is None:
            allocation = "sequential" if coordinated else "independent"
        keeping = allocation in ("keep", "independent-keep")
        self.floor = float(params.check("keep_floor", keep_floor) if keeping else floor)
        known = ("sequential", "keep", "independent-keep", "independent")
        if allocation not in known:
            raise InvalidArgumentError(
                f"allocation = {allocation!r}: expected one of {', '.join(map(repr, known))}"
            )
        self.allocation = allocation
        self.unseen = float(params.check("unseen", unseen))
        self.coordinated = allocation in ("sequential", "keep")
        self.gain = gain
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
            if self.allocation in ("keep", "independent-keep"):
                self.nodes = self.core.plan_keep(
                    self.gain,
                    "mcts",
                    self.iterations,
                    self.seed,
                    self.threshold,
                    self.floor,
                    self.unseen,
                    self.coordinated,
                )
            else:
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
    seed)``. With ``rate`` (a probability in ``[0, 1]``) the moves are uniformly random and
    each robot senses at each step with probability ``rate``, independently: a random sensing
    schedule at that rate."""

    def __init__(self, env: Any, seed: int = 0, rate: float | None = None) -> None:
        if rate is not None and not (math.isfinite(rate) and 0.0 <= rate <= 1.0):
            raise InvalidArgumentError(f"rate = {rate!r}: must be a probability in [0, 1]")
        self.env, self.seed = env, int(seed)
        self.rate = None if rate is None else float(rate)
        self.discrete = env.model.action_mode == "discrete"
        self.reset()

    def reset(self) -> None:
        """Reseed from the env's episode seed."""
        ss = np.random.SeedSequence([self.seed, int(self.env.core.episode_seed)])
        for k, a in enumerate(self.env.possible_agents):
            self.env.action_space(a).seed(int(ss.generate_state(k + 1, np.uint64)[k]))
        self.rng = np.random.default_rng(ss.spawn(1)[0])

    def act(self) -> dict[str, Any]:
        """A random action per robot."""
        agents = self.env.possible_agents
        if self.rate is None:
            return {a: self.env.action_space(a).sample() for a in agents}
        sense = self.rng.random(len(agents)) < self.rate
        out: dict[str, Any] = {}
        for a, s in zip(agents, sense, strict=True):
            if self.discrete:
                move = int(self.rng.integers(_core.N_MOVES))
                out[a] = int(_core.encode_action(move, bool(s)))
            else:
                v = self.env.action_space(a).sample()
                v[2] = 1.0 if s else -1.0
                out[a] = v
        return out


def planner_row(name: str) -> tuple[str, str] | None:
    """``(allocation, gain)`` of a planner row's name: a prefix of :data:`MULTI_POLICIES`
    (``team-keep-``, ``independent-keep-``, ``team-mcts-``, ``independent-mcts-``) and a gain
    as the core reads it, weights included (``team-keep-trajectory:1:0.05``); None for any
    other name."""
    for prefix, allocation in _PLANNER_PREFIXES:
        if name.startswith(prefix):
            gain = name.removeprefix(prefix)
            try:
                check_gain("policy", gain)
            except InvalidArgumentError:
                return None
            return allocation, gain
    return None


def make_team_policy(
    name: str,
    env: Any,
    *,
    iterations: int = params.default("iterations"),
    seed: int = 0,
    floor: float = params.default("floor"),
    unseen: float = params.default("unseen"),
    rate: float | None = None,
    keep_floor: float = params.default("keep_floor"),
) -> Any:
    """A team policy by name (:data:`MULTI_POLICIES`); ``floor`` is the coordinated planners'
    allocation floor ``f`` (``keep_floor`` that of the keeping ones), ``unseen`` the keeping
    planner's weight of a target unseen since t = 0, ``rate`` the sensing probability per
    robot and step of ``random-at-rate`` (required for it)."""
    planner = planner_row(name)
    if planner is not None:
        allocation, gain = planner
        return TeamPlannerPolicy(
            env,
            gain=gain,
            iterations=iterations,
            seed=seed,
            floor=floor,
            allocation=allocation,
            unseen=unseen,
            keep_floor=keep_floor,
        )
    if name == "random":
        return TeamRandomPolicy(env, seed=seed)
    if name == "random-at-rate":
        if rate is None:
            raise InvalidArgumentError("random-at-rate needs the sensing rate (rate=...)")
        return TeamRandomPolicy(env, seed=seed, rate=rate)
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


#: The per-episode metrics of the multi bench given with an interval and a paired test:
#: ``(key, label, statistic over the episodes)``. ``success`` is the share of an episode's
#: targets detected after t = 0 (its mean over the episodes is the table's per-target rate),
#: ``ade_all`` the mean ADE over an episode's targets, ``sensing`` its sensing actions and
#: ``ret`` its team return.
MULTI_INTERVAL_METRICS: tuple[tuple[str, str, str], ...] = (
    ("success", "target success %", "rate"),
    ("ade_all", "mean_ade_all [m]", "mean"),
    ("sensing", "sensing actions", "mean"),
    ("ret", "team return", "mean"),
)


def _episode_table(rows: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Per-episode values of :data:`MULTI_INTERVAL_METRICS`, episodes in order."""
    by_ep: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        by_ep.setdefault(int(r["episode"]), []).append(r)
    eps = [by_ep[k] for k in sorted(by_ep)]
    return {
        "episode": np.array(sorted(by_ep), dtype=np.int64),
        "success": np.array([np.mean([bool(r["success"]) for r in e]) for e in eps]),
        "ade_all": np.array([np.mean([float(r["ade"]) for r in e]) for e in eps]),
        "sensing": np.array([float(e[0]["sensing_actions"]) for e in eps]),
        "ret": np.array([float(e[0]["team_return"]) for e in eps]),
    }


def multi_intervals(
    rows: Mapping[str, Sequence[dict[str, Any]]], reference: str, seed: int = 0
) -> list[dict[str, Any]]:
    """For every row and metric of :data:`MULTI_INTERVAL_METRICS`: the statistic over the
    episodes, its 95 % percentile bootstrap interval (episodes resampled, so an episode's
    targets stay together) and, for the rows other than ``reference``, the mean per-episode
    difference from it on the same episodes and the sign-flip test's two-sided p-value
    (:func:`hig_env.stats.bootstrap_ci`, :func:`hig_env.stats.paired_test`)."""
    if reference not in rows:
        raise InvalidArgumentError(f"reference {reference!r} is not a row; rows: {list(rows)}")
    ref = _episode_table(rows[reference])
    out = []
    for name, rs in rows.items():
        ep = _episode_table(rs)
        row: dict[str, Any] = {"policy": name}
        for key, _, stat in MULTI_INTERVAL_METRICS:
            scale = 100.0 if stat == "rate" else 1.0
            v = ep[key]
            row[key] = scale * float(np.mean(v))
            lo, hi = stats.bootstrap_ci(v, np.mean, seed=seed)
            row[f"{key}_ci"] = (scale * lo, scale * hi)
            if name != reference and np.array_equal(ep["episode"], ref["episode"]):
                d, p = stats.paired_test(v, ref[key], seed=seed)
                row[f"{key}_diff"] = scale * d
                row[f"{key}_p"] = p
        out.append(row)
    return out


def format_multi_intervals(rows: Sequence[dict[str, Any]], reference: str) -> str:
    """:func:`multi_intervals` as a text table: ``value [low, high]`` per metric, then the
    paired difference from the reference row and its p-value."""
    head = ["policy", *(label for _, label, _ in MULTI_INTERVAL_METRICS)]
    head += [f"{label} - ref (p)" for _, label, _ in MULTI_INTERVAL_METRICS]
    lines = []
    for r in rows:
        cells = [str(r["policy"])]
        for key, _, _ in MULTI_INTERVAL_METRICS:
            lo, hi = r[f"{key}_ci"]
            cells.append(f"{r[key]:.2f} [{lo:.2f}, {hi:.2f}]")
        for key, _, _ in MULTI_INTERVAL_METRICS:
            cells.append(
                f"{r[f'{key}_diff']:+.2f} ({r[f'{key}_p']:.3f})" if f"{key}_diff" in r else "-"
            )
        lines.append(cells)
    widths = [max(len(x[i]) for x in [head, *lines]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    title = (
        f"95 % bootstrap intervals over episodes; differences from {reference} on the same "
        "episodes (mean per episode) with the sign-flip test's two-sided p-value"
    )
    rule = "  ".join("-" * w for w in widths)
    return "\n".join([title, fmt.format(*head), rule, *(fmt.format(*x) for x in lines)])


@dataclass
class MultiBenchResult:
    """Episodes of every team policy on one multi env: one row per (episode, target).
    ``reward_mode`` and ``measurement_cost`` define every row's return; ``reference`` is the
    row the others are compared with (None or not a row: the first row); ``rates`` the
    sensing probability per robot and step each ``random-at-rate`` row used and the row it
    was taken from."""

    env_id: str
    n_robots: int
    n_targets: int
    data_source: str
    seed: int
    iterations: int
    rows: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    reward_mode: str = params.default("reward_mode")
    measurement_cost: float = params.default("measurement_cost")
    reference: str | None = None
    rates: dict[str, tuple[str, float]] = field(default_factory=dict)

    def reference_row(self) -> str:
        """The name of the reference row (see :attr:`reference`)."""
        if self.reference is not None and self.reference in self.rows:
            return self.reference
        return next(iter(self.rows))

    def intervals(self) -> list[dict[str, Any]]:
        """:func:`multi_intervals` of every row against the reference row."""
        return multi_intervals(self.rows, self.reference_row(), seed=self.seed)

    def intervals_table(self) -> str:
        """The intervals as a text table."""
        return format_multi_intervals(self.intervals(), self.reference_row())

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
            "reward_mode": self.reward_mode,
            "measurement_cost": self.measurement_cost,
            "rates": {k: {"from": f, "rate": r} for k, (f, r) in self.rates.items()},
            "summary": self.summary(),
            "reference": self.reference_row(),
            "intervals": self.intervals(),
        }
        rows = [r for rs in self.rows.values() for r in rs]
        table = self.table() + "\n\n" + self.intervals_table()
        return write_results(out_dir, rows, meta, table)


#: The columns of a multi bench row (one per episode and target), in order.
MULTI_ROW_FIELDS = (
    "policy",
    "episode",
    "seed",
    "target",
    "trajectory",
    "success",
    "n_measurements",
    "n_detections",
    "ade",
    "weight_kld",
    "team_return",
    "sensing_actions",
    "robot_steps",
    "wall",
)


class MultiBenchInterrupted(KeyboardInterrupt):
    """:func:`run_multi_bench` stopped by a signal: ``result`` holds the episodes that
    finished, ``signal_name`` the signal."""

    def __init__(self, result: MultiBenchResult, signal_name: str = "SIGINT") -> None:
        super().__init__(signal_name)
        self.result = result
        self.signal_name = signal_name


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
    unseen: float = params.default("unseen"),
    keep_floor: float = params.default("keep_floor"),
    reference: str | None = None,
    rate_from: str | None = None,
    rate: float | None = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    finished: Sequence[dict[str, Any]] = (),
) -> MultiBenchResult:
    """Run every policy on the same ``episodes`` episodes (reset seeds ``seed + i``, targets
    chosen by the seed) of the multi env of ``scene`` (the ``split`` split: the benchmark's is
    the test split; design choices are validated on the training split).

    ``random-at-rate`` senses with probability ``rate`` per robot and step; without ``rate``
    it is the rate of the row ``rate_from`` (default: the first planner row of ``policies``,
    which must come before it): that row's sensing actions over its robot steps. ``reference``
    is the row of the paired tests (default the first row).

    ``on_rows`` gets the rows of each episode as it finishes; ``finished`` are rows of an
    earlier part of the same run (``--resume``): an episode of a policy with a row for every
    target is kept and not played again. SIGINT or SIGTERM (in
    :func:`.stopping.stop_on_signals`) stops the run before the next episode with
    :class:`MultiBenchInterrupted`, which holds the episodes that finished."""
    from .. import multi

    unknown = [p for p in policies if p not in MULTI_POLICIES and planner_row(p) is None]
    if unknown:
        raise InvalidArgumentError(
            f"unknown policies {unknown}; known: {', '.join(MULTI_POLICIES)} (a planner row "
            "takes a weighted gain too: team-keep-trajectory:1:0.05)"
        )
    policies = list(policies)
    if "random-at-rate" in policies and rate is None:
        planners = [p for p in policies if p not in ("random", "random-at-rate")]
        source = rate_from if rate_from is not None else (planners[0] if planners else None)
        if source is None or source not in policies:
            raise InvalidArgumentError(
                f"random-at-rate takes its rate from the row rate_from = {source!r}, "
                "which is not among the policies (give rate=... or a planner row)"
            )
        if policies.index(source) > policies.index("random-at-rate"):
            raise InvalidArgumentError(
                f"random-at-rate takes its rate from {source!r}, which must run before it"
            )
        rate_from = source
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
        reward_mode=str(env.settings.reward_mode),
        measurement_cost=float(env.settings.measurement_cost),
        reference=reference,
    )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes * len(policies), desc="multi bench", unit="ep")
    try:
        done = _finished_episodes(finished, n_targets)
        _play_rows(result, env, policies, episodes, seed, iterations, floor, unseen, keep_floor,
                   rate, rate_from, bar, on_rows, done)  # fmt: skip
    except KeyboardInterrupt as e:
        result.rows = {k: v for k, v in result.rows.items() if v}
        raise MultiBenchInterrupted(result, getattr(e, "signal_name", "SIGINT")) from None
    finally:
        if bar is not None:
            bar.close()
    return result


def _finished_episodes(
    finished: Sequence[dict[str, Any]], n_targets: int
) -> dict[tuple[str, int], list[dict[str, Any]]]:
    """The complete episodes of ``finished`` rows: ``(policy, episode)`` with a row for every
    target (the last row of a repeated target counts), those rows in target order."""
    kept: dict[tuple[str, int], dict[int, dict[str, Any]]] = {}
    for r in finished:
        kept.setdefault((str(r["policy"]), int(r["episode"])), {})[int(r["target"])] = r
    return {
        key: [by_target[j] for j in range(n_targets)]
        for key, by_target in kept.items()
        if set(by_target) == set(range(n_targets))
    }


def _play_rows(
    result: MultiBenchResult,
    env: Any,
    policies: Sequence[str],
    episodes: int,
    seed: int,
    iterations: int,
    floor: float,
    unseen: float,
    keep_floor: float,
    rate: float | None,
    rate_from: str | None,
    bar: Any,
    on_rows: Callable[[list[dict[str, Any]]], None] | None,
    done: dict[tuple[str, int], list[dict[str, Any]]],
) -> None:
    """Every policy's episodes into ``result.rows`` (those in ``done`` kept, not played)."""
    robot_steps: dict[str, int] = {}
    for name in policies:
        policy = None
        rows: list[dict[str, Any]] = []
        result.rows[name] = rows
        name_rate = None
        if name == "random-at-rate":
            if rate is not None:
                name_rate = float(rate)
                result.rates[name] = ("", name_rate)
            elif rate_from is not None:
                total = sum(
                    int(r["sensing_actions"]) for r in result.rows[rate_from] if r["target"] == 0
                )
                name_rate = total / max(1, robot_steps[rate_from])
                result.rates[name] = (rate_from, name_rate)
        steps_total = 0
        for ep in range(episodes):
            if (name, ep) in done:
                rows.extend(done[(name, ep)])
                steps_total += int(done[(name, ep)][0]["robot_steps"])
                if bar is not None:
                    bar.update(1)
                continue
            check()
            start = len(rows)
            t0 = time.perf_counter()
            env.reset(seed=seed + ep)
            if policy is None:
                policy = make_team_policy(
                    name,
                    env,
                    iterations=iterations,
                    seed=seed,
                    floor=floor,
                    unseen=unseen,
                    rate=name_rate,
                    keep_floor=keep_floor,
                )
            policy.reset()
            team_return, sensing, steps = 0.0, 0, 0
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
                steps += len(actions)
            steps_total += steps
            wall = time.perf_counter() - t0
            info = next(iter(infos.values()))
            for j, m in enumerate(info["targets_metrics"]):
                rows.append(
                    {
                        "policy": name,
                        "episode": ep,
                        "seed": seed + ep,
                        "target": j,
                        "trajectory": int(info["targets"][j]),
                        "success": bool(m["success"]),
                        "n_measurements": int(m["n_measurements"]),
                        "n_detections": int(m["n_detections"]),
                        "ade": float(m["ade"]),
                        "weight_kld": float(m["weight_kld"]),
                        "team_return": team_return,
                        "sensing_actions": int(sensing),
                        "robot_steps": steps,
                        "wall": wall,
                    }
                )
            if on_rows is not None:
                on_rows(rows[start:])
            if bar is not None:
                bar.update(1)
        robot_steps[name] = steps_total
