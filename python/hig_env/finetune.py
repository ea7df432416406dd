"""Reinforcement learning on top of imitation: PPO fine-tuning of an imitation policy.

The imitation recipe (:mod:`hig_env.imitation`) copies the planner; this module improves on the
copy with the env's own reward (the trajectory gain net of the cost per measurement).
:func:`finetune` runs a compact masked PPO (Schulman et al., 2017) in torch on the batched env
(:class:`hig_env.sb3.HigVecEnv`, ``obs_mode="flat"``, the imitation policy's env arguments):

1. **Actor from the imitation weights.** The actor is the imitation MLP itself
   (:class:`hig_env.mlp.MLPWeights`, its layers copied into a torch network of the same shape,
   in float64), so at step 0 its masked logits are those of the NumPy forward pass. Actions are
   sampled from the masked softmax of the logits (invalid actions get logit ``-1e9``).
2. **Critic pre-trained on the imitation policy's returns.** The critic has the actor's hidden
   layers as its starting point and a fresh linear head. Before any actor update the
   imitation policy plays ``value_warmup_steps`` env steps (at least one episode's length per
   env); the critic is fitted
   (``value_epochs`` passes, mean squared error) to the discounted return to go of every state
   whose episode ended within that rollout.
3. **PPO with an annealed KL term toward the imitation policy.** Every update collects
   ``n_steps`` steps from each of the ``n_envs`` envs, computes GAE(``gamma``, ``gae_lambda``)
   advantages (an episode cut by the time limit is bootstrapped with the critic's value of its
   last observation) and runs ``epochs`` passes of shuffled mini-batches of the loss

       L = L_clip(ratio, A, clip_range) + vf_coef * (V - R)^2 - ent_coef * H(pi)
           + beta(t) * KL(pi_imitation || pi),

   where ``beta(t) = kl_coef * max(0, 1 - t / (kl_anneal * timesteps))`` decays linearly to 0,
   the KL divergence taken over the valid actions of each visited state against the frozen
   initial actor. Gradients are clipped to ``max_grad_norm``.

After the critic's warm-up and every ``eval_every`` updates the deterministic policy (argmax
of the masked logits, the NumPy forward pass) plays ``val_episodes`` training-split episodes of
a stage of their own (:func:`hig_env.imitation.episode_seeds` stage :data:`VAL_STAGE`), in
``workers`` processes; the network with the best mean return is kept, the imitation policy
itself (update 0) included. Every random draw comes from ``seed`` (torch's generator, the env
batch's seeds, the validation episodes), so a run is reproducible on the same machine.
"""

from __future__ import annotations

import copy
import multiprocessing as mp
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import InvalidArgumentError, SyntheticDataWarning
from .mlp import MLPWeights

__all__ = [
    "VAL_STAGE",
    "FinetuneConfig",
    "UpdateLog",
    "actor_from_weights",
    "finetune",
    "weights_from_actor",
]

#: The stage (:func:`hig_env.imitation.episode_seeds`) of the fine-tuning's validation
#: episodes: a stage the imitation recipe never plays.
VAL_STAGE = 1000
#: The logit of an invalid action.
_MASKED = -1e9


@dataclass
class FinetuneConfig:
    """The fine-tuning's settings (``baselines/configs/dagger-ppo.yml`` holds the documented
    ones). The env id and arguments default to the imitation policy's."""

    #: Env steps of PPO (after the critic's warm-up, which adds ``value_warmup_steps``).
    timesteps: int = 100_000
    n_envs: int = 16
    #: Steps per env per update.
    n_steps: int = 128
    epochs: int = 4
    batch_size: int = 512
    learning_rate: float = 3e-5
    critic_learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    vf_coef: float = 0.5
    ent_coef: float = 0.0
    #: Weight of KL(imitation || policy) at step 0 and the fraction of ``timesteps`` over
    #: which it decays linearly to 0.
    kl_coef: float = 1.0
    kl_anneal: float = 0.5
    max_grad_norm: float = 0.5
    value_warmup_steps: int = 16_000
    value_epochs: int = 10
    val_episodes: int = 60
    #: Updates between validations.
    eval_every: int = 10
    seed: int = 0
    workers: int = 2
    #: Env arguments laid over the imitation policy's (the split is always ``"train"``).
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def check(self) -> None:
        """Raise :class:`InvalidArgumentError` naming the first bad field."""
        positive = ("timesteps", "n_envs", "n_steps", "epochs", "batch_size", "value_epochs")
        for name in (*positive, "val_episodes", "eval_every", "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise InvalidArgumentError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("value_warmup_steps", "seed"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InvalidArgumentError(f"{name} must be an integer >= 0, got {v!r}")
        for name, lo, hi in (
            ("learning_rate", 0.0, 1.0),
            ("critic_learning_rate", 0.0, 1.0),
            ("clip_range", 0.0, 1.0),
            ("max_grad_norm", 0.0, 1e6),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo < v < hi:
                raise InvalidArgumentError(
                    f"{name} must be a number in ({lo:g}, {hi:g}), got {v!r}"
                )
        for name, lo, hi in (
            ("gamma", 0.0, 1.0),
            ("gae_lambda", 0.0, 1.0),
            ("kl_anneal", 0.0, 1.0),
            ("vf_coef", 0.0, 1e6),
            ("ent_coef", 0.0, 1e6),
            ("kl_coef", 0.0, 1e6),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise InvalidArgumentError(
                    f"{name} must be a number in [{lo:g}, {hi:g}], got {v!r}"
                )
        if not isinstance(self.env_kwargs, dict):
            raise InvalidArgumentError(f"env_kwargs must be a mapping, got {self.env_kwargs!r}")


@dataclass
class UpdateLog:
    """One validation: the update it follows, the env steps so far and the validation."""

    update: int
    env_steps: int
    seconds: float
    kl_weight: float
    approx_kl: float
    val_return: float
    val_success: float
    val_measurements: float
    val_ade: float


# ---- the networks --------------------------------------------------------------------------


def _activation(weights: MLPWeights) -> Any:
    from torch import nn

    return nn.Tanh() if weights.activation == "tanh" else nn.ReLU()


def actor_from_weights(weights: MLPWeights) -> Any:
    """A float64 torch ``nn.Sequential`` computing exactly the logits of ``weights``."""
    import torch
    from torch import nn

    mods: list[Any] = []
    for k, (w, b) in enumerate(weights.layers):
        lin = nn.Linear(w.shape[1], w.shape[0], dtype=torch.float64)
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(np.asarray(w, np.float64)))
            lin.bias.copy_(torch.from_numpy(np.asarray(b, np.float64)))
        mods.append(lin)
        if k < len(weights.layers) - 1:
            mods.append(_activation(weights))
    return nn.Sequential(*mods)


def _critic_from_actor(actor: Any) -> Any:
    """The actor's hidden layers (a copy) and a fresh linear head of one output, zero-init."""
    import torch
    from torch import nn

    body = copy.deepcopy(list(actor)[:-1])
    width = list(actor)[-1].in_features
    head = nn.Linear(width, 1, dtype=torch.float64)
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()
    return nn.Sequential(*body, head)


def weights_from_actor(actor: Any, meta: dict[str, Any]) -> MLPWeights:
    """The torch actor as :class:`MLPWeights` with ``meta``."""
    from torch import nn

    layers = [
        (m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
        for m in actor
        if isinstance(m, nn.Linear)
    ]
    act = "tanh" if any(isinstance(m, nn.Tanh) for m in actor) else "relu"
    return MLPWeights(layers, {**meta, "activation": act})


# ---- rollouts ------------------------------------------------------------------------------


@dataclass
class _Rollout:
    """``T`` steps of ``N`` envs (arrays of shape ``(T, N, ...)``)."""

    obs: Any
    mask: Any
    action: Any
    logp: Any
    value: Any
    reward: Any
    done: Any
    last_value: Any
    episodes: list[dict[str, Any]]


class _Collector:
    """The env batch and its current observation; :meth:`run` plays the actor."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], n_envs: int, seed: int) -> None:
        from .sb3 import HigVecEnv

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntheticDataWarning)
            self.venv = HigVecEnv(
                n_envs, env_id=env_id, **{**env_kwargs, "split": "train", "obs_mode": "flat"}
            )
        self.venv.seed(seed)
        self.obs = np.asarray(self.venv.reset(), dtype=np.float64)
        self.mask = self._masks()
        self.steps = 0
        #: The longest episode (the time limit, the batch's episode length without one).
        spec = self.venv.spec
        limit = spec.max_episode_steps if spec is not None else None
        self.episode_steps = int(limit or self.venv._vec.model.t_len)

    def _masks(self) -> npt.NDArray[np.bool_]:
        return np.asarray(self.venv.env_method("action_masks"), dtype=bool)

    def run(self, actor: Any, critic: Any, n_steps: int, gen: Any, gamma: float) -> _Rollout:
        import torch

        n = self.venv.num_envs
        shape = (n_steps, n)
        obs = np.zeros((*shape, self.obs.shape[1]))
        mask = np.zeros((*shape, self.mask.shape[1]), dtype=bool)
        action = np.zeros(shape, dtype=np.int64)
        logp, value, reward = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        done = np.zeros(shape, dtype=bool)
        episodes: list[dict[str, Any]] = []
        for t in range(n_steps):
            x = torch.from_numpy(self.obs)
            m = torch.from_numpy(self.mask)
            with torch.no_grad():
                logits = actor(x).masked_fill(~m, _MASKED)
                lp = torch.log_softmax(logits, dim=1)
                a = torch.multinomial(lp.exp(), 1, generator=gen).squeeze(1)
                v = critic(x).squeeze(1)
            obs[t], mask[t] = self.obs, self.mask
            action[t] = a.numpy()
            logp[t] = lp.gather(1, a[:, None]).squeeze(1).numpy()
            value[t] = v.numpy()
            nxt, r, d, infos = self.venv.step(action[t])
            r = np.asarray(r, dtype=np.float64).copy()
            for i in np.flatnonzero(d):
                info = infos[i]
                if info.get("TimeLimit.truncated"):
                    last = torch.from_numpy(np.asarray(info["terminal_observation"], np.float64))
                    with torch.no_grad():
                        r[i] += gamma * float(critic(last[None]).squeeze())
                episodes.append(
                    {
                        "success": bool(info["success"]),
                        "n_measurements": int(info["n_measurements"]),
                    }
                )
            reward[t], done[t] = r, d
            self.obs = np.asarray(nxt, dtype=np.float64)
            self.mask = self._masks()
        self.steps += n_steps * n
        with torch.no_grad():
            last_value = critic(torch.from_numpy(self.obs)).squeeze(1).numpy()
        return _Rollout(obs, mask, action, logp, value, reward, done, last_value, episodes)

    def close(self) -> None:
        self.venv.close()


def _gae(ro: _Rollout, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """The GAE advantages and the returns (advantage + value) of a rollout."""
    adv = np.zeros_like(ro.reward)
    last = np.zeros(ro.reward.shape[1])
    for t in reversed(range(ro.reward.shape[0])):
        nxt = ro.last_value if t == ro.reward.shape[0] - 1 else ro.value[t + 1]
        live = 1.0 - ro.done[t]
        delta = ro.reward[t] + gamma * nxt * live - ro.value[t]
        last = delta + gamma * lam * live * last
        adv[t] = last
    return adv, adv + ro.value


def _returns_to_go(ro: _Rollout, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """The discounted return to go of every step and whether its episode ended in the
    rollout (the steps after an env's last episode end have no known return)."""
    ret = np.zeros_like(ro.reward)
    known = np.zeros(ro.reward.shape, dtype=bool)
    acc = np.zeros(ro.reward.shape[1])
    ended = np.zeros(ro.reward.shape[1], dtype=bool)
    for t in reversed(range(ro.reward.shape[0])):
        acc = np.where(ro.done[t], 0.0, acc)
        ended |= ro.done[t]
        acc = ro.reward[t] + gamma * acc
        ret[t], known[t] = acc, ended
    return ret, known


# ---- validation ----------------------------------------------------------------------------


def _validate(pool: Any, seeds: list[int], weights: MLPWeights) -> dict[str, float]:
    from .imitation import collect

    eps = collect(pool, seeds, weights, False)
    ade = [e["ade"] for e in eps if e["success"]]
    return {
        "return": float(np.mean([e["return"] for e in eps])),
        "success": float(np.mean([e["success"] for e in eps])),
        "measurements": float(np.median([e["n_measurements"] for e in eps])),
        "ade": float(np.mean(ade)) if ade else float("nan"),
    }


# ---- the fine-tuning -----------------------------------------------------------------------


def finetune(
    init: MLPWeights,
    cfg: FinetuneConfig,
    meta: dict[str, Any] | None = None,
    log: Callable[[str], None] = print,
) -> tuple[MLPWeights, MLPWeights, list[UpdateLog]]:
    """Fine-tune the imitation policy ``init`` (see the module docs). Returns the kept network
    (its metadata: ``init``'s env id, env arguments, observation meaning and recipe, with
    ``meta``, the settings under ``"finetune"`` and the validations under ``"updates"``), the
    network after the last update and the log of every validation."""
    import torch

    from .imitation import _init_worker, episode_seeds

    cfg.check()
    env_id = init.meta.get("env_id")
    if not isinstance(env_id, str):
        raise InvalidArgumentError("the imitation policy's metadata names no env_id")
    trained = {k: v for k, v in (init.meta.get("env_kwargs") or {}).items() if k != "obs_mode"}
    env_kwargs = {**trained, **cfg.env_kwargs}
    recipe = init.meta.get("recipe") or {}
    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    actor = actor_from_weights(init)
    reference = copy.deepcopy(actor).requires_grad_(False)
    critic = _critic_from_actor(actor)
    env_seed = int(np.random.SeedSequence([cfg.seed, 7919, 2000]).generate_state(1)[0])
    collector = _Collector(env_id, env_kwargs, cfg.n_envs, env_seed)
    if collector.obs.shape[1] != init.obs_len:
        raise InvalidArgumentError(
            f"the imitation policy takes observations of length {init.obs_len}, the env gives "
            f"{collector.obs.shape[1]}"
        )
    base_meta = {
        **init.meta,
        **(meta or {}),
        "env_id": env_id,
        "env_kwargs": {**(init.meta.get("env_kwargs") or {}), **cfg.env_kwargs, "obs_mode": "flat"},
        "finetune": asdict(cfg),
        "init_policy": {k: init.meta.get(k) for k in ("command", "seed", "commit", "round")},
    }
    base_meta.pop("rounds", None)
    val_seeds = episode_seeds(cfg.seed, VAL_STAGE, cfg.val_episodes)
    pool_init = (
        env_id,
        env_kwargs,
        recipe.get("expert_gain", "trajectory"),
        int(recipe.get("expert_iterations", 0)),
    )
    ctx = mp.get_context("spawn" if os.name == "nt" else "forkserver")
    logs: list[UpdateLog] = []
    t_start = time.perf_counter()
    n_batch = cfg.n_envs * cfg.n_steps
    n_updates = max(1, -(-cfg.timesteps // n_batch))
    opt = torch.optim.Adam(
        [
            {"params": actor.parameters(), "lr": cfg.learning_rate},
            {"params": critic.parameters(), "lr": cfg.critic_learning_rate},
        ]
    )
    try:
        with ctx.Pool(cfg.workers, initializer=_init_worker, initargs=pool_init) as pool:
            _warm_up_critic(collector, actor, critic, cfg, gen, log)

            def validate(update: int, beta: float, kl: float) -> MLPWeights:
                w = weights_from_actor(actor, {**base_meta, "update": update})
                v = _validate(pool, val_seeds, w)
                entry = UpdateLog(
                    update=update,
                    env_steps=collector.steps,
                    seconds=time.perf_counter() - t_start,
                    kl_weight=beta,
                    approx_kl=kl,
                    val_return=v["return"],
                    val_success=v["success"],
                    val_measurements=v["measurements"],
                    val_ade=v["ade"],
                )
                logs.append(entry)
                log(
                    f"update {update} ({entry.env_steps} env steps, {entry.seconds:.0f} s): "
                    f"KL weight {beta:.3f}, KL {kl:.4f}, validation return {v['return']:.3f}, "
                    f"success {100 * v['success']:.1f} %, median measurements "
                    f"{v['measurements']:g}, ADE {v['ade']:.3f} m"
                )
                return w

            first = validate(0, cfg.kl_coef, 0.0)
            best = (logs[-1].val_return, first)
            ppo_steps = 0
            for u in range(1, n_updates + 1):
                beta = cfg.kl_coef * max(0.0, 1.0 - ppo_steps / (cfg.kl_anneal * cfg.timesteps))
                if cfg.kl_anneal == 0:
                    beta = 0.0
                ro = collector.run(actor, critic, cfg.n_steps, gen, cfg.gamma)
                ppo_steps += n_batch
                kl = _ppo_update(actor, critic, reference, opt, ro, cfg, beta, gen)
                if u % cfg.eval_every == 0 or u == n_updates:
                    last = validate(u, beta, kl)
                    if logs[-1].val_return > best[0]:
                        best = (logs[-1].val_return, last)
    finally:
        collector.close()
    kept = best[1]
    for w in (kept, last):
        w.meta["updates"] = [asdict(x) for x in logs]
        w.meta["env_steps"] = collector.steps
    return kept, last, logs


def _warm_up_critic(
    collector: _Collector,
    actor: Any,
    critic: Any,
    cfg: FinetuneConfig,
    gen: Any,
    log: Callable[[str], None],
) -> None:
    """Fit the critic to the returns to go of the imitation policy's own rollout."""
    import torch

    if cfg.value_warmup_steps == 0:
        return
    # At least one episode's length per env, so every env ends an episode.
    steps = max(-(-cfg.value_warmup_steps // cfg.n_envs), collector.episode_steps)
    ro = collector.run(actor, critic, steps, gen, cfg.gamma)
    ret, known = _returns_to_go(ro, cfg.gamma)
    x = torch.from_numpy(ro.obs[known])
    y = torch.from_numpy(ret[known])
    opt = torch.optim.Adam(critic.parameters(), lr=cfg.critic_learning_rate)
    n = x.shape[0]
    for _ in range(cfg.value_epochs):
        perm = torch.randperm(n, generator=gen)
        for i in range(0, n, cfg.batch_size):
            idx = perm[i : i + cfg.batch_size]
            loss = torch.nn.functional.mse_loss(critic(x[idx]).squeeze(1), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        pred = critic(x).squeeze(1)
        var = float(torch.var(y)) if n > 1 else 0.0
        explained = 1.0 - float(torch.var(y - pred)) / var if var > 0 else float("nan")
    log(
        f"critic warm-up: {ro.reward.size} steps of the imitation policy, {n} with a known "
        f"return, {len(ro.episodes)} episodes, explained variance {explained:.3f}"
    )


def _ppo_update(
    actor: Any,
    critic: Any,
    reference: Any,
    opt: Any,
    ro: _Rollout,
    cfg: FinetuneConfig,
    beta: float,
    gen: Any,
) -> float:
    """``cfg.epochs`` passes of the clipped PPO loss with the KL term; returns the mean
    approximate KL divergence (old policy || new) of the last pass."""
    import torch

    adv, ret = _gae(ro, cfg.gamma, cfg.gae_lambda)
    x = torch.from_numpy(ro.obs.reshape(-1, ro.obs.shape[-1]))
    m = torch.from_numpy(ro.mask.reshape(-1, ro.mask.shape[-1]))
    a = torch.from_numpy(ro.action.reshape(-1))
    old_logp = torch.from_numpy(ro.logp.reshape(-1))
    advantage = torch.from_numpy(adv.reshape(-1))
    target = torch.from_numpy(ret.reshape(-1))
    with torch.no_grad():
        ref_logp = torch.log_softmax(reference(x).masked_fill(~m, _MASKED), dim=1)
    n = x.shape[0]
    params = [*actor.parameters(), *critic.parameters()]
    approx_kl = 0.0
    for _ in range(cfg.epochs):
        perm = torch.randperm(n, generator=gen)
        kls = []
        for i in range(0, n, cfg.batch_size):
            idx = perm[i : i + cfg.batch_size]
            lp_all = torch.log_softmax(actor(x[idx]).masked_fill(~m[idx], _MASKED), dim=1)
            lp = lp_all.gather(1, a[idx, None]).squeeze(1)
            adv_b = advantage[idx]
            if adv_b.numel() > 1:
                adv_b = (adv_b - adv_b.mean()) / (adv_b.std() + 1e-8)
            ratio = torch.exp(lp - old_logp[idx])
            clipped = torch.clamp(ratio, 1 - cfg.clip_range, 1 + cfg.clip_range)
            pg = -torch.min(ratio * adv_b, clipped * adv_b).mean()
            vf = torch.nn.functional.mse_loss(critic(x[idx]).squeeze(1), target[idx])
            p = lp_all.exp()
            entropy = -(p * lp_all).sum(dim=1).mean()
            ref = ref_logp[idx]
            kl_ref = (ref.exp() * (ref - lp_all)).sum(dim=1).mean()
            loss = pg + cfg.vf_coef * vf - cfg.ent_coef * entropy + beta * kl_ref
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            opt.step()
            with torch.no_grad():
                kls.append(float(((ratio - 1) - (lp - old_logp[idx])).mean()))
        approx_kl = float(np.mean(kls))
    return approx_kl
