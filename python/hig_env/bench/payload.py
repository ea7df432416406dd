"""An env shipped to a worker (a :mod:`.pool` process or a :mod:`.ray_bench` task): the
driver's env id, keyword arguments and fitted model file (:class:`EnvPayload`), and the env a
worker builds from it once (:func:`worker_env`; a model file the worker's cache lacks is
written there first, so every worker plays the driver's model)."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from .. import _core
from ..errors import InvalidArgumentError
from .episodes import make_env

__all__ = ["EnvPayload", "env_payload", "worker_env"]


@dataclass(frozen=True)
class EnvPayload:
    """What a worker needs to build the driver's env: the id, the keyword arguments and the
    fitted model file (path relative to the model cache, and its bytes; None when the driver's
    env has no cached model file). ``key`` identifies it (a hash of all three)."""

    env_id: str
    env_kwargs: dict[str, Any]
    model_file: tuple[str, bytes] | None
    key: str = field(init=False)

    def __post_init__(self) -> None:
        h = hashlib.sha256(self.env_id.encode())
        h.update(json.dumps(self.env_kwargs, sort_keys=True, default=str).encode())
        if self.model_file is not None:
            h.update(self.model_file[0].encode())
            h.update(hashlib.sha256(self.model_file[1]).digest())
        object.__setattr__(self, "key", h.hexdigest())


def env_payload(env: gym.Env, env_id: str, env_kwargs: dict[str, Any]) -> EnvPayload:
    """The payload of a tracking env made with ``gymnasium.make(env_id, split="test",
    **env_kwargs)`` (as :func:`.episodes.make_env` does)."""
    cached = env.unwrapped.model.cache_path  # type: ignore[attr-defined]
    root = _core.cache_dir()
    model_file = None
    if cached is not None and root is not None and Path(cached).is_file():
        path = Path(cached)
        model_file = (os.fspath(path.relative_to(root)), path.read_bytes())
    return EnvPayload(env_id, dict(env_kwargs), model_file)


def _install_model(model_file: tuple[str, bytes]) -> Path:
    """Write the shipped model file into this node's model cache unless it is there already
    (atomically: a temporary file renamed)."""
    rel, data = model_file
    root = _core.cache_dir()
    if root is None:
        raise InvalidArgumentError("no cache folder on this node (set HIG_ENV_CACHE_DIR)")
    dest = Path(root) / rel
    if dest.is_file() and dest.stat().st_size == len(data) and dest.read_bytes() == data:
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, dest)
    return dest


#: Envs built in this worker process, by payload key.
_ENVS: dict[str, gym.Env] = {}


def worker_env(payload: EnvPayload) -> gym.Env:
    """The env of ``payload`` in this worker process, built on the first call; refused when
    this node's training data give another model than the driver's."""
    key = payload.key
    env = _ENVS.get(key)
    if env is None:
        if payload.model_file is not None:
            dest = _install_model(payload.model_file)
        env = make_env(payload.env_id, **payload.env_kwargs)
        if payload.model_file is not None:
            cached = env.unwrapped.model.cache_path  # type: ignore[attr-defined]
            here = Path(cached) if cached is not None else Path("<no cache>")
            if here != dest:
                raise InvalidArgumentError(
                    f"the training data of {payload.env_id} on this node differ from the "
                    f"driver's (model cache key {here.name} instead of {dest.name}): give every "
                    "node the same data_dir"
                )
        _ENVS[key] = env
    return env
