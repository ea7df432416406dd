"""Train a learned policy on a hig-env tracking env: the imitation recipe (``--algo dagger``,
behaviour cloning of the planner then DAgger, the documented default) or a stable-baselines3
agent.

    python baselines/train.py --algo dagger --env HomotopicTracking-ATC-v0 --seed 0 \\
        --out runs/dagger-atc-s0

writes ``policy.npz`` (a NumPy MLP, :mod:`hig_env.mlp`, with its provenance), ``config.yml``
and ``rounds.json``; ``python -m hig_env bench --model runs/dagger-atc-s0/policy.npz`` plays it.

    python baselines/train.py --algo dagger-ppo --env HomotopicTracking-ATC-v0 --seed 0 \\
        --init runs/dagger-atc-s0/policy.npz --out runs/dagger-ppo-atc-s0

fine-tunes that imitation policy with PPO (:mod:`hig_env.finetune`, ``configs/dagger-ppo.yml``)
and writes ``policy.npz``, ``last.npz``, ``config.yml`` and ``updates.json``; without
``--init`` it first trains the imitation recipe into ``<out>/imitation/``.

    python baselines/train.py --algo ppo --env HomotopicTracking-Sim3-v0 --timesteps 200000 \\
        --config baselines/configs/ppo.yml --seed 0 --out runs/ppo-sim3

Hyperparameters come from an rl-baselines3-zoo style YAML file (one per algorithm, keyed by
env id, with a ``default`` entry; see ``baselines/configs/ppo.yml``). Training envs replay the
training split, are seeded (env ``i`` of the batch gets ``seed + i``) and Monitor-wrapped with
the env's end-of-episode metrics as info keywords; ``EvalCallback`` evaluates the
deterministic policy on ``--eval-episodes`` training-split episodes with other seeds every
``--eval-freq`` env steps (the test split is kept for ``baselines/evaluate.py``), and
``CheckpointCallback`` saves every ``--save-freq`` env steps. The vectorised env is the env's
own batched stable-baselines3 adapter (:class:`hig_env.sb3.HigVecEnv`, one Rust batch) unless
``--vec-env dummy`` or ``subproc`` asks for SB3's own. ``--env-kwargs obs_mode=flat`` trains on
the env's flat observation with ``MlpPolicy`` (the Dict observation takes
``MultiInputPolicy``).

Writes into ``--out``: ``final_model.zip``, ``best_model.zip``, ``evaluations.npz``,
``checkpoints/``, ``train.monitor.csv`` (or ``monitor/`` for dummy/subproc),
``config.yml`` (the resolved hyperparameters and the command), ``vecnormalize.pkl`` when
``normalize`` is on, and ``learning_curve.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import hig_env  # noqa: F401 - registers the env ids
from hig_env.bench import EPISODE_METRICS
from hig_env.cli_types import key_value_pairs
from hig_env.errors import SyntheticDataWarning
from hig_env.provenance import git_commit
from hig_env.training_curve import TrainingProgress, plot_training_curve

ALGOS = ("dagger", "dagger-ppo", "ppo", "dqn", "a2c", "maskable-ppo")
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
#: Keys of a YAML entry that are not arguments of the algorithm.
SPECIAL_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "policy_kwargs")


def algo_class(algo: str) -> Any:
    """The SB3 class of ``algo``."""
    if algo == "maskable-ppo":
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    import stable_baselines3 as sb3

    try:
        return {"ppo": sb3.PPO, "dqn": sb3.DQN, "a2c": sb3.A2C}[algo]
    except KeyError:
        raise SystemExit(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}") from None


def load_hyperparams(path: str | os.PathLike[str], env_id: str) -> dict[str, Any]:
    """The ``default`` entry of the YAML file with the ``env_id`` entry laid over it."""
    with open(path) as f:
        conf = yaml.safe_load(f) or {}
    if not isinstance(conf, dict):
        raise SystemExit(f"{path}: expected a mapping of env ids to hyperparameters")
    key = env_id.split(":")[-1]
    if "default" not in conf and key not in conf:
        raise SystemExit(f"{path}: no entry for {key!r} and no 'default' entry")
    hp = dict(conf.get("default") or {})
    own = dict(conf.get(key) or {})
    if "env_kwargs" in own and "env_kwargs" in hp:
        own["env_kwargs"] = {**(hp["env_kwargs"] or {}), **(own["env_kwargs"] or {})}
    hp.update(own)
    return hp


def linear_schedule(start: float) -> Any:
    """``lin_<x>``: the value decays linearly from x (start of training) to 0."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * start

    return schedule


def _eval_dict(text: str) -> Any:
    """Evaluate an rl-zoo ``"dict(...)"`` string (only ``dict`` and ``torch.nn`` are known)."""
    import torch.nn as nn

    return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307


def algo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The algorithm's keyword arguments: everything but :data:`SPECIAL_KEYS`, schedules
    resolved, ``policy_kwargs`` evaluated."""
    out: dict[str, Any] = {}
    for k, v in hp.items():
        if k in SPECIAL_KEYS:
            continue
        if isinstance(v, str) and v.startswith("lin_"):
            v = linear_schedule(float(v[4:]))
        out[k] = v
    pk = hp.get("policy_kwargs")
    if pk:
        out["policy_kwargs"] = _eval_dict(pk) if isinstance(pk, str) else dict(pk)
    return out


def make_vec(
    env_id: str,
    n_envs: int,
    seed: int,
    vec_env: str,
    env_kwargs: dict[str, Any],
    monitor: Path,
    split: str = "train",
) -> Any:
    """``n_envs`` Monitor-wrapped, seeded envs of ``env_id`` on ``split``."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    kwargs = {**env_kwargs, "split": split}
    if vec_env == "native":
        from hig_env.sb3 import HigVecEnv

        venv = VecMonitor(
            HigVecEnv(n_envs, env_id=env_id.split(":")[-1], **kwargs),
            filename=os.fspath(monitor),
            info_keywords=EPISODE_METRICS,
        )
        venv.seed(seed)
        return venv
    gym_id = env_id if ":" in env_id else f"hig_env:{env_id}"
    monitor.mkdir(parents=True, exist_ok=True)
    return make_vec_env(
        gym_id,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=kwargs,
        monitor_dir=os.fspath(monitor),
        monitor_kwargs={"info_keywords": EPISODE_METRICS},
        vec_env_cls=SubprocVecEnv if vec_env == "subproc" else DummyVecEnv,
    )


def _normalize_kwargs(value: Any) -> dict[str, Any] | None:
    if value in (None, False):
        return None
    if value is True:
        return {}
    if isinstance(value, str):
        return dict(_eval_dict(value))
    return dict(value)


def train(
    algo: str,
    env_id: str,
    timesteps: int | None = None,
    config: str | os.PathLike[str] | None = None,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    vec_env: str = "native",
    n_envs: int | None = None,
    eval_freq: int = 10_000,
    eval_episodes: int = 20,
    save_freq: int = 50_000,
    tensorboard: bool = False,
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    device: str = "cpu",
    verbose: int = 1,
    command: str | None = None,
) -> Path:
    """Train and save; returns the output folder (see the module docstring)."""
    from stable_baselines3.common.utils import set_random_seed

    cls = algo_class(algo)
    config = Path(config) if config else CONFIG_DIR / f"{algo}.yml"
    hp = resolve_hyperparams(config, env_id, hyperparams, env_kwargs, n_envs, timesteps)
    n_envs_ = int(hp.get("n_envs", 1))
    total = int(float(hp.get("n_timesteps", 1e5)))
    ekw = dict(hp.get("env_kwargs") or {})
    scene = env_id.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    out_dir = Path(out) if out else Path("runs") / f"{algo}-{scene.lower()}-s{seed}"
    out_dir.mkdir(parents=True, exist_ok=True)

    set_random_seed(seed)
    norm = _normalize_kwargs(hp.get("normalize"))
    venv, eval_venv = training_envs(
        env_id, n_envs_, seed, vec_env, ekw, out_dir, eval_episodes, norm
    )
    tb = None
    if tensorboard:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise SystemExit("--tensorboard needs the tensorboard package installed") from None
        tb = os.fspath(out_dir / "tb")
    hp["policy"] = policy_name(hp, ekw)
    model = cls(
        hp["policy"],
        venv,
        seed=seed,
        device=device,
        verbose=verbose,
        tensorboard_log=tb,
        **algo_kwargs(hp),
    )
    callbacks = training_callbacks(
        algo, eval_venv, out_dir, n_envs_, eval_freq, eval_episodes, save_freq, norm, verbose
    )
    resolved = {
        "algo": algo,
        "env_id": env_id,
        "seed": seed,
        "vec_env": vec_env,
        "eval_freq": eval_freq,
        "eval_episodes": eval_episodes,
        "save_freq": save_freq,
        "config_file": os.fspath(config),
        "command": command,
        "hyperparams": {**hp, "n_timesteps": total, "n_envs": n_envs_},
        "env_kwargs": ekw,
    }
    (out_dir / "config.yml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=False)
    elapsed = time.perf_counter() - t0
    model.save(out_dir / "final_model.zip")
    if norm is not None:
        venv.save(os.fspath(out_dir / "vecnormalize.pkl"))
    venv.close()
    eval_venv.close()
    timing = {"timesteps": int(model.num_timesteps), "seconds": elapsed}
    timing["steps_per_second"] = timing["timesteps"] / max(elapsed, 1e-9)
    (out_dir / "timing.json").write_text(json.dumps(timing, indent=2) + "\n")
    plot_learning_curve(out_dir, title=f"{algo.upper()} on {env_id}")
    if verbose:
        print(
            f"trained {algo} on {env_id}: {timing['timesteps']} steps in {elapsed:.0f} s "
            f"({timing['steps_per_second']:.0f} steps/s); outputs in {out_dir.resolve()}/"
        )
    return out_dir


def resolve_hyperparams(
    config: Path,
    env_id: str,
    hyperparams: dict[str, Any] | None,
    env_kwargs: dict[str, Any] | None,
    n_envs: int | None,
    timesteps: int | None,
) -> dict[str, Any]:
    """The hyperparameters of ``env_id`` in ``config`` with the command line's overrides."""
    hp = load_hyperparams(config, env_id)
    hp.update(hyperparams or {})
    if env_kwargs:
        hp["env_kwargs"] = {**(hp.get("env_kwargs") or {}), **env_kwargs}
    if n_envs is not None:
        hp["n_envs"] = n_envs
    if timesteps is not None:
        hp["n_timesteps"] = timesteps
    return hp


def training_envs(
    env_id: str,
    n_envs: int,
    seed: int,
    vec_env: str,
    env_kwargs: dict[str, Any],
    out_dir: Path,
    eval_episodes: int,
    norm: dict[str, Any] | None,
) -> tuple[Any, Any]:
    """The training envs and the evaluation envs (training split, seeds from ``seed +
    10000``), both ``VecNormalize``-wrapped when ``norm`` is given (the evaluation's frozen)."""
    from stable_baselines3.common.vec_env import VecNormalize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        venv = make_vec(env_id, n_envs, seed, vec_env, env_kwargs, out_dir / "train")
        n_eval_envs = max(1, min(n_envs, eval_episodes))
        eval_venv = make_vec(
            env_id, n_eval_envs, seed + 10_000, vec_env, env_kwargs, out_dir / "eval", split="train"
        )
    if norm is not None:
        venv = VecNormalize(venv, **norm)
        eval_venv = VecNormalize(
            eval_venv,
            training=False,
            norm_reward=False,
            **{k: v for k, v in norm.items() if k not in ("training", "norm_reward")},
        )
    return venv, eval_venv


def policy_name(hp: dict[str, Any], env_kwargs: dict[str, Any]) -> str:
    """SB3's policy class name: a Dict observation takes ``MultiInputPolicy``, the flat one
    (``obs_mode="flat"``) a plain ``MlpPolicy``, whatever the YAML's default entry says."""
    flat = env_kwargs.get("obs_mode") == "flat"
    policy = str(hp.get("policy", "MlpPolicy" if flat else "MultiInputPolicy"))
    if flat and policy == "MultiInputPolicy":
        policy = "MlpPolicy"
    return policy


def training_callbacks(
    algo: str,
    eval_venv: Any,
    out_dir: Path,
    n_envs: int,
    eval_freq: int,
    eval_episodes: int,
    save_freq: int,
    norm: dict[str, Any] | None,
    verbose: int,
) -> Any:
    """The evaluation callback (masked for ``maskable-ppo``) every ``eval_freq`` env steps and
    the checkpoint callback every ``save_freq`` env steps."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback

    if algo == "maskable-ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as EvalCb
    else:
        EvalCb = EvalCallback  # noqa: N806
    return CallbackList(
        [
            EvalCb(
                eval_venv,
                n_eval_episodes=eval_episodes,
                eval_freq=max(eval_freq // n_envs, 1),
                log_path=os.fspath(out_dir),
                best_model_save_path=os.fspath(out_dir),
                deterministic=True,
                verbose=verbose,
            ),
            CheckpointCallback(
                save_freq=max(save_freq // n_envs, 1),
                save_path=os.fspath(out_dir / "checkpoints"),
                name_prefix=algo,
                save_vecnormalize=norm is not None,
            ),
        ]
    )


def train_imitation(
    env_id: str,
    config: str | os.PathLike[str] | None = None,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
) -> Path:
    """The recipe of ``configs/dagger.yml`` (:func:`hig_env.imitation.train_dagger`): writes
    ``policy.npz`` (the NumPy MLP with its provenance), ``bc.npz`` (the behaviour-cloning
    network of round 0), ``config.yml`` and ``rounds.json`` (the log of every round) into
    ``out``."""
    from hig_env.imitation import ImitationConfig, train_dagger
    from hig_env.mlp import save_weights

    config = Path(config) if config else CONFIG_DIR / "dagger.yml"
    hp = load_hyperparams(config, env_id)
    hp.update(hyperparams or {})
    ekw = {**(hp.pop("env_kwargs", None) or {}), **(env_kwargs or {})}
    if "net_arch" in hp:
        hp["net_arch"] = tuple(hp["net_arch"])
    cfg = ImitationConfig(env_id=env_id, env_kwargs=ekw, seed=seed, **hp)
    scene = env_id.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    out_dir = Path(out) if out else Path("runs") / f"dagger-{scene.lower()}-s{seed}"
    if (out_dir / "policy.npz").exists():
        raise SystemExit(f"{out_dir / 'policy.npz'} exists; pick another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        probe = gym.make(env_id, **ekw).unwrapped
    meta = {
        "command": command,
        "seed": seed,
        "commit": git_commit(Path(__file__).resolve().parent.parent),
        "data": probe.data_source,
        "config_file": os.fspath(config),
    }
    t0 = time.perf_counter()
    weights, cloned, logs = train_dagger(cfg, meta=meta)
    elapsed = time.perf_counter() - t0
    weights.meta["train_seconds"] = elapsed
    save_weights(out_dir / "policy.npz", weights)
    save_weights(out_dir / "bc.npz", cloned)
    resolved = {
        "algo": "dagger",
        "env_id": env_id,
        "seed": seed,
        "config_file": os.fspath(config),
        "command": command,
        "hyperparams": {k: v for k, v in weights.meta["recipe"].items() if k != "env_kwargs"},
        "env_kwargs": ekw,
    }
    (out_dir / "config.yml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    rounds = [dict(vars(x)) for x in logs]
    (out_dir / "rounds.json").write_text(
        json.dumps({"seconds": elapsed, "rounds": rounds}, indent=2) + "\n"
    )
    print(f"trained dagger on {env_id} in {elapsed:.0f} s; outputs in {out_dir.resolve()}/")
    return out_dir


def train_finetune(
    env_id: str,
    init: str | os.PathLike[str] | None,
    config: str | os.PathLike[str] | None = None,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
) -> Path:
    """PPO fine-tuning of an imitation policy (``configs/dagger-ppo.yml``,
    :func:`hig_env.finetune.finetune`): writes ``policy.npz`` (the kept network), ``last.npz``
    (the network after the last update), ``config.yml`` and ``updates.json`` (every
    validation, the env steps and seconds) into ``out``. ``init`` is the imitation policy's
    file; None trains the recipe of ``configs/dagger.yml`` first, with the same seed, into
    ``<out>/imitation/``."""
    from dataclasses import asdict

    from hig_env.finetune import FinetuneConfig, finetune
    from hig_env.mlp import load_weights, save_weights

    config = Path(config) if config else CONFIG_DIR / "dagger-ppo.yml"
    hp = load_hyperparams(config, env_id)
    hp.update(hyperparams or {})
    ekw = {**(hp.pop("env_kwargs", None) or {}), **(env_kwargs or {})}
    unknown = sorted(set(hp) - set(FinetuneConfig.__dataclass_fields__))
    if unknown:
        raise SystemExit(f"{config}: unknown fine-tuning settings {', '.join(unknown)}")
    for k, v in hp.items():
        # YAML reads 1e-4 (no dot) as a string: such a value of a float setting is a float.
        if FinetuneConfig.__dataclass_fields__[k].type == "float" and isinstance(v, str):
            try:
                hp[k] = float(v)
            except ValueError:
                raise SystemExit(f"{k} must be a number, got {v!r}") from None
    cfg = FinetuneConfig(seed=seed, env_kwargs=ekw, **hp)
    scene = env_id.split(":")[-1].removeprefix("HomotopicTracking-").removesuffix("-v0")
    out_dir = Path(out) if out else Path("runs") / f"dagger-ppo-{scene.lower()}-s{seed}"
    if (out_dir / "policy.npz").exists():
        raise SystemExit(f"{out_dir / 'policy.npz'} exists; pick another --out")
    t0 = time.perf_counter()
    if init is None:
        init = train_imitation(env_id, seed=seed, out=out_dir / "imitation", command=command)
        init = Path(init) / "policy.npz"
    weights = load_weights(init)
    if weights.meta.get("env_id") != env_id.split(":")[-1]:
        raise SystemExit(
            f"{init} was trained on {weights.meta.get('env_id')!r}, not {env_id.split(':')[-1]!r}"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = {
        "command": command,
        "seed": seed,
        "commit": git_commit(Path(__file__).resolve().parent.parent),
        "config_file": os.fspath(config),
        "init_file": os.fspath(init),
    }
    t1, cpu1 = time.perf_counter(), time.process_time()
    kept, last, logs = finetune(weights, cfg, meta=meta)
    elapsed, cpu = time.perf_counter() - t1, time.process_time() - cpu1
    kept.meta["train_seconds"] = last.meta["train_seconds"] = elapsed
    save_weights(out_dir / "policy.npz", kept)
    save_weights(out_dir / "last.npz", last)
    resolved = {
        "algo": "dagger-ppo",
        "env_id": env_id,
        "seed": seed,
        "init": os.fspath(init),
        "config_file": os.fspath(config),
        "command": command,
        "hyperparams": {k: v for k, v in asdict(cfg).items() if k != "env_kwargs"},
        "env_kwargs": ekw,
    }
    (out_dir / "config.yml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    steps = int(kept.meta["env_steps"])
    summary = {
        "seconds": elapsed,
        # The main process's CPU time (collection and updates; the validation workers' apart).
        "cpu_seconds": cpu,
        "seconds_with_imitation": time.perf_counter() - t0,
        "env_steps": steps,
        "env_steps_per_second": steps / max(elapsed, 1e-9),
        "kept_update": kept.meta["update"],
        "updates": [dict(vars(x)) for x in logs],
    }
    (out_dir / "updates.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"fine-tuned {init} on {env_id}: {steps} env steps in {elapsed:.0f} s "
        f"({summary['env_steps_per_second']:.0f} steps/s), kept update {kept.meta['update']}; "
        f"outputs in {out_dir.resolve()}/"
    )
    return out_dir


def _monitor_frames(out_dir: Path, name: str) -> list[Any]:
    """Rows of the Monitor CSV files of ``name`` (``train.monitor.csv`` or ``name/*.csv``)."""
    import csv

    files = [out_dir / f"{name}.monitor.csv"]
    files += sorted((out_dir / name).glob("*.monitor.csv")) if (out_dir / name).is_dir() else []
    rows: list[dict[str, str]] = []
    for f in files:
        if f.is_file():
            with open(f) as fh:
                first = fh.readline()
                if not first.startswith("#"):
                    fh.seek(0)
                rows += list(csv.DictReader(fh))
    rows.sort(key=lambda r: float(r["t"]))
    return rows


def _rolling(x: np.ndarray, n: int) -> np.ndarray:
    """Mean of the last ``n`` values (of all values so far for the first ``n - 1``)."""
    if len(x) == 0:
        return x
    c = np.cumsum(np.r_[0.0, x])
    i = np.arange(1, len(x) + 1)
    lo = np.maximum(i - n, 0)
    return (c[i] - c[lo]) / (i - lo)


def plot_learning_curve(out_dir: str | os.PathLike[str], title: str = "") -> Path:
    """``learning_curve.png``: the return of training episodes (rolling mean over 100) and the
    periodic evaluations (mean and standard deviation), and the training episodes' success
    rate and measurements per episode."""
    out_dir = Path(out_dir)
    rows = _monitor_frames(out_dir, "train")
    steps = np.cumsum([float(r["l"]) for r in rows])
    ev = out_dir / "evaluations.npz"

    def returns(ax: Any) -> None:
        if rows:
            ret = np.array([float(r["r"]) for r in rows])
            ax.plot(
                steps, _rolling(ret, 100), color="tab:blue", lw=1.2, label="training (rolling 100)"
            )
        if ev.is_file():
            d = np.load(ev)
            mean, std = d["results"].mean(axis=1), d["results"].std(axis=1)
            ax.errorbar(
                d["timesteps"],
                mean,
                yerr=std,
                color="tab:red",
                fmt="o-",
                ms=3,
                lw=1,
                capsize=2,
                label="evaluation (mean, sd)",
            )

    progress = None
    if rows:
        succ = np.array([r.get("success", "") in ("True", "1", "1.0") for r in rows], float)
        meas = np.array([float(r.get("n_measurements") or "nan") for r in rows])
        progress = TrainingProgress(
            steps=steps,
            success_pct=100 * _rolling(succ, 100),
            measurements=_rolling(meas, 100),
            window="rolling 100",
        )
    return plot_training_curve(out_dir / "learning_curve.png", title, returns, progress)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--env", default="HomotopicTracking-ATC-v0", help="env id")
    p.add_argument("--timesteps", type=int, default=None, help="overrides n_timesteps")
    p.add_argument("--config", default=None, help="YAML file (default configs/<algo>.yml)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="output folder (default runs/<algo>-<env>-s<seed>)")
    p.add_argument("--vec-env", default="native", choices=("native", "dummy", "subproc"))
    p.add_argument("--n-envs", type=int, default=None, help="overrides n_envs")
    p.add_argument("--eval-freq", type=int, default=10_000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--save-freq", type=int, default=50_000, help="env steps between checkpoints")
    p.add_argument("--tensorboard", action="store_true", help="log to <out>/tb")
    p.add_argument("--hyperparams", nargs="*", help="overrides, key=value (YAML values)")
    p.add_argument("--env-kwargs", nargs="*", help="env arguments, key=value (YAML values)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--device", default="cpu")
    p.add_argument(
        "--init", default=None, help="dagger-ppo: the imitation policy (.npz) to fine-tune"
    )
    p.add_argument("--verbose", type=int, default=1)
    a = p.parse_args(argv)
    command = " ".join(
        ["python", "baselines/train.py", *(argv if argv is not None else sys.argv[1:])]
    )
    if a.algo == "dagger":
        train_imitation(
            a.env,
            config=a.config,
            seed=a.seed,
            out=a.out,
            hyperparams=key_value_pairs(a.hyperparams, "--hyperparams"),
            env_kwargs=key_value_pairs(a.env_kwargs, "--env-kwargs"),
            command=command,
        )
        return 0
    if a.init is not None and a.algo != "dagger-ppo":
        p.error("--init is for --algo dagger-ppo")
    if a.algo == "dagger-ppo":
        train_finetune(
            a.env,
            a.init,
            config=a.config,
            seed=a.seed,
            out=a.out,
            hyperparams=key_value_pairs(a.hyperparams, "--hyperparams"),
            env_kwargs=key_value_pairs(a.env_kwargs, "--env-kwargs"),
            command=command,
        )
        return 0
    import torch

    torch.set_num_threads(a.threads)
    train(
        a.algo,
        a.env,
        timesteps=a.timesteps,
        config=a.config,
        seed=a.seed,
        out=a.out,
        vec_env=a.vec_env,
        n_envs=a.n_envs,
        eval_freq=a.eval_freq,
        eval_episodes=a.eval_episodes,
        save_freq=a.save_freq,
        tensorboard=a.tensorboard,
        hyperparams=key_value_pairs(a.hyperparams, "--hyperparams"),
        env_kwargs=key_value_pairs(a.env_kwargs, "--env-kwargs"),
        device=a.device,
        verbose=a.verbose,
        command=command,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
