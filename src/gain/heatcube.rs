//! The heatcube (paper section V-A): expected gain at every sensing location of the grid for
//! every remaining time, `H[t, x] = gain(x, t)` for `t = t_now + 1 .. T - 1`.
//!
//! Every kind factors as `net(sum_c gamma_c(x, t) (alpha_c(t) + beta_c(t) MI_c(x, t) + delta_c(t)
//! D_c(x, t)))`; the one definition is [`super::kind`].

use std::ops::Range;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::kind::{add_gain, GainKind};
use super::{MixtureView, SensorModel};
use crate::scene::{Point, Scene};

/// Expected gain over the active sensing cells for a range of times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heatcube {
    /// The gain it holds.
    pub kind: GainKind,
    /// First time index of the cube.
    pub t_first: usize,
    /// Number of times.
    pub n_times: usize,
    /// Grid index of each active cell (row-major in the scene's sensing grid).
    pub cells: Vec<usize>,
    /// Location of each active cell.
    pub points: Vec<Point>,
    /// Values, `n_times x cells.len()`, row-major (time-major).
    pub values: Vec<f64>,
}

impl Heatcube {
    /// Value at time index `t` (absolute) and active cell `j`.
    pub fn get(&self, t: usize, j: usize) -> f64 {
        self.values[(t - self.t_first) * self.cells.len() + j]
    }

    /// Largest value (0 for an empty cube).
    pub fn max(&self) -> f64 {
        self.values.iter().copied().fold(0.0, f64::max)
    }

    /// One time slice scattered onto the full grid (masked cells 0), length `grid.len()`.
    pub fn grid_slice(&self, t: usize, grid_len: usize) -> Vec<f64> {
        let mut out = vec![0.0; grid_len];
        let row = &self.values[(t - self.t_first) * self.cells.len()..][..self.cells.len()];
        for (&cell, &v) in self.cells.iter().zip(row) {
            out[cell] = v;
        }
        out
    }
}

/// Build the expected-gain cube over `times` (each `t >= 1` and `t < T`). `kls` are the letter
/// informations of [`super::homotopic::letter_kls`] (unused by kinds without a homotopic term).
pub fn build<M: MixtureView + ?Sized>(
    view: &M,
    scene: &Scene,
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    times: Range<usize>,
) -> Heatcube {
    let (cells, points, xs) = active_cells(scene);
    let n_cells = cells.len();
    let t_first = times.start;
    let n_times = times.len();
    let mut values = vec![0.0; n_times * n_cells];
    if n_cells > 0 {
        for (row, t) in values.chunks_mut(n_cells).zip(times) {
            fill_row(view, scene, sensor, kind, kls, &xs, row, t);
        }
    }
    kind.net_all(&mut values);
    Heatcube {
        kind,
        t_first,
        n_times,
        cells,
        points,
        values,
    }
}

/// The active cells of the scene's sensing grid: grid indices, locations, and the locations as
/// vectors.
pub(crate) fn active_cells(scene: &Scene) -> (Vec<usize>, Vec<Point>, Vec<Vector2<f64>>) {
    let cells = scene.grid.active();
    let points: Vec<Point> = cells.iter().map(|&i| scene.grid.point(i)).collect();
    let xs: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::new(p[0], p[1])).collect();
    (cells, points, xs)
}

/// Add the gain of every component at time `t` to `row` (one value per cell at `xs`): the
/// reference evaluation, one (component, time) pair after the other.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fill_row<M: MixtureView + ?Sized>(
    view: &M,
    scene: &Scene,
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    xs: &[Vector2<f64>],
    row: &mut [f64],
    t: usize,
) {
    add_gain(view, &scene.rays, sensor, kind, kls, t, 0..xs.len(), xs, row);
}

#[cfg(test)]
mod tests {
    use super::super::homotopic::{expected_kl, letter_kls};
    use super::super::kind::MetricWeight;
    use super::super::metric::gaussian_mi;
    use super::*;
    use crate::Word;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2, Matrix4, Vector4};

    /// A small mixture of independent straight walks with fixed per-time covariance.
    struct Walks {
        starts: Vec<[f64; 2]>,
        vel: Vec<[f64; 2]>,
        weights: Vec<f64>,
        class: Vec<usize>,
        t_len: usize,
    }

    impl MixtureView for Walks {
        fn n_components(&self) -> usize {
            self.weights.len()
        }
        fn t_len(&self) -> usize {
            self.t_len
        }
        fn weight(&self, c: usize) -> f64 {
            self.weights[c]
        }
        fn class_of(&self, c: usize) -> usize {
            self.class[c]
        }
        fn marginal(&self, c: usize, t: usize) -> (Vector2<f64>, Matrix2<f64>) {
            let m = Vector2::new(
                self.starts[c][0] + self.vel[c][0] * t as f64,
                self.starts[c][1] + self.vel[c][1] * t as f64,
            );
            (m, Matrix2::identity() * 0.3)
        }
        fn joint(&self, c: usize, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
            let (a, _) = self.marginal(c, t);
            let (b, _) = self.marginal(c, t + 1);
            let mut s = Matrix4::identity() * 0.3;
            s[(0, 2)] = 0.25;
            s[(2, 0)] = 0.25;
            s[(1, 3)] = 0.25;
            s[(3, 1)] = 0.25;
            (Vector4::new(a[0], a[1], b[0], b[1]), s)
        }
        fn mse_block(&self, _c: usize, t: usize) -> Matrix2<f64> {
            // Banded: Cov(y_t, y_t) = 0.3 I, Cov(y_t, y_t+-1) = 0.25 I, 0 beyond.
            let neighbours = usize::from(t > 0) + usize::from(t + 1 < self.t_len);
            Matrix2::identity() * (0.3 * 0.3 + 0.25 * 0.25 * neighbours as f64)
        }
    }

    /// `HIG(x, t) = sum_c w_c gamma_c(x, t) G_c(t - 1)` at one point (eqs. 6-8).
    fn hig(view: &Walks, sensor: &SensorModel, scene: &Scene, kls: &[(i32, f64)], x: Point, t: usize) -> f64 {
        let xv = Vector2::new(x[0], x[1]);
        (0..view.n_components())
            .map(|c| {
                let (mu, s) = view.marginal(c, t);
                view.weight(c) * super::super::gamma(sensor, xv, mu, &s) * expected_kl(view, c, t - 1, &scene.rays, kls)
            })
            .sum()
    }

    /// `MIG(x, t) = sum_c w_c gamma_c(x, t) 1/2 ln det(I + R(x)^-1 Sigma_c,t)` at one point (eq. 14).
    fn mig(view: &Walks, sensor: &SensorModel, x: Point, t: usize) -> f64 {
        let xv = Vector2::new(x[0], x[1]);
        (0..view.n_components())
            .map(|c| {
                let (mu, s) = view.marginal(c, t);
                let v = sensor.noise_var((xv - mu).norm());
                view.weight(c) * super::super::gamma(sensor, xv, mu, &s) * gaussian_mi(&s, v)
            })
            .sum()
    }

    #[test]
    fn cube_matches_pointwise_gains_and_is_sparse() {
        let scene = Scene::builtin("sim3").unwrap();
        let sensor = SensorModel::default();
        // Two classes: above obstacle 1 (+1) and below it (no letter 1).
        let walks = Walks {
            starts: vec![[-10.0, 3.0], [-10.0, -1.5]],
            vel: vec![[0.5, 0.0], [0.5, 0.0]],
            weights: vec![0.6, 0.4],
            class: vec![0, 1],
            t_len: 40,
        };
        let classes = vec![Word(vec![1, 2, 3]), Word(vec![2])];
        let mut kls = Vec::new();
        letter_kls(&classes, &[0.6, 0.4], &Word::empty(), scene.n_obstacles(), &mut kls);
        let cube = build(&walks, &scene, &sensor, GainKind::Homotopic, &kls, 1..40);
        let mcube = build(&walks, &scene, &sensor, GainKind::Metric, &kls, 1..40);
        let lambda = 0.3;
        let hyb = GainKind::Hybrid(MetricWeight::new(lambda).unwrap());
        let hcube = build(&walks, &scene, &sensor, hyb, &kls, 1..40);
        for t in [5, 14, 20, 33] {
            for (j, p) in cube.points.iter().enumerate() {
                let (h, m) = (hig(&walks, &sensor, &scene, &kls, *p, t), mig(&walks, &sensor, *p, t));
                assert_relative_eq!(cube.get(t, j), h, epsilon = 1e-14);
                assert_relative_eq!(mcube.get(t, j), m, epsilon = 1e-14);
                assert_relative_eq!(hcube.get(t, j), h + lambda * m, epsilon = 1e-13);
            }
        }
        assert!(cube.values.iter().all(|&v| v >= 0.0));
        // Crossing ray 1 (x = -3) happens around t = 14: the cube peaks there, not at t = 5.
        let row_max = |t: usize| (0..cube.cells.len()).map(|j| cube.get(t, j)).fold(0.0, f64::max);
        assert!(row_max(14) > 100.0 * row_max(5));
        assert!(cube.max() > 0.0);
        // With a certain belief nothing can be learnt.
        let mut none = vec![(1, 1.0)];
        letter_kls(&classes, &[1.0, 0.0], &Word::empty(), 3, &mut none);
        assert!(none.is_empty());
        let zero = build(&walks, &scene, &sensor, GainKind::Homotopic, &none, 1..40);
        assert!(zero.values.iter().all(|&v| v == 0.0));
    }
}
