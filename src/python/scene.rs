//! `hig_env.Scene` and word helpers.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use super::convert::{points_from_array, points_to_array};
use super::errors::{guard, named, to_py_err};
use crate::{Scene, Word};

/// A scene: domain boundary, numbered obstacles, their upward rays and the sensing grid.
#[pyclass(module = "hig_env._core", name = "Scene", frozen)]
#[derive(Clone)]
pub struct PyScene {
    pub(crate) inner: Scene,
}

#[pymethods]
impl PyScene {
    /// A built-in scene: `atc`, `thor`, `sim3` .. `sim7`.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        guard(|| Scene::builtin(name).map(|inner| PyScene { inner }).map_err(to_py_err))
    }

    /// Names of the built-in scenes.
    #[staticmethod]
    fn names() -> Vec<&'static str> {
        crate::scene::BUILTIN_SCENES.to_vec()
    }

    /// Scene name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Number of obstacles.
    #[getter]
    fn n_obstacles(&self) -> usize {
        self.inner.n_obstacles()
    }

    /// Boundary polygon, shape (N, 2).
    #[getter]
    fn boundary<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points_to_array(py, &self.inner.boundary)
    }

    /// Obstacle outlines, obstacle k at index k - 1, each of shape (M, 2).
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray2<f64>>> {
        self.inner
            .obstacles
            .iter()
            .map(|o| points_to_array(py, &o.polygon))
            .collect()
    }

    /// Representative points (ray origins), shape (n, 2).
    #[getter]
    fn representative_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let reps: Vec<_> = self.inner.obstacles.iter().map(|o| o.rep).collect();
        points_to_array(py, &reps)
    }

    /// Rays as rows `(x, y_origin, y_top)`, shape (n, 3).
    #[getter]
    fn rays<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self
            .inner
            .rays
            .iter()
            .flat_map(|r| [r.origin[0], r.origin[1], r.top])
            .collect();
        Array2::from_shape_vec((self.inner.rays.len(), 3), flat)
            .expect("shape")
            .into_pyarray(py)
    }

    /// Sensing-grid x coordinates.
    #[getter]
    fn grid_x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.grid.xs.clone().into_pyarray(py)
    }

    /// Sensing-grid y coordinates.
    #[getter]
    fn grid_y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.grid.ys.clone().into_pyarray(py)
    }

    /// Sensing-grid mask, shape (ny, nx), True where a cell is a sensing location.
    #[getter]
    fn grid_mask<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        let g = &self.inner.grid;
        Array2::from_shape_vec((g.ny(), g.nx()), g.mask.clone())
            .expect("shape")
            .into_pyarray(py)
    }

    /// Bounding box `(xmin, xmax, ymin, ymax)`.
    #[getter]
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let b = self.inner.bounds();
        (b[0], b[1], b[2], b[3])
    }

    /// The box the robot moves in, `(xmin, xmax, ymin, ymax)`: the domain and the sensing
    /// grid (`EnvModel.workspace` of every env on this scene).
    #[getter]
    fn workspace(&self) -> (f64, f64, f64, f64) {
        let b = crate::env::action::Workspace::of_scene(&self.inner).bounds();
        (b[0], b[1], b[2], b[3])
    }

    /// h-signature of an (N, 2) polyline, reduced by default, as a tuple of letters.
    #[pyo3(signature = (path, reduced = true))]
    fn signature(&self, py: Python<'_>, path: PyReadonlyArray2<'_, f64>, reduced: bool) -> PyResult<Vec<i32>> {
        let pts = points_from_array(py, "path", &path)?;
        guard(|| {
            let w = self.inner.signature(&pts).map_err(to_py_err)?;
            Ok(if reduced { w.reduced().0 } else { w.0 })
        })
    }

    /// True when the point is inside the domain and outside every obstacle.
    fn is_free(&self, py: Python<'_>, x: f64, y: f64) -> PyResult<bool> {
        let p = finite_xy(py, x, y)?;
        guard(|| Ok(self.inner.is_free(p)))
    }

    /// The obstacle number (1-based) containing the point, or None.
    fn obstacle_at(&self, py: Python<'_>, x: f64, y: f64) -> PyResult<Option<usize>> {
        let p = finite_xy(py, x, y)?;
        guard(|| Ok(self.inner.obstacle_at(p)))
    }

    /// Distance from the point to the domain boundary.
    fn distance_to_boundary(&self, py: Python<'_>, x: f64, y: f64) -> PyResult<f64> {
        let p = finite_xy(py, x, y)?;
        guard(|| Ok(self.inner.distance_to_boundary(p)))
    }

    /// Distance from the point to the nearest obstacle (0 inside one).
    fn distance_to_obstacles(&self, py: Python<'_>, x: f64, y: f64) -> PyResult<f64> {
        let p = finite_xy(py, x, y)?;
        guard(|| Ok(self.inner.distance_to_obstacles(p)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(name={:?}, obstacles={}, grid={}x{})",
            self.inner.name,
            self.inner.n_obstacles(),
            self.inner.grid.nx(),
            self.inner.grid.ny()
        )
    }
}

/// The point `(x, y)`, or `InvalidArgumentError` when a coordinate is NaN or infinite.
fn finite_xy(py: Python<'_>, x: f64, y: f64) -> PyResult<crate::Point> {
    if x.is_finite() && y.is_finite() {
        Ok([x, y])
    } else {
        Err(named(
            py,
            "InvalidArgumentError",
            format!("point ({x}, {y}) is not finite"),
        ))
    }
}

/// Format a word the way the paper writes it, e.g. `(+1,+2,-2)`.
#[pyfunction]
pub fn format_word(letters: Vec<i32>) -> PyResult<String> {
    guard(|| Word::new(letters).map(|w| w.to_string()).map_err(to_py_err))
}

/// Parse a word written as `(+1,-2)` into a tuple of letters.
#[pyfunction]
pub fn parse_word(text: &str) -> PyResult<Vec<i32>> {
    guard(|| text.parse::<Word>().map(|w| w.0).map_err(to_py_err))
}
