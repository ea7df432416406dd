"""Trained policies in the benchmark: loading a stable-baselines3 PPO, A2C, DQN or MaskablePPO
zip (the ``train`` extra), the env arguments it was trained with, and :class:`SB3Policy`,
which plays it through the env's own interface; an RLlib checkpoint (the ``ray`` extra)
through :class:`hig_env.rllib.RLlibPolicy`. The factories (:class:`SB3PolicyFactory`,
:class:`RLlibPolicyFactory`) build the policy on an env and pickle, so Ray workers can build it
too."""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from ..errors import InvalidArgumentError, MissingDependencyError, ModelFileError
from ..observer import OwnObservation
from ..policies import Policy

__all__ = [
    "SPACE_KWARGS",
    "MLPPolicyFactory",
    "learned_factory",
    "model_config",
    "same_env_id",
    "RLlibPolicyFactory",
    "SB3Policy",
    "SB3PolicyFactory",
    "load_model",
    "model_env_kwargs",
    "obs_normalizer",
    "require_train_extra",
    "train_kwargs",
]


_ALGOS = ("ppo", "maskable-ppo", "a2c", "dqn")


def _algo_class(name: str) -> Any:
    if name == "maskable-ppo":
        from sb3_contrib import MaskablePPO

        return MaskablePPO
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "a2c": sb3.A2C, "dqn": sb3.DQN}[name]


def _guess_algo(path: Path) -> list[str]:
    """Algorithms to try for a saved model, most likely first: the saved hyperparameters tell
    PPO (``clip_range``) from A2C and DQN (``exploration_rate``); the policy class tells
    MaskablePPO."""
    try:
        import zipfile

        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode())
    except Exception:  # noqa: BLE001 - an unreadable file falls through to plain trying
        return list(_ALGOS)
    policy = json.dumps(data.get("policy_class", ""))  # holds the policy's module name
    if "maskable" in policy.lower():
        first = "maskable-ppo"
    elif "exploration_rate" in data or "target_update_interval" in data:
        first = "dqn"
    elif "clip_range" in data:
        first = "ppo"
    else:
        first = "a2c"
    return [first, *(a for a in _ALGOS if a != first)]


def require_train_extra(what: str = "a trained model") -> None:
    """Raise :class:`MissingDependencyError` naming the extra to install when
    stable-baselines3 or PyYAML (the ``train`` extra) is missing."""
    import importlib.util

    missing = [m for m in ("stable_baselines3", "yaml") if importlib.util.find_spec(m) is None]
    if missing:
        raise MissingDependencyError(
            f"{what} needs {' and '.join(missing)}, which the 'bench' extra does not install: "
            "pip install '.[train]' (or 'hig-env[train]')"
        )


def load_model(path: str | os.PathLike[str], device: str = "cpu") -> tuple[Any, str]:
    """Load a stable-baselines3 model zip of any of PPO, MaskablePPO, A2C or DQN; returns
    ``(model, algorithm name)``. The algorithms are tried in turn, the likeliest first."""
    require_train_extra()
    p = Path(path)
    if not os.path.lexists(p) and p.with_suffix(".zip").exists():
        p = p.with_suffix(".zip")
    from ..readers import regular_file

    regular_file(p, "model file")
    errors = []
    for name in _guess_algo(p):
        try:
            cls = _algo_class(name)
        except ImportError as e:
            errors.append(f"{name}: {e}")
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return cls.load(p, device=device), name
        except Exception as e:  # noqa: BLE001 - try the next algorithm
            errors.append(f"{name}: {type(e).__name__}: {e}")
    raise InvalidArgumentError(
        f"{os.fspath(p)!r} is not a PPO, MaskablePPO, A2C or DQN model: " + "; ".join(errors)
    )


def obs_normalizer(model_path: Path, env: gym.Env) -> Callable[[Any], Any] | None:
    """Observation normalisation saved next to a model (``vecnormalize.pkl``), if any."""
    stats = model_path.parent / "vecnormalize.pkl"
    if not stats.is_file():
        return None
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: env])
    vn = VecNormalize.load(os.fspath(stats), venv)
    vn.training = False
    return vn.normalize_obs if vn.norm_obs else None


class SB3Policy(Policy):
    """A trained stable-baselines3 model acting in a tracking env.

    ``model.predict(obs, deterministic=deterministic)`` on the env's own observation (after the
    saved ``VecNormalize`` statistics, if the model was trained with them); MaskablePPO gets
    the env's ``action_masks()``. A model trained on flat observations (``obs_mode="flat"`` or
    behind ``FlattenObservation``) plays a Dict env through ``gymnasium.spaces.flatten``.
    """

    def __init__(
        self,
        env: gym.Env,
        model: Any,
        deterministic: bool = True,
        normalize: Callable[[Any], Any] | None = None,
        trained: dict[str, Any] | None = None,
        name: str = "model",
    ) -> None:
        super().__init__(env)
        self.own = OwnObservation(env, dict(trained or {}), f"model {name!r}")
        self.reads_observation = self.own.reads_env_observation
        space = self.own.space(env)
        self.flatten: gym.spaces.Space[Any] | None = None
        if (
            model.observation_space != space
            and isinstance(space, gym.spaces.Dict)
            and model.observation_space == gym.spaces.flatten_space(space)
        ):
            self.flatten = space
        elif model.observation_space != space:
            raise InvalidArgumentError(
                "the model was trained on another observation space than this env's: "
                f"{model.observation_space} vs {space}"
            )
        if model.action_space != self.base.action_space:
            raise InvalidArgumentError(
                f"the model's action space {model.action_space} is not this env's "
                f"{self.base.action_space}"
            )
        self.model = model
        self.deterministic = bool(deterministic)
        self.normalize = normalize
        self.masked = type(model).__name__ == "MaskablePPO"

    def reset(self) -> None:
        self.own.reset()

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        x: Any = self.own(obs)
        if self.flatten is not None:
            x = gym.spaces.flatten(self.flatten, x)
        o = self.normalize(x) if self.normalize is not None else x
        kw = {"action_masks": self.base.action_masks()} if self.masked else {}
        action, _ = self.model.predict(o, deterministic=self.deterministic, **kw)
        return self.own.record(action)


#: Env arguments that change the observation or action space: a model is evaluated with the
#: values it was trained with.
SPACE_KWARGS = ("action_mode", "gain_map", "t_len", "include_empty", "scene", "obs_mode")


def model_config(model: str | os.PathLike[str]) -> tuple[str | None, dict[str, Any]]:
    """``(env id, env_kwargs)`` a model was trained with (``config.yml`` next to it, as written
    by ``baselines/train.py``), or ``(None, {})`` without that file."""
    from ..readers import load_config

    cfg = Path(model).resolve().parent / "config.yml"
    if not os.path.lexists(cfg):
        return None, {}
    data = load_config(cfg) or {}
    if not isinstance(data, dict):
        raise ModelFileError(f"{os.fspath(cfg)!r}: expected a mapping")
    kw = data.get("env_kwargs") or {}
    if not isinstance(kw, dict):
        raise ModelFileError(f"{os.fspath(cfg)!r}: env_kwargs must be a mapping")
    kw = dict(kw)
    kw.pop("split", None)
    env_id = data.get("env_id")
    return (str(env_id) if env_id else None), kw


def model_env_kwargs(model: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``env_kwargs`` a model was trained with (:func:`model_config`)."""
    return model_config(model)[1]


def same_env_id(a: str, b: str) -> bool:
    """Whether two env ids name the same registered env (``"hig_env:"`` prefixes aside)."""
    return a.split(":")[-1] == b.split(":")[-1]


def train_kwargs(kwargs: dict[str, Any], trained: dict[str, Any]) -> None:
    """Set the space-shaping env arguments (:data:`SPACE_KWARGS`) in ``kwargs`` to the values a
    learned policy was trained with (noting any value of the caller's that is replaced)."""
    for k in SPACE_KWARGS:
        if k in trained and kwargs.get(k, trained[k]) != trained[k]:
            print(f"note: {k} = {trained[k]!r} as the model was trained (not {kwargs[k]!r})")
        if k in trained:
            kwargs[k] = trained[k]


def _torch_threads(n: int | None) -> None:
    if n is not None:
        import torch

        torch.set_num_threads(int(n))


class SB3PolicyFactory:
    """Builds :class:`SB3Policy` on an env from a model file (loaded here, so a bad file fails
    at once; a pickled factory holds the path, and a Ray worker loads the file itself: it must
    be readable there)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        deterministic: bool = True,
        torch_threads: int | None = 1,
    ) -> None:
        require_train_extra("bench --model")
        self.path, self.deterministic, self.torch_threads = Path(path), deterministic, torch_threads
        _torch_threads(torch_threads)
        self.model: Any = None
        self.model, self.algo = load_model(self.path)
        self.env_id, self.env_kwargs = model_config(self.path)
        p = self.path.resolve()
        self.label = f"{p.parent.name}/{p.stem}"
        self.name = f"{self.label}-{'det' if deterministic else 'stoch'}"

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "model"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.model = None

    def __call__(self, env: gym.Env) -> Policy:
        _torch_threads(self.torch_threads)
        if self.model is None:
            self.model, _ = load_model(self.path)
        norm = obs_normalizer(self.path, env)
        return SB3Policy(
            env,
            self.model,
            deterministic=self.deterministic,
            normalize=norm,
            trained=self.env_kwargs,
            name=self.label,
        )


class RLlibPolicyFactory:
    """Builds :class:`hig_env.rllib.RLlibPolicy` on an env from an RLlib checkpoint; the loaded
    module is pickled with the factory (so Ray ships it through the object store)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        deterministic: bool = True,
        torch_threads: int | None = 1,
    ) -> None:
        from .. import rllib

        path = Path(path).resolve()
        self.module = rllib.load_rl_module(path)
        saved = rllib.checkpoint_env_config(path)
        self.algo = f"rllib-{saved.get('algo', 'policy')}"
        self.name = f"{self.algo}-{'det' if deterministic else 'stoch'}"
        self.env_id = saved.get("env_id")
        self.env_kwargs = rllib.trained_env_kwargs(path)
        self.deterministic, self.torch_threads = deterministic, torch_threads

    def __call__(self, env: gym.Env) -> Policy:
        from .. import rllib

        _torch_threads(self.torch_threads)
        return rllib.RLlibPolicy(env, self.module, deterministic=self.deterministic)


class MLPPolicyFactory:
    """Builds :class:`hig_env.mlp.MLPPolicy` from a ``.npz`` weights file or the name of a
    packaged policy (:func:`hig_env.mlp.packaged_policies`); needs no torch."""

    def __init__(self, spec: str | os.PathLike[str], deterministic: bool = True) -> None:
        from ..mlp import load_weights, packaged_policies

        packaged = packaged_policies()
        if isinstance(spec, str) and spec in packaged:
            path, self.label = packaged[spec], spec
        else:
            path = Path(spec)
            self.label = f"{path.resolve().parent.name}/{path.stem}"
        self.weights = load_weights(path)
        self.deterministic = bool(deterministic)
        self.name = f"{self.label}-{'det' if deterministic else 'stoch'}"
        self.env_id = self.weights.meta.get("env_id")
        self.env_kwargs = dict(self.weights.meta.get("env_kwargs") or {})

    def __call__(self, env: gym.Env) -> Policy:
        from ..mlp import MLPPolicy

        return MLPPolicy(env, self.weights, deterministic=self.deterministic, name=self.label)


def learned_factory(
    spec: str | os.PathLike[str], deterministic: bool = True, torch_threads: int | None = 1
) -> Any:
    """The factory of a learned policy: a packaged policy's name or a ``.npz`` file (NumPy
    MLP), else a stable-baselines3 zip (played with ``torch_threads`` torch threads)."""
    from ..mlp import packaged_policies

    if (isinstance(spec, str) and spec in packaged_policies()) or Path(spec).suffix == ".npz":
        return MLPPolicyFactory(spec, deterministic=deterministic)
    return SB3PolicyFactory(spec, deterministic=deterministic, torch_threads=torch_threads)
