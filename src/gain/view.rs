//! The online belief as a [`MixtureView`].

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::MixtureView;
use crate::belief::Belief;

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
