"""Pedestrian datasets: cleaned, labelled trajectories split into train and test.

A trajectory is T points (default 100) resampled from a raw track; its label is the reduced
h-signature of the scene (a tuple of letters ``+k`` / ``-k``). Classes are the labels kept by
class selection; the split is seeded and stratified by class.

Which data is used:

* ``data_dir=`` (a folder holding ``atc/``, ``thor/`` or ``implicit-crowds/``, the scene's own
  folder, or one file): real data; an error if it holds none for the scene.
* otherwise the ``HIG_ENV_DATA`` environment variable, the same way; a scene it has no data
  for falls back to the synthetic generator.
* otherwise the synthetic generator.

``test_data_dir=`` takes the test tracks from other files (other hours or days) instead of a
random split. Built datasets are cached in the user's cache directory (``HIG_ENV_CACHE_DIR``
overrides it), keyed by scene, source, parameters and seed.
"""

from __future__ import annotations

import inspect
import os
import warnings
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, params
from ._core import Scene, format_word
from .errors import DataFileWarning, DataFormatError, InvalidArgumentError, warn_synthetic_data

__all__ = ["Dataset", "load", "load_implicit_crowds", "load_splits", "plot_dataset"]


@dataclass(frozen=True, eq=False)
class Dataset:
    """One split of a dataset.

    Attributes:
        trajectories: (N, T, 2) float64 positions in metres.
        labels: the class word of each trajectory, a tuple of letters.
        classes: the class words, in a fixed order.
        class_index: (N,) int64, index into ``classes`` of each trajectory.
        source: ``"real"`` or ``"synthetic"``.
        scene: the :class:`hig_env.Scene` the labels refer to.
        split: ``"train"`` or ``"test"``.
        data_path: the real-data path used, or None.
        cleaning: what reading and cleaning did to the raw tracks the split was drawn from
            (docs/DATA.md, "Cleaning report"): ``tracks_read``, ``duplicate_rows_dropped``,
            ``tracks_resorted``, ``tracks_dropped`` (by rule) and ``tracks_kept``.
        unread_files: ``(file, reason)`` of every file of the data folders that was not
            read (notes, images, other formats or scenes, and the suspicious ones
            :func:`load` warns about).
    """

    trajectories: npt.NDArray[np.float64]
    labels: list[tuple[int, ...]]
    classes: list[tuple[int, ...]]
    class_index: npt.NDArray[np.int64]
    source: str
    scene: Scene
    split: str
    data_path: str | None
    cleaning: dict[str, Any] = field(default_factory=dict)
    unread_files: list[tuple[str, str]] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.trajectories.shape[0])

    @property
    def t_len(self) -> int:
        """Points per trajectory (T)."""
        return int(self.trajectories.shape[1])

    @property
    def class_names(self) -> list[str]:
        """Class words as the paper writes them, e.g. ``(+1,-2)``."""
        return [format_word(list(c)) for c in self.classes]

    def class_counts(self) -> dict[tuple[int, ...], int]:
        """Number of trajectories per class, in class order."""
        c = Counter(self.labels)
        return {k: c.get(k, 0) for k in self.classes}

    def __repr__(self) -> str:
        return (
            f"Dataset(scene={self.scene.name!r}, split={self.split!r}, n={len(self)}, "
            f"classes={len(self.classes)}, T={self.t_len}, source={self.source!r})"
        )


def _from_dict(d: dict[str, Any], split: str) -> Dataset:
    classes = [tuple(int(a) for a in c) for c in d["classes"]]
    idx = np.asarray(d["class_index"], dtype=np.int64)
    traj = np.asarray(d["trajectories"], dtype=np.float64)
    return Dataset(
        trajectories=traj,
        labels=[classes[i] for i in idx],
        classes=classes,
        class_index=idx,
        source=str(d["source"]),
        scene=d["scene"],
        split=split,
        data_path=d["data_path"],
        cleaning=dict(d.get("cleaning", {})),
        unread_files=[(str(f), str(r)) for f, r, _ in d.get("unread_files", [])],
    )


def _report_unread(unread: list[tuple[str, str, bool]], strict: bool) -> None:
    """Warn (:class:`DataFileWarning`) about each suspicious unread file, or with ``strict``
    raise :class:`DataFormatError` naming them all."""
    suspicious = [(f, r) for f, r, s in unread if s]
    if not suspicious:
        return
    if strict:
        listed = "; ".join(f"{f}: {r}" for f, r in suspicious)
        raise DataFormatError(f"data files not read (strict=True): {listed}")
    for f, r in suspicious:
        warnings.warn(f"hig_env: data file {f} not read: {r}", DataFileWarning, stacklevel=3)


def _scene_default(v: Any) -> Any:
    """A checked ``"scene"`` (the scene's own default) as the core's None."""
    return None if v == "scene" else v


def _cap(v: Any) -> int | None:
    """A checked per-class cap for the core: ``"scene"`` -> None (the scene's cap), None -> -1
    (no cap)."""
    return -1 if v is None else _scene_default(v)


#: The selection arguments of :func:`load`, each a row of the parameter table.
_SELECTION = (
    "seed",
    "t_len",
    "include_empty",
    "min_class_count",
    "max_train_per_class",
    "max_test_per_class",
    "test_fraction",
    "resampling",
)


def _common(**selection: Any) -> dict[str, Any]:
    """The selection keyword arguments of the core loaders, checked by the core's parameter
    table (:mod:`hig_env.params`); shared by :func:`load`, :func:`load_splits` and
    :func:`load_implicit_crowds`."""
    c = params.check_all(**selection)
    return dict(
        c,
        min_class_count=_scene_default(c["min_class_count"]),
        max_train_per_class=_cap(c["max_train_per_class"]),
        max_test_per_class=_cap(c["max_test_per_class"]),
    )


def _split(split: Any) -> int:
    return 0 if params.check("split", split) == "train" else 1


def load(
    scene: str | Scene,
    split: str = params.default("split"),
    include_empty: bool = params.default("include_empty"),
    data_dir: str | os.PathLike[str] | None = None,
    seed: int = params.default("seed"),
    t_len: int = params.default("t_len"),
    min_class_count: int | str = params.default("min_class_count"),
    max_train_per_class: int | str | None = params.default("max_train_per_class"),
    max_test_per_class: int | str | None = params.default("max_test_per_class"),
    test_fraction: float = params.default("test_fraction"),
    test_data_dir: str | os.PathLike[str] | None = None,
    resampling: str = params.default("resampling"),
    cache: bool | str | os.PathLike[str] = params.default("cache"),
    *,
    warn: bool = params.default("warn"),
    strict: bool = params.default("strict"),
) -> Dataset:
    """Load one split of a scene's dataset.

    Args:
        scene: a built-in scene name (``"atc"``, ``"thor"``, ``"sim3"`` .. ``"sim7"``) or a
            :class:`hig_env.Scene`.
        split: ``"train"`` or ``"test"``.
        include_empty: keep the class ``()`` of paths that cross no ray.
        data_dir: real data (see the module documentation); None: ``HIG_ENV_DATA`` or
            synthetic.
        seed: seed of the split (and of the synthetic generator).
        t_len: points per trajectory.
        min_class_count: keep classes with at least this many training tracks; ``"scene"``
            (the default): the scene's, ATC 8, THÖR 5, simulated 48.
        max_train_per_class, max_test_per_class: per-class caps; ``"scene"`` (the default):
            ATC and THÖR 100 / 20, simulated 48 / 12; None: no cap.
        test_fraction: share of each class held out for testing (random split).
        test_data_dir: real test data from other files; ``data_dir`` then holds the training
            tracks only.
        resampling: ``"index"`` (uniform in sample index, the paper) or ``"time"``.
        cache: True for the user cache directory, False for none, or a directory.
        warn: issue a :class:`hig_env.errors.SyntheticDataWarning` (the env's warning) when
            no real data is configured and the synthetic dataset is returned; the env passes
            False and warns once itself.
        strict: a text file of the data folders that fits no format (a header only, ``;``
            separators, words) is an error instead of a :class:`DataFileWarning`. Every
            file not read is in :attr:`Dataset.unread_files` with the reason.

    Raises:
        DataNotFoundError: no data for the scene (the message names ``HIG_ENV_DATA``).
        DataFormatError: a malformed data file (``.file`` and ``.line`` say where).
        InvalidArgumentError: a bad argument, or no class survives selection.
    """
    which = _split(split)
    kw = _common(
        seed=seed,
        t_len=t_len,
        include_empty=include_empty,
        min_class_count=min_class_count,
        max_train_per_class=max_train_per_class,
        max_test_per_class=max_test_per_class,
        test_fraction=test_fraction,
        resampling=resampling,
    )
    pair = _load_pair(scene, data_dir, test_data_dir, cache, strict, kw, which)
    ds = pair[which]
    if params.check("warn", warn) and ds.source == "synthetic":
        warn_synthetic_data(ds.scene.name, stacklevel=2)
    return ds


def load_splits(
    scene: str | Scene,
    *,
    warn: bool = params.default("warn"),
    strict: bool = params.default("strict"),
    **kwargs: Any,
) -> tuple[Dataset, Dataset]:
    """Both splits of a scene's dataset from one load: ``(train, test)``. The keyword
    arguments and their defaults are those of :func:`load` (without ``split``); the data is
    read, cleaned and split once."""
    if "split" in kwargs:
        raise InvalidArgumentError("load_splits returns both splits: it takes no split")
    bound = inspect.signature(load).bind(scene, **kwargs)
    bound.apply_defaults()
    a = bound.arguments
    kw = _common(**{k: a[k] for k in _SELECTION})
    pair = _load_pair(scene, a["data_dir"], a["test_data_dir"], a["cache"], strict, kw, 0)
    if params.check("warn", warn) and pair[0].source == "synthetic":
        warn_synthetic_data(pair[0].scene.name, stacklevel=2)
    return pair


def _load_pair(
    scene: str | Scene,
    data_dir: Any,
    test_data_dir: Any,
    cache: Any,
    strict: Any,
    kw: dict[str, Any],
    which: int,
) -> tuple[Dataset, Dataset]:
    """The core's load of both splits; the unread files are reported once (of split
    ``which``: both splits list the same files)."""
    strict = params.check("strict", strict)
    pair = _core.load_dataset(
        scene,
        data_dir=params.check("data_dir", data_dir),
        test_data_dir=params.check("test_data_dir", test_data_dir),
        cache=params.check("cache", cache),
        **kw,
    )
    unread: Any = pair[which].get("unread_files", [])
    _report_unread(list(unread), bool(strict))
    return _from_dict(pair[0], "train"), _from_dict(pair[1], "test")


def load_implicit_crowds(
    scenario: str | os.PathLike[str],
    output: str | os.PathLike[str],
    split: str = params.default("split"),
    include_empty: bool = params.default("include_empty"),
    seed: int = params.default("seed"),
    t_len: int = params.default("t_len"),
    min_class_count: int | str = params.default("min_class_count"),
    max_train_per_class: int | str | None = params.default("max_train_per_class"),
    max_test_per_class: int | str | None = params.default("max_test_per_class"),
    test_fraction: float = params.default("test_fraction"),
    resampling: str = params.default("resampling"),
) -> Dataset:
    """Load one split of an Implicit-Crowds (scenario, output) pair, labelled in the scene of
    the scenario file (its rectangle and boxes); the simulated cleaning rules apply."""
    which = _split(split)
    kw = _common(
        seed=seed,
        t_len=t_len,
        include_empty=include_empty,
        min_class_count=min_class_count,
        max_train_per_class=max_train_per_class,
        max_test_per_class=max_test_per_class,
        test_fraction=test_fraction,
        resampling=resampling,
    )
    scenario_p = params.check("data_dir", scenario, argument="scenario")
    output_p = params.check("data_dir", output, argument="output")
    pair = _core.load_implicit_crowds(scenario_p, output_p, **kw)
    return _from_dict(pair[which], split)


def plot_dataset(ds: Dataset, ax: Any = None, legend: bool = True, alpha: float = 0.5) -> Any:
    """Draw the trajectories of ``ds`` over its scene, one colour per class.

    Needs matplotlib (the ``plot`` extra). Returns the axes.
    """
    import matplotlib.pyplot as plt  # lazy: matplotlib is optional

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 6))
    scene = ds.scene
    b = np.asarray(scene.boundary)
    ax.plot(np.r_[b[:, 0], b[:1, 0]], np.r_[b[:, 1], b[:1, 1]], color="black", lw=1.0)
    for k, poly in enumerate(scene.obstacles):
        p = np.asarray(poly)
        ax.fill(p[:, 0], p[:, 1], color="0.6", zorder=3)
        r = scene.representative_points[k]
        ax.annotate(str(k + 1), r, ha="center", va="center", fontsize=8, zorder=4)
    for x, y0, y1 in np.asarray(scene.rays):
        ax.plot([x, x], [y0, y1], color="0.4", lw=0.6, ls="--", zorder=2)
    cmap = plt.get_cmap("tab20" if len(ds.classes) > 10 else "tab10")
    names = ds.class_names
    counts = np.bincount(ds.class_index, minlength=len(ds.classes))
    for c in range(len(ds.classes)):
        color = cmap(c % cmap.N)
        sel = ds.trajectories[ds.class_index == c]
        for i, tr in enumerate(sel):
            label = f"{names[c]} ({counts[c]})" if i == 0 else None
            ax.plot(tr[:, 0], tr[:, 1], color=color, lw=0.8, alpha=alpha, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scene.name} {ds.split}: {len(ds)} trajectories, {len(ds.classes)} classes")
    if legend and len(ds.classes):
        ax.legend(fontsize=7, loc="best")
    return ax
