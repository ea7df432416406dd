//! Scenes: a polygonal domain, numbered obstacles, one upward ray per obstacle, and the
//! sensing grid of the planner.
//!
//! Obstacles are numbered 1..n from left to right by representative point. Ray k starts at
//! the representative point of obstacle k and goes straight up (+y) to the top of the
//! domain's bounding box (the paper's Fig. 2b), so it covers the whole column of the domain
//! above the obstacle. Rays are vertical and at distinct x, so they never intersect.

mod builtin;
pub mod geometry;

use serde::{Deserialize, Serialize};

/// A point in the plane, metres.
pub type Point = [f64; 2];

/// Errors raised while building or querying a scene.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SceneError {
    /// The name is not one of the built-in scenes.
    #[error("unknown scene {name:?}; built-in scenes are {known}")]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// The names that exist, comma separated.
        known: String,
    },
    /// A polygon has fewer than three vertices or a non-finite coordinate.
    #[error("invalid polygon for {what}: {reason}")]
    InvalidPolygon {
        /// Which polygon (`boundary` or `obstacle k`).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Two rays share the same x and would overlap.
    #[error("rays of obstacles {a} and {b} are both at x = {x}; rays must not intersect")]
    OverlappingRays {
        /// First obstacle (1-based).
        a: usize,
        /// Second obstacle (1-based).
        b: usize,
        /// The shared x.
        x: f64,
    },
    /// A path given to a signature or containment query is malformed.
    #[error("invalid path: {0}")]
    InvalidPath(String),
}

/// An obstacle: a simple polygon and the representative point its ray starts from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// Number of the obstacle, 1-based, left to right by representative point.
    pub id: usize,
    /// Outline, in order (either orientation).
    pub polygon: Vec<Point>,
    /// Representative point (inside the obstacle's outline or its hull).
    pub rep: Point,
}

/// The upward ray of one obstacle: the vertical segment `x = origin.x`, `origin.y <= y <= top`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ray {
    /// Obstacle number, 1-based.
    pub obstacle: usize,
    /// Start of the ray (the representative point).
    pub origin: Point,
    /// Upper end of the ray (top of the domain's bounding box).
    pub top: f64,
}

/// Uniform grid of candidate sensing locations, row-major (`index = iy * nx + ix`, x fastest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensingGrid {
    /// Cell x coordinates (length nx).
    pub xs: Vec<f64>,
    /// Cell y coordinates (length ny).
    pub ys: Vec<f64>,
    /// `true` where the cell is a valid sensing location (length nx * ny).
    pub mask: Vec<bool>,
}

impl SensingGrid {
    /// Number of columns.
    pub fn nx(&self) -> usize {
        self.xs.len()
    }
    /// Number of rows.
    pub fn ny(&self) -> usize {
        self.ys.len()
    }
    /// Total number of cells, masked ones included.
    pub fn len(&self) -> usize {
        self.xs.len() * self.ys.len()
    }
    /// True when the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Location of cell `index` (row-major).
    pub fn point(&self, index: usize) -> Point {
        [self.xs[index % self.nx()], self.ys[index / self.nx()]]
    }
    /// Indices of the unmasked cells, in row-major order.
    pub fn active(&self) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.mask[i]).collect()
    }
}

/// `n` evenly spaced values from `a` to `b` inclusive (NumPy's `linspace`).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![a],
        _ => (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect(),
    }
}

/// A scene: domain boundary, obstacles, rays and sensing grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Scene name (`atc`, `thor`, `sim3` .. `sim7`, or a user name).
    pub name: String,
    /// Walkable-domain boundary, a closed simple polygon.
    pub boundary: Vec<Point>,
    /// Obstacles numbered 1..n left to right (index i holds obstacle i + 1).
    pub obstacles: Vec<Obstacle>,
    /// One ray per obstacle, same order (so also sorted by x).
    pub rays: Vec<Ray>,
    /// Candidate sensing locations of the planner.
    pub grid: SensingGrid,
}

/// Names of the built-in scenes.
pub const BUILTIN_SCENES: [&str; 7] = ["atc", "thor", "sim3", "sim4", "sim5", "sim6", "sim7"];

fn check_polygon(what: &str, poly: &[Point]) -> Result<(), SceneError> {
    if poly.len() < 3 {
        return Err(SceneError::InvalidPolygon {
            what: what.to_string(),
            reason: format!("{} vertices, need at least 3", poly.len()),
        });
    }
    if let Some((i, p)) = poly
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(SceneError::InvalidPolygon {
            what: what.to_string(),
            reason: format!("vertex {i} is not finite: {p:?}"),
        });
    }
    if geometry::signed_area(poly).abs() < 1e-12 {
        return Err(SceneError::InvalidPolygon {
            what: what.to_string(),
            reason: "zero area".into(),
        });
    }
    Ok(())
}

impl Scene {
    /// Build a scene from a boundary and `(polygon, representative point)` obstacles.
    ///
    /// Obstacles are renumbered 1..n by representative x (then y); rays are built from the
    /// representative points up to the top of the boundary's bounding box. `grid` is masked
    /// further to cells inside the domain and outside every obstacle.
    pub fn new(
        name: &str,
        boundary: Vec<Point>,
        obstacles: Vec<(Vec<Point>, Point)>,
        mut grid: SensingGrid,
    ) -> Result<Scene, SceneError> {
        check_polygon("boundary", &boundary)?;
        let mut obstacles = obstacles;
        for (i, (poly, rep)) in obstacles.iter().enumerate() {
            check_polygon(&format!("obstacle {}", i + 1), poly)?;
            if !(rep[0].is_finite() && rep[1].is_finite()) {
                return Err(SceneError::InvalidPolygon {
                    what: format!("obstacle {}", i + 1),
                    reason: format!("representative point is not finite: {rep:?}"),
                });
            }
        }
        obstacles.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]).then(a.1[1].total_cmp(&b.1[1])));
        let top = boundary.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max) + 1.0;
        let obstacles: Vec<Obstacle> = obstacles
            .into_iter()
            .enumerate()
            .map(|(i, (polygon, rep))| Obstacle {
                id: i + 1,
                polygon,
                rep,
            })
            .collect();
        let rays: Vec<Ray> = obstacles
            .iter()
            .map(|o| Ray {
                obstacle: o.id,
                origin: o.rep,
                top: top.max(o.rep[1]),
            })
            .collect();
        for w in rays.windows(2) {
            if (w[1].origin[0] - w[0].origin[0]).abs() < 1e-9 {
                return Err(SceneError::OverlappingRays {
                    a: w[0].obstacle,
                    b: w[1].obstacle,
                    x: w[0].origin[0],
                });
            }
        }
        if grid.mask.len() != grid.len() {
            grid.mask = vec![true; grid.len()];
        }
        let mut scene = Scene {
            name: name.to_string(),
            boundary,
            obstacles,
            rays,
            grid,
        };
        for i in 0..scene.grid.len() {
            let p = scene.grid.point(i);
            scene.grid.mask[i] = scene.grid.mask[i] && scene.is_free(p);
        }
        Ok(scene)
    }

    /// One of the built-in scenes by name (see [`BUILTIN_SCENES`]).
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        match name {
            "atc" => Ok(Self::atc()),
            "thor" => Ok(Self::thor()),
            _ => match builtin::SIM_BOXES.iter().find(|(n, _)| *n == name) {
                Some((_, boxes)) => Ok(Self::sim(name, boxes)),
                None => Err(SceneError::UnknownScene {
                    name: name.to_string(),
                    known: BUILTIN_SCENES.join(", "),
                }),
            },
        }
    }

    fn atc() -> Scene {
        let mut boundary = vec![builtin::ATC_BOUNDARY_START];
        let mut p0 = builtin::ATC_BOUNDARY_START;
        for seg in builtin::ATC_BOUNDARY_BEZIER.iter() {
            for k in 1..=20 {
                let s = k as f64 / 20.0;
                let (a, b, c, d) = (
                    (1.0 - s).powi(3),
                    3.0 * (1.0 - s).powi(2) * s,
                    3.0 * (1.0 - s) * s * s,
                    s.powi(3),
                );
                boundary.push([
                    a * p0[0] + b * seg[0][0] + c * seg[1][0] + d * seg[2][0],
                    a * p0[1] + b * seg[0][1] + c * seg[1][1] + d * seg[2][1],
                ]);
            }
            p0 = seg[2];
        }
        boundary.pop(); // the path is closed: the last sample repeats the first
        let mut obstacles: Vec<(Vec<Point>, Point)> = builtin::ATC_PILLARS
            .iter()
            .map(|&(rep, [xl, xr])| {
                let c = [(xl + xr) / 2.0, rep[1]];
                (geometry::circle(c, (xr - xl) / 2.0, 24), rep)
            })
            .collect();
        obstacles.push((builtin::ATC_U_SHAPE.to_vec(), builtin::ATC_U_REP));
        // Sensing grid and mask of the reference planner: 12 x 12 over x [-40, 17],
        // y [-15, 17]; cells with y > 15, y < -13, y > 0.85 x + 34 or y > -0.85 x + 14.45 are
        // out. The mask is by half-planes only (a cell slightly outside the drawn boundary still
        // sees into the domain), so only cells inside obstacles are dropped on top of it.
        let xs = linspace(-40.0, 17.0, 12);
        let ys = linspace(-15.0, 17.0, 12);
        let grid = SensingGrid {
            xs,
            ys,
            mask: vec![true; 144],
        };
        let mut s = Scene::new("atc", boundary, obstacles, grid).expect("built-in ATC geometry is valid");
        let atc_half_planes =
            |x: f64, y: f64| (-13.0..=15.0).contains(&y) && y <= 0.85 * x + 34.0 && y <= -0.85 * x + 14.45;
        for i in 0..s.grid.len() {
            let p = s.grid.point(i);
            s.grid.mask[i] = atc_half_planes(p[0], p[1]) && s.obstacle_at(p).is_none();
        }
        s
    }

    fn thor() -> Scene {
        let obstacles = builtin::THOR_OBSTACLES
            .iter()
            .map(|corners| (corners.to_vec(), geometry::centroid(corners)))
            .collect();
        let boundary = builtin::THOR_BOUNDARY.to_vec();
        let grid = SensingGrid {
            xs: linspace(-7.0, 9.5, 12),
            ys: linspace(-7.0, 8.0, 11),
            mask: vec![],
        };
        Scene::new("thor", boundary, obstacles, grid).expect("built-in THOR geometry is valid")
    }

    fn sim(name: &str, boxes: &[[f64; 4]]) -> Scene {
        let boundary = geometry::axis_box([0.0, 0.0], 20.0, 20.0);
        let obstacles = boxes
            .iter()
            .map(|b| (geometry::axis_box([b[0], b[1]], b[2], b[3]), [b[0], b[1]]))
            .collect();
        let grid = SensingGrid {
            xs: linspace(-9.0, 9.0, 10),
            ys: linspace(-9.0, 9.0, 10),
            mask: vec![],
        };
        Scene::new(name, boundary, obstacles, grid).expect("built-in sim geometry is valid")
    }

    /// Number of obstacles.
    pub fn n_obstacles(&self) -> usize {
        self.obstacles.len()
    }

    /// Bounding box of the domain: `[xmin, xmax, ymin, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        self.boundary.iter().fold(
            [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
            |b, p| [b[0].min(p[0]), b[1].max(p[0]), b[2].min(p[1]), b[3].max(p[1])],
        )
    }

    /// True when `p` is inside the domain boundary.
    pub fn in_domain(&self, p: Point) -> bool {
        geometry::contains(&self.boundary, p)
    }

    /// The obstacle (1-based number) whose outline contains `p`, if any.
    pub fn obstacle_at(&self, p: Point) -> Option<usize> {
        self.obstacles
            .iter()
            .find(|o| geometry::contains(&o.polygon, p))
            .map(|o| o.id)
    }

    /// True when `p` is inside the domain and outside every obstacle.
    pub fn is_free(&self, p: Point) -> bool {
        self.in_domain(p) && self.obstacle_at(p).is_none()
    }

    /// Distance from `p` to the domain boundary.
    pub fn distance_to_boundary(&self, p: Point) -> f64 {
        geometry::distance_to_edges(&self.boundary, p)
    }

    /// Distance from `p` to the nearest obstacle outline (0 inside an obstacle).
    pub fn distance_to_obstacles(&self, p: Point) -> f64 {
        self.obstacles
            .iter()
            .map(|o| {
                if geometry::contains(&o.polygon, p) {
                    0.0
                } else {
                    geometry::distance_to_edges(&o.polygon, p)
                }
            })
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_build() {
        for name in BUILTIN_SCENES {
            let s = Scene::builtin(name).unwrap();
            assert_eq!(s.rays.len(), s.obstacles.len());
            for (k, o) in s.obstacles.iter().enumerate() {
                assert_eq!(o.id, k + 1);
            }
            assert!(s.grid.mask.iter().any(|&m| m), "{name} has active cells");
        }
        assert!(matches!(Scene::builtin("mars"), Err(SceneError::UnknownScene { .. })));
    }

    #[test]
    fn atc_matches_reference_facts() {
        let s = Scene::builtin("atc").unwrap();
        assert_eq!(s.n_obstacles(), 5);
        let xs: Vec<f64> = s.rays.iter().map(|r| r.origin[0]).collect();
        assert_eq!(xs, vec![-30.40, -21.36, -13.68, -6.61, 2.50]);
        assert_eq!(s.grid.active().len(), 96);
        assert_eq!(s.boundary.len(), 960);
        let b = s.bounds();
        assert!((b[0] + 37.27).abs() < 0.1 && (b[1] - 14.12).abs() < 0.1, "{b:?}");
        // Representative points lie in their obstacles.
        for o in &s.obstacles {
            assert!(geometry::contains(&o.polygon, o.rep), "obstacle {}", o.id);
        }
    }

    #[test]
    fn sim_and_thor_numbering() {
        let s = Scene::builtin("sim3").unwrap();
        assert_eq!(s.obstacles[0].rep, [-3.0, 1.0]);
        assert_eq!(s.obstacles[1].rep, [0.0, -3.0]);
        assert_eq!(s.obstacles[2].rep, [3.0, 1.0]);
        let t = Scene::builtin("thor").unwrap();
        assert_eq!(t.n_obstacles(), 3);
        for o in &t.obstacles {
            assert!(t.in_domain(o.rep));
        }
    }
}
