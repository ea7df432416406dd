"""Information gain and the heatcube on ATC, against independent NumPy/SciPy oracles."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import IntegrationWarning, quad
from scipy.stats import multivariate_normal, norm

import hig_env
from hig_env import datasets
from hig_env.errors import InvalidArgumentError

SENSOR_R = 4.0


@pytest.fixture(scope="module")
def atc(shared_data):
    train = datasets.load("atc", split="train", data_dir=str(shared_data / "atc"))
    test = datasets.load("atc", split="test", data_dir=str(shared_data / "atc"))
    model = hig_env.HomotopicModel.fit(
        train.trajectories, train.labels, "atc", n_components=3, seed=0
    )
    return model, test


def initial_belief(model, traj):
    b = hig_env.Belief(model)
    b.update(traj[0] + 0.01, 0, traj[0])
    return b


def _integrate(f, lo: float, hi: float, step: float | None = None) -> float:
    """Adaptive quadrature of a function of a standard normal variable over [lo, hi], clipped
    to [-38, 38] where the density is non-zero in double precision; ``step`` is where the
    integrand changes fast (split there, so a nearly discontinuous integrand converges)."""
    lo, hi = max(lo, -38.0), min(hi, 38.0)
    if hi <= lo:
        return 0.0
    if step is not None and lo < step < hi:
        return _integrate(f, lo, step) + _integrate(f, step, hi)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IntegrationWarning)
        val, err = quad(f, lo, hi, epsabs=1e-15, epsrel=1e-13, limit=200)
    # A warning is acceptable only where the whole integral is negligible (deep in a tail,
    # where the integrand is below 1e-13 and rounding stops the error estimate from falling).
    if caught:
        assert abs(val) + err < 1e-12, (lo, hi, val, err, [str(w.message) for w in caught])
    return val


def x_crossings(u: float, v: float, r: float) -> tuple[float, float]:
    """P(X < u, Y >= v) and P(X >= u, Y < v) for standard normals with correlation r, by
    integrating phi(x) Phi(+-(r x - v) / sqrt(1 - r^2)) over x."""
    if abs(r) > 1 - 1e-12:
        y = lambda x: r * x  # noqa: E731  (Y is a deterministic function of X)
        right = _integrate(lambda x: norm.pdf(x) * (y(x) >= v), -np.inf, u, v / r)
        left = _integrate(lambda x: norm.pdf(x) * (y(x) < v), u, np.inf, v / r)
        return right, left
    s = np.sqrt(1 - r * r)
    step = v / r if r != 0 else None
    right = _integrate(lambda x: norm.pdf(x) * norm.cdf((r * x - v) / s), -np.inf, u, step)
    left = _integrate(lambda x: norm.pdf(x) * norm.cdf((v - r * x) / s), u, np.inf, step)
    return right, left


def crossing_oracle(m, S, x, y0, top):
    s1, s2 = np.sqrt(S[0, 0]), np.sqrt(S[2, 2])
    u, v = (x - m[0]) / s1, (x - m[2]) / s2
    r = np.clip(S[0, 2] / (s1 * s2), -1, 1)
    right, left = x_crossings(u, v, r)
    dx = m[2] - m[0]
    f = np.clip((x - m[0]) / dx, 0, 1) if abs(dx) > 1e-12 else 0.5
    w = np.array([1 - f, f])
    my = w @ m[[1, 3]]
    sy = np.sqrt(w @ S[np.ix_([1, 3], [1, 3])] @ w)
    on_ray = max(norm.cdf((top - my) / sy) - norm.cdf((y0 - my) / sy), 0.0)
    return right * on_ray, left * on_ray


def reduce_push(word, letter):
    word = list(word)
    if word and word[-1] == -letter:
        word.pop()
    else:
        word.append(letter)
    return tuple(word)


def letter_kls(classes, belief, rho, n_obstacles):
    out = {}
    for k in range(1, n_obstacles + 1):
        for letter in (k, -k):
            nxt = reduce_push(rho, letter)
            mass = sum(b for h, b in zip(classes, belief, strict=True) if h[: len(nxt)] == nxt)
            if 0 < mass < 1:
                out[letter] = -np.log(mass)
    return out


def gamma_oracle(x, mu, S, r=SENSOR_R):
    d = x - mu
    A = S + r * r * np.eye(2)
    return np.linalg.det(S / r**2 + np.eye(2)) ** -0.5 * np.exp(-0.5 * d @ np.linalg.solve(A, d))


def hig_slice_oracle(model, belief, scene, t):
    classes = [tuple(c) for c in model.classes]
    kls = letter_kls(classes, belief.homotopic_belief, tuple(belief.rho), scene.n_obstacles)
    w = belief.weights
    jm, jS = belief.joint(t - 1)
    mm, mS = belief.marginal(t)
    G = np.zeros(len(w))
    for c in range(len(w)):
        # A component of weight below 1e-15 of the largest adds less than the comparison's
        # tolerance (G_c <= sum_i KL_i and gamma_c <= 1).
        if w[c] < 1e-15 * w.max():
            continue
        for letter, kl in kls.items():
            x, y0, top = scene.rays[abs(letter) - 1]
            pr, pl = crossing_oracle(jm[c], jS[c], x, y0, top)
            G[c] += kl * (pr if letter > 0 else pl)
    gx, gy = np.meshgrid(scene.grid_x, scene.grid_y)
    out = np.full(gx.shape, np.nan)
    for iy, ix in zip(*np.nonzero(scene.grid_mask), strict=True):
        x = np.array([gx[iy, ix], gy[iy, ix]])
        out[iy, ix] = sum(
            w[c] * G[c] * gamma_oracle(x, mm[c], mS[c]) for c in range(len(w)) if w[c] * G[c] > 0
        )
    return out


def test_hig_slice_matches_numpy(atc):
    model, test = atc
    scene = hig_env.Scene.builtin("atc")
    checked = 0
    for i in range(4):
        belief = initial_belief(model, test.trajectories[i])
        cube, t_first = belief.heatcube("homotopic", 0)
        assert t_first == 1 and cube.shape == (99, 12, 12)
        assert np.all(np.isnan(cube) == ~scene.grid_mask[None])
        assert np.nanmin(cube) >= 0.0
        per_t = np.nansum(cube, axis=(1, 2))
        if per_t.max() <= 0:
            continue
        t = t_first + int(np.argmax(per_t))
        want = hig_slice_oracle(model, belief, scene, t)
        got = cube[t - t_first]
        scale = np.nanmax(want)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * scale)
        checked += 1
    assert checked >= 2


def test_crossing_probabilities_match_monte_carlo(atc):
    model, test = atc
    scene = hig_env.Scene.builtin("atc")
    rng = np.random.default_rng(0)
    n = 100_000
    compared = 0
    for i in range(3):
        belief = initial_belief(model, test.trajectories[i])
        means = belief.posterior_means()
        for c in range(0, model.total_components, 5):
            # A time where the component's mean passes one of the ray columns.
            for k, (x, y0, top) in enumerate(scene.rays):
                side = np.sign(means[c, :, 0] - x)
                flips = np.flatnonzero(side[:-1] != side[1:])
                if len(flips) == 0:
                    continue
                t = int(flips[0])
                jm, jS = belief.joint(t)
                m, S = jm[c], jS[c]
                got = hig_env.crossing_probabilities(m, S, x, y0, top)
                smp = rng.multivariate_normal(m, S, size=n)
                f = np.clip((x - m[0]) / (m[2] - m[0]), 0, 1)
                yc = (1 - f) * smp[:, 1] + f * smp[:, 3]
                # The definition (docs/DESIGN.md section 8.1, eq. 8) is a product: the
                # x-crossing rectangle probability times the probability that the height at
                # the crossing is on the ray. Estimate each factor from the samples.
                on = np.mean((yc >= y0) & (yc <= top))
                mc_r = np.mean((smp[:, 0] < x) & (smp[:, 2] >= x))
                mc_l = np.mean((smp[:, 0] >= x) & (smp[:, 2] < x))
                # Exact oracle of the same product: SciPy's bivariate normal CDF for the
                # x-crossing rectangle and the normal CDF of the linear crossing height.
                both_left = multivariate_normal(
                    mean=[m[0], m[2]], cov=[[S[0, 0], S[0, 2]], [S[2, 0], S[2, 2]]]
                ).cdf([x, x])
                exact_r = norm.cdf(x, m[0], np.sqrt(S[0, 0])) - both_left
                exact_l = norm.cdf(x, m[2], np.sqrt(S[2, 2])) - both_left
                a = np.array([0.0, 1 - f, 0.0, f])
                my, sy = a @ m, np.sqrt(a @ S @ a)
                on_exact = norm.cdf(top, my, sy) - norm.cdf(y0, my, sy)
                np.testing.assert_allclose(
                    got, (exact_r * on_exact, exact_l * on_exact), rtol=1e-6, atol=1e-9
                )
                for p, q in zip(got, (mc_r * on, mc_l * on), strict=True):
                    # Delta-method standard error of a product of two sample means; the
                    # Monte Carlo estimate is a sanity check of the definition, so the bound
                    # is loose (about 30 comparisons are made).
                    se = np.sqrt((q * (1 - q) + q * q) / n) + 1e-4
                    assert abs(p - q) <= 5 * se, (k, c, t, p, q)
                compared += 1
                break
    assert compared >= 5


def test_hig_is_zero_when_the_class_is_known(atc):
    model, test = atc
    traj = test.trajectories[0]
    b = hig_env.Belief(model)
    for t in range(0, 100, 3):
        b.update(traj[t], t, traj[t])
    hb = b.homotopic_belief
    cube, _ = b.heatcube("homotopic", 0)
    if np.isclose(hb.max(), 1.0):
        assert np.nanmax(cube) == 0.0
    # The metric gain never vanishes this way, and both are non-negative.
    mcube, _ = b.heatcube("metric", 0)
    assert np.nanmin(mcube) >= 0.0 and np.nanmax(mcube) > 0.0


def near_obstacle_fraction(cube, scene, radius=3.0):
    gx, gy = np.meshgrid(scene.grid_x, scene.grid_y)
    near = np.array(
        [
            [scene.distance_to_obstacles(x, y) <= radius for x, y in zip(rx, ry, strict=True)]
            for rx, ry in zip(gx, gy, strict=True)
        ]
    )
    mass = np.nansum(cube, axis=0)
    return mass[near].sum() / mass.sum()


def test_hig_is_sparser_than_mig(atc):
    model, test = atc
    scene = hig_env.Scene.builtin("atc")
    fh, fm = [], []
    for i in range(8):
        belief = initial_belief(model, test.trajectories[i])
        h, _ = belief.heatcube("homotopic", 0)
        m, _ = belief.heatcube("metric", 0)
        if np.nansum(h) > 0:
            fh.append(near_obstacle_fraction(h, scene))
            fm.append(near_obstacle_fraction(m, scene))
    print(f"mass within 3 m of an obstacle: HIG {np.mean(fh):.3f}, MIG {np.mean(fm):.3f}")
    assert np.mean(fh) > np.mean(fm)


# -- the hybrid gain: HIG + lambda MIG (docs/DESIGN.md, "Gains") ------------------------------

SIGMA0_SQ, ALPHA = 1e-3, 0.01


def mig_slice_oracle(belief, scene, t):
    """``sum_c w_c gamma_c(x) 1/2 ln det(I + Sigma_c / (sigma0^2 + alpha |x - mu_c|))``."""
    w = belief.weights
    mm, mS = belief.marginal(t)
    gx, gy = np.meshgrid(scene.grid_x, scene.grid_y)
    out = np.full(gx.shape, np.nan)
    for iy, ix in zip(*np.nonzero(scene.grid_mask), strict=True):
        x = np.array([gx[iy, ix], gy[iy, ix]])
        total = 0.0
        for c in range(len(w)):
            v = SIGMA0_SQ + ALPHA * np.linalg.norm(x - mm[c])
            mi = 0.5 * np.log(np.linalg.det(np.eye(2) + mS[c] / v))
            total += w[c] * gamma_oracle(x, mm[c], mS[c]) * mi
        out[iy, ix] = total
    return out


def test_gains_list_is_the_core_list():
    assert hig_env.GAINS == ("homotopic", "metric", "hybrid", "gated", "trajectory")
    assert hig_env.GAINS == tuple(hig_env._core.GAINS)
    assert 0 < hig_env.gains.HYBRID_WEIGHT < np.inf


def test_hybrid_slice_matches_numpy(atc):
    model, test = atc
    scene = hig_env.Scene.builtin("atc")
    lam = 0.2
    checked = 0
    for i in range(3):
        belief = initial_belief(model, test.trajectories[i])
        cube, t_first = belief.heatcube(f"hybrid:{lam}", 0)
        hcube, _ = belief.heatcube("homotopic", 0)
        per_t = np.nansum(hcube, axis=(1, 2))
        t = t_first + (int(np.argmax(per_t)) if per_t.max() > 0 else 10)
        want = hig_slice_oracle(model, belief, scene, t) + lam * mig_slice_oracle(belief, scene, t)
        got = cube[t - t_first]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.nanmax(want))
        checked += 1
    assert checked == 3


@pytest.fixture(scope="module")
def atc_beliefs(atc):
    """Beliefs after 1 to 4 exact measurements along a few test tracks."""
    model, test = atc
    out = []
    for i in range(4):
        traj = test.trajectories[i]
        b = hig_env.Belief(model)
        for k, t in enumerate((0, 7, 15, 30)):
            b.update(traj[t] + 0.01, t, traj[t] if k % 2 == 0 else None)
            out.append((b.copy(), t))
    return out


@settings(max_examples=12, deadline=None)
@given(
    idx=st.integers(0, 15),
    lam=st.floats(0.0, 50.0, allow_nan=False, allow_infinity=False),
)
def test_hybrid_is_the_weighted_sum_and_non_negative(atc_beliefs, idx, lam):
    belief, t = atc_beliefs[idx]
    h, t_first = belief.heatcube("homotopic", t)
    m, _ = belief.heatcube("metric", t)
    y, _ = belief.heatcube(f"hybrid:{lam!r}", t)
    assert np.nanmin(y) >= 0.0
    scale = max(np.nanmax(h), lam * np.nanmax(m), 1e-300)
    np.testing.assert_allclose(y, h + lam * m, rtol=1e-12, atol=1e-13 * scale)
    if lam == 0.0:
        np.testing.assert_array_equal(y, h)


def test_hybrid_limits(atc_beliefs):
    for belief, t in atc_beliefs[::3]:
        h, _ = belief.heatcube("homotopic", t)
        m, _ = belief.heatcube("metric", t)
        np.testing.assert_array_equal(belief.heatcube("hybrid:0", t)[0], h)
        # lambda -> infinity: the normalised cube (what the planner reads) is the metric one.
        big, _ = belief.heatcube("hybrid:1e9", t)
        np.testing.assert_allclose(big / np.nanmax(big), m / np.nanmax(m), atol=1e-8)


def test_hybrid_vanishes_only_without_anything_to_learn(atc):
    model, test = atc
    traj = test.trajectories[0]
    b = hig_env.Belief(model)
    for t in range(0, 100, 3):
        b.update(traj[t], t, traj[t])
    y, _ = b.heatcube("hybrid", 0)
    # A certain class leaves the metric term: positive, as the metric gain is.
    assert np.nanmin(y) >= 0.0 and np.nanmax(y) > 0.0
    # The gated gain stops with the homotopic one once nothing can be learnt about the class.
    g, _ = b.heatcube("gated", 0)
    if b.homotopic_belief.max() == 1.0:  # every letter has KL_i = 0: the class is settled
        assert np.nanmax(g) == 0.0
    else:
        np.testing.assert_array_equal(g, y)


def test_gated_is_the_hybrid_while_the_class_is_open(atc_beliefs):
    opened = 0
    for belief, t in atc_beliefs:
        g, _ = belief.heatcube("gated:0.5", t)
        h, _ = belief.heatcube("homotopic", t)
        y, _ = belief.heatcube("hybrid:0.5", t)
        assert np.nanmin(g) >= 0.0
        if np.nanmax(h) > 0.0:  # some letter is informative: the class is open
            np.testing.assert_array_equal(g, y)
            opened += 1
        else:
            assert np.array_equal(g, h) or np.array_equal(g, y)
    assert opened > 0


@pytest.mark.parametrize("bad", ["hybrid:-1", "hybrid:nan", "hybrid:x", "Hybrid", "kl"])
def test_bad_gain_names_are_rejected(atc, bad):
    model, test = atc
    b = initial_belief(model, test.trajectories[0])
    with pytest.raises(ValueError, match="gain|weight"):
        b.heatcube(bad, 0)


# -- the trajectory gain: max(0, HIG + mu D - c) (docs/DESIGN.md 8.6) ------------------------


def posterior_covariance(model, belief, c, robots):
    """``P_c = Sigma_c - Sigma_c,O (Sigma_c,OO + R_O)^-1 Sigma_c,O^T`` over the detected
    coordinates ``O``, with the noise ``sigma0^2 + alpha |robot - z|`` of each detection."""
    cov = model.covariances()[c]
    obs, noise = [], []
    for t, z in belief.detections:
        v = SIGMA0_SQ + ALPHA * np.linalg.norm(np.asarray(robots[t]) - np.asarray(z))
        obs += [2 * t, 2 * t + 1]
        noise += [v, v]
    if not obs:
        return cov
    so = cov[:, obs]
    return cov - so @ np.linalg.solve(cov[np.ix_(obs, obs)] + np.diag(noise), so.T)


def mse_slice_oracle(model, belief, scene, t, robots):
    """``sum_c w_c gamma_c(x) 1/T tr((P_c,tt + v(x) I)^-1 sum_s P_c,ts P_c,st)``."""
    w = belief.weights
    mm, mS = belief.marginal(t)
    t_len = model.t_len
    blocks = []
    for c in range(len(w)):
        p = posterior_covariance(model, belief, c, robots)
        np.testing.assert_allclose(p[2 * t : 2 * t + 2, 2 * t : 2 * t + 2], mS[c], atol=1e-8)
        rows = p[2 * t : 2 * t + 2]
        blocks.append(rows @ rows.T)
    gx, gy = np.meshgrid(scene.grid_x, scene.grid_y)
    out = np.full(gx.shape, np.nan)
    for iy, ix in zip(*np.nonzero(scene.grid_mask), strict=True):
        x = np.array([gx[iy, ix], gy[iy, ix]])
        total = 0.0
        for c in range(len(w)):
            v = SIGMA0_SQ + ALPHA * np.linalg.norm(x - mm[c])
            d = np.trace(np.linalg.solve(mS[c] + v * np.eye(2), blocks[c])) / t_len
            total += w[c] * gamma_oracle(x, mm[c], mS[c]) * d
        out[iy, ix] = total
    return out


def test_trajectory_slice_matches_numpy(atc):
    model, test = atc
    scene = hig_env.Scene.builtin("atc")
    mu, cost = 0.7, 0.05
    for i in range(2):
        traj = test.trajectories[i]
        b = hig_env.Belief(model)
        robots = {}
        for k, t in enumerate((0, 9, 20)):
            robots[t] = traj[t] + 0.01
            b.update(robots[t], t, traj[t] if k != 1 else None)
        cube, t_first = b.heatcube(f"trajectory:{mu}:{cost}", 20)
        # The homotopic term is checked against its oracle above; here the trajectory term
        # and the net of the cost.
        hcube, _ = b.heatcube("homotopic", 20)
        positive = zeroed = 0
        for t in (t_first, t_first + 25, 90):
            want = hcube[t - t_first] + mu * mse_slice_oracle(model, b, scene, t, robots)
            want = np.where(np.isnan(want), np.nan, np.maximum(want - cost, 0.0))
            got = cube[t - t_first]
            np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10 * np.nanmax(want))
            positive += int(np.nanmax(got) > 0)
            zeroed += int(np.nanmin(got) == 0)
        # Some cells are worth their cost and some are not.
        assert positive >= 1 and zeroed >= 1


@settings(max_examples=10, deadline=None)
@given(
    idx=st.integers(0, 15),
    mu=st.floats(0.0, 20.0, allow_nan=False, allow_infinity=False),
    cost=st.floats(0.0, 2.0, allow_nan=False, allow_infinity=False),
)
def test_trajectory_is_the_net_of_its_gross_gain(atc_beliefs, idx, mu, cost):
    belief, t = atc_beliefs[idx]
    gross, _ = belief.heatcube(f"trajectory:{mu!r}:0", t)
    net, _ = belief.heatcube(f"trajectory:{mu!r}:{cost!r}", t)
    assert np.nanmin(net) >= 0.0
    np.testing.assert_allclose(net, np.maximum(gross - cost, 0.0), atol=1e-12 * max(1.0, mu))
    # mu = 0 and no cost: the homotopic gain.
    h, _ = belief.heatcube("homotopic", t)
    np.testing.assert_allclose(belief.heatcube("trajectory:0:0", t)[0], h, rtol=1e-12, atol=0)
    # The trajectory term only adds.
    assert np.all(gross[np.isfinite(gross)] >= h[np.isfinite(h)] - 1e-15)


def test_trajectory_term_shrinks_with_detections(atc):
    """Each detection lowers the trajectory's posterior variance, so the expected reduction of
    its mean squared error left to gain falls."""
    model, test = atc
    traj = test.trajectories[1]
    b = hig_env.Belief(model)
    left = []
    for t in (0, 20, 40, 60, 80):
        b.update(traj[t] + 0.01, t, traj[t])
        cube, _ = b.heatcube("trajectory:1:0", 0)
        h, _ = b.heatcube("homotopic", 0)
        left.append(np.nansum(cube - h))
    assert all(a > b_ for a, b_ in zip(left, left[1:], strict=False)), left


@pytest.mark.parametrize(
    "bad", ["trajectory:-1", "trajectory:1:-2", "trajectory:a", "trajectory:1:2:3"]
)
def test_bad_trajectory_gains_are_refused(bad):
    with pytest.raises(InvalidArgumentError, match="gain must be one of"):
        hig_env.gains.check_gain("gain", bad)
