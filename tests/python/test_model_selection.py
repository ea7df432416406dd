"""Model selection (``n_components="auto"``) and the calibration metrics, against NumPy/SciPy
oracles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp
from scipy.stats import chi2, multivariate_normal

import hig_env
from hig_env import _core
from hig_env.envs import HomotopicTrackingEnv
from hig_env.errors import InvalidArgumentError
from hig_env.experiment import fit_model
from hig_env.summary import format_summary

# Synthetic fallbacks warn (SyntheticDataWarning); these tests load synthetic data on purpose.
pytestmark = pytest.mark.filterwarnings("ignore::hig_env.errors.SyntheticDataWarning")


def clustered_tracks(rng: np.random.Generator, n: int, centres: list[float], t_len: int = 3):
    """Tracks of ``t_len`` points (dimension 2 t_len) from isotropic clusters offset along y."""
    k = len(centres)
    base = np.stack([np.linspace(-8.0, 8.0, t_len), np.zeros(t_len)], axis=-1)
    out = np.repeat(base[None], n, axis=0)
    for i in range(n):
        out[i, :, 1] += centres[i % k]
    return out + 0.3 * rng.standard_normal(out.shape)


def two_class_data(seed: int = 0):
    """Class (1,) from three well-separated clusters, class (-1,) from one."""
    rng = np.random.default_rng(seed)
    a = clustered_tracks(rng, 240, [-6.0, 0.0, 6.0])
    b = clustered_tracks(rng, 240, [3.0])
    trajs = np.concatenate([a, b])
    labels = [(1,)] * len(a) + [(-1,)] * len(b)
    return trajs, labels


def test_auto_picks_the_true_number_of_components():
    trajs, labels = two_class_data()
    model = hig_env.HomotopicModel.fit(trajs, labels, "sim3", seed=3)
    sel = {s["class"]: s for s in model.selection}
    assert sel[(1,)]["n_components"] == 3, sel[(1,)]
    assert sel[(-1,)]["n_components"] == 1, sel[(-1,)]
    for s in sel.values():
        assert s["method"] == "cv"
        assert s["folds"] == 5
        assert s["n_tracks"] == 240
    for h, tried in (((1,), [1, 2, 3, 4]), ((-1,), [1, 2])):
        # Forward search over N_C: it stops at the first N_C scoring below the previous one.
        assert sorted({c["n_components"] for c in sel[h]["candidates"]}) == tried
    for s in sel.values():
        assert s["ridge"] in {c["ridge"] for c in s["candidates"]}
        assert s["ridge_abs"] > 0
        assert all(np.isfinite(c["cv_loglik"]) for c in s["candidates"])
        for c in s["candidates"]:
            assert (c["n_components"] == 1) == np.isfinite(c["cv_coverage"])
    # The model has the chosen components per class.
    counts = np.bincount(model.component_class, minlength=2)
    classes = model.classes
    for h, s in sel.items():
        assert counts[classes.index(h)] == s["n_components"]
    # For the three-cluster class, the chosen candidate beats every single-Gaussian one.
    s = sel[(1,)]
    best_one = max(c["cv_loglik"] for c in s["candidates"] if c["n_components"] == 1)
    chosen = [
        c["cv_loglik"]
        for c in s["candidates"]
        if c["n_components"] == 3 and c["ridge"] == s["ridge"]
    ]
    assert chosen[0] > best_one + 1.0


def test_selection_is_deterministic_and_survives_save(tmp_path):
    trajs, labels = two_class_data(1)
    a = hig_env.HomotopicModel.fit(trajs, labels, "sim3", seed=5)
    b = hig_env.HomotopicModel.fit(trajs, labels, "sim3", seed=5)
    # repr: the NaN coverages of N_C >= 2 candidates compare equal as text.
    assert repr(a.selection) == repr(b.selection)
    np.testing.assert_array_equal(a.means, b.means)
    path = tmp_path / "m.model"
    a.save(str(path))
    c = hig_env.HomotopicModel.load(str(path))
    assert repr(c.selection) == repr(a.selection)


def test_fixed_values_are_kept():
    trajs, labels = two_class_data(2)
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=2, reg_covar=1e-6)
    assert [s["method"] for s in m.selection] == ["fixed", "fixed"]
    assert [s["n_components"] for s in m.selection] == [2, 2]
    assert all(s["candidates"] == [] for s in m.selection)
    # Fixed N_C, ridge chosen: only that N_C is cross-validated.
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=2)
    for s in m.selection:
        assert s["method"] == "cv" and {c["n_components"] for c in s["candidates"]} == {2}
    # "paper" is the scene's fixed count (sim 1).
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components="paper", reg_covar=1e-6)
    assert m.total_components == 2


def test_small_classes_get_one_component():
    rng = np.random.default_rng(4)
    trajs = np.concatenate(
        [clustered_tracks(rng, 200, [-6.0, 6.0]), clustered_tracks(rng, 1, [0.0])]
    )
    labels = [(1,)] * 200 + [(-1,)]
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3")
    sel = {s["class"]: s for s in m.selection}
    assert sel[(-1,)]["method"] == "too_small"
    assert sel[(-1,)]["n_components"] == 1
    assert sel[(1,)]["n_components"] == 2


def shared_structure_data(seed: int, n_classes: int = 5, n: int = 9, t_len: int = 12):
    """Few tracks per class in 2 t_len dimensions, every class with the same smooth deviations
    (a random speed and a random lateral offset) around its own straight path."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, t_len)
    trajs, labels = [], []
    for h in range(n_classes):
        for _ in range(n):
            speed = 1.0 + 0.2 * rng.standard_normal()
            side = 0.5 * rng.standard_normal()
            x = -8.0 + 16.0 * np.clip(s * speed, 0.0, 1.2)
            y = 2.0 * h + side + 0.05 * rng.standard_normal(t_len)
            trajs.append(np.stack([x, y], axis=-1))
            labels.append((h + 1,))
    return np.asarray(trajs), labels


def pooled_scatter(x: np.ndarray, labels: list[tuple[int, ...]]) -> np.ndarray:
    """S_W = sum_h sum_i (Y_i - m_h)(Y_i - m_h)^T / (N - H), tracks flattened (x0, y0, x1, ...)."""
    flat = x.reshape(len(x), -1)
    lab = np.array([lb[0] for lb in labels])
    s = np.zeros((flat.shape[1], flat.shape[1]))
    for h in np.unique(lab):
        d = flat[lab == h] - flat[lab == h].mean(axis=0)
        s += d.T @ d
    return s / (len(flat) - len(np.unique(lab)))


def test_shrunk_covariance_against_numpy():
    trajs, labels = shared_structure_data(0)
    alpha, ridge = 0.4, 1e-3
    m = hig_env.HomotopicModel.fit(
        trajs, labels, "sim5", n_components=1, reg_covar=ridge, shrinkage=alpha, cache=False
    )
    sh = m.shrinkage
    assert (sh["selected"], sh["alpha"], sh["ridge"], sh["candidates"]) == (False, alpha, ridge, [])
    sw = pooled_scatter(trajs, labels)
    flat = trajs.reshape(len(trajs), -1)
    lab = np.array([lb[0] for lb in labels])
    for c, h in enumerate(m.component_class):
        word = m.classes[h]
        xs = flat[lab == word[0]]
        d = xs - xs.mean(axis=0)
        scatter = d.T @ d / len(xs)
        scale = xs.var(axis=0).mean()  # the class's mean per-coordinate variance
        want = (1 - alpha) * scatter + alpha * sw + ridge * scale * np.eye(flat.shape[1])
        np.testing.assert_allclose(m.covariances()[c], want, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(m.ridges[h], ridge * scale, rtol=1e-12)


def test_auto_shrinkage_is_the_best_candidate_and_pools_shared_structure():
    trajs, labels = shared_structure_data(1)
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim5", cache=False)
    sh = m.shrinkage
    assert sh["selected"] and sh["folds"] == 5
    cands = sh["candidates"]
    # 6 weights x 6 ridges x (no tail + 5 tail weights x 4 tail scales).
    assert len(cands) == 6 * 6 * 21
    assert sorted({c["alpha"] for c in cands}) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert all(c["tail_scale"] == 1.0 for c in cands if c["tail_weight"] == 0.0)
    best = max((c for c in cands if np.isfinite(c["cv_loglik"])), key=lambda c: c["cv_loglik"])
    chosen = (sh["alpha"], sh["ridge"], sh["tail_weight"], sh["tail_scale"])
    assert chosen == (best["alpha"], best["ridge"], best["tail_weight"], best["tail_scale"])
    # 9 tracks per class in 24 dimensions, one deviation structure: pooling must win.
    ridge_only = max(c["cv_loglik"] for c in cands if c["alpha"] == 0.0)
    assert sh["alpha"] > 0 and best["cv_loglik"] > ridge_only + 5.0
    # The fit uses the chosen regularisation; a fixed ridge alone means no shrinkage.
    assert all(s["ridge"] == sh["ridge"] for s in m.selection)
    fixed = hig_env.HomotopicModel.fit(trajs, labels, "sim5", reg_covar=1e-3, cache=False)
    assert fixed.shrinkage["selected"] is False and fixed.shrinkage["alpha"] == 0.0
    # Shrinkage raises the held-out likelihood of new tracks of the same structure.
    new_trajs, new_labels = shared_structure_data(2)
    assert m.log_likelihood(new_trajs).mean() > fixed.log_likelihood(new_trajs).mean()


def heavy_tailed_data(seed: int, n_classes: int = 3, n: int = 40, t_len: int = 6):
    """Straight tracks per class with smooth deviations; one track in four deviates five times
    as far (a scale mixture, the heavy tails of real tracks)."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, t_len)
    trajs, labels = [], []
    for h in range(n_classes):
        for i in range(n):
            scale = 5.0 if i % 4 == 0 else 1.0
            speed = 1.0 + scale * 0.1 * rng.standard_normal()
            side = scale * 0.3 * rng.standard_normal()
            x = -8.0 + 16.0 * s * speed + scale * 0.05 * rng.standard_normal(t_len)
            y = 3.0 * h + side + scale * 0.05 * rng.standard_normal(t_len)
            trajs.append(np.stack([x, y], axis=-1))
            labels.append((h + 1,))
    return np.asarray(trajs), labels


def test_heavy_tails_are_twin_components_of_the_contaminated_normal():
    trajs, labels = heavy_tailed_data(4)
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", cache=False)
    sh = m.shrinkage
    eps, kappa = sh["tail_weight"], sh["tail_scale"]
    assert eps > 0.0 and kappa > 1.0, sh
    no_tail = max(c["cv_loglik"] for c in sh["candidates"] if c["tail_weight"] == 0.0)
    assert max(c["cv_loglik"] for c in sh["candidates"]) > no_tail + 1.0
    # Two components per class and Gaussian: one narrow, one kappa times as wide, same mean.
    cls = m.component_class
    assert m.total_components == 2 * len(m.classes)
    means, covs, w_in = m.means, m.covariances(), m.weights_in_class
    for h in range(len(m.classes)):
        a, b = np.flatnonzero(cls == h)
        np.testing.assert_array_equal(means[a], means[b])
        np.testing.assert_allclose(covs[b], kappa * covs[a], rtol=1e-12)
        np.testing.assert_allclose([w_in[a], w_in[b]], [1.0 - eps, eps], rtol=1e-12)
    # The model's density of new tracks is the contaminated normal of the narrow part (SciPy).
    new, new_labels = heavy_tailed_data(5)
    x = new.reshape(len(new), -1)
    prior = m.class_prior
    per_class = []
    for h in range(len(m.classes)):
        a = np.flatnonzero(cls == h)[0]
        mean, cov = means[a].reshape(-1), covs[a]
        per_class.append(
            np.log(prior[h])
            + np.logaddexp(
                np.log1p(-eps) + multivariate_normal(mean, cov).logpdf(x),
                np.log(eps) + multivariate_normal(mean, kappa * cov).logpdf(x),
            )
        )
    np.testing.assert_allclose(m.log_likelihood(new), logsumexp(per_class, axis=0), rtol=1e-9)
    # A fixed ridge keeps Gaussian components (and fits new tracks worse); a fixed alpha with
    # the ridge chosen still chooses the tail.
    fixed = hig_env.HomotopicModel.fit(trajs, labels, "sim3", reg_covar=1e-3, cache=False)
    assert fixed.shrinkage["tail_weight"] == 0.0 and fixed.total_components == len(m.classes)
    assert m.log_likelihood(new).mean() > fixed.log_likelihood(new).mean()
    fixed_alpha = hig_env.HomotopicModel.fit(
        trajs, labels, "sim3", shrinkage=sh["alpha"], cache=False
    )
    assert fixed_alpha.shrinkage["tail_weight"] == eps


@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan"), "big", True])
def test_bad_shrinkage_names_the_field(value):
    trajs, labels = shared_structure_data(3)
    with pytest.raises(InvalidArgumentError, match="shrinkage must be a number in"):
        hig_env.HomotopicModel.fit(trajs, labels, "sim5", shrinkage=value, cache=False)


def test_held_out_log_likelihood_against_scipy():
    trajs, labels = two_class_data(6)
    rng = np.random.default_rng(0)
    test = np.concatenate(
        [clustered_tracks(rng, 20, [-6.0, 0.0, 6.0]), clustered_tracks(rng, 10, [3.0])]
    )
    model = hig_env.HomotopicModel.fit(trajs, labels, "sim3", seed=0)
    got = model.log_likelihood(test)
    x = test.reshape(len(test), -1)
    comps = [
        np.log(w) + multivariate_normal(mean=m.reshape(-1), cov=c).logpdf(x)
        for w, m, c in zip(model.weights, model.means, model.covariances(), strict=False)
    ]
    want = logsumexp(np.array(comps), axis=0)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-8)


def test_held_out_log_likelihood_against_scikit_learn():
    sklearn_mixture = pytest.importorskip("sklearn.mixture")
    rng = np.random.default_rng(7)
    trajs = clustered_tracks(rng, 300, [-6.0, 0.0, 6.0])
    labels = [(1,)] * len(trajs)
    test = clustered_tracks(rng, 30, [-6.0, 0.0, 6.0])
    model = hig_env.HomotopicModel.fit(trajs, labels, "sim3")
    k = model.total_components
    gm = sklearn_mixture.GaussianMixture(n_components=k, covariance_type="full")
    gm.weights_ = model.weights
    gm.means_ = model.means.reshape(k, -1)
    gm.covariances_ = model.covariances()
    gm.precisions_cholesky_ = np.array(
        [np.linalg.inv(np.linalg.cholesky(c)).T for c in model.covariances()]
    )
    np.testing.assert_allclose(
        model.log_likelihood(test), gm.score_samples(test.reshape(len(test), -1)), rtol=1e-9
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_components": 0}, "n_components must be a positive integer.*got 0"),
        ({"n_components": "autox"}, "n_components must be .*got ['\"]autox['\"]"),
        ({"n_components": True}, "n_components must be .*got True"),
        ({"n_components": 2.5}, "n_components must be .*got 2.5"),
        ({"reg_covar": -1.0}, "reg_covar must be a finite number >= 0.*got -1.0"),
        ({"reg_covar": "big"}, "reg_covar must be .*got ['\"]big['\"]"),
        ({"reg_covar": float("nan")}, "reg_covar must be .*got nan"),
    ],
)
def test_bad_values_name_the_field(kwargs, match):
    trajs, labels = two_class_data(8)
    with pytest.raises(InvalidArgumentError, match=match):
        hig_env.HomotopicModel.fit(trajs, labels, "sim3", **kwargs)
    train = hig_env.datasets.load("sim3", "train")
    with pytest.raises(InvalidArgumentError, match=match):
        fit_model(train, cache=False, **kwargs)
    with pytest.raises(InvalidArgumentError, match=match):
        HomotopicTrackingEnv(scene="sim3", **kwargs)


def test_log_likelihood_shape_errors():
    trajs, labels = two_class_data(9)
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=1, reg_covar=1e-6)
    with pytest.raises(InvalidArgumentError, match=r"shape \(N, 3, 2\)"):
        m.log_likelihood(np.zeros((2, 4, 2)))
    bad = trajs[:2].copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(InvalidArgumentError, match=r"trajectories\[1, 2, 0\] is not finite"):
        m.log_likelihood(bad)


# ---------------------------------------------------------------- predictive regions


def test_single_gaussian_region_is_the_chi2_ellipse():
    rng = np.random.default_rng(0)
    mu = np.array([1.0, -2.0])
    cov = np.array([[2.0, 0.6], [0.6, 0.5]])
    pts = mu + rng.standard_normal((400, 2)) * 2.5
    got = _core.in_predictive_region(np.ones(1), mu[None], cov[None], pts, level=0.95)
    d = pts - mu
    maha = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
    np.testing.assert_array_equal(got, maha <= chi2.ppf(0.95, df=2))
    got80 = _core.in_predictive_region(np.ones(1), mu[None], cov[None], pts, level=0.8)
    np.testing.assert_array_equal(got80, maha <= chi2.ppf(0.8, df=2))


def mixture_logpdf(x, w, m, c):
    return logsumexp(
        np.array(
            [
                np.log(wi) + multivariate_normal(mean=mi, cov=ci).logpdf(x)
                for wi, mi, ci in zip(w, m, c, strict=False)
            ]
        ),
        axis=0,
    )


def test_mixture_region_is_the_highest_density_region():
    rng = np.random.default_rng(1)
    w = np.array([0.6, 0.3, 0.1])
    m = np.array([[0.0, 0.0], [3.0, 1.0], [-4.0, 2.0]])
    c = np.array([np.eye(2), [[1.0, 0.5], [0.5, 1.0]], 0.3 * np.eye(2)])
    # Oracle threshold from many NumPy samples: c_95 = 5 % quantile of ln p(X), X ~ p.
    n = 200_000
    k = rng.choice(3, size=n, p=w)
    samples = np.empty((n, 2))
    for j in range(3):
        idx = np.flatnonzero(k == j)
        samples[idx] = rng.multivariate_normal(m[j], c[j], size=len(idx))
    threshold = np.quantile(mixture_logpdf(samples, w, m, c), 0.05)
    pts = rng.uniform(-7.0, 7.0, size=(600, 2))
    lp = mixture_logpdf(pts, w, m, c)
    got = _core.in_predictive_region(w, m, c, pts, samples=4000, seed=3)
    # Away from the boundary the region agrees with the oracle.
    clear = np.abs(lp - threshold) > 0.3
    np.testing.assert_array_equal(got[clear], lp[clear] >= threshold)
    # And it holds about 95 % of the mixture's own draws.
    share = _core.in_predictive_region(w, m, c, samples[:3000], samples=4000, seed=4).mean()
    assert 0.93 < share < 0.97
    with pytest.raises(InvalidArgumentError, match="level must be in"):
        _core.in_predictive_region(w, m, c, pts, level=1.0)


def test_episode_coverage_against_a_replay():
    train = hig_env.datasets.load("sim3", "train")
    test = hig_env.datasets.load("sim3", "test")
    model = fit_model(train, cache=False)
    res = hig_env.run_experiment("sim3", planner="exact", episodes=3, cache=False, seed=2)
    q = chi2.ppf(0.95, df=2)
    for r in res:
        truth = test.trajectories[r["index"]]
        b = hig_env.Belief(model)
        inside = pairs = 0
        for t, robot, z in zip(
            r["measurement_t"], r["measurement_robot"], r["measurement_z"], strict=False
        ):
            b.update(tuple(robot), int(t), None if np.isnan(z[0]) else tuple(z))
            c = int(np.argmax(b.weights))
            for s in range(int(t) + 1, model.t_len):
                mu, cov = b.marginal(s)
                d = truth[s] - mu[c]
                inside += d @ np.linalg.solve(cov[c], d) <= q
                pairs += 1
        assert r["coverage_pairs"] == pairs
        assert r["coverage_map"] == pytest.approx(inside / pairs, abs=1e-12)
        assert 0.0 <= r["coverage_mix"] <= 1.0
        ll = model.log_likelihood(truth[None])[0]
        assert r["prior_loglik"] == pytest.approx(ll, rel=1e-9)
        assert r["pred_loglik"] == pytest.approx(ll / model.t_len, rel=1e-9)
    s = hig_env.summarize(res)
    pooled = sum(r["coverage_map"] * r["coverage_pairs"] for r in res) / sum(
        r["coverage_pairs"] for r in res
    )
    assert s["coverage_map_pct"] == pytest.approx(100.0 * pooled)
    assert "coverage_map %" in format_summary([("x", s)])
    assert s["pred_loglik"] == pytest.approx(np.mean([r["pred_loglik"] for r in res]))
