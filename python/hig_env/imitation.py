"""Learning from the planner: behaviour cloning and DAgger with the MCTS planner as the expert.

The planner (:class:`hig_env.MCTSPolicy`) is an expert available at every state, in
milliseconds. With ``replan="step"`` its action is a function of the current state alone, so it
can label any state a learner visits; with the node view on (``node_map=True``) it plans on the
env's own heatcube (``heatcube="env"``), which changes only at a measurement.
:func:`train_dagger` runs

1. behaviour cloning: ``demo_episodes`` episodes of the expert on the training split, every
   (observation, action mask, expert action) kept; a network fitted to them by cross-entropy
   of the masked logits (``epochs`` passes);
2. ``dagger_rounds`` rounds of DAgger (Ross et al., 2011): ``dagger_episodes`` episodes played
   by the current network (its deterministic action), every visited state labelled by the
   expert and added to the data, the network fitted again on all of it (``dagger_epochs``
   passes, starting from the last fit).

After every round the network plays ``val_episodes`` further training-split episodes; the
round with the best mean return (the env's reward net of its cost) is kept. Episodes are played
in ``workers`` processes by the NumPy forward pass (:class:`hig_env.mlp.MLPWeights`), so the
workers need no torch; only the fitting uses torch (the ``train`` extra). The network is an MLP
on the flat observation (``obs_mode="flat"``) with invalid actions masked out of the softmax.
Every episode's seed comes from ``seed``, so a run is reproducible.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import params
from .errors import InvalidArgumentError
from .mlp import MLPWeights
from .observer import EPISODE_KWARGS, observation_meaning

__all__ = [
    "HELDOUT_SEED",
    "ImitationConfig",
    "RoundLog",
    "collect",
    "episode_seeds",
    "evaluate_heldout",
    "fit",
    "train_dagger",
]


@dataclass
class ImitationConfig:
    """The recipe's settings (``baselines/configs/dagger.yml`` holds the documented ones)."""

    env_id: str = "HomotopicTracking-ATC-v0"
    #: Arguments of the training env (the split is always ``"train"``).
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    #: The expert's gain and MCTS iterations per plan.
    expert_gain: str = "trajectory"
    expert_iterations: int = params.default("iterations")
    demo_episodes: int = 200
    dagger_rounds: int = 3
    dagger_episodes: int = 100
    val_episodes: int = 60
    #: Passes over the data at the first fit, and at every DAgger round's (warm-started) fit.
    epochs: int = 20
    dagger_epochs: int = 20
    batch_size: int = 256
    learning_rate: float = 1e-3
    net_arch: tuple[int, ...] = (256, 256)
    activation: str = "tanh"
    #: Loss weight of the expert's sensing actions (1: plain cross-entropy). Sensing is a few
    #: percent of the labels; a weight above 1 counters the network's lean toward not sensing.
    sense_weight: float = 1.0
    seed: int = 0
    workers: int = 2

    def check(self) -> None:
        """Raise :class:`InvalidArgumentError` naming the first bad field."""
        positive = ("demo_episodes", "val_episodes", "epochs", "dagger_epochs", "batch_size")
        for name in (*positive, "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InvalidArgumentError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("dagger_rounds", "dagger_episodes", "expert_iterations"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InvalidArgumentError(f"{name} must be an integer >= 0, got {v!r}")
        if not (isinstance(self.learning_rate, float) and 0 < self.learning_rate < 1):
            raise InvalidArgumentError(
                f"learning_rate must be a float in (0, 1), got {self.learning_rate!r}"
            )
        w = self.sense_weight
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0 < w < 1e6:
            raise InvalidArgumentError(f"sense_weight must be a number in (0, 1e6), got {w!r}")
        if self.activation not in ("tanh", "relu"):
            raise InvalidArgumentError(
                f"activation must be 'tanh' or 'relu', got {self.activation!r}"
            )
        if not self.net_arch or any(not isinstance(n, int) or n < 1 for n in self.net_arch):
            raise InvalidArgumentError(
                f"net_arch must be positive layer sizes, got {self.net_arch!r}"
            )


@dataclass
class RoundLog:
    """One round: its data, fit and validation."""

    round: int
    samples: int
    fit_seconds: float
    collect_seconds: float
    train_accuracy: float
    val_return: float
    val_success: float
    val_measurements: float
    val_ade: float


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def episode_seeds(seed: int, stage: int, n: int) -> list[int]:
    """``n`` reset seeds of a stage (0: demonstrations, r: DAgger round r, -1: validation),
    disjoint across stages and runs with other seeds."""
    ss = np.random.SeedSequence([int(seed), 7919, int(stage) + 1])
    return [int(s) for s in ss.generate_state(n, np.uint32)]


# ---- episodes in worker processes -------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def _make_env(env_id: str, env_kwargs: dict[str, Any]) -> Any:
    import warnings

    import gymnasium as gym

    from .errors import SyntheticDataWarning

    kw = {**env_kwargs, "split": "train", "obs_mode": "flat"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        return gym.make(env_id, **kw).unwrapped


def _init_worker(env_id: str, env_kwargs: dict[str, Any], gain: str, iterations: int) -> None:
    from .policies import MCTSPolicy

    env = _make_env(env_id, env_kwargs)
    _WORKER["env"] = env
    # The expert plans at every step; on the env's own heatcube when it holds one of its gain.
    cube = "env" if env.settings.node_map and env.settings.reward_mode == gain else "fresh"
    _WORKER["expert"] = MCTSPolicy(
        env, gain=gain, iterations=iterations, replan="step", heatcube=cube
    )
    # The benchmark's planner of the same gain (``mcts-<gain>``: it commits to a node).
    _WORKER["planner"] = MCTSPolicy(env, gain=gain, iterations=iterations)


def _play(job: tuple[int, MLPWeights | None, bool]) -> dict[str, Any]:
    """One episode: the expert acts when ``weights`` is None, else the network; every state is
    labelled by the expert when ``label``. Returns the arrays and the episode's metrics."""
    seed, weights, label = job
    env, expert = _WORKER["env"], _WORKER["expert"]
    obs, info = env.reset(seed=seed)
    expert.reset()
    xs, masks, acts = [], [], []
    total, done = 0.0, False
    while not done:
        mask = np.asarray(info["action_mask"], dtype=bool)
        a_exp = expert.act(obs, info) if (label or weights is None) else None
        if label:
            xs.append(np.asarray(obs, dtype=np.float32))
            masks.append(mask)
            acts.append(int(a_exp))  # type: ignore[arg-type]  # labelled: a_exp is set
        if weights is None:
            a = int(a_exp)  # type: ignore[arg-type]  # no learner: the expert acts
        else:
            a = weights.greedy(obs, mask)
        obs, r, term, trunc, info = env.step(np.int64(a))
        total += float(r)
        done = term or trunc
    n_obs, n_x, n_a = len(xs), env.observation_space.shape[0], env.action_space.n
    return {
        "obs": np.asarray(xs, dtype=np.float32).reshape(n_obs, n_x),
        "mask": np.asarray(masks, dtype=bool).reshape(n_obs, n_a),
        "action": np.asarray(acts, dtype=np.int64),
        **_episode_metrics(total, info),
    }


def _episode_metrics(total: float, info: dict[str, Any]) -> dict[str, Any]:
    """An episode's return and its end-of-episode metrics (the last info)."""
    return {
        "return": total,
        "success": bool(info["success"]),
        "n_measurements": int(info["n_measurements"]),
        "ade": float(info["ade"]),
    }


def _play_planner(seed: int) -> dict[str, Any]:
    """One episode of the benchmark's planner; its metrics as :func:`_play` gives them."""
    from .policies import run_episode

    return _episode_metrics(*run_episode(_WORKER["env"], _WORKER["planner"], seed=seed))


def collect(
    pool: Any, seeds: Sequence[int], weights: MLPWeights | None, label: bool
) -> list[dict[str, Any]]:
    """Play the episodes ``seeds`` in the pool (see :func:`_play`), in seed order."""
    return list(pool.map(_play, [(s, weights, label) for s in seeds], chunksize=1))


# ---- fitting -------------------------------------------------------------------------------


def _network(n_in: int, n_out: int, cfg: ImitationConfig) -> Any:
    import torch
    from torch import nn

    torch.manual_seed(cfg.seed)
    act = nn.Tanh if cfg.activation == "tanh" else nn.ReLU
    layers: list[Any] = []
    width = n_in
    for n in cfg.net_arch:
        layers += [nn.Linear(width, n), act()]
        width = n
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


def fit(
    net: Any,
    obs: npt.NDArray[np.float32],
    mask: npt.NDArray[np.bool_],
    action: npt.NDArray[np.int64],
    cfg: ImitationConfig,
    seed: int,
    epochs: int,
) -> float:
    """Fit ``net`` to the expert's actions by cross-entropy of the masked logits (Adam,
    ``epochs`` passes of shuffled mini-batches; the sensing actions weighted by
    ``cfg.sense_weight``); returns the final training accuracy."""
    import torch

    from . import _core

    weight = None
    if cfg.sense_weight != 1:
        sensing = [bool(row[2]) for row in _core.action_table()]
        weight = torch.tensor([cfg.sense_weight if s else 1.0 for s in sensing])
    g = torch.Generator().manual_seed(int(seed))
    x = torch.from_numpy(obs)
    m = torch.from_numpy(mask)
    y = torch.from_numpy(action)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate)
    n = x.shape[0]
    for _ in range(epochs):
        perm = torch.randperm(n, generator=g)
        for i in range(0, n, cfg.batch_size):
            idx = perm[i : i + cfg.batch_size]
            logits = net(x[idx]).masked_fill(~m[idx], -1e9)
            loss = torch.nn.functional.cross_entropy(logits, y[idx], weight=weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        pred = net(x).masked_fill(~m, -1e9).argmax(dim=1)
        return float((pred == y).float().mean())


def to_weights(net: Any, cfg: ImitationConfig, meta: dict[str, Any]) -> MLPWeights:
    """The torch network as :class:`MLPWeights` (for the NumPy forward pass and the file)."""
    from torch import nn

    layers = [
        (m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
        for m in net
        if isinstance(m, nn.Linear)
    ]
    return MLPWeights(layers, {**meta, "activation": cfg.activation})


def train_dagger(
    cfg: ImitationConfig,
    meta: dict[str, Any] | None = None,
    log: Callable[[str], None] = print,
) -> tuple[MLPWeights, MLPWeights, list[RoundLog]]:
    """Behaviour cloning then DAgger (see the module docs). Returns the kept network (with
    ``meta`` and the recipe's settings in its metadata), the behaviour-cloning network (round
    0: imitation of the demonstrations alone) and the log of every round."""
    import torch

    cfg.check()
    torch.set_num_threads(1)
    ctx = mp.get_context("spawn" if os.name == "nt" else "forkserver")
    init = (cfg.env_id, dict(cfg.env_kwargs), cfg.expert_gain, cfg.expert_iterations)
    logs: list[RoundLog] = []
    probe = _make_env(cfg.env_id, cfg.env_kwargs)
    # The episode settings in full (a player refuses other episodes, hig_env.observer), and
    # what every input slot means (it refuses an env where one means another thing).
    episode = {k: getattr(probe.settings, k) for k in EPISODE_KWARGS if k != "scene"}
    base_meta = {
        **(meta or {}),
        "env_id": cfg.env_id,
        "env_kwargs": {**episode, **cfg.env_kwargs, "obs_mode": "flat"},
        "observation": observation_meaning(probe),
        "recipe": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
    }
    best: tuple[float, MLPWeights] | None = None
    with ctx.Pool(cfg.workers, initializer=_init_worker, initargs=init) as pool:
        t0 = time.perf_counter()
        data = collect(pool, episode_seeds(cfg.seed, 0, cfg.demo_episodes), None, True)
        collect_s = time.perf_counter() - t0
        obs = np.concatenate([d["obs"] for d in data])
        mask = np.concatenate([d["mask"] for d in data])
        act = np.concatenate([d["action"] for d in data])
        net = _network(obs.shape[1], mask.shape[1], cfg)
        val_seeds = episode_seeds(cfg.seed, -1, cfg.val_episodes)
        weights: MLPWeights | None = None
        for r in range(cfg.dagger_rounds + 1):
            if r > 0:
                t0 = time.perf_counter()
                new = collect(pool, episode_seeds(cfg.seed, r, cfg.dagger_episodes), weights, True)
                collect_s = time.perf_counter() - t0
                obs = np.concatenate([obs, *(d["obs"] for d in new)])
                mask = np.concatenate([mask, *(d["mask"] for d in new)])
                act = np.concatenate([act, *(d["action"] for d in new)])
            t0 = time.perf_counter()
            epochs = cfg.epochs if r == 0 else cfg.dagger_epochs
            acc = fit(net, obs, mask, act, cfg, seed=cfg.seed * 1000 + r, epochs=epochs)
            fit_s = time.perf_counter() - t0
            weights = to_weights(net, cfg, {**base_meta, "round": r})
            if r == 0:
                first = weights
            val = collect(pool, val_seeds, weights, False)
            entry = RoundLog(
                round=r,
                samples=int(obs.shape[0]),
                fit_seconds=fit_s,
                collect_seconds=collect_s,
                train_accuracy=acc,
                val_return=float(np.mean([v["return"] for v in val])),
                val_success=float(np.mean([v["success"] for v in val])),
                val_measurements=float(np.median([v["n_measurements"] for v in val])),
                val_ade=_mean([v["ade"] for v in val if v["success"]]),
            )
            logs.append(entry)
            log(
                f"round {r}: {entry.samples} samples, accuracy {acc:.3f}, validation return "
                f"{entry.val_return:.3f}, success {100 * entry.val_success:.1f} %, median "
                f"measurements {entry.val_measurements:g}, ADE {entry.val_ade:.3f} m "
                f"(collect {collect_s:.0f} s, fit {fit_s:.0f} s)"
            )
            if best is None or entry.val_return > best[0]:
                best = (entry.val_return, weights)
    assert best is not None
    kept = best[1]
    kept.meta["rounds"] = [asdict(x) for x in logs]
    first.meta["rounds"] = [asdict(logs[0])]
    return kept, first, logs


#: The seed of the held-out stage: :func:`episode_seeds` ``(HELDOUT_SEED, -1, n)`` gives
#: training-split episodes that no run with a seed below it plays in any stage.
HELDOUT_SEED = 12345


def evaluate_heldout(
    env_id: str,
    env_kwargs: dict[str, Any],
    policies: Sequence[MLPWeights | str | None],
    episodes: int = 150,
    expert_gain: str = "trajectory",
    expert_iterations: int = params.default("iterations"),
    workers: int = 2,
) -> list[dict[str, float]]:
    """Mean return, success rate, median measurements and mean ADE (over successful
    episodes) of each policy (None: the re-planning expert; ``"planner"``: the benchmark's
    planner of the expert's gain, which commits to a node) on ``episodes`` training-split
    episodes of the held-out stage (:data:`HELDOUT_SEED`), every policy on the same ones: the
    episodes on which recipe variants are compared without touching the test split."""
    seeds = episode_seeds(HELDOUT_SEED, -1, episodes)
    init = (env_id, dict(env_kwargs), expert_gain, expert_iterations)
    ctx = mp.get_context("spawn" if os.name == "nt" else "forkserver")
    out = []
    with ctx.Pool(workers, initializer=_init_worker, initargs=init) as pool:
        for weights in policies:
            if isinstance(weights, str):
                if weights != "planner":
                    raise InvalidArgumentError(f"policy must be 'planner', got {weights!r}")
                eps = list(pool.map(_play_planner, seeds, chunksize=1))
            else:
                eps = collect(pool, seeds, weights, False)
            out.append(
                {
                    "return": float(np.mean([e["return"] for e in eps])),
                    "success": float(np.mean([e["success"] for e in eps])),
                    "median_measurements": float(np.median([e["n_measurements"] for e in eps])),
                    "ade": _mean([e["ade"] for e in eps if e["success"]]),
                }
            )
    return out
