//! Properties of h-signatures: homotopy invariance, half-open crossings, reversal.

use hig_env::scene::geometry;
use hig_env::{Point, Scene, Word};
use proptest::prelude::*;

/// True when the closed triangle (a, b, c) meets no obstacle of the scene.
fn triangle_is_free(scene: &Scene, a: Point, b: Point, c: Point) -> bool {
    let tri = [a, b, c];
    for o in &scene.obstacles {
        let poly = &o.polygon;
        if poly.iter().any(|&p| geometry::contains(&tri, p)) || tri.iter().any(|&p| geometry::contains(poly, p)) {
            return false;
        }
        for i in 0..poly.len() {
            let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
            for j in 0..3 {
                if geometry::segments_intersect(tri[j], tri[(j + 1) % 3], p, q) {
                    return false;
                }
            }
        }
    }
    true
}

fn free_point(scene: &Scene, p: Point) -> bool {
    scene.is_free(p) && scene.distance_to_obstacles(p) > 1e-6
}

fn segment_is_free(scene: &Scene, a: Point, b: Point) -> bool {
    triangle_is_free(scene, a, b, [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0 + 1e-9])
}

/// A random obstacle-free polyline in a sim scene, built from random waypoints.
fn free_path(scene: &Scene, raw: &[(f64, f64)]) -> Option<Vec<Point>> {
    let pts: Vec<Point> = raw.iter().map(|&(x, y)| [x, y]).collect();
    if !pts.iter().all(|&p| free_point(scene, p)) {
        return None;
    }
    if !pts.windows(2).all(|w| segment_is_free(scene, w[0], w[1])) {
        return None;
    }
    Some(pts)
}

/// Deform `path` by inserting displaced midpoints whose triangles sweep no obstacle: each step is
/// a homotopy with fixed end points in the punctured plane.
fn deform(scene: &Scene, path: &[Point], moves: &[(usize, f64, f64)]) -> Vec<Point> {
    let mut p = path.to_vec();
    for &(k, dx, dy) in moves {
        if p.len() < 2 {
            break;
        }
        let i = k % (p.len() - 1);
        let (a, b) = (p[i], p[i + 1]);
        let m = [(a[0] + b[0]) / 2.0 + dx, (a[1] + b[1]) / 2.0 + dy];
        if free_point(scene, m) && triangle_is_free(scene, a, b, m) {
            p.insert(i + 1, m);
        }
    }
    p
}

fn coord() -> impl Strategy<Value = f64> {
    -9.5f64..9.5
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn deformation_keeps_reduced_word(
        raw in prop::collection::vec((coord(), coord()), 2..8),
        moves in prop::collection::vec((0usize..64, -6.0f64..6.0, -6.0f64..6.0), 1..40),
        scene_idx in 0usize..5,
    ) {
        let scene = Scene::builtin(["sim3", "sim4", "sim5", "sim6", "sim7"][scene_idx]).unwrap();
        if let Some(path) = free_path(&scene, &raw) {
            let deformed = deform(&scene, &path, &moves);
            prop_assert_eq!(scene.reduced_signature(&path).unwrap(), scene.reduced_signature(&deformed).unwrap());
        }
    }

    #[test]
    fn sample_on_a_ray_counts_once(
        raw in prop::collection::vec((coord(), coord()), 2..10),
        seg in 0usize..16,
        scene_idx in 0usize..5,
    ) {
        let scene = Scene::builtin(["sim3", "sim4", "sim5", "sim6", "sim7"][scene_idx]).unwrap();
        let mut path: Vec<Point> = raw.iter().map(|&(x, y)| [x, y]).collect();
        let before = scene.signature(&path).unwrap();
        // Insert, on one segment, a sample exactly on every ray line it meets: the word must not change.
        let i = seg % (path.len() - 1);
        let (a, b) = (path[i], path[i + 1]);
        let mut extra: Vec<(f64, Point)> = scene
            .rays
            .iter()
            .filter(|r| (a[0] - r.origin[0]) * (b[0] - r.origin[0]) < 0.0)
            .map(|r| {
                let s = (r.origin[0] - a[0]) / (b[0] - a[0]);
                (s, [r.origin[0], a[1] + s * (b[1] - a[1])])
            })
            .collect();
        extra.sort_by(|p, q| p.0.total_cmp(&q.0));
        for (k, (_, p)) in extra.into_iter().enumerate() {
            path.insert(i + 1 + k, p);
        }
        prop_assert_eq!(before, scene.signature(&path).unwrap());
    }

    #[test]
    fn reversal_inverts_word(
        raw in prop::collection::vec((-40.0f64..15.0, -12.0f64..16.0), 1..30),
        scene_idx in 0usize..7,
    ) {
        let scene = Scene::builtin(hig_env::scene::BUILTIN_SCENES[scene_idx]).unwrap();
        let path: Vec<Point> = raw.iter().map(|&(x, y)| [x, y]).collect();
        let rev: Vec<Point> = path.iter().rev().copied().collect();
        let w = scene.signature(&path).unwrap();
        prop_assert_eq!(scene.signature(&rev).unwrap(), w.inverse());
        prop_assert_eq!(scene.reduced_signature(&rev).unwrap(), w.reduced().inverse());
    }

    #[test]
    fn reduction_is_idempotent_and_group_like(letters in prop::collection::vec(prop::sample::select(vec![-3, -2, -1, 1, 2, 3]), 0..30)) {
        let w = Word(letters);
        let r = w.reduced();
        prop_assert!(r.is_reduced());
        prop_assert_eq!(r.reduced(), r.clone());
        prop_assert_eq!(w.concat(&w.inverse()).reduced(), Word::empty());
        prop_assert_eq!(w.to_string().parse::<Word>().unwrap(), w);
    }
}

#[test]
fn a_loop_around_an_obstacle_is_not_trivial() {
    let scene = Scene::builtin("sim3").unwrap();
    // Around obstacle 2 at (0, -3), counter-clockwise, back to the start.
    let path = [
        [2.0, -3.0],
        [2.0, -1.0],
        [-2.0, -1.0],
        [-2.0, -5.0],
        [2.0, -5.0],
        [2.0, -3.0],
    ];
    assert_eq!(scene.reduced_signature(&path).unwrap(), Word(vec![-2]));
}
