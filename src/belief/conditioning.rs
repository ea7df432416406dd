//! The exact Gaussian conditioning of one component on the detections (paper eqs. 4-5), the
//! maths under the online belief ([`super::Belief`]) and the ground truth ([`super::truth`]).
//!
//! Posterior of component `c` given the observed coordinates `O` (Schur complement):
//! `mu_c|O = mu_c + Sigma_c,:O S_c^{-1} (z_O - mu_c,O)`,
//! `Sigma_c|O = Sigma_c - Sigma_c,:O S_c^{-1} Sigma_c,O:`, `S_c = Sigma_c,OO + R_O = L_c L_c^T`.
//! With `W_c = L_c^{-1} Sigma_c,O:` (`2k x 2T`) and `alpha_c = L_c^{-1} (z_O - mu_c,O)` the
//! posterior mean is `mu_c + W_c^T alpha_c`, each 2 x 2 block `Sigma_c,tt - W_c,t^T W_c,t`
//! (projected to PSD) and each cross block of consecutive times
//! `Sigma_c,t(t+1) - W_c,t^T W_c,t+1`. The whitened columns `W_c,t` of one time are solved
//! from the factor's rows (`O(k^2)`, [`ColumnPair`]); all times at once cost `O(k^2 T)`
//! ([`marginal_pieces`]). Every path sums in the same order, so they give the same numbers.

use nalgebra::{Matrix4, Vector4};

use super::component::Component;
use super::gaussian::{chol2, clone_with_room, psd2, PackedCholesky, Sym2};
use crate::Point;

/// The joint of two consecutive times from the means `(m_t, m_{t+1})` and the blocks
/// `(cov_t, cov_{t+1}, cross_t)` (layouts of [`super::ComponentMarginals::cov`] and
/// [`super::ComponentMarginals::cross`]).
pub(super) fn joint_of((m0, m1): (Point, Point), (a, b, x): (Sym2, Sym2, [f64; 4])) -> (Vector4<f64>, Matrix4<f64>) {
    #[rustfmt::skip]
    let cov = Matrix4::new(
        a[0], a[1], x[0], x[1],
        a[1], a[2], x[2], x[3],
        x[0], x[2], b[0], b[1],
        x[1], x[3], b[1], b[2],
    );
    (Vector4::new(m0[0], m0[1], m1[0], m1[1]), cov)
}

/// No time (an empty column pair).
pub(super) const NO_TIME: usize = usize::MAX;

/// The two whitened columns `W_c[:, 2t..2t+2] = L_c^{-1} Sigma_c,O (2t, 2t+1)` of one time `t`,
/// solved for the first `rows.len()` observed coordinates. The factor grows by rows, so a
/// detection only adds rows to solve (`O(k)`), never invalidates the solved ones.
#[derive(Debug, Default)]
pub(super) struct ColumnPair {
    pub(super) t: usize,
    pub(super) rows: Vec<[f64; 2]>,
}

impl Clone for ColumnPair {
    /// With room for one more detection (two rows), like every per-component buffer of a
    /// cloned belief.
    fn clone(&self) -> Self {
        ColumnPair {
            t: self.t,
            rows: clone_with_room(&self.rows, 2),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        self.t = src.t;
        self.rows.clone_from(&src.rows);
    }
}

/// Gather the prior covariances `Sigma (2t, o), Sigma (2t + 1, o)` of the observed coordinates
/// `obs[start..]` onto `rows` and finish the solve. The entries are read from columns `2t` and
/// `2t + 1` of the column-major `cs` (dimension `d`): two contiguous columns that the next
/// step's window reads again, where column `o` would cost one cache line per observation. The
/// model's covariances are exactly symmetric ([`super::HomotopicModel::make_symmetric`]), so
/// the values equal those of the all-times cache, which copies column `o`.
pub(super) fn extend_pair(chol: &PackedCholesky, pair: &mut ColumnPair, cs: &[f64], d: usize, obs: &[usize], t: usize) {
    if pair.t != t {
        pair.t = t;
        pair.rows.clear();
    }
    let start = pair.rows.len();
    if start < obs.len() {
        pair.rows.extend(
            obs[start..]
                .iter()
                .map(|&o| [cs[2 * t * d + o], cs[(2 * t + 1) * d + o]]),
        );
        chol.forward_solve2_from(&mut pair.rows, start);
    }
}

/// Posterior mean and (PSD-projected) 2 x 2 covariance of `y_t` from its whitened columns:
/// `mu_t + W_t^T alpha` and `Sigma_tt - W_t^T W_t`, in one pass over the rows (the update's
/// hot loop), by the operations of [`pair_mean`] and [`pair_cov`] (each sum is its own chain,
/// so the numbers are theirs).
pub(super) fn pair_marginal(comp: &Component, d: usize, t: usize, rows: &[[f64; 2]], alpha: &[f64]) -> (Point, Sym2) {
    let cs = comp.cov.as_slice();
    let tx = 2 * t;
    let mut m = [comp.mean[tx], comp.mean[tx + 1]];
    let mut p = [cs[tx * d + tx], cs[(tx + 1) * d + tx], cs[(tx + 1) * d + tx + 1]];
    for (vi, &a) in rows.iter().zip(alpha) {
        m[0] += vi[0] * a;
        m[1] += vi[1] * a;
        p[0] -= vi[0] * vi[0];
        p[1] -= vi[0] * vi[1];
        p[2] -= vi[1] * vi[1];
    }
    (m, psd2(p))
}

/// `mu_t + W_t^T alpha` from the whitened columns `(W_t[i, 0], W_t[i, 1])` of time `t`, summed
/// in row order.
#[inline]
pub(super) fn pair_mean(comp: &Component, t: usize, rows: impl Iterator<Item = (f64, f64)>, alpha: &[f64]) -> Point {
    let tx = 2 * t;
    let mut m = [comp.mean[tx], comp.mean[tx + 1]];
    for ((vx, vy), &a) in rows.zip(alpha) {
        m[0] += vx * a;
        m[1] += vy * a;
    }
    m
}

/// `Sigma_tt - W_t^T W_t`, projected to PSD, from the whitened columns of time `t`.
#[inline]
pub(super) fn pair_cov(comp: &Component, d: usize, t: usize, rows: &[[f64; 2]]) -> Sym2 {
    let cs = comp.cov.as_slice();
    let tx = 2 * t;
    let mut p = [cs[tx * d + tx], cs[(tx + 1) * d + tx], cs[(tx + 1) * d + tx + 1]];
    for vi in rows {
        p[0] -= vi[0] * vi[0];
        p[1] -= vi[0] * vi[1];
        p[2] -= vi[1] * vi[1];
    }
    psd2(p)
}

/// The Cholesky factor of a detection's `P + R` (`R = noise I`): `chol2`, or `sqrt(noise) I`
/// when `P + R` is not numerically positive definite.
#[inline]
pub(super) fn innovation_factor(p: Sym2, noise: f64) -> Sym2 {
    let s = [p[0] + noise, p[1], p[2] + noise];
    let sd = noise.sqrt();
    chol2(s).unwrap_or([sd, 0.0, sd])
}

/// The whitened columns of time `t` of a factor built by detections at `0, 1, .., t - 1` in
/// order (observed coordinates `0 .. 2t`), solved from scratch as [`extend_pair`] solves them.
pub(super) fn full_pair(chol: &PackedCholesky, cs: &[f64], d: usize, t: usize, rows: &mut Vec<[f64; 2]>) {
    rows.clear();
    rows.extend((0..2 * t).map(|o| [cs[2 * t * d + o], cs[(2 * t + 1) * d + o]]));
    chol.forward_solve2_from(rows, 0);
}

/// Posterior cross-covariance of `y_t` and `y_{t+1}` from their whitened columns `a`, `b`.
pub(super) fn pair_cross(comp: &Component, d: usize, t: usize, a: &[[f64; 2]], b: &[[f64; 2]]) -> [f64; 4] {
    let cs = comp.cov.as_slice();
    let at = |r: usize, col: usize| cs[col * d + r];
    let tx = 2 * t;
    let mut x4 = [at(tx, tx + 2), at(tx, tx + 3), at(tx + 1, tx + 2), at(tx + 1, tx + 3)];
    for (u, v) in a.iter().zip(b) {
        x4[0] -= u[0] * v[0];
        x4[1] -= u[0] * v[1];
        x4[2] -= u[1] * v[0];
        x4[3] -= u[1] * v[1];
    }
    x4
}

/// The parts of a component's all-times marginals that do not depend on the measured values,
/// given the factor `L` of its observed coordinates `obs`: `W = L^{-1} Sigma_O,:` (row-major,
/// `obs.len() x 2T`), the 2 x 2 blocks `Sigma_tt - W_t^T W_t` (PSD-projected) and the cross
/// blocks of consecutive times.
#[derive(Debug)]
pub(super) struct MarginalPieces {
    pub(super) w: Vec<f64>,
    pub(super) blocks: Vec<Sym2>,
    pub(super) cross: Vec<[f64; 4]>,
}

/// `W = L^{-1} Sigma_O` (row-major `|obs| x D`) of `comp` with the factor `chol` of the
/// coordinates `obs`: row `i` starts as column `obs[i]` of `Sigma` and is forward-solved.
pub(super) fn whitened_rows(comp: &Component, chol: &PackedCholesky, obs: &[usize]) -> Vec<f64> {
    let cs = comp.cov.as_slice();
    let d = comp.cov.nrows();
    let mut w = vec![0.0; obs.len() * d];
    for (i, &o) in obs.iter().enumerate() {
        w[i * d..(i + 1) * d].copy_from_slice(&cs[o * d..(o + 1) * d]);
    }
    chol.forward_solve_rows(&mut w, d);
    w
}

/// [`MarginalPieces`] of `comp` with the factor `chol` of the coordinates `obs` (`O(k^2 T)`).
pub(super) fn marginal_pieces(comp: &Component, chol: &PackedCholesky, obs: &[usize], t_len: usize) -> MarginalPieces {
    let d = 2 * t_len;
    let cs = comp.cov.as_slice();
    let n = obs.len();
    let w = whitened_rows(comp, chol, obs);
    let at = |r: usize, col: usize| cs[col * d + r];
    let mut blocks: Vec<Sym2> = (0..t_len)
        .map(|t| [at(2 * t, 2 * t), at(2 * t, 2 * t + 1), at(2 * t + 1, 2 * t + 1)])
        .collect();
    let mut cross: Vec<[f64; 4]> = (0..t_len - 1)
        .map(|t| {
            [
                at(2 * t, 2 * t + 2),
                at(2 * t, 2 * t + 3),
                at(2 * t + 1, 2 * t + 2),
                at(2 * t + 1, 2 * t + 3),
            ]
        })
        .collect();
    for i in 0..n {
        let row = &w[i * d..(i + 1) * d];
        for (t, b) in blocks.iter_mut().enumerate() {
            let (x, y) = (row[2 * t], row[2 * t + 1]);
            b[0] -= x * x;
            b[1] -= x * y;
            b[2] -= y * y;
        }
        for (t, x4) in cross.iter_mut().enumerate() {
            let (x0, y0, x1, y1) = (row[2 * t], row[2 * t + 1], row[2 * t + 2], row[2 * t + 3]);
            x4[0] -= x0 * x1;
            x4[1] -= x0 * y1;
            x4[2] -= y0 * x1;
            x4[3] -= y0 * y1;
        }
    }
    for b in &mut blocks {
        *b = psd2(*b);
    }
    MarginalPieces { w, blocks, cross }
}

/// Posterior means `mu + W^T alpha` of every time (`W` of [`marginal_pieces`], summed in row
/// order).
pub(super) fn posterior_means(comp: &Component, w: &[f64], alpha: &[f64]) -> Vec<Point> {
    let d = comp.mean.len();
    let mut mean: Vec<f64> = comp.mean.iter().copied().collect();
    for (i, &a) in alpha.iter().enumerate() {
        for (m, &wv) in mean.iter_mut().zip(&w[i * d..(i + 1) * d]) {
            *m += a * wv;
        }
    }
    (0..d / 2).map(|t| [mean[2 * t], mean[2 * t + 1]]).collect()
}

/// `M_t = sum_s P_ts P_st`, the `t`-th diagonal 2 x 2 block of `P^2`, `P = Sigma - W^T W` the
/// posterior covariance of the whole trajectory under `comp` given the whitened rows `w` of the
/// detected coordinates (`W` of [`whitened_rows`], `|O|` rows of `D`): `M_t = [x.x, x.y, y.y]`
/// with `x`, `y` the columns `2t`, `2t + 1` of `P`, `O(|O| D)` for one time. Each column is
/// `Sigma`'s minus `w_ij w_i` for `i` in row order (rows with `w_ij = 0` skipped), the same
/// operations in the same order as the whole `P` of [`mse_blocks`], so both give the same bits.
pub(super) fn mse_block_at(comp: &Component, w: &[f64], t: usize) -> Sym2 {
    let d = comp.cov.nrows();
    let cs = comp.cov.as_slice();
    let column = |j: usize| {
        let mut col = cs[j * d..(j + 1) * d].to_vec();
        for row in w.chunks_exact(d) {
            let wj = row[j];
            if wj == 0.0 {
                continue;
            }
            for (pk, &wk) in col.iter_mut().zip(row) {
                *pk -= wj * wk;
            }
        }
        col
    };
    let (x, y) = (column(2 * t), column(2 * t + 1));
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    [dot(&x, &x), dot(&x, &y), dot(&y, &y)]
}

/// [`mse_block_at`] of every time at once, from the whole `P` (`O(|O| D^2)`): the oracle the
/// per-time blocks are tested against.
#[cfg(test)]
pub(super) fn mse_blocks(comp: &Component, chol: &PackedCholesky, obs: &[usize], t_len: usize) -> Vec<Sym2> {
    let d = 2 * t_len;
    let cs = comp.cov.as_slice();
    let n = obs.len();
    let w = whitened_rows(comp, chol, obs);
    // P = Sigma - W^T W, column-major like Sigma (symmetric, so rows read the same).
    let mut p = cs.to_vec();
    for i in 0..n {
        let row = &w[i * d..(i + 1) * d];
        for (j, &wj) in row.iter().enumerate() {
            if wj == 0.0 {
                continue;
            }
            let col = &mut p[j * d..(j + 1) * d];
            for (pk, &wk) in col.iter_mut().zip(row) {
                *pk -= wj * wk;
            }
        }
    }
    (0..t_len)
        .map(|t| {
            let (x, y) = (&p[2 * t * d..(2 * t + 1) * d], &p[(2 * t + 1) * d..(2 * t + 2) * d]);
            let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
            [dot(x, x), dot(x, y), dot(y, y)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// The MSE block of one time from the whitened rows equals, bit for bit, the block of the
    /// whole `P^2` (the form it replaced), without detections and with detections at one and
    /// at scattered times.
    #[test]
    fn one_times_mse_block_is_the_whole_matrixs_block_bit_for_bit() {
        let t_len = 12;
        let d = 2 * t_len;
        let a = DMatrix::from_fn(d, d, |i, j| (((i * 7 + j * 3) % 11) as f64 - 5.0) * 0.1);
        let cov = &a * a.transpose() + DMatrix::identity(d, d) * 0.5;
        let comp = Component {
            class: 0,
            weight_in_class: 1.0,
            mean: DVector::zeros(d),
            cov,
        };
        for obs in [vec![], vec![0, 1], vec![4, 5, 14, 15, 22, 23]] {
            let n = obs.len();
            let s = DMatrix::from_fn(n, n, |i, j| {
                comp.cov[(obs[i], obs[j])] + if i == j { 0.01 } else { 0.0 }
            });
            let l = nalgebra::Cholesky::new(s).unwrap().l();
            let mut chol = PackedCholesky::new();
            for i in 0..n {
                let row: Vec<f64> = (0..i).map(|j| l[(i, j)]).collect();
                chol.push_row(&row, l[(i, i)]);
            }
            let whole = mse_blocks(&comp, &chol, &obs, t_len);
            let w = whitened_rows(&comp, &chol, &obs);
            assert_eq!(whole.len(), t_len);
            for (t, block) in whole.iter().enumerate() {
                let one = mse_block_at(&comp, &w, t);
                assert_eq!(one.map(f64::to_bits), block.map(f64::to_bits), "obs {obs:?}, t {t}");
            }
        }
    }
}
