//! Small planar helpers for the generator: hulls, polygon offsets, simplification, clipping.

use crate::scene::geometry::{point_segment_distance, signed_area};
use crate::Point;

pub(crate) fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1]]
}

pub(crate) fn add(a: Point, b: Point) -> Point {
    [a[0] + b[0], a[1] + b[1]]
}

pub(crate) fn scale(a: Point, s: f64) -> Point {
    [a[0] * s, a[1] * s]
}

pub(crate) fn dot(a: Point, b: Point) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// z-component of the cross product `a x b`.
pub(crate) fn cross(a: Point, b: Point) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Euclidean length (plain `sqrt(x^2 + y^2)`: coordinates are metres, far from overflow).
pub(crate) fn norm(a: Point) -> f64 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}

pub(crate) fn dist(a: Point, b: Point) -> f64 {
    norm(sub(a, b))
}

/// `a / |a|`, or `None` for a (near) zero vector.
pub(crate) fn unit(a: Point) -> Option<Point> {
    let n = norm(a);
    (n > 1e-12).then(|| scale(a, 1.0 / n))
}

/// Left normal of the unit direction `d`: `(-d_y, d_x)`.
pub(crate) fn left(d: Point) -> Point {
    [-d[1], d[0]]
}

/// Rotate `v` by `angle` radians (counter-clockwise).
pub(crate) fn rotate(v: Point, angle: f64) -> Point {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// The polygon in counter-clockwise order (reversed when its signed area is negative).
pub(crate) fn ccw(poly: &[Point]) -> Vec<Point> {
    let mut p = poly.to_vec();
    if signed_area(&p) < 0.0 {
        p.reverse();
    }
    p
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear points.
pub(crate) fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<Point> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2 {
                let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
                if cross(sub(b, a), sub(q, a)) <= 1e-12 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Outward offset of a convex counter-clockwise polygon by `r` (the Minkowski sum with a disc,
/// with each round corner replaced by the intersection of the two shifted edge lines; the
/// corner point of edges with outward normals `n1`, `n2` is `v + r (n1 + n2) / (1 + n1 . n2)`).
///
/// Round polygons (more than 8 vertices) are replaced by the regular octagon circumscribing
/// the circle of radius `max |v - c| + r` about their centroid `c`.
pub(crate) fn inflate_convex(hull: &[Point], r: f64) -> Vec<Point> {
    let n = hull.len();
    if n > 8 {
        let c = crate::scene::geometry::centroid(hull);
        let rad = hull.iter().map(|&v| dist(v, c)).fold(0.0, f64::max) + r;
        let rc = rad / (std::f64::consts::PI / 8.0).cos();
        return (0..8)
            .map(|i| {
                let a = std::f64::consts::TAU * (i as f64 + 0.5) / 8.0;
                [c[0] + rc * a.cos(), c[1] + rc * a.sin()]
            })
            .collect();
    }
    (0..n)
        .map(|i| {
            let prev = hull[(i + n - 1) % n];
            let v = hull[i];
            let next = hull[(i + 1) % n];
            // Outward normal of a CCW edge d is the right normal (d_y, -d_x).
            let d1 = unit(sub(v, prev)).unwrap_or([1.0, 0.0]);
            let d2 = unit(sub(next, v)).unwrap_or([1.0, 0.0]);
            let n1 = [d1[1], -d1[0]];
            let n2 = [d2[1], -d2[0]];
            let k = (1.0 + dot(n1, n2)).max(0.3);
            add(v, scale(add(n1, n2), r / k))
        })
        .collect()
}

/// Douglas-Peucker simplification of a closed ring to tolerance `tol` (metres).
pub(crate) fn simplify_ring(ring: &[Point], tol: f64) -> Vec<Point> {
    let n = ring.len();
    if n <= 8 {
        return ring.to_vec();
    }
    // Split the ring at vertex 0 and at the vertex farthest from it.
    let far = (1..n)
        .max_by(|&a, &b| dist(ring[a], ring[0]).total_cmp(&dist(ring[b], ring[0])))
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    let open: Vec<usize> = (0..=n).map(|i| i % n).collect();
    dp(ring, &open[..=far], tol, &mut keep);
    dp(ring, &open[far..], tol, &mut keep);
    (0..n).filter(|&i| keep[i]).map(|i| ring[i]).collect()
}

fn dp(ring: &[Point], idx: &[usize], tol: f64, keep: &mut [bool]) {
    if idx.len() < 3 {
        return;
    }
    let (a, b) = (ring[idx[0]], ring[idx[idx.len() - 1]]);
    let (mut best, mut at) = (0.0, 0);
    for (j, &i) in idx.iter().enumerate().take(idx.len() - 1).skip(1) {
        let d = point_segment_distance(ring[i], a, b);
        if d > best {
            best = d;
            at = j;
        }
    }
    if best > tol {
        keep[idx[at]] = true;
        dp(ring, &idx[..=at], tol, keep);
        dp(ring, &idx[at..], tol, keep);
    }
}

/// True when the segment `a -> b` passes through the interior of the convex counter-clockwise
/// polygon `poly` (Cyrus-Beck clipping against its edge half-planes, with a tolerance of
/// `1e-9` m so that touching a vertex or running along an edge does not count).
pub(crate) fn segment_enters_convex(a: Point, b: Point, poly: &[Point]) -> bool {
    let n = poly.len();
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let d = sub(b, a);
    for i in 0..n {
        let p = poly[i];
        let e = sub(poly[(i + 1) % n], p);
        let len = norm(e).max(1e-12);
        // Signed distance of a + t d to the edge line, positive inside: (n0 + t n1) / len.
        let n0 = cross(e, sub(a, p)) / len - 1e-9;
        let n1 = cross(e, d) / len;
        if n1.abs() < 1e-15 {
            if n0 <= 0.0 {
                return false;
            }
        } else {
            let t = -n0 / n1;
            if n1 > 0.0 {
                lo = lo.max(t);
            } else {
                hi = hi.min(t);
            }
            if lo >= hi {
                return false;
            }
        }
    }
    lo < hi
}

/// True when `p` is strictly inside the convex counter-clockwise polygon `poly`.
pub(crate) fn inside_convex(p: Point, poly: &[Point]) -> bool {
    let n = poly.len();
    (0..n).all(|i| cross(sub(poly[(i + 1) % n], poly[i]), sub(p, poly[i])) > 0.0)
}

/// Distance between the segments `[a, b]` and `[c, d]` (0 when they intersect).
pub(crate) fn segment_segment_distance(a: Point, b: Point, c: Point, d: Point) -> f64 {
    if crate::scene::geometry::segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Distance from `p` to the closed polygon `poly` (its edges, not its interior).
pub(crate) fn ring_distance(poly: &[Point], p: Point) -> f64 {
    crate::scene::geometry::distance_to_edges(poly, p)
}

/// True when every point of the segment `[a, b]` is at least `clearance` from the edges of
/// the closed ring `poly` (edges whose bounding box is farther away are skipped).
pub(crate) fn segment_clear_of_ring(a: Point, b: Point, poly: &[Point], clearance: f64) -> bool {
    let n = poly.len();
    let (xmin, xmax) = (a[0].min(b[0]) - clearance, a[0].max(b[0]) + clearance);
    let (ymin, ymax) = (a[1].min(b[1]) - clearance, a[1].max(b[1]) + clearance);
    for i in 0..n {
        let (c, d) = (poly[i], poly[(i + 1) % n]);
        if c[0].max(d[0]) < xmin || c[0].min(d[0]) > xmax || c[1].max(d[1]) < ymin || c[1].min(d[1]) > ymax {
            continue;
        }
        if segment_segment_distance(a, b, c, d) < clearance {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::geometry::{axis_box, circle};
    use approx::assert_relative_eq;

    #[test]
    fn hull_and_inflate_box() {
        let b = axis_box([0.0, 0.0], 2.0, 2.0);
        let h = convex_hull(&b);
        assert_eq!(h.len(), 4);
        assert!(signed_area(&h) > 0.0);
        let inf = inflate_convex(&h, 0.5);
        // Corners move diagonally to (1.5, 1.5) etc.: every edge is 0.5 m out.
        for v in &inf {
            assert_relative_eq!(v[0].abs(), 1.5, epsilon = 1e-12);
            assert_relative_eq!(v[1].abs(), 1.5, epsilon = 1e-12);
        }
        let round = inflate_convex(&convex_hull(&circle([1.0, 2.0], 1.0, 24)), 0.5);
        assert_eq!(round.len(), 8);
        for k in 0..8 {
            // Each octagon edge is tangent to the circle of radius 1.5 or outside it.
            let (p, q) = (round[k], round[(k + 1) % 8]);
            assert!(point_segment_distance([1.0, 2.0], p, q) >= 1.5 - 1e-9);
        }
    }

    #[test]
    fn clipping() {
        let sq = ccw(&axis_box([0.0, 0.0], 2.0, 2.0));
        assert!(segment_enters_convex([-2.0, 0.0], [2.0, 0.0], &sq));
        assert!(!segment_enters_convex([-2.0, 1.0], [2.0, 1.0], &sq), "along an edge");
        assert!(!segment_enters_convex([-2.0, 2.0], [2.0, 2.0], &sq));
        assert!(
            !segment_enters_convex([1.0, 1.0], [2.0, 3.0], &sq),
            "from a vertex outwards"
        );
        assert!(segment_enters_convex([0.0, 0.0], [0.1, 0.1], &sq), "inside");
        assert!(
            !segment_enters_convex([-2.0, -1.0], [-1.0, 2.0], &sq),
            "touches a vertex only"
        );
        assert!(inside_convex([0.5, 0.5], &sq) && !inside_convex([1.5, 0.5], &sq));
    }

    #[test]
    fn simplify_keeps_shape() {
        let c = circle([0.0, 0.0], 10.0, 400);
        let s = simplify_ring(&c, 0.05);
        assert!(s.len() < 60 && s.len() > 8, "{}", s.len());
        for p in &c {
            assert!(ring_distance(&s, *p) < 0.051);
        }
    }

    #[test]
    fn segment_distances() {
        assert_relative_eq!(
            segment_segment_distance([0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]),
            1.0
        );
        assert_eq!(
            segment_segment_distance([0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]),
            0.0
        );
        let sq = axis_box([0.0, 0.0], 2.0, 2.0);
        // The segment's ends are 0.5 m from the left and right edges.
        assert!(segment_clear_of_ring([-0.5, 0.0], [0.5, 0.0], &sq, 0.49));
        assert!(!segment_clear_of_ring([-0.5, 0.0], [0.5, 0.0], &sq, 0.51));
        assert!(
            !segment_clear_of_ring([-0.5, 0.0], [1.5, 0.0], &sq, 0.01),
            "crosses an edge"
        );
    }
}
