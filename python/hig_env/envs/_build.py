"""Building the shared core of tracking envs: dataset, fitted model (cached on disk), spaces."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from .. import _core, datasets, params
from ..errors import warn_synthetic_data

_MEMO: OrderedDict[tuple[Any, ...], tuple[_core.EnvModel, str]] = OrderedDict()
_MEMO_SIZE = 8


@dataclass(frozen=True)
class EnvSettings:
    """Validated keyword arguments of a tracking env: the ``env`` rows of the core's
    parameter table (:mod:`hig_env.params`), their defaults and checks."""

    scene: str = params.default("scene")
    include_empty: bool = params.default("include_empty")
    reward_mode: str = params.default("reward_mode")
    measurement_cost: float = params.default("measurement_cost")
    action_mode: str = params.default("action_mode")
    data_dir: str | None = params.default("data_dir")
    split: str = params.default("split")
    seed_dataset: int = params.default("seed_dataset")
    t_len: int = params.default("t_len")
    gain_map: bool = params.default("gain_map")
    cache: bool | str = params.default("cache")
    obs_mode: str = params.default("obs_mode")
    n_components: int | str = params.default("n_components")
    reg_covar: float | str = params.default("reg_covar")
    node_map: bool = params.default("node_map")
    class_view: str = params.default("class_view")
    test_data_dir: str | None = params.default("test_data_dir")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvSettings:
        """Validated settings from an env constructor's arguments (those not given keep the
        table's defaults). A bad value raises :class:`InvalidArgumentError` naming the
        argument; an argument that is not a setting raises ``TypeError``."""
        unknown = set(kwargs) - set(cls.__dataclass_fields__)
        if unknown:
            raise TypeError(f"unknown env settings {sorted(unknown)}")
        return cls(**params.check_all(**kwargs))


def is_int(v: Any) -> bool:
    """``v`` is an ``int`` or a NumPy integer, and not a bool."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def load_splits(settings: EnvSettings) -> tuple[datasets.Dataset, datasets.Dataset]:
    """``(train, test)`` of the dataset the settings name (scene, empty class, data folders,
    seed, T), read once."""
    s = settings
    return datasets.load_splits(
        s.scene,
        include_empty=s.include_empty,
        data_dir=s.data_dir,
        test_data_dir=s.test_data_dir,
        seed=s.seed_dataset,
        t_len=s.t_len,
        warn=False,
    )


def build(settings: EnvSettings) -> tuple[_core.EnvModel, str]:
    """The shared env core and the data source (``"real"`` or ``"synthetic"``).

    The model is fitted on the training split and cached on disk by the core (its key and
    folder: ``hig_env::belief::cache``) and in this process, so building the same env again
    is fast. Warns once per build when the data is synthetic.
    """
    s = settings
    key_kw = (
        s.scene,
        s.include_empty,
        s.data_dir,
        s.test_data_dir,
        s.seed_dataset,
        s.t_len,
        s.n_components,
        s.reg_covar,
    )
    memo_key = (
        *key_kw,
        s.split,
        s.reward_mode,
        s.measurement_cost,
        s.action_mode,
        s.gain_map,
        s.node_map,
        s.class_view,
    )
    hit = _MEMO.get(memo_key)
    if hit is None:
        train, test = load_splits(s)
        part = train if s.split == "train" else test
        model = _core.EnvModel.build(
            train.scene,
            [list(c) for c in train.classes],
            np.ascontiguousarray(train.trajectories, dtype=np.float64),
            np.ascontiguousarray(train.class_index, dtype=np.int64),
            np.ascontiguousarray(part.trajectories, dtype=np.float64),
            np.ascontiguousarray(part.class_index, dtype=np.int64),
            train.data_path if train.source == "real" else None,
            cache=s.cache,
            reward_mode=s.reward_mode,
            measurement_cost=s.measurement_cost,
            action_mode=s.action_mode,
            gain_map=s.gain_map,
            n_components=s.n_components,
            reg_covar=s.reg_covar,
            node_map=s.node_map,
            class_view=s.class_view,
        )
        hit = (model, train.source)
        _MEMO[memo_key] = hit
        while len(_MEMO) > _MEMO_SIZE:
            _MEMO.popitem(last=False)
    else:
        _MEMO.move_to_end(memo_key)
    if hit[1] == "synthetic":
        warn_synthetic_data(s.scene, stacklevel=3)
    return hit


def observation_space(model: _core.EnvModel, obs_mode: str = "dict") -> spaces.Space[Any]:
    """The observation space, bounds from the core: a Dict of one float32 Box per field
    (``obs_mode="dict"``), or the flat float32 Box of the core's observation buffer
    (``"flat"``), whose layout is the Dict's fields in sorted key order."""
    fields = model.obs_fields()
    if obs_mode == "flat":
        low = np.concatenate([np.asarray(lo, dtype=np.float32) for _, _, _, lo, _ in fields])
        high = np.concatenate([np.asarray(hi, dtype=np.float32) for _, _, _, _, hi in fields])
        return spaces.Box(low=low, high=high, dtype=np.float32)
    return spaces.Dict(
        {
            name: spaces.Box(low=low, high=high, shape=(n,), dtype=np.float32)
            for name, _, n, low, high in fields
        }
    )


def action_space(model: _core.EnvModel) -> spaces.Space[Any]:
    """``Discrete(N_ACTIONS)`` (the core's action table) or Box(-1, 1, (3,), float32)."""
    if model.action_mode == "discrete":
        return spaces.Discrete(_core.N_ACTIONS)
    return spaces.Box(low=-1.0, high=1.0, shape=(3,), dtype=np.float32)


def obs_slices(model: _core.EnvModel) -> list[tuple[str, slice]]:
    """``(key, slice of the flat observation)`` per field."""
    return [(name, slice(off, off + n)) for name, off, n, _, _ in model.obs_fields()]
