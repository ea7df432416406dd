"""Uncertainty of benchmark numbers: bootstrap intervals over episodes, a paired test between
two policies on the same episodes, and the interquartile mean over training seeds with
stratified bootstrap intervals (the aggregate of Agarwal et al., "Deep RL at the edge of the
statistical precipice", 2021).

Every resampling draws from a NumPy generator seeded by the caller, so an interval is
reproducible.

* Percentile bootstrap of a statistic ``s`` of ``n`` values: draw ``B`` resamples of ``n``
  indices with replacement, the interval is the ``(alpha / 2, 1 - alpha / 2)`` quantiles of
  ``s`` over the resamples.
* Paired test: the per-episode differences ``d_i = a_i - b_i``; the two-sided p-value of the
  sign-flip permutation test of ``mean(d) = 0``: ``(1 + #{|mean(s * d)| >= |mean(d)|}) /
  (1 + B)`` over ``B`` random sign vectors ``s`` (exact under the null that each difference is
  symmetric about 0).
* Sign test of a median: the per-episode differences ``d_i`` (a count such as the number of
  measurements, where a mean would hide a shift of the median), ``n`` the nonzero ones and
  ``k`` the smaller of the positive and negative counts; the two-sided exact p-value is
  ``min(1, 2 sum_{i <= k} C(n, i) / 2^n)`` (the binomial test of ``P(d > 0) = 1/2``,
  ``scipy.stats.binomtest(k, n).pvalue``), with the median of ``d`` as the difference.
* IQM of an ``(n_runs, n_tasks)`` score matrix (one score per training seed and env, e.g. the
  success rate of a seed's policy on an env's test episodes): the mean of the middle 50 % of
  all its values by rank (``scipy.stats.trim_mean(x, 0.25)``); the stratified bootstrap
  resamples the runs of each task with replacement, task by task (as ``rliable`` does).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .errors import InvalidArgumentError

__all__ = ["bootstrap_ci", "iqm", "iqm_ci", "paired_test", "sign_test"]

#: Resamples of every interval and test unless told otherwise.
N_RESAMPLES = 2000


def _values(x: npt.ArrayLike, what: str) -> npt.NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise InvalidArgumentError(f"{what} must be a non-empty 1-D sequence, got shape {a.shape}")
    return a


def bootstrap_ci(
    x: npt.ArrayLike,
    statistic: Callable[[npt.NDArray[np.float64]], float] = np.mean,
    *,
    confidence: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over the values ``x`` (NaN values are
    dropped; an all-NaN input gives ``(nan, nan)``)."""
    a = _values(x, "x")
    a = a[~np.isnan(a)]
    if not 0.0 < confidence < 1.0:
        raise InvalidArgumentError(f"confidence must be in (0, 1), got {confidence!r}")
    if a.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(n_resamples, a.size))
    stats = np.array([statistic(a[i]) for i in idx])
    lo, hi = np.quantile(stats, [(1 - confidence) / 2, (1 + confidence) / 2])
    return float(lo), float(hi)


def paired_test(
    a: npt.ArrayLike, b: npt.ArrayLike, *, n_resamples: int = N_RESAMPLES, seed: int = 0
) -> tuple[float, float]:
    """``(mean(a - b), two-sided p-value)`` of the sign-flip test on paired values (the same
    episodes played by two policies). Pairs with a NaN are dropped."""
    x, y = _values(a, "a"), _values(b, "b")
    if x.shape != y.shape:
        raise InvalidArgumentError(f"paired values differ in length: {x.size} vs {y.size}")
    d = x - y
    d = d[~np.isnan(d)]
    if d.size == 0:
        return float("nan"), float("nan")
    observed = abs(float(d.mean()))
    rng = np.random.default_rng(seed)
    signs = rng.choice(np.array([-1.0, 1.0]), size=(n_resamples, d.size))
    flipped = np.abs((signs * d).mean(axis=1))
    p = (1 + int(np.count_nonzero(flipped >= observed - 1e-12))) / (1 + n_resamples)
    return float(d.mean()), float(p)


def sign_test(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[float, float]:
    """``(median(a - b), two-sided p-value)`` of the exact sign test on paired values (see the
    module docs). Pairs with a NaN are dropped; no nonzero difference gives p = 1."""
    from math import comb

    x, y = _values(a, "a"), _values(b, "b")
    if x.shape != y.shape:
        raise InvalidArgumentError(f"paired values differ in length: {x.size} vs {y.size}")
    d = x - y
    d = d[~np.isnan(d)]
    if d.size == 0:
        return float("nan"), float("nan")
    pos, neg = int(np.count_nonzero(d > 0)), int(np.count_nonzero(d < 0))
    n, k = pos + neg, min(pos, neg)
    if n == 0:
        return float(np.median(d)), 1.0
    tail = sum(comb(n, i) for i in range(k + 1))
    return float(np.median(d)), float(min(1.0, 2 * tail / 2**n))


def iqm(scores: npt.ArrayLike) -> float:
    """Interquartile mean of all the values: the mean of those between the 25 % and 75 %
    quantiles by rank (``scipy.stats.trim_mean(values, 0.25)``)."""
    v = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    if v.size == 0:
        raise InvalidArgumentError("iqm of no values")
    cut = int(0.25 * v.size)
    return float(v[cut : v.size - cut].mean())


def iqm_ci(
    scores: npt.ArrayLike,
    *,
    confidence: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(IQM, low, high)`` of an ``(n_runs, n_tasks)`` score matrix (a 1-D input is one
    task), with the stratified bootstrap interval: every resample draws, for each task, its
    runs with replacement."""
    m = np.asarray(scores, dtype=np.float64)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2 or m.size == 0:
        raise InvalidArgumentError(f"scores must be (n_runs, n_tasks), got shape {m.shape}")
    rng = np.random.default_rng(seed)
    n_runs, n_tasks = m.shape
    idx = rng.integers(0, n_runs, size=(n_resamples, n_runs, n_tasks))
    cols = np.arange(n_tasks)[None, :]
    stats = np.array([iqm(m[i, cols]) for i in idx])
    lo, hi = np.quantile(stats, [(1 - confidence) / 2, (1 + confidence) / 2])
    return iqm(m), float(lo), float(hi)
