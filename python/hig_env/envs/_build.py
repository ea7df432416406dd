"""Building the shared core of tracking envs: dataset, fitted model (cached on disk), spaces."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from .. import _core, datasets
from ..checks import check_number, check_path
from ..errors import InvalidArgumentError, warn_synthetic_data
from ..gains import check_gain

_SCENES = ("atc", "thor", "sim3", "sim4", "sim5", "sim6", "sim7")
#: Observation layouts: a Dict of Boxes, or one flat Box (the Dict's fields concatenated in
#: its sorted key order, i.e. ``gymnasium.spaces.flatten`` of the Dict observation).
OBS_MODES = ("dict", "flat")
_MEMO: OrderedDict[tuple[Any, ...], tuple[_core.EnvModel, str]] = OrderedDict()
_MEMO_SIZE = 8


@dataclass(frozen=True)
class EnvSettings:
    """Validated keyword arguments of a tracking env."""

    scene: str
    include_empty: bool
    reward_mode: str
    measurement_cost: float
    action_mode: str
    data_dir: str | None
    split: str
    seed_dataset: int
    t_len: int
    gain_map: bool
    cache: bool
    obs_mode: str = "dict"
    n_components: int | str = "auto"
    reg_covar: float | str = "auto"
    node_map: bool = False
    test_data_dir: str | None = None

    @classmethod
    def from_kwargs(
        cls,
        *,
        scene: Any,
        include_empty: Any,
        reward_mode: Any,
        measurement_cost: Any,
        action_mode: Any,
        data_dir: Any,
        split: Any,
        seed_dataset: Any,
        t_len: Any,
        gain_map: Any,
        cache: Any = True,
        obs_mode: Any = "dict",
        n_components: Any = "auto",
        reg_covar: Any = "auto",
        node_map: Any = False,
        test_data_dir: Any = None,
    ) -> EnvSettings:
        """Validated settings from an env constructor's arguments (their defaults are the
        constructors'). A bad value raises :class:`InvalidArgumentError` naming the argument."""

        def choice(name: str, v: Any, options: tuple[str, ...]) -> str:
            if not isinstance(v, str) or v not in options:
                raise InvalidArgumentError(f"{name} must be one of {options}, got {v!r}")
            return v

        def flag(name: str, v: Any) -> bool:
            if not isinstance(v, (bool, np.bool_)):
                raise InvalidArgumentError(f"{name} must be a bool, got {v!r}")
            return bool(v)

        def integer(name: str, v: Any, lo: int) -> int:
            if not is_int(v) or v < lo:
                raise InvalidArgumentError(f"{name} must be an integer >= {lo}, got {v!r}")
            return int(v)

        from ..experiment import check_model_choice

        n_components, reg_covar = check_model_choice(n_components, reg_covar)
        cost = check_number("measurement_cost", measurement_cost, 0.0)
        return cls(
            scene=choice("scene", scene.lower() if isinstance(scene, str) else scene, _SCENES),
            include_empty=flag("include_empty", include_empty),
            reward_mode=check_gain("reward_mode", reward_mode),
            measurement_cost=cost,
            action_mode=choice("action_mode", action_mode, ("discrete", "continuous")),
            data_dir=check_path("data_dir", data_dir),
            split=choice("split", split, ("train", "test")),
            seed_dataset=integer("seed_dataset", seed_dataset, 0),
            t_len=integer("t_len", t_len, 3),
            gain_map=flag("gain_map", gain_map),
            cache=flag("cache", cache),
            obs_mode=choice("obs_mode", obs_mode, OBS_MODES),
            n_components=n_components,
            reg_covar=reg_covar,
            node_map=flag("node_map", node_map),
            test_data_dir=check_path("test_data_dir", test_data_dir),
        )


def is_int(v: Any) -> bool:
    """``v`` is an ``int`` or a NumPy integer, and not a bool."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def load_split(settings: EnvSettings, split: str) -> datasets.Dataset:
    """The ``split`` of the dataset the settings name (scene, empty class, data folder, seed,
    T)."""
    s = settings
    return datasets.load(
        s.scene,
        split,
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
    )
    hit = _MEMO.get(memo_key)
    if hit is None:
        train = load_split(s, "train")
        part = train if s.split == "train" else load_split(s, s.split)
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
