"""The paper's tracking experiment (section VI) on the test split of a scene.

For each test trajectory, a robot starts at the pedestrian's first position plus (0.01, 0.01)
m and measures at t = 0; then it repeatedly builds the heatcube of expected information gain
(homotopic or metric) from its belief, thresholds it to orienteering nodes, plans (MCTS or the
exact longest-path planner), travels to the plan's first node at 1 m per step, measures at
that node's time and updates the belief, until no node is left or reachable or t = T - 1.

:func:`run_experiment` returns one dict per episode; :func:`summarize` (the core's summary,
:mod:`hig_env.summary`) gives the columns of the paper's comparison (success %, median
measurements, ``mean_ade`` over the successful episodes and ``mean_ade_all`` over all, median
wall time, ...) and :func:`planner_ratios` how close each compared planner came to the exact
optimum.

The model is fitted on the training split and cached on disk (``HIG_ENV_CACHE_DIR`` or the
user cache directory, ``models/``), keyed by the training data and the model settings.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from . import _core, datasets, params
from ._core import HomotopicModel, format_word
from .errors import InvalidArgumentError, short_repr
from .summary import format_summary, summarize

__all__ = [
    "fit_model",
    "format_summary",
    "planner_ratios",
    "run_experiment",
    "summarize",
]


def fit_model(
    train: datasets.Dataset,
    n_components: int | str = params.default("n_components"),
    seed: int = params.default("seed"),
    cache: bool | str | os.PathLike[str] = params.default("cache"),
    *,
    reg_covar: float | str = params.default("reg_covar"),
) -> HomotopicModel:
    """The homotopic model fitted on ``train``, read from the on-disk cache when the same data
    and settings were fitted before.

    ``n_components``: components per class, ``"auto"`` (default: chosen per class by 5-fold
    cross-validated held-out log-likelihood, see ``HomotopicModel.selection``), ``"paper"``
    (the paper's per-scene value: ATC 3, THÖR 4, sim 1) or a positive integer.
    ``reg_covar``: relative covariance ridge, ``"auto"`` (default: chosen per class the same
    way) or a number >= 0 (the paper's is 1e-6). ``cache``: True for the cache folder
    (``$HIG_ENV_CACHE_DIR``, else the user cache directory), False for none, or a folder; the
    key and the policy live in the core (``hig_env::belief::cache``), a damaged cache file is
    refitted with a ``CacheWarning``.
    """
    n_components = params.check("n_components", n_components)
    reg_covar = params.check("reg_covar", reg_covar)
    seed, cache = params.check("seed", seed), params.check("cache", cache)
    return HomotopicModel.fit(
        train.trajectories,
        train.labels,
        train.scene.name,
        n_components=n_components,
        reg_covar=reg_covar,
        seed=seed,
        cache=cache,
    )


def run_experiment(
    scene: str,
    gain: str = params.default("gain"),
    planner: str = params.default("planner"),
    episodes: int | None = None,
    seed: int = params.default("seed"),
    data_dir: str | os.PathLike[str] | None = None,
    test_data_dir: str | os.PathLike[str] | None = None,
    iterations: int = params.default("iterations"),
    threshold: float = params.default("threshold"),
    include_empty: bool = params.default("include_empty"),
    variant: str = params.default("variant"),
    *,
    compare: tuple[str, ...] | list[str] = (),
    ground_truth: bool = True,
    n_components: int | str = params.default("n_components"),
    reg_covar: float | str = params.default("reg_covar"),
    seed_dataset: int = params.default("seed_dataset"),
    detection: str | None = None,
    sensor_range: float | None = None,
    max_replans: int | None = None,
    cache: bool | str | os.PathLike[str] = params.default("cache"),
    max_test_per_class: int | str | None = params.default("max_test_per_class"),
    progress: Any = None,
    skip: Collection[int] = (),
    on_results: Callable[[list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the tracking experiment on the test split of ``scene``.

    Args:
        scene: a built-in scene name (``"atc"``, ``"thor"``, ``"sim3"`` .. ``"sim7"``).
        gain: a name of :data:`hig_env.GAINS`: ``"homotopic"`` (HIG, eqs. 6-8),
            ``"metric"`` (MIG, eq. 14) or ``"hybrid"`` (HIG + lambda MIG; ``"hybrid:0.3"``
            sets lambda).
        planner: ``"mcts"`` or ``"exact"`` (longest path over the time-ordered nodes).
        episodes: number of test trajectories (a seeded random subset, sorted); None: all.
        seed: experiment seed; episode ``i`` uses ``hig_env._core.episode_seed(seed, i)`` for
            its measurement and planner streams, whatever subset it is run in.
        data_dir, test_data_dir: real data as for :func:`hig_env.datasets.load`;
            ``test_data_dir`` takes the test trajectories from other files than the training
            data (other hours or days).
        iterations: MCTS iterations per replanning.
        threshold: node threshold, fraction of the heatcube's maximum.
        include_empty: keep the class ``()`` (the paper's ablation).
        variant: MCTS settings, ``"tuned"`` (default) or ``"paper"`` (Algorithm 1 as published).
        compare: planners also run at every replanning on the same nodes, e.g.
            ``("exact", "mcts", "mcts-paper")``; their returns are in ``replan_compared``.
        ground_truth: compute the ground-truth mixture and the metrics that need it.
        n_components: Gaussian components per class: ``"auto"`` (default, chosen per class by
            cross-validation), ``"paper"`` (ATC 3, THÖR 4, sim 1) or a positive integer.
        reg_covar: relative covariance ridge, ``"auto"`` (default) or a number >= 0.
        seed_dataset: seed of the train/test split and of the model fit (the env's
            ``seed_dataset``).
        detection: simulated and modelled detection, ``"gaussian"`` (default, paper eq. 9) or
            ``"hard_disc"`` (the reference code's simulated sensor; the belief keeps eq. 10).
        sensor_range: sensing radius r in metres (default 4).
        max_replans: stop an episode after this many replannings.
        cache: model cache, as for :func:`fit_model`.
        max_test_per_class: per-class cap of the test split, as for :func:`hig_env.datasets.load`
            (None: every test track once).
        progress: a progress bar (``tqdm``) advanced by the number of episodes done; the
            episodes then run in chunks (the results are the same: an episode's streams
            depend only on ``seed`` and its index).
        skip: test-split indices (``index`` of a result) not to run, e.g. those an
            interrupted run has finished; the others are the episodes they would have been.
        on_results: called with the results of every chunk of episodes as soon as it
            finishes (the episodes then run in chunks as with ``progress``).

    Returns:
        One dict per episode with ``index`` (in the test split), ``episode`` (its position
        among the episodes asked for), ``success``,
        ``n_measurements`` (the initial one included), ``n_detections``, ``n_replans``,
        ``stop``, ``ade``, ``de`` (T,), ``wall_time`` and ``eval_time`` (s),
        ``true_signature`` and ``map_signature`` (tuples; also ``*_str`` as the paper writes
        them), ``truth_map_signature``, ``weight_kld`` (one per measurement),
        ``variational_divergence``, the calibration metrics ``coverage_map`` and
        ``coverage_mix`` (share of the ``coverage_pairs`` (measurement, later time) pairs whose
        true position lies in the nominal 95 % region of the MAP component's and of the
        mixture's posterior 2-D marginal), ``prior_loglik`` (ln p of the test trajectory under
        the prior model, nats) and ``pred_loglik`` (divided by T), per-measurement
        arrays (``measurement_t``,
        ``measurement_robot``, ``measurement_z`` with NaN for misses, ``detected``,
        ``weights``, ``class_belief``, ``kl_reward``, ``ood``, ``rho``), per-replanning arrays
        (``replan_t``, ``replan_nodes``, ``replan_value``, ``replan_cube_max``,
        ``replan_compared``, ``heatcube_seconds``, ``plan_seconds``) and ``robot_path``, plus
        ``gain``, ``planner``, ``variant`` and ``scene``.
    """
    gain, planner, variant, iterations, threshold = map(
        params.check, _CHECKED, (gain, planner, variant, iterations, threshold)
    )
    seed, seed_dataset = params.check("seed", seed), params.check("seed_dataset", seed_dataset)
    compare_names = _names(compare, "compare")
    if episodes is not None and (
        not isinstance(episodes, (int, np.integer)) or isinstance(episodes, bool)
    ):  # before the data is read and the model fitted
        raise InvalidArgumentError(
            f"episodes must be an integer or None, got {short_repr(episodes)}"
        )
    skipped = _skipped(skip, on_results)
    train, test = _load_splits(
        scene, data_dir, test_data_dir, include_empty, seed_dataset, max_test_per_class
    )
    model = fit_model(
        train, n_components=n_components, reg_covar=reg_covar, seed=seed_dataset, cache=cache
    )
    play = functools.partial(
        _core.run_episodes,
        model,
        np.ascontiguousarray(test.trajectories, dtype=np.float64),
        gain=gain,
        planner=params.planner_name(planner, variant),
        iterations=int(iterations),
        threshold=float(threshold),
        seed=int(seed),
        compare=compare_names,
        ground_truth=bool(ground_truth),
        detection=detection,
        sensor_range=sensor_range,
        max_replans=max_replans,
    )
    labels = dict(scene=scene, gain=gain, planner=planner, variant=variant, compare=compare_names)
    labels["data_source"] = test.source
    indices = _episode_indices(len(test), episodes, seed)
    return _run_chunks(play, indices, skipped, labels, progress, on_results)


#: The arguments of :func:`run_experiment` checked against the parameter table.
_CHECKED = ("gain", "planner", "variant", "iterations", "threshold")


def _load_splits(
    scene: str,
    data_dir: str | os.PathLike[str] | None,
    test_data_dir: str | os.PathLike[str] | None,
    include_empty: bool,
    seed_dataset: int,
    max_test_per_class: Any,
) -> tuple[datasets.Dataset, datasets.Dataset]:
    """The training and the test split of ``scene``, as :func:`run_experiment` takes them
    (one load; the test cap leaves the training split as it is)."""
    return datasets.load_splits(
        scene,
        data_dir=data_dir,
        test_data_dir=test_data_dir,
        include_empty=include_empty,
        seed=seed_dataset,
        max_test_per_class=max_test_per_class,
    )


def _names(value: Any, name: str) -> list[str]:
    """``value`` as a list of names (a list or tuple of strings); a string, which would be
    read as its letters, or anything else is an :class:`InvalidArgumentError` naming
    ``name``."""
    if isinstance(value, (list, tuple)) and all(isinstance(c, str) for c in value):
        return list(value)
    raise InvalidArgumentError(
        f"{name} must be a list of planner names, e.g. ['exact'], got {short_repr(value)}"
    )


def _skipped(skip: Any, on_results: Any) -> set[int]:
    """The test-split indices of ``skip`` (checked), after checking ``on_results``."""
    if isinstance(skip, (str, bytes)) or not isinstance(skip, Collection):
        raise InvalidArgumentError(f"skip must be a collection of integers, got {skip!r}")
    skipped = {_skip_index(v) for v in skip}
    if on_results is not None and not callable(on_results):
        raise InvalidArgumentError(f"on_results must be callable or None, got {on_results!r}")
    return skipped


def _episode_indices(n: int, episodes: Any, seed: int) -> list[int]:
    """The test-split indices of the experiment's episodes: all ``n`` (``episodes`` None), or
    a sorted random subset of ``episodes`` drawn with ``seed``."""
    if episodes is None:
        return list(range(n))
    if not isinstance(episodes, (int, np.integer)) or isinstance(episodes, bool):
        raise InvalidArgumentError(
            f"episodes must be an integer or None, got {short_repr(episodes)}"
        )
    if not 1 <= episodes <= n:
        raise InvalidArgumentError(
            f"episodes must be in 1..{n} (the size of the test split), got {episodes}"
        )
    rng = np.random.default_rng(seed)
    return sorted(int(i) for i in rng.choice(n, size=int(episodes), replace=False))


def _run_chunks(
    play: Callable[[list[int]], list[dict[str, Any]]],
    indices: list[int],
    skipped: set[int],
    labels: dict[str, Any],
    progress: Any,
    on_results: Callable[[list[dict[str, Any]]], None] | None,
) -> list[dict[str, Any]]:
    """``play`` the episodes of ``indices`` not in ``skipped``, labelled with ``labels``, in
    chunks when there is a ``progress`` bar or ``on_results`` (called with every chunk)."""
    episode_of = {i: k for k, i in enumerate(indices)}
    indices = [i for i in indices if i not in skipped]
    # Chunks of about 2 % of the episodes (at least 2, one per core) for the progress bar.
    chunked = progress is not None or on_results is not None
    step = max(2, len(indices) // 50) if chunked else len(indices)
    results: list[dict[str, Any]] = []
    for start in range(0, len(indices), max(step, 1)):
        chunk = indices[start : start + step]
        done = play(chunk)
        for r in done:
            r["episode"] = episode_of[int(r["index"])]
            r.update(labels)
            r["compare"] = list(labels["compare"])
            r["true_signature_str"] = format_word(list(r["true_signature"]))
            r["map_signature_str"] = format_word(list(r["map_signature"]))
        results += done
        if on_results is not None:
            on_results(done)
        if progress is not None:
            progress.update(len(chunk))
    return results


def _skip_index(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InvalidArgumentError(f"skip must hold test-split indices (integers), got {v!r}")
    return int(v)


def planner_ratios(results: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """How close each compared planner came to the exact optimum over every replanning of
    ``results`` (which must have been run with ``"exact"`` in ``compare``): for each other
    compared planner, the mean and minimum of its return over the exact return, the share of
    replannings at >= 95 % and at the optimum (within 1e-9), and the number of replannings."""
    if not results:
        raise InvalidArgumentError("planner_ratios needs at least one result")
    names = list(results[0].get("compare", []))
    if "exact" not in names:
        raise InvalidArgumentError("the results were not run with 'exact' in compare")
    e = names.index("exact")
    rows = [np.asarray(r["replan_compared"], dtype=np.float64) for r in results]
    rows = [x for x in rows if x.size]
    if not rows:
        return {}
    table = np.concatenate(rows, axis=0)
    exact = table[:, e]
    keep = exact > 0
    out: dict[str, dict[str, float]] = {}
    for j, name in enumerate(names):
        if j == e:
            continue
        ratio = table[keep, j] / exact[keep]
        out[name] = {
            "mean": float(ratio.mean()) if ratio.size else float("nan"),
            "min": float(ratio.min()) if ratio.size else float("nan"),
            "share_95": 100.0 * float((ratio >= 0.95 - 1e-12).mean()) if ratio.size else 0.0,
            "share_optimal": 100.0 * float((ratio >= 1.0 - 1e-9).mean()) if ratio.size else 0.0,
            "replannings": float(ratio.size),
        }
    return out
