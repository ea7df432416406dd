//! The posterior marginals of the belief and their three lazy caches, each valid until the next
//! detection (a miss changes only the weights): per component the marginals of all times
//! ([`ComponentMarginals`], `O(k^2 T)` on first use), the MSE blocks `M_t` of the `trajectory`
//! gain (the whitened rows once, `O(k^2 D)`, then `O(k D)` per time asked for) and the step
//! window of times `t, t + 1` (`O(k^2)` for a new time, `O(k)` for the rows a detection
//! added).

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::Belief;
use crate::belief::conditioning::{
    extend_pair, joint_of, marginal_pieces, mse_block_at, pair_cross, pair_marginal, posterior_means, whitened_rows,
    MarginalPieces, NO_TIME,
};
use crate::belief::gaussian::Sym2;
use crate::belief::{BeliefError, HomotopicModel};
use crate::Point;

/// Posterior marginals of one component at every time.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentMarginals {
    means: Vec<Point>,
    blocks: Vec<Sym2>,
    cross: Vec<[f64; 4]>,
}

impl ComponentMarginals {
    /// Posterior means of all `T` positions.
    pub fn means(&self) -> &[Point] {
        &self.means
    }

    /// Posterior mean at `t` (panics if `t >= T`).
    #[inline]
    pub fn mean(&self, t: usize) -> Point {
        self.means[t]
    }

    /// Posterior 2 x 2 covariance at `t` as `[var_x, cov_xy, var_y]` (panics if `t >= T`).
    #[inline]
    pub fn cov(&self, t: usize) -> Sym2 {
        self.blocks[t]
    }

    /// Posterior cross-covariance of `y_t` and `y_{t+1}` as
    /// `[c(x_t, x_{t+1}), c(x_t, y_{t+1}), c(y_t, x_{t+1}), c(y_t, y_{t+1})]` (panics if `t + 1 >= T`).
    #[inline]
    pub fn cross(&self, t: usize) -> [f64; 4] {
        self.cross[t]
    }

    /// Mean and 4 x 4 covariance of `(x_t, y_t, x_{t+1}, y_{t+1})` as stored (not projected to
    /// PSD; [`Belief::joint`] does that), panics if `t + 1 >= T`.
    pub fn joint(&self, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
        joint_of(
            (self.mean(t), self.mean(t + 1)),
            (self.cov(t), self.cov(t + 1), self.cross(t)),
        )
    }

    /// Heap bytes of its vectors.
    pub(super) fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        self.means.capacity() * 2 * f + self.blocks.capacity() * 3 * f + self.cross.capacity() * 4 * f
    }
}

/// Posterior marginals of one component at the times `(t, t + 1)` of the step window.
#[derive(Debug, Clone, Copy)]
pub(super) struct WindowMarginals {
    /// The window's first time (`NO_TIME`: none, or out of date).
    t: usize,
    means: [Point; 2],
    blocks: [Sym2; 2],
    cross: [f64; 4],
}

impl Default for WindowMarginals {
    fn default() -> Self {
        WindowMarginals {
            t: NO_TIME,
            means: [[0.0; 2]; 2],
            blocks: [[0.0; 3]; 2],
            cross: [0.0; 4],
        }
    }
}

impl Belief {
    /// Forget the cached marginals of every component (after a detection or a reset).
    pub(super) fn clear_marginals(&mut self) {
        for c in &mut self.cache {
            c.take();
        }
        for c in &mut self.mse {
            c.clear();
        }
        for w in &mut self.window {
            w.t = NO_TIME;
        }
    }

    /// Compute the marginals of component `c` at every time (`O(k^2 T)`): all of
    /// `W = L^{-1} Sigma_O,:` at once, in the arithmetic order of the update and the step window
    /// (so every path gives the same numbers).
    fn compute_marginals(&self, c: usize) -> ComponentMarginals {
        let comp = &self.model.components()[c];
        let st = &self.comps[c];
        let pieces = marginal_pieces(comp, &st.chol, &self.obs, self.model.t_len());
        ComponentMarginals {
            means: posterior_means(comp, &pieces.w, &st.alpha),
            blocks: pieces.blocks,
            cross: pieces.cross,
        }
    }

    /// Fill the all-times marginal cache from the trajectory-free `pieces` of every component
    /// (those of [`marginal_pieces`] for this belief's factor and observed coordinates), as
    /// [`Belief::compute_marginals`] would compute them.
    pub(in crate::belief) fn install_marginals(&self, pieces: &[MarginalPieces]) {
        for ((c, comp), p) in self.model.components().iter().enumerate().zip(pieces) {
            let m = ComponentMarginals {
                means: posterior_means(comp, &p.w, &self.comps[c].alpha),
                blocks: p.blocks.clone(),
                cross: p.cross.clone(),
            };
            let _ = self.cache[c].set(m);
        }
    }

    /// Compute the marginals at `t` and `t + 1` and their cross-covariance (the step window:
    /// what one env step reads) of every component, or only of those with a weight above 0
    /// when `weighted_only` (the others add nothing to a gain and are not the MAP component).
    /// Costs `O(k^2)` per component for a new time and `O(k)` for the rows a detection added.
    /// [`Belief::marginal`] and [`Belief::joint`] read the window until the next detection;
    /// other (component, time) pairs fall back to the all-times cache. Does nothing for
    /// `t >= T`.
    pub fn prepare_window(&mut self, t: usize, weighted_only: bool) {
        let model: &HomotopicModel = &self.model;
        let t_len = model.t_len();
        if t >= t_len {
            return;
        }
        let d = model.dim();
        let next = t + 1 < t_len;
        for (c, comp) in model.components().iter().enumerate() {
            if self.window[c].t == t || (weighted_only && self.weights[c] <= 0.0) {
                continue;
            }
            let st = &mut self.comps[c];
            let cs = comp.cov.as_slice();
            extend_pair(&st.chol, &mut st.pairs[t & 1], cs, d, &self.obs, t);
            if next {
                extend_pair(&st.chol, &mut st.pairs[(t + 1) & 1], cs, d, &self.obs, t + 1);
            }
            let w = &mut self.window[c];
            let a = &st.pairs[t & 1].rows;
            let (m0, b0) = pair_marginal(comp, d, t, a, &st.alpha);
            w.means[0] = m0;
            w.blocks[0] = b0;
            if next {
                let b = &st.pairs[(t + 1) & 1].rows;
                let (m1, b1) = pair_marginal(comp, d, t + 1, b, &st.alpha);
                w.means[1] = m1;
                w.blocks[1] = b1;
                w.cross = pair_cross(comp, d, t, a, b);
            }
            w.t = t;
        }
    }

    /// Mean and covariance of `y_t` under `c` from the step window, if it holds `t`.
    #[inline]
    fn window_marginal(&self, c: usize, t: usize) -> Option<(Point, Sym2)> {
        let w = &self.window[c];
        let w0 = w.t;
        if w0 == NO_TIME {
            None
        } else if t == w0 {
            Some((w.means[0], w.blocks[0]))
        } else if t == w0 + 1 && t < self.model.t_len() {
            Some((w.means[1], w.blocks[1]))
        } else {
            None
        }
    }

    /// Posterior marginals of component `c` at every time (computed on first use after an
    /// update, then cached).
    pub fn component_marginals(&self, c: usize) -> Result<&ComponentMarginals, BeliefError> {
        self.check_c(c)?;
        Ok(self.cache[c].get_or_init(|| self.compute_marginals(c)))
    }

    /// `M_t = sum_s Cov(y_t, y_s) Cov(y_s, y_t)` under component `c`'s posterior: the `t`-th
    /// 2 x 2 diagonal block of `P_c^2`, `P_c = Sigma_c - W^T W` the posterior covariance of the
    /// whole trajectory (`W = L^-1 Sigma_c,O` over the detected coordinates `O`). A detection
    /// of `y_t` with noise `v I` lowers `tr P_c` by `tr((P_c,tt + v I)^-1 M_t)`
    /// ([`crate::gain::metric::mse_reduction`]). Computed for every time on first use after a
    /// detection, per time (`O(|O| D)`, after the whitened rows once), then cached: a step's
    /// gain map asks for one time, a heatcube for all.
    pub fn mse_block(&self, c: usize, t: usize) -> Result<Matrix2<f64>, BeliefError> {
        self.check_t(t)?;
        self.check_c(c)?;
        let cache = &self.mse[c];
        let b = *cache.blocks(self.model.t_len())[t].get_or_init(|| {
            let comp = &self.model.components()[c];
            let w = cache
                .rows
                .get_or_init(|| whitened_rows(comp, &self.comps[c].chol, &self.obs));
            mse_block_at(comp, w, t)
        });
        Ok(Matrix2::new(b[0], b[1], b[1], b[2]))
    }

    /// Compute and cache the marginals of every component now.
    pub fn prepare_marginals(&self) {
        for c in 0..self.model.n_components() {
            self.cache[c].get_or_init(|| self.compute_marginals(c));
        }
    }

    /// Posterior mean and 2 x 2 covariance of `y_t` under component `c`.
    pub fn marginal(&self, c: usize, t: usize) -> Result<(Vector2<f64>, Matrix2<f64>), BeliefError> {
        self.check_t(t)?;
        self.check_c(c)?;
        let (mu, s) = match self.window_marginal(c, t) {
            Some(v) => v,
            None => {
                let m = self.component_marginals(c)?;
                (m.mean(t), m.cov(t))
            }
        };
        Ok((Vector2::new(mu[0], mu[1]), Matrix2::new(s[0], s[1], s[1], s[2])))
    }

    /// Posterior mean and 4 x 4 covariance of `(x_t, y_t, x_{t+1}, y_{t+1})` under component `c`
    /// (needs `t + 1 < T`). Projected to the nearest PSD matrix if rounding made it indefinite.
    pub fn joint(&self, c: usize, t: usize) -> Result<(Vector4<f64>, Matrix4<f64>), BeliefError> {
        self.check_t(t)?;
        if t + 1 >= self.model.t_len() {
            return Err(BeliefError::NoNextTime {
                t,
                t_len: self.model.t_len(),
            });
        }
        self.check_c(c)?;
        let w = &self.window[c];
        let (mean, cov) = match w.t {
            w0 if w0 == t => joint_of((w.means[0], w.means[1]), (w.blocks[0], w.blocks[1], w.cross)),
            _ => self.component_marginals(c)?.joint(t),
        };
        let cov = if nalgebra::Cholesky::new(cov).is_some() {
            cov
        } else {
            let mut e = nalgebra::SymmetricEigen::new(cov);
            for l in e.eigenvalues.iter_mut() {
                *l = l.max(0.0);
            }
            let r = e.recompose();
            (r + r.transpose()) * 0.5
        };
        Ok((mean, cov))
    }

    /// Posterior means of component `c` at all `T` times.
    pub fn posterior_means(&self, c: usize) -> Result<&[Point], BeliefError> {
        Ok(self.component_marginals(c)?.means())
    }

    /// Posterior mean and covariance of every component at time `t`.
    pub fn marginals_at(&self, t: usize) -> Result<Vec<(Point, Sym2)>, BeliefError> {
        self.check_t(t)?;
        (0..self.model.n_components())
            .map(|c| {
                let m = self.component_marginals(c)?;
                Ok((m.mean(t), m.cov(t)))
            })
            .collect()
    }
}
