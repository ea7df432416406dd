"""The homotopic model and the online belief against independent NumPy/SciPy oracles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import hig_env
from hig_env.errors import DataNotFoundError, InvalidArgumentError, ModelFileError

T = 100


def walks(rng: np.random.Generator, n: int, t_len: int = T, y_range=(-8.0, 8.0)) -> np.ndarray:
    """Noisy left-to-right walks across the sim3 domain, shape (n, t_len, 2)."""
    s = np.linspace(0.0, 1.0, t_len)
    y0 = rng.uniform(*y_range, n)
    y1 = rng.uniform(*y_range, n)
    amp = rng.uniform(-1.5, 1.5, n)
    x = -10.0 + 20.0 * s[None, :] + 0.03 * rng.standard_normal((n, t_len))
    y = (
        y0[:, None]
        + (y1 - y0)[:, None] * s[None, :]
        + amp[:, None] * np.sin(np.pi * s)[None, :]
        + 0.03 * rng.standard_normal((n, t_len))
    )
    return np.stack([x, y], axis=-1)


def labelled_walks(seed: int, n: int, t_len: int = T, min_count: int = 12):
    scene = hig_env.Scene.builtin("sim3")
    trajs = walks(np.random.default_rng(seed), n, t_len)
    labels = [tuple(scene.signature(p)) for p in trajs]
    counts: dict[tuple[int, ...], int] = {}
    for h in labels:
        counts[h] = counts.get(h, 0) + 1
    keep = [i for i, h in enumerate(labels) if counts[h] >= min_count]
    return trajs[keep], [labels[i] for i in keep]


@pytest.fixture(scope="module")
def model() -> hig_env.HomotopicModel:
    trajs, labels = labelled_walks(0, 500)
    return hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=2, reg_covar=1e-6, seed=1)


# ---------------------------------------------------------------- EM against scikit-learn


def precisions(covs: np.ndarray) -> np.ndarray:
    """Symmetric inverses through the Cholesky factors."""
    out = []
    for c in covs:
        li = np.linalg.inv(np.linalg.cholesky(c))
        out.append(li.T @ li)
    return np.array(out)


@pytest.mark.parametrize("t_len", [8, T])
def test_em_matches_sklearn_on_held_out_data(t_len):
    sklearn_mixture = pytest.importorskip("sklearn.mixture")
    rng = np.random.default_rng(3)
    # Three overlapping lanes of walks above the obstacles (one homotopy class, several modes).
    lanes = [walks(rng, 260, t_len, (lo, lo + 3.0)) for lo in (2.0, 3.0, 4.5)]
    data = np.concatenate(lanes).reshape(-1, 2 * t_len)
    data = data[rng.permutation(len(data))]
    train, test = data[:600], data[600:]
    ridge = 1e-6
    ours = hig_env.fit_gaussian_mixture(train, 3, ridge=ridge, seed=0)
    assert ours["converged"]
    np.testing.assert_allclose(ours["weights"].sum(), 1.0, rtol=0, atol=1e-12)
    sk = sklearn_mixture.GaussianMixture(
        n_components=3,
        covariance_type="full",
        reg_covar=ridge,
        tol=1e-3,
        max_iter=100,
        weights_init=ours["init_weights"],
        means_init=ours["init_means"],
        precisions_init=precisions(ours["init_covariances"]),
    ).fit(train)
    # Independent evaluation of our mixture on the held-out data.
    comp = np.stack(
        [
            np.log(w) + multivariate_normal(m, c).logpdf(test)
            for w, m, c in zip(ours["weights"], ours["means"], ours["covariances"], strict=True)
        ]
    )
    peak = comp.max(axis=0)
    our_ll = float(np.mean(peak + np.log(np.exp(comp - peak).sum(axis=0))))
    sk_ll = float(sk.score(test))
    assert abs(our_ll - sk_ll) <= 0.01 * abs(sk_ll), (our_ll, sk_ll)
    assert abs(ours["lower_bound"] - sk.lower_bound_) <= 0.01 * abs(sk.lower_bound_)
    # Same iteration from the same start: same number of EM steps.
    assert ours["n_iter"] == sk.n_iter_


def test_model_fit_uses_the_same_em():
    trajs = walks(np.random.default_rng(4), 120, 30, (3.0, 8.0))
    scene = hig_env.Scene.builtin("sim3")
    labels = [tuple(scene.signature(p)) for p in trajs]
    assert len(set(labels)) == 1
    m = hig_env.HomotopicModel.fit(trajs, labels, "sim3", n_components=2, reg_covar=1e-6, seed=5)
    direct = hig_env.fit_gaussian_mixture(
        trajs.reshape(len(trajs), -1), 2, ridge=float(m.ridges[0]), seed=5
    )
    np.testing.assert_array_equal(m.weights_in_class, direct["weights"])
    np.testing.assert_array_equal(m.means.reshape(2, -1), direct["means"])
    np.testing.assert_array_equal(m.covariances(), direct["covariances"])
    # The relative ridge is 1e-6 times the mean per-coordinate variance of the class.
    flat = trajs.reshape(len(trajs), -1)
    np.testing.assert_allclose(m.ridges[0], 1e-6 * flat.var(axis=0).mean(), rtol=1e-10)


# ------------------------------------------------- conditioning against dense NumPy algebra


def noise_var(model, x, z) -> float:
    s = model.sensor
    return s["sigma0_sq"] + s["alpha"] * float(np.hypot(x[0] - z[0], x[1] - z[1]))


def dense_condition(mean, cov, dets):
    """Full 2T-dimensional conditioning on detections [(t, z, r)]; returns mean, cov, loglik."""
    if not dets:
        return mean, cov, 0.0
    idx = np.array([[2 * t, 2 * t + 1] for t, _, _ in dets]).ravel()
    z = np.array([zz for _, zz, _ in dets]).ravel()
    s = cov[np.ix_(idx, idx)] + np.diag(np.repeat([r for _, _, r in dets], 2))
    c = cov[:, idx]
    gain = np.linalg.solve(s, c.T).T
    post_mean = mean + gain @ (z - mean[idx])
    post_cov = cov - gain @ c.T
    ll = multivariate_normal(mean[idx], s).logpdf(z)
    return post_mean, post_cov, float(ll)


def gamma(model, x, m, p) -> float:
    s = model.sensor
    r2 = s["range"] ** 2
    e = np.asarray(x) - m
    a = p + r2 * np.eye(2)
    return float(
        s["amplitude"]
        * np.linalg.det(p / r2 + np.eye(2)) ** -0.5
        * np.exp(-0.5 * e @ np.linalg.solve(a, e))
    )


@pytest.mark.parametrize("k", [1, 5, 20])
def test_conditioning_matches_numpy(model, k):
    rng = np.random.default_rng(10 + k)
    means = model.means.reshape(model.total_components, -1)
    covs = model.covariances()
    belief = hig_env.Belief(model)
    times = np.sort(rng.choice(T, size=k, replace=False))
    dets = []
    for t in times:
        c_true = int(rng.integers(model.total_components))
        z = means[c_true, 2 * t : 2 * t + 2] + rng.normal(0.0, 0.3, 2)
        x = z + rng.normal(0.0, 2.0, 2)
        belief.update(x, int(t), z)
        dets.append((int(t), z, noise_var(model, x, z)))
    terms = belief.weight_terms
    for c in range(model.total_components):
        pm, pc, ll = dense_condition(means[c], covs[c], dets)
        scale = np.abs(np.diag(pc)).max()
        for t in range(T):
            m2, s2 = belief.marginal(t)
            np.testing.assert_allclose(m2[c], pm[2 * t : 2 * t + 2], rtol=1e-8, atol=1e-8)
            np.testing.assert_allclose(
                s2[c], pc[2 * t : 2 * t + 2, 2 * t : 2 * t + 2], rtol=0, atol=1e-8 * scale
            )
        for t in (0, T // 2, T - 2):
            m4, s4 = belief.joint(t)
            np.testing.assert_allclose(m4[c], pm[2 * t : 2 * t + 4], rtol=1e-8, atol=1e-8)
            np.testing.assert_allclose(
                s4[c], pc[2 * t : 2 * t + 4, 2 * t : 2 * t + 4], rtol=0, atol=1e-8 * scale
            )
        assert abs(terms["log_likelihood"][c] - ll) <= 1e-8 * abs(ll), (c, ll)
        np.testing.assert_allclose(belief.posterior_means()[c].ravel(), pm, rtol=1e-8, atol=1e-8)


def test_weights_follow_the_formula(model):
    rng = np.random.default_rng(7)
    means = model.means.reshape(model.total_components, -1)
    covs = model.covariances()
    classes = model.classes
    belief = hig_env.Belief(model)
    np.testing.assert_allclose(belief.weights, model.weights, rtol=1e-12)
    dets = []
    log_detect = np.zeros(model.total_components)
    plan = [(3, True), (15, False), (30, True), (44, True), (60, False), (75, True)]
    for k, (t, detect) in enumerate(plan):
        z = means[0, 2 * t : 2 * t + 2] + rng.normal(0.0, 0.2, 2)
        x = z + np.array([1.0, -1.5])
        want_gamma = []
        for c in range(model.total_components):
            pm, pc, _ = dense_condition(means[c], covs[c], dets)
            g = gamma(model, x, pm[2 * t : 2 * t + 2], pc[2 * t : 2 * t + 2, 2 * t : 2 * t + 2])
            want_gamma.append(g)
            log_detect[c] += np.log(g) if detect else np.log1p(-g)
        belief.update(x, t, z if detect else None)
        np.testing.assert_allclose(belief.gammas(k), want_gamma, rtol=1e-9)
        if detect:
            dets.append((t, z, noise_var(model, x, z)))
    # Homotopic belief: P(h) over the classes compatible with rho (exactly 0 elsewhere).
    rho = belief.rho
    prior = model.class_prior
    compat = np.array([h[: len(rho)] == rho for h in classes])
    want_h = np.where(compat, prior, 0.0) / prior[compat].sum()
    np.testing.assert_allclose(belief.homotopic_belief, want_h, rtol=1e-12)
    assert np.all(belief.homotopic_belief[~compat] == 0.0)
    # log w_c = ln w_{c|h} + ln p(h_c | rho) + ln N(z_O; ...) + detection terms.
    lw = []
    for c in range(model.total_components):
        _, _, ll = dense_condition(means[c], covs[c], dets)
        h = model.component_class[c]
        with np.errstate(divide="ignore"):
            lw.append(np.log(model.weights_in_class[c]) + np.log(want_h[h]) + ll + log_detect[c])
    lw = np.array(lw)
    w = np.exp(lw - lw[np.isfinite(lw)].max())
    np.testing.assert_allclose(belief.weights, w / w.sum(), rtol=1e-7, atol=1e-300)
    assert np.isfinite(belief.weights).all()


# ------------------------------------------------------------------ VOMP and homotopic belief


def test_vomp_probabilities(model):
    prior = model.class_prior
    assert abs(prior.sum() - 1.0) < 1e-12
    pw = np.array([model.word_probability(h) for h in model.classes])
    np.testing.assert_allclose(prior, pw / pw.sum(), rtol=1e-12)
    # P sums to at most 1 over all reduced words and approaches 1 with longer words.
    letters = [1, -1, 2, -2, 3, -3]
    total = 0.0
    for n in range(0, 6):
        for w in itertools.product(letters, repeat=n):
            if all(a != -b for a, b in itertools.pairwise(w)):
                total += model.word_probability(w)
    assert 0.97 < total <= 1.0 + 1e-12
    assert model.word_probability((1, -1)) == 0.0


def test_empty_rho_and_ood(model):
    belief = hig_env.Belief(model)
    assert belief.rho == ()
    np.testing.assert_allclose(belief.homotopic_belief, model.class_prior, rtol=1e-15)
    assert not belief.ood
    # Walking right to left above obstacles 3 and 2 gives rho = (-3, -2): no class of
    # left-to-right walks starts so, so the belief is out of distribution and kept.
    assert not any(h[:1] == (-3,) for h in model.classes)
    belief.update((5.0, 9.0), 1, (5.0, 9.0))
    kept = belief.homotopic_belief.copy()
    info = belief.update((-2.0, 9.0), 2, (-2.0, 9.0))
    assert info["rho"] == (-3, -2)
    assert info["ood"] and belief.ood
    np.testing.assert_array_equal(belief.homotopic_belief, kept)
    assert np.isfinite(belief.weights).all() and abs(belief.weights.sum() - 1.0) < 1e-12
    # Walking back cancels the letters: rho = () and in distribution again.
    info = belief.update((5.0, 9.0), 3, (5.0, 9.0))
    assert info["rho"] == () and not info["ood"]


# ------------------------------------------------------------------------ model files


def test_model_file_round_trip_and_errors(model, tmp_path):
    path = tmp_path / "model.hig"
    model.save(path)
    back = hig_env.HomotopicModel.load(str(path))
    assert back.classes == model.classes and back.scene == "sim3" and back.t_len == T
    np.testing.assert_array_equal(back.means, model.means)
    np.testing.assert_array_equal(back.covariances(), model.covariances())
    np.testing.assert_array_equal(back.weights, model.weights)
    data = path.read_bytes()
    trunc = tmp_path / "trunc.hig"
    trunc.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="truncated"):
        hig_env.HomotopicModel.load(trunc)
    other = tmp_path / "v99.hig"
    other.write_bytes(data[:8] + (99).to_bytes(4, "little") + data[12:])
    with pytest.raises(ModelFileError, match="version 99"):
        hig_env.HomotopicModel.load(other)
    flipped = bytearray(data)
    flipped[-10] ^= 0xFF
    bad = tmp_path / "bad.hig"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(ModelFileError, match="corrupt"):
        hig_env.HomotopicModel.load(bad)
    with pytest.raises(DataNotFoundError):
        hig_env.HomotopicModel.load(tmp_path / "absent.hig")
    with pytest.raises(FileNotFoundError):
        hig_env.HomotopicModel.load(tmp_path / "absent.hig")


# ------------------------------------------------------------------------ argument errors


def test_argument_errors(model):
    belief = hig_env.Belief(model)
    with pytest.raises(InvalidArgumentError):
        belief.update((0.0, 0.0), -1)
    with pytest.raises(InvalidArgumentError):
        belief.update((0.0, 0.0), T)
    with pytest.raises(InvalidArgumentError):
        belief.update((np.nan, 0.0), 3)
    with pytest.raises(InvalidArgumentError):
        belief.update((0.0, 0.0), 3, (0.0, np.inf))
    belief.update((0.0, 0.0), 10)
    with pytest.raises(InvalidArgumentError, match="non-decreasing"):
        belief.update((0.0, 0.0), 9)
    with pytest.raises(InvalidArgumentError):
        belief.marginal(T)
    with pytest.raises(InvalidArgumentError):
        belief.joint(T - 1)
    trajs = walks(np.random.default_rng(1), 20, 10)
    with pytest.raises(InvalidArgumentError, match="not a reduced word"):
        hig_env.HomotopicModel.fit(trajs, [(1, -1)] * 20, "sim3")
    with pytest.raises(InvalidArgumentError):
        hig_env.HomotopicModel.fit(trajs[:, :, :1].copy(), [()] * 20, "sim3")
    with pytest.raises(InvalidArgumentError, match="labels"):
        hig_env.HomotopicModel.fit(trajs, [()] * 19, "sim3")
    with pytest.raises(hig_env.errors.UnknownSceneError):
        hig_env.HomotopicModel.fit(trajs, [()] * 20, "nowhere")
    copy = belief.copy()
    copy.reset()
    assert copy.n_measurements == 0 and belief.n_measurements == 1
