//! [`MixtureView`], the read access to a Gaussian mixture over trajectories that the gains,
//! the heatcube and the metrics use, and the online belief as one.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::Belief;

/// Read access to a Gaussian mixture over trajectories `y_0 .. y_{T-1}` in the plane.
pub trait MixtureView {
    /// Number of components K.
    fn n_components(&self) -> usize;
    /// Trajectory length T.
    fn t_len(&self) -> usize;
    /// Normalised weight of component `c`.
    fn weight(&self, c: usize) -> f64;
    /// Homotopy class (index into the class list) of component `c`.
    fn class_of(&self, c: usize) -> usize;
    /// Mean and covariance of `y_t` under component `c`.
    fn marginal(&self, c: usize, t: usize) -> (Vector2<f64>, Matrix2<f64>);
    /// Mean and covariance of `(x_t, y_t, x_{t+1}, y_{t+1})` under component `c` (`t + 1 < T`).
    fn joint(&self, c: usize, t: usize) -> (Vector4<f64>, Matrix4<f64>);
    /// `M_c,t = sum_s Cov(y_t, y_s) Cov(y_s, y_t)` under component `c`: the `t`-th 2 x 2
    /// diagonal block of the squared covariance of the whole trajectory (the `trajectory`
    /// gain's term, `gain::metric::mse_reduction`).
    fn mse_block(&self, c: usize, t: usize) -> Matrix2<f64>;
}

impl MixtureView for Belief {
    fn n_components(&self) -> usize {
        self.model().n_components()
    }

    fn t_len(&self) -> usize {
        self.model().t_len()
    }

    fn weight(&self, c: usize) -> f64 {
        self.weights()[c]
    }

    fn class_of(&self, c: usize) -> usize {
        self.model().components()[c].class
    }

    fn marginal(&self, c: usize, t: usize) -> (Vector2<f64>, Matrix2<f64>) {
        Belief::marginal(self, c, t).expect("MixtureView::marginal requires c < K and t < T")
    }

    fn joint(&self, c: usize, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
        Belief::joint(self, c, t).expect("MixtureView::joint requires c < K and t + 1 < T")
    }

    fn mse_block(&self, c: usize, t: usize) -> Matrix2<f64> {
        Belief::mse_block(self, c, t).expect("MixtureView::mse_block requires c < K and t < T")
    }
}
