"""Ray RLlib support: every env id in Ray's env registry, with an observation RLlib's default
encoders take, and trained RLlib policies as benchmark policies.

    import hig_env.rllib
    from ray.rllib.algorithms.ppo import PPOConfig

    hig_env.rllib.register()
    config = PPOConfig().environment("HomotopicTracking-Sim3-v0", env_config={"t_len": 50})
    algo = config.env_runners(num_env_runners=2).build_algo()

:func:`register` registers ``HomotopicTracking-{ATC,THOR,Sim3..Sim7}-v0`` with
``ray.tune.registry.register_env``; the env creator (:func:`make_env`) takes the env's own
keyword arguments from ``env_config`` and returns the env behind :class:`FlatObservation`:

* the observation is the env's ``obs_mode="flat"`` one: a float32 ``Box``, the ``Dict``
  observation's fields in sorted key order (``gymnasium.spaces.flatten`` layout);
  :func:`flat_layout` gives the slice of every key (``class_belief``, ``detected``,
  ``gain_map``, ...);
* the Discrete(18) action mask (False for moves that leave the workspace, see the env's
  docstring) is in every step's ``info["action_mask"]``; with
  ``env_config={"action_mask": True}`` the observation is instead
  ``Dict(action_mask=Box(0, 1, (18,)), observations=<the flat Box>)``, the layout RLlib's
  action-masking RLModule example (``ActionMaskingTorchRLModule``) reads.

``env_config`` also takes ``split`` (default ``"train"``). Ray itself is imported only by
:func:`register` and the checkpoint functions, so this module imports without Ray.

:class:`RLlibPolicy` plays a trained RLlib RLModule (PPO, DQN, ...; from a checkpoint written by
``Algorithm.save_to_path``) through the env's action interface, so ``python -m hig_env bench
--rllib-checkpoint PATH`` compares it with MCTS on the same episodes.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from .errors import InvalidArgumentError, SyntheticDataWarning
from .policies import Policy

__all__ = [
    "ENV_CONFIG_FILE",
    "FlatObservation",
    "RLlibPolicy",
    "checkpoint_env_config",
    "env_kwargs_of",
    "flat_layout",
    "load_rl_module",
    "log_episode_metrics",
    "make_env",
    "register",
    "rl_module_path",
    "trained_env_kwargs",
]

#: Keys of ``env_config`` that are not env arguments.
_WRAPPER_KEYS = ("action_mask",)
#: Written next to a checkpoint by ``baselines/rllib_train.py``: the env id and ``env_config``.
ENV_CONFIG_FILE = "hig_env_config.json"


class FlatObservation(gym.Wrapper[Any, Any, Any, Any]):
    """A tracking env made with ``obs_mode="flat"`` (one float32 ``Box``), with the Discrete(18)
    action mask in ``info["action_mask"]`` and, with ``action_mask=True``, in the observation
    too: ``Dict(action_mask=Box(0, 1, (18,)), observations=<the flat Box>)``."""

    def __init__(self, env: gym.Env, action_mask: bool = False) -> None:
        super().__init__(env)
        base = env.unwrapped
        if getattr(getattr(base, "settings", None), "obs_mode", None) != "flat":
            raise InvalidArgumentError(
                "FlatObservation wraps a tracking env made with obs_mode='flat'"
            )
        self._discrete = base.model.action_mode == "discrete"  # type: ignore[attr-defined]
        if action_mask and not self._discrete:
            raise InvalidArgumentError(
                "action_mask=True needs action_mode='discrete' (continuous actions have no mask)"
            )
        self.flat_space = env.observation_space
        self.action_mask = bool(action_mask)
        if self.action_mask:
            mask = spaces.Box(0.0, 1.0, (18,), dtype=np.float32)
            self.observation_space = spaces.Dict(
                {"action_mask": mask, "observations": self.flat_space}
            )

    def _out(self, obs: Any, info: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
        if not self._discrete:
            return obs, info
        mask = np.asarray(self.env.unwrapped.action_masks(), dtype=np.bool_)  # type: ignore[attr-defined]
        info["action_mask"] = mask
        if self.action_mask:
            return {"action_mask": mask.astype(np.float32), "observations": obs}, info
        return obs, info

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return self._out(obs, info)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        obs, info = self._out(obs, info)
        return obs, reward, terminated, truncated, info


def flat_layout(env: gym.Env) -> list[tuple[str, slice]]:
    """``(key, slice)`` of every observation field in the flat observation (any tracking env
    or a wrapper of one): the ``Dict`` keys in sorted order, as ``gymnasium.spaces.flatten``
    lays them out."""
    fields = env.unwrapped.model.obs_fields()  # type: ignore[attr-defined]
    return [(name, slice(off, off + n)) for name, off, n, _, _ in fields]


def make_env(env_id: str, env_config: Mapping[str, Any] | None = None) -> gym.Env:
    """The env creator behind :func:`register`: ``gymnasium.make(env_id, obs_mode="flat",
    **kwargs)`` wrapped in :class:`FlatObservation`, with the env arguments from
    ``env_config`` (Ray's ``EnvContext`` or a dict; ``action_mask`` is the wrapper's; default
    ``split="train"``). The synthetic-data warning is not repeated in every env runner."""
    cfg = dict(env_config or {})
    mask = cfg.pop(_WRAPPER_KEYS[0], False)
    if not isinstance(mask, bool):
        raise InvalidArgumentError(f"env_config['action_mask'] must be a bool, got {mask!r}")
    if cfg.get("obs_mode", "flat") != "flat":
        raise InvalidArgumentError(
            f"env_config['obs_mode'] must be 'flat' for RLlib, got {cfg['obs_mode']!r}"
        )
    cfg["obs_mode"] = "flat"
    cfg.setdefault("split", "train")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntheticDataWarning)
        env = gym.make(env_id, **cfg)
    return FlatObservation(env, action_mask=mask)


def _creator(env_id: str) -> Any:
    def create(env_config: Mapping[str, Any]) -> gym.Env:
        return make_env(env_id, env_config)

    create.__name__ = f"make_{env_id.replace('-', '_')}"
    return create


def register() -> list[str]:
    """Register every env id (``hig_env.ENV_IDS``) with Ray's env registry
    (``ray.tune.registry.register_env``); returns the ids. Call it in the driver before building
    an algorithm (Ray ships the registry to its workers)."""
    from ray.tune.registry import register_env

    from . import ENV_IDS

    for env_id in ENV_IDS:
        register_env(env_id, _creator(env_id))
    return list(ENV_IDS)


def log_episode_metrics(*, episode: Any, metrics_logger: Any = None, **_: Any) -> None:
    """RLlib ``on_episode_end`` callback (``config.callbacks(on_episode_end=...)``): logs the
    env's end-of-episode metrics ``success``, ``n_measurements`` and ``ade`` (from the last
    ``info``) as means over the last 100 episodes, beside RLlib's ``episode_return_mean``
    (in ``result["env_runners"]``)."""
    if metrics_logger is None:
        return
    info = episode.get_infos(-1)
    for key in ("success", "n_measurements", "ade"):
        if key in info:
            metrics_logger.log_value(key, float(info[key]), reduce="mean", window=100)


# -- trained policies -------------------------------------------------------------------------


def rl_module_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The single-agent RLModule inside an ``Algorithm.save_to_path`` checkpoint (or the path
    itself when it is an RLModule checkpoint)."""
    p = Path(checkpoint)
    if not p.is_dir():
        raise InvalidArgumentError(f"RLlib checkpoint {os.fspath(checkpoint)!r} is not a folder")
    for cand in (p / "learner_group" / "learner" / "rl_module" / "default_policy", p):
        if (cand / "class_and_ctor_args.pkl").is_file() and any(cand.glob("module_state*")):
            return cand
    raise InvalidArgumentError(
        f"{os.fspath(p)!r} is not an RLlib algorithm or RLModule checkpoint (no "
        "learner_group/learner/rl_module/default_policy/module_state.* in it)"
    )


def load_rl_module(checkpoint: str | os.PathLike[str]) -> Any:
    """The trained RLModule of a checkpoint (``RLModule.from_checkpoint``), on the CPU in
    inference mode."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    # RLlib reads checkpoints through pyarrow, which takes absolute paths (or URIs) only.
    module = RLModule.from_checkpoint(os.fspath(Path(rl_module_path(checkpoint)).resolve()))
    module.eval()  # type: ignore[attr-defined]
    return module


def checkpoint_env_config(checkpoint: str | os.PathLike[str]) -> dict[str, Any]:
    """``{"env_id": ..., "algo": ..., "env_config": {...}}`` saved with the checkpoint (see
    :data:`ENV_CONFIG_FILE`), or {} without that file."""
    f = Path(checkpoint) / ENV_CONFIG_FILE
    return json.loads(f.read_text()) if f.is_file() else {}


def env_kwargs_of(env_config: Mapping[str, Any]) -> dict[str, Any]:
    """The env's own keyword arguments in an ``env_config`` (without the wrapper's
    ``action_mask``, ``split`` and ``obs_mode``, which the creator sets)."""
    drop = (*_WRAPPER_KEYS, "split", "obs_mode")
    return {k: v for k, v in env_config.items() if k not in drop}


def trained_env_kwargs(checkpoint: str | os.PathLike[str]) -> dict[str, Any]:
    """The env arguments a checkpoint was trained with (:func:`env_kwargs_of` its saved
    ``env_config``), or {} when it was not saved."""
    return env_kwargs_of(checkpoint_env_config(checkpoint).get("env_config") or {})


class RLlibPolicy(Policy):
    """A trained RLlib RLModule acting in a tracking env of either observation mode (a
    ``Dict`` observation is flattened with ``gymnasium.spaces.flatten``, which gives the
    ``obs_mode="flat"`` vector the module was trained on).

    Deterministic: the module's ``forward_inference`` actions where it gives them (DQN: the
    greedy action), else the mode of its action distribution (PPO: the most likely action);
    ``deterministic=False`` samples from the exploration distribution with torch's generator.
    Modules trained with ``action_mask=True`` get the mask in their observation.
    """

    def __init__(self, env: gym.Env, module: Any, deterministic: bool = True) -> None:
        super().__init__(env)
        import torch

        self._torch = torch
        self.module = module
        self.deterministic = bool(deterministic)
        own = self.base.observation_space
        self._dict_space = own if isinstance(own, spaces.Dict) else None
        flat = spaces.flatten_space(own) if self._dict_space is not None else own
        space = module.observation_space
        # A Dict space with the mask, or (RLlib's action-masking example module) the inner
        # Box with the full space kept aside.
        with_mask = getattr(module, "observation_space_with_mask", None)
        self.masked = with_mask is not None or (
            isinstance(space, spaces.Dict) and "action_mask" in space.spaces
        )
        want = space["observations"] if isinstance(space, spaces.Dict) else space
        if want is None or tuple(want.shape) != tuple(flat.shape):  # type: ignore[arg-type]
            raise InvalidArgumentError(
                "the RLlib module was trained on another observation space than this env's "
                f"flat observation: {want} vs {flat}"
            )
        if module.action_space != self.base.action_space:
            raise InvalidArgumentError(
                f"the RLlib module's action space {module.action_space} is not this env's "
                f"{self.base.action_space}"
            )

    def _batch(self, obs: Any) -> dict[str, Any]:
        torch = self._torch
        vec = spaces.flatten(self._dict_space, obs) if self._dict_space is not None else obs
        flat = torch.from_numpy(np.asarray(vec, dtype=np.float32)[None])
        if not self.masked:
            return {"obs": flat}
        mask = np.asarray(self.base.action_masks(), dtype=np.float32)[None]
        return {"obs": {"action_mask": torch.from_numpy(mask), "observations": flat}}

    def act(self, obs: dict[str, npt.NDArray[np.float32]], info: dict[str, Any]) -> Any:
        torch = self._torch
        with torch.no_grad():
            batch = self._batch(obs)
            if self.deterministic:
                out = self.module.forward_inference(batch)
                dist_cls = self.module.get_inference_action_dist_cls
            else:
                out = self.module.forward_exploration(batch)
                dist_cls = self.module.get_exploration_action_dist_cls
            if "actions" in out:
                action = out["actions"]
            else:
                dist = dist_cls().from_logits(out["action_dist_inputs"])
                if self.deterministic:
                    dist = dist.to_deterministic()
                action = dist.sample()
        a = action[0].cpu().numpy()
        if self.discrete:
            return np.int64(a)
        return np.clip(a.astype(np.float32), -1.0, 1.0)
