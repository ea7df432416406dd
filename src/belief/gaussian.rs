//! Small Gaussian-algebra kernels: a lower-triangular Cholesky factor in packed row storage
//! that grows by rows (the incremental factor of `Sigma_OO + R_O`, paper eqs. 4-5),
//! closed-form 2 x 2 helpers, the stable `ln sum exp`, the squared Mahalanobis distance of a
//! planar point and the chi-square quantile with two degrees of freedom.

use nalgebra::{Matrix2, Vector2};

use crate::Point;

/// `ln(2 pi)`.
pub const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A lower-triangular `n x n` factor `L` stored row by row (row `i` holds `L[i, 0..=i]`), so
/// that appending rows (a new observed coordinate) is a push at the end.
#[derive(Debug, Default, PartialEq)]
pub struct PackedCholesky {
    n: usize,
    data: Vec<f64>,
}

impl Clone for PackedCholesky {
    /// With room for two more rows (one more detection), so a clone's next update does not
    /// reallocate.
    fn clone(&self) -> Self {
        let mut data = Vec::with_capacity(self.data.len() + 2 * self.n + 3);
        data.extend_from_slice(&self.data);
        PackedCholesky { n: self.n, data }
    }

    /// Reuses the allocation of `self`.
    fn clone_from(&mut self, src: &Self) {
        self.n = src.n;
        self.data.clone_from(&src.data);
    }
}

impl PackedCholesky {
    /// An empty `0 x 0` factor.
    pub fn new() -> Self {
        Self::default()
    }

    /// Dimension `n`.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Back to `0 x 0`, keeping the allocation.
    pub fn clear(&mut self) {
        self.n = 0;
        self.data.clear();
    }

    /// The leading `n x n` block (the factor of the first `n` coordinates), `n <= dim`.
    pub fn prefix(&self, n: usize) -> PackedCholesky {
        assert!(n <= self.n, "a {n}-row prefix of a {}-row factor", self.n);
        PackedCholesky {
            n,
            data: self.data[..n * (n + 1) / 2].to_vec(),
        }
    }

    /// Row `i`: `L[i, 0..=i]`.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        let s = i * (i + 1) / 2;
        &self.data[s..s + i + 1]
    }

    /// Append one row `[l, d]` (`l` of length `n`, `d = L[n, n] > 0`).
    pub fn push_row(&mut self, l: &[f64], d: f64) {
        debug_assert_eq!(l.len(), self.n);
        self.data.extend_from_slice(l);
        self.data.push(d);
        self.n += 1;
    }

    /// Append the two rows of a new observed 2-vector: `[v[..][0], l00]` and
    /// `[v[..][1], l10, l11]`, with `v = L^{-1} S_12` (length `n`) and `[l00, l10, l11]` the
    /// Cholesky factor of the Schur complement `S_22 - v^T v`.
    pub fn push_rows2(&mut self, v: &[[f64; 2]], l: Sym2) {
        debug_assert_eq!(v.len(), self.n);
        self.data.reserve(2 * self.n + 3);
        self.data.extend(v.iter().map(|p| p[0]));
        self.data.push(l[0]);
        self.data.extend(v.iter().map(|p| p[1]));
        self.data.push(l[1]);
        self.data.push(l[2]);
        self.n += 2;
    }

    /// `ln det(L L^T) = 2 sum ln L_ii`.
    pub fn log_det(&self) -> f64 {
        (0..self.n).map(|i| self.row(i)[i].ln()).sum::<f64>() * 2.0
    }

    /// Solve `L y = b` in place.
    pub fn forward_solve(&self, b: &mut [f64]) {
        for i in 0..self.n {
            let r = self.row(i);
            let mut s = b[i];
            for j in 0..i {
                s -= r[j] * b[j];
            }
            b[i] = s / r[i];
        }
    }

    /// Solve `L Y = B` in place for two right-hand sides stored as pairs `B[i] = [b_i0, b_i1]`.
    pub fn forward_solve2(&self, b: &mut [[f64; 2]]) {
        self.forward_solve2_from(b, 0);
    }

    /// Finish a two-column forward solve whose first `start` rows are already solved: rows
    /// `start..n` of `L Y = B` (`b` has length `n`). Because the factor grows by rows, the
    /// solved rows of `L^{-1} B` stay valid when rows are appended to `L` (and to `B`): only the
    /// new rows need solving.
    ///
    /// Every entry is `y_i = (b_i - L[i, 0] y_0 - L[i, 1] y_1 - ... - L[i, i-1] y_{i-1}) * (1 / L[i, i])`,
    /// subtracted in that order, exactly as [`PackedCholesky::forward_solve_rows`] does column by
    /// column, so both give the same numbers. Rows are solved four at a time: their sums over
    /// the already solved rows run side by side (eight independent chains instead of two).
    pub fn forward_solve2_from(&self, b: &mut [[f64; 2]], start: usize) {
        debug_assert_eq!(b.len(), self.n);
        let n = self.n;
        let mut i = start;
        while i + 4 <= n {
            let (r0, r1, r2, r3) = (self.row(i), self.row(i + 1), self.row(i + 2), self.row(i + 3));
            let (done, block) = b.split_at_mut(i);
            let mut s = [block[0], block[1], block[2], block[3]];
            for ((((y, &l0), &l1), &l2), &l3) in done.iter().zip(&r0[..i]).zip(&r1[..i]).zip(&r2[..i]).zip(&r3[..i]) {
                s[0][0] -= l0 * y[0];
                s[0][1] -= l0 * y[1];
                s[1][0] -= l1 * y[0];
                s[1][1] -= l1 * y[1];
                s[2][0] -= l2 * y[0];
                s[2][1] -= l2 * y[1];
                s[3][0] -= l3 * y[0];
                s[3][1] -= l3 * y[1];
            }
            // The triangle inside the block, in the same order.
            for (k, r) in [r0, r1, r2, r3].into_iter().enumerate() {
                let mut v = s[k];
                for (kk, y) in block[..k].iter().enumerate() {
                    v[0] -= r[i + kk] * y[0];
                    v[1] -= r[i + kk] * y[1];
                }
                let inv = 1.0 / r[i + k];
                block[k] = [v[0] * inv, v[1] * inv];
            }
            i += 4;
        }
        for i in i..n {
            let r = self.row(i);
            let (done, rest) = b.split_at_mut(i);
            let mut v = rest[0];
            for (y, &l) in done.iter().zip(&r[..i]) {
                v[0] -= l * y[0];
                v[1] -= l * y[1];
            }
            let inv = 1.0 / r[i];
            rest[0] = [v[0] * inv, v[1] * inv];
        }
    }

    /// Solve `L Y = B` in place, `B` an `n x width` row-major matrix (row `i` at
    /// `b[i * width..(i + 1) * width]`), in the order of [`PackedCholesky::forward_solve2_from`].
    pub fn forward_solve_rows(&self, b: &mut [f64], width: usize) {
        for i in 0..self.n {
            let r = self.row(i);
            let (done, rest) = b.split_at_mut(i * width);
            let yi = &mut rest[..width];
            for (j, &lij) in r[..i].iter().enumerate() {
                let yj = &done[j * width..(j + 1) * width];
                for (a, &c) in yi.iter_mut().zip(yj) {
                    *a -= lij * c;
                }
            }
            let inv = 1.0 / r[i];
            for a in yi.iter_mut() {
                *a *= inv;
            }
        }
    }

    /// Set the capacity to exactly `rows` rows in all (`rows (rows + 1) / 2` entries), or the
    /// current size if that is larger: shrinks a buffer that an earlier, longer factor grew.
    pub fn set_capacity_rows(&mut self, rows: usize) {
        set_capacity(&mut self.data, rows * (rows + 1) / 2);
    }

    /// Reserve room for `rows` more rows.
    pub fn reserve_rows(&mut self, rows: usize) {
        let n = self.n;
        let extra = rows * n + rows * (rows + 1) / 2;
        self.data.reserve(extra);
    }

    /// Approximate heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }
}

/// Set the capacity of `v` to `cap` (or `v.len()` if larger), shrinking or growing it, so
/// the memory a buffer keeps does not depend on the largest size it ever held.
pub fn set_capacity<T>(v: &mut Vec<T>, cap: usize) {
    let cap = cap.max(v.len());
    if v.capacity() > cap {
        v.shrink_to(cap);
    } else {
        v.reserve_exact(cap - v.len());
    }
}

/// A copy of `v` with room for `extra` more entries.
pub(super) fn clone_with_room<T: Clone>(v: &[T], extra: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + extra);
    out.extend_from_slice(v);
    out
}

/// A symmetric 2 x 2 matrix `[[a, b], [b, d]]` as `[a, b, d]`.
pub type Sym2 = [f64; 3];

/// Cholesky factor `[l00, l10, l11]` of a symmetric 2 x 2 matrix, or `None` when it is not
/// (numerically) positive definite.
#[inline]
pub fn chol2(m: Sym2) -> Option<Sym2> {
    let [a, b, d] = m;
    if a.is_nan() || a <= 0.0 {
        return None;
    }
    let l00 = a.sqrt();
    let l10 = b / l00;
    let s = d - l10 * l10;
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    Some([l00, l10, s.sqrt()])
}

/// The nearest positive semi-definite matrix (eigenvalues clamped at 0) of a symmetric 2 x 2
/// matrix; the identity map on PSD input. Non-finite input gives the zero matrix.
pub fn psd2(m: Sym2) -> Sym2 {
    let [a, b, d] = m;
    if !(a.is_finite() && b.is_finite() && d.is_finite()) {
        return [0.0; 3];
    }
    if a >= 0.0 && d >= 0.0 && a * d - b * b >= 0.0 {
        return m;
    }
    let mid = 0.5 * (a + d);
    let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let (l1, l2) = (mid + rad, mid - rad);
    // Unit eigenvector of l1.
    let (vx, vy) = if b.abs() > 1e-300 {
        let (x, y) = (l1 - d, b);
        let n = (x * x + y * y).sqrt();
        (x / n, y / n)
    } else if a >= d {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let (l1, l2) = (l1.max(0.0), l2.max(0.0));
    // l1 v v^T + l2 w w^T with w = (-vy, vx).
    [
        l1 * vx * vx + l2 * vy * vy,
        (l1 - l2) * vx * vy,
        l1 * vy * vy + l2 * vx * vx,
    ]
}

/// `ln N(e; 0, S)` for a 2-vector `e` and the Cholesky factor `l` of `S`, with `L^{-1} e`.
#[inline]
pub fn log_normal2(e: [f64; 2], l: Sym2) -> (f64, [f64; 2]) {
    let a0 = e[0] / l[0];
    let a1 = (e[1] - l[1] * a0) / l[2];
    let ll = -0.5 * (a0 * a0 + a1 * a1) - (l[0] * l[2]).ln() - LN_2PI;
    (ll, [a0, a1])
}

/// Exact symmetry of a matrix that is symmetric up to rounding: `m_ij = m_ji = (m_ij + m_ji) / 2`.
pub(crate) fn symmetrise(m: &mut nalgebra::DMatrix<f64>) {
    let d = m.nrows();
    for j in 0..d {
        for i in 0..j {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

/// `ln sum_i exp(v_i)`, computed stably (negative infinity for no terms).
pub fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// `chi2_2(level) = -2 ln(1 - level)`, the `level` quantile of the chi-square law with two
/// degrees of freedom (5.991 for 0.95).
pub fn chi2_2_quantile(level: f64) -> f64 {
    -2.0 * (1.0 - level).ln()
}

/// Squared Mahalanobis distance `(y - mu)^T S^{-1} (y - mu)` of a planar point (infinite when
/// `S` is singular).
pub fn mahalanobis2(y: Point, mu: &Vector2<f64>, s: &Matrix2<f64>) -> f64 {
    Precision2::new(s).mahalanobis2(y, mu)
}

/// The parts of [`mahalanobis2`] that depend on `S` alone, for many points against one `S`:
/// `(S_11 dx^2 - (S_01 + S_10) dx dy + S_00 dy^2) / det S`, the same operations in the same
/// order (so the same bits).
#[derive(Debug, Clone, Copy)]
pub struct Precision2 {
    s00: f64,
    s11: f64,
    off: f64,
    det: f64,
}

impl Precision2 {
    /// The pieces of `s`.
    pub fn new(s: &Matrix2<f64>) -> Precision2 {
        Precision2 {
            s00: s[(0, 0)],
            s11: s[(1, 1)],
            off: s[(0, 1)] + s[(1, 0)],
            det: s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)],
        }
    }

    /// `(y - mu)^T S^{-1} (y - mu)`, infinite when `S` is singular.
    #[inline]
    pub fn mahalanobis2(&self, y: Point, mu: &Vector2<f64>) -> f64 {
        if self.det.is_nan() || self.det <= 0.0 {
            return f64::INFINITY;
        }
        let (dx, dy) = (y[0] - mu[0], y[1] - mu[1]);
        (self.s11 * dx * dx - self.off * dx * dy + self.s00 * dy * dy) / self.det
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Matrix2};

    #[test]
    fn packed_matches_dense_cholesky() {
        let n = 7;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 3 + j * 5) % 7) as f64 * 0.3 - 1.0);
        let s = &a * a.transpose() + DMatrix::identity(n, n);
        let l = nalgebra::Cholesky::new(s.clone()).unwrap().l();
        let mut p = PackedCholesky::new();
        for i in 0..n {
            let row: Vec<f64> = (0..i).map(|j| l[(i, j)]).collect();
            p.push_row(&row, l[(i, i)]);
        }
        assert!((p.log_det() - s.determinant().ln()).abs() < 1e-10);
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let mut y = b.clone();
        p.forward_solve(&mut y);
        let r = &l * nalgebra::DVector::from_vec(y.clone()) - nalgebra::DVector::from_vec(b.clone());
        assert!(r.norm() < 1e-12);
        let mut pairs: Vec<[f64; 2]> = b.iter().map(|&v| [v, 2.0 * v + 1.0]).collect();
        p.forward_solve2(&mut pairs);
        let mut rows: Vec<f64> = b.iter().flat_map(|&v| [v, 2.0 * v + 1.0, -v]).collect();
        p.forward_solve_rows(&mut rows, 3);
        for i in 0..n {
            assert!((pairs[i][0] - y[i]).abs() < 1e-12);
            assert!((rows[i * 3] - y[i]).abs() < 1e-12);
            assert!((rows[i * 3 + 1] - pairs[i][1]).abs() < 1e-12);
        }
    }

    #[test]
    fn two_by_two_helpers() {
        let m = [4.0, 1.0, 3.0];
        let l = chol2(m).unwrap();
        assert!((l[0] * l[0] - 4.0).abs() < 1e-15 && (l[1] * l[1] + l[2] * l[2] - 3.0).abs() < 1e-15);
        assert!(chol2([1.0, 2.0, 1.0]).is_none());
        assert!(chol2([f64::NAN, 0.0, 1.0]).is_none());
        assert_eq!(psd2(m), m);
        let p = psd2([1.0, 2.0, 1.0]); // eigenvalues 3, -1
        assert!((p[0] - 1.5).abs() < 1e-12 && (p[1] - 1.5).abs() < 1e-12 && (p[2] - 1.5).abs() < 1e-12);
        assert_eq!(psd2([-1.0, 0.0, 2.0]), [0.0, 0.0, 2.0]);
        let (ll, _) = log_normal2([0.5, -1.0], l);
        let s: Matrix2<f64> = Matrix2::new(4.0, 1.0, 1.0, 3.0);
        let e = nalgebra::Vector2::new(0.5, -1.0);
        let q = (e.transpose() * s.try_inverse().unwrap() * e)[0];
        let want = -0.5 * q - 0.5 * s.determinant().ln() - LN_2PI;
        assert!((ll - want).abs() < 1e-13);
    }
}
