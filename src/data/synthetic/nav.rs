//! Route planning: a visibility graph around the inflated obstacles and the reflex corners of
//! the domain, searched in the product of graph nodes and (partial) h-signature words.
//!
//! Graph nodes are the corners of each obstacle's convex hull inflated by the clearance `c`
//! (see [`super::geom::inflate_convex`]) and the reflex corners of the simplified domain
//! boundary moved inwards by the wall clearance. Two nodes are joined when the straight segment
//! between them enters no inflated obstacle and stays at least the wall clearance from the
//! boundary. Every edge carries the ray crossings (letters) of its segment.
//!
//! Both searches are A* (Euclidean heuristic, so the first time a state is taken from the queue
//! its cost is optimal) over states `(node, reduced word so far)`:
//!
//! * [`Nav::plan_word`]: shortest path whose reduced h-signature is a given word; the reduced
//!   word so far may leave the target's prefixes by at most [`EXCURSION`] letters.
//! * [`Nav::plan_classes`]: shortest path of every class reachable within `slack` metres of the
//!   shortest path overall.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use super::geom::{
    ccw, convex_hull, dist, inflate_convex, inside_convex, ring_distance, scale, segment_clear_of_ring,
    segment_enters_convex, simplify_ring, sub, unit,
};
use crate::homotopy::segment_crossings;
use crate::scene::geometry::{centroid, contains};
use crate::{Point, Scene, Word};

/// Tolerance of the boundary simplification used for planning and guarding, metres.
pub(crate) const WALL_SIMPLIFY_TOL: f64 = 0.05;

/// How many letters the reduced word of a partial route may go beyond the target's prefixes
/// in [`Nav::plan_word`].
pub(crate) const EXCURSION: usize = 1;

/// Callback of [`Nav::explore`]: `(f, Some((word, cost, node path)) at the goal)` -> go on?
type Visit<'v> = dyn FnMut(f64, Option<(&Word, f64, &[usize])>) -> bool + 'v;

#[derive(Debug, Clone)]
struct Edge {
    to: usize,
    len: f64,
    letters: Vec<i32>,
}

/// The connections of a start `s` and a goal `g` to the graph (computed once per pair).
#[derive(Debug, Clone)]
pub(crate) struct Links {
    s: Point,
    g: Point,
    from_s: Vec<Edge>,
    to_g: Vec<Option<Edge>>,
}

/// A planned route: polyline from start to goal and, for each point, the unit direction in
/// which it may be pushed away from the obstacle or wall corner it rounds (zero at the ends).
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    pub points: Vec<Point>,
    pub push: Vec<Point>,
}

impl Plan {
    /// Length of the polyline.
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| dist(w[0], w[1])).sum()
    }
}

/// The navigation structure of one scene for one clearance setting.
#[derive(Debug, Clone)]
pub(crate) struct Nav<'a> {
    pub scene: &'a Scene,
    /// Simplified domain boundary, counter-clockwise.
    pub walls: Vec<Point>,
    /// Convex hulls of the obstacles, counter-clockwise.
    pub hulls: Vec<Vec<Point>>,
    /// Hulls inflated by the planning clearance.
    pub shapes: Vec<Vec<Point>>,
    pub wall_clearance: f64,
    nodes: Vec<Point>,
    push: Vec<Point>,
    adj: Vec<Vec<Edge>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    f: f64,
    state: usize,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f, ties broken by state index (deterministic).
        other.f.total_cmp(&self.f).then_with(|| other.state.cmp(&self.state))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<'a> Nav<'a> {
    /// Build the graph for `scene` with obstacle clearance `clearance` and boundary clearance
    /// `wall_clearance`.
    pub fn new(scene: &'a Scene, clearance: f64, wall_clearance: f64) -> Nav<'a> {
        let walls = ccw(&simplify_ring(&scene.boundary, WALL_SIMPLIFY_TOL));
        let hulls: Vec<Vec<Point>> = scene.obstacles.iter().map(|o| convex_hull(&o.polygon)).collect();
        let shapes: Vec<Vec<Point>> = hulls.iter().map(|h| inflate_convex(h, clearance)).collect();
        let mut nav = Nav {
            scene,
            walls,
            hulls,
            shapes,
            wall_clearance,
            nodes: vec![],
            push: vec![],
            adj: vec![],
        };
        let mut cand: Vec<(Point, Point)> = Vec::new();
        for shape in &nav.shapes {
            let c = centroid(shape);
            for &v in shape {
                let out = unit(sub(v, c)).unwrap_or([1.0, 0.0]);
                // Just outside the inflated shape, so the edge to a neighbouring corner is clear.
                cand.push(([v[0] + 0.01 * out[0], v[1] + 0.01 * out[1]], out));
            }
        }
        let w = &nav.walls;
        let n = w.len();
        for i in 0..n {
            let (prev, v, next) = (w[(i + n - 1) % n], w[i], w[(i + 1) % n]);
            let (Some(d1), Some(d2)) = (unit(sub(v, prev)), unit(sub(next, v))) else {
                continue;
            };
            if super::geom::cross(d1, d2) >= -1e-9 {
                continue; // convex corner of a counter-clockwise ring: no path bends there
            }
            let (n1, n2) = ([-d1[1], d1[0]], [-d2[1], d2[0]]); // inward (left) normals
            let k = 1.0 + n1[0] * n2[0] + n1[1] * n2[1];
            let off = wall_clearance * 1.02 / k.max(0.3);
            let dir = unit([n1[0] + n2[0], n1[1] + n2[1]]).unwrap_or(n1);
            let p = [v[0] + (n1[0] + n2[0]) * off, v[1] + (n1[1] + n2[1]) * off];
            cand.push((p, dir));
        }
        for (p, dir) in cand {
            if nav.point_ok(p, wall_clearance) {
                nav.nodes.push(p);
                nav.push.push(dir);
            }
        }
        let m = nav.nodes.len();
        nav.adj = vec![Vec::new(); m];
        for i in 0..m {
            for j in (i + 1)..m {
                let (a, b) = (nav.nodes[i], nav.nodes[j]);
                if nav.visible(a, b, wall_clearance) {
                    let len = dist(a, b);
                    let mut fwd = Vec::new();
                    segment_crossings(scene, a, b, &mut fwd);
                    let mut back = Vec::new();
                    segment_crossings(scene, b, a, &mut back);
                    nav.adj[i].push(Edge {
                        to: j,
                        len,
                        letters: fwd,
                    });
                    nav.adj[j].push(Edge {
                        to: i,
                        len,
                        letters: back,
                    });
                }
            }
        }
        for a in &mut nav.adj {
            a.sort_by_key(|e| e.to);
        }
        nav
    }

    /// Number of graph nodes (for diagnostics and tests).
    #[cfg(test)]
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Distance from `p` to the simplified boundary.
    pub fn wall_distance(&self, p: Point) -> f64 {
        ring_distance(&self.walls, p)
    }

    /// True when `p` is inside the simplified domain, at least `wall` from its boundary, outside
    /// every inflated obstacle and free in the scene.
    pub fn point_ok(&self, p: Point, wall: f64) -> bool {
        contains(&self.walls, p)
            && self.wall_distance(p) >= wall
            && !self.shapes.iter().any(|s| inside_convex(p, s))
            && self.scene.is_free(p)
    }

    /// True when the segment enters no inflated obstacle and keeps `wall` from the boundary.
    pub fn visible(&self, a: Point, b: Point, wall: f64) -> bool {
        !self.shapes.iter().any(|s| segment_enters_convex(a, b, s)) && segment_clear_of_ring(a, b, &self.walls, wall)
    }

    /// Wall clearance required of segments that start or end at `p` (a point near the
    /// boundary keeps at least 95 % of its own distance to it).
    pub fn endpoint_wall(&self, p: Point) -> f64 {
        self.wall_clearance.min(0.95 * self.wall_distance(p))
    }

    fn letters(&self, a: Point, b: Point) -> Vec<i32> {
        let mut out = Vec::new();
        segment_crossings(self.scene, a, b, &mut out);
        out
    }

    /// Edges from `s` (to nodes and directly to `g`) and, per node, the edge to `g`.
    pub fn links(&self, s: Point, g: Point) -> Links {
        let (from_s, to_g) = self.connect(s, g);
        Links { s, g, from_s, to_g }
    }

    fn connect(&self, s: Point, g: Point) -> (Vec<Edge>, Vec<Option<Edge>>) {
        let m = self.nodes.len();
        let (ws, wg) = (self.endpoint_wall(s), self.endpoint_wall(g));
        let mut from_s = Vec::new();
        for (i, &p) in self.nodes.iter().enumerate() {
            if self.visible(s, p, ws) {
                from_s.push(Edge {
                    to: i,
                    len: dist(s, p),
                    letters: self.letters(s, p),
                });
            }
        }
        if self.visible(s, g, ws.min(wg)) {
            from_s.push(Edge {
                to: m + 1,
                len: dist(s, g),
                letters: self.letters(s, g),
            });
        }
        let to_g = self
            .nodes
            .iter()
            .map(|&p| {
                self.visible(p, g, wg).then(|| Edge {
                    to: m + 1,
                    len: dist(p, g),
                    letters: self.letters(p, g),
                })
            })
            .collect();
        (from_s, to_g)
    }

    fn node_point(&self, v: usize, s: Point, g: Point) -> Point {
        let m = self.nodes.len();
        if v == m {
            s
        } else if v == m + 1 {
            g
        } else {
            self.nodes[v]
        }
    }

    fn plan_from_nodes(&self, vs: &[usize], s: Point, g: Point) -> Plan {
        let m = self.nodes.len();
        Plan {
            points: vs.iter().map(|&v| self.node_point(v, s, g)).collect(),
            push: vs
                .iter()
                .map(|&v| if v < m { self.push[v] } else { [0.0, 0.0] })
                .collect(),
        }
    }

    /// Visit the out-edges of `v` (graph edges, plus the start's and goal's connections).
    fn for_edges(&self, v: usize, from_s: &[Edge], to_g: &[Option<Edge>], mut f: impl FnMut(&Edge)) {
        let m = self.nodes.len();
        if v == m {
            from_s.iter().for_each(&mut f);
        } else if v < m {
            self.adj[v].iter().for_each(&mut f);
            if let Some(e) = &to_g[v] {
                f(e);
            }
        }
    }

    /// Shortest route from `s` to `g` whose reduced h-signature is `target` (reduced).
    ///
    /// The reduced word so far may leave the target's prefixes by at most [`EXCURSION`]
    /// letters that are cancelled later (a route squeezing past an obstacle next to another's
    /// ray crosses that ray twice).
    #[cfg(test)]
    pub fn plan_word(&self, s: Point, g: Point, target: &[i32]) -> Option<Plan> {
        self.plan_word_via(&self.links(s, g), target)
    }

    /// [`Nav::plan_word`] with precomputed links.
    pub fn plan_word_via(&self, links: &Links, target: &[i32]) -> Option<Plan> {
        let (s, g) = (links.s, links.g);
        let allow = |w: &Word| {
            let common = w.0.iter().zip(target).take_while(|(a, b)| a == b).count();
            w.len() - common <= EXCURSION
        };
        let mut out = None;
        self.explore(links, target.len() + EXCURSION, 200_000, &allow, &mut |_, goal| {
            if let Some((w, _, vs)) = goal {
                if w.0 == target {
                    out = Some(self.plan_from_nodes(vs, s, g));
                    return false;
                }
            }
            true
        });
        out
    }

    /// The shortest route of each homotopy class whose shortest route is at most `slack`
    /// longer than the shortest overall, as `(reduced word, length, plan)` in order of length.
    /// Words longer than `max_len` letters are not followed; the search stops after
    /// `max_states` states.
    pub fn plan_classes(
        &self,
        s: Point,
        g: Point,
        slack: f64,
        max_len: usize,
        max_states: usize,
    ) -> Vec<(Word, f64, Plan)> {
        let mut found: Vec<(Word, f64, Plan)> = Vec::new();
        let mut l_min = f64::INFINITY;
        self.explore(&self.links(s, g), max_len, max_states, &|_| true, &mut |f, goal| {
            if f > l_min + slack {
                return false;
            }
            if let Some((w, cost, vs)) = goal {
                if !found.iter().any(|(x, _, _)| x == w) {
                    l_min = l_min.min(cost);
                    found.push((w.clone(), cost, self.plan_from_nodes(vs, s, g)));
                }
            }
            true
        });
        found
    }

    /// A* over states `(node, reduced word so far)`, in order of `f = cost + |x - g|`.
    ///
    /// `visit(f, goal)` is called for every popped state, with `(word, cost, node path)` when
    /// the state is at the goal (goal states are not expanded); the search stops when it
    /// returns false. Only words accepted by `allow` and at most `max_len` long are followed.
    fn explore(
        &self,
        links: &Links,
        max_len: usize,
        max_states: usize,
        allow: &dyn Fn(&Word) -> bool,
        visit: &mut Visit<'_>,
    ) {
        let m = self.nodes.len();
        let (s, g) = (links.s, links.g);
        let (from_s, to_g) = (&links.from_s, &links.to_g);
        let mut words: Vec<Word> = vec![Word::empty()];
        let mut word_id: HashMap<Word, usize> = HashMap::from([(Word::empty(), 0)]);
        // State records: (node, word, cost, parent record); best record per word and node.
        let mut recs: Vec<(usize, usize, f64, usize)> = vec![(m, 0, 0.0, usize::MAX)];
        let mut best: Vec<Vec<usize>> = vec![vec![usize::MAX; m + 2]];
        best[0][m] = 0;
        let mut heap = BinaryHeap::new();
        heap.push(Entry {
            f: dist(s, g),
            state: 0,
        });
        let mut pushes: Vec<(usize, usize, f64)> = Vec::new();
        while let Some(Entry { f, state }) = heap.pop() {
            let (v, w, gv, _) = recs[state];
            if best[w][v] != state {
                continue; // superseded
            }
            if v == m + 1 {
                let mut vs = vec![];
                let mut st = state;
                while st != usize::MAX {
                    vs.push(recs[st].0);
                    st = recs[st].3;
                }
                vs.reverse();
                if !visit(f, Some((&words[w], gv, &vs))) {
                    return;
                }
                continue;
            }
            if !visit(f, None) || recs.len() >= max_states {
                return;
            }
            pushes.clear();
            self.for_edges(v, from_s, to_g, |e| {
                if e.letters.is_empty() {
                    pushes.push((e.to, w, gv + e.len));
                    return;
                }
                let mut nw = words[w].clone();
                for &l in &e.letters {
                    nw.push_reduced(l);
                }
                if nw.len() > max_len || !allow(&nw) {
                    return;
                }
                let wid = match word_id.get(&nw) {
                    Some(&id) => id,
                    None => {
                        words.push(nw.clone());
                        word_id.insert(nw, words.len() - 1);
                        best.push(vec![usize::MAX; m + 2]);
                        words.len() - 1
                    }
                };
                pushes.push((e.to, wid, gv + e.len));
            });
            for &(to, wid, cand) in &pushes {
                let r = best[wid][to];
                if r == usize::MAX || cand < recs[r].2 - 1e-12 {
                    recs.push((to, wid, cand, state));
                    best[wid][to] = recs.len() - 1;
                    let h = dist(self.node_point(to, s, g), g);
                    heap.push(Entry {
                        f: cand + h,
                        state: recs.len() - 1,
                    });
                }
            }
        }
    }

    /// Length of the shortest route from `s` to `g` of any class (`None`: unreachable).
    #[cfg(test)]
    pub fn shortest_length(&self, s: Point, g: Point) -> Option<f64> {
        self.shortest_length_via(&self.links(s, g))
    }

    /// [`Nav::shortest_length`] with precomputed links.
    pub fn shortest_length_via(&self, links: &Links) -> Option<f64> {
        let m = self.nodes.len();
        let (s, g) = (links.s, links.g);
        let (from_s, to_g) = (&links.from_s, &links.to_g);
        let mut best = vec![f64::INFINITY; m + 2];
        let mut closed = vec![false; m + 2];
        let mut heap = BinaryHeap::new();
        best[m] = 0.0;
        heap.push(Entry {
            f: dist(s, g),
            state: m,
        });
        while let Some(Entry { f: _, state: v }) = heap.pop() {
            if v == m + 1 {
                return Some(best[v]);
            }
            if std::mem::replace(&mut closed[v], true) {
                continue;
            }
            let gv = best[v];
            self.for_edges(v, from_s, to_g, |e| {
                let cand = gv + e.len;
                if cand < best[e.to] - 1e-12 {
                    best[e.to] = cand;
                    let h = dist(self.node_point(e.to, s, g), g);
                    heap.push(Entry {
                        f: cand + h,
                        state: e.to,
                    });
                }
            });
        }
        None
    }

    /// Reduced h-signature of a polyline.
    pub fn word_of(&self, pts: &[Point]) -> Word {
        let mut w = Word::empty();
        let mut buf = Vec::new();
        for p in pts.windows(2) {
            buf.clear();
            segment_crossings(self.scene, p[0], p[1], &mut buf);
            for &l in &buf {
                w.push_reduced(l);
            }
        }
        w
    }

    /// True when every leg of the polyline is visible (legs touching the first or last point
    /// use that point's own wall clearance).
    pub fn polyline_ok(&self, pts: &[Point]) -> bool {
        let n = pts.len();
        (0..n.saturating_sub(1)).all(|i| {
            let mut wall = self.wall_clearance;
            if i == 0 {
                wall = wall.min(self.endpoint_wall(pts[0]));
            }
            if i + 2 == n {
                wall = wall.min(self.endpoint_wall(pts[n - 1]));
            }
            self.visible(pts[i], pts[i + 1], wall)
        })
    }

    /// Move `p` by `d` along `dir`.
    pub fn pushed(p: Point, dir: Point, d: f64) -> Point {
        let o = scale(dir, d);
        [p[0] + o[0], p[1] + o[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim3_words_are_realised() {
        let scene = Scene::builtin("sim3").unwrap();
        let nav = Nav::new(&scene, 0.5, 0.4);
        assert!(nav.n_nodes() >= 12, "{}", nav.n_nodes());
        let (s, g) = ([-9.8, 0.0], [9.8, 0.0]);
        let classes = nav.plan_classes(s, g, 30.0, 4, 100_000);
        assert!(classes.len() >= 6, "{} classes", classes.len());
        for (w, len, plan) in &classes {
            assert_eq!(&nav.word_of(&plan.points), w);
            assert!((plan.length() - len).abs() < 1e-9);
            assert!(nav.polyline_ok(&plan.points));
            let again = nav.plan_word(s, g, &w.0).expect("class is reachable");
            assert!((again.length() - len).abs() < 1e-6, "{w}: {} vs {len}", again.length());
        }
        // Sorted by length; the first is the shortest of all.
        assert!(classes.windows(2).all(|p| p[0].1 <= p[1].1));
        // Crossing ray 1 leftwards on a left-to-right walk means circling obstacle 1: possible,
        // but much longer than the shortest route.
        let shortest = nav.shortest_length(s, g).unwrap();
        assert!((shortest - classes[0].1).abs() < 1e-9);
        let loop_route = nav.plan_word(s, g, &[-1]).expect("a loop exists");
        assert_eq!(nav.word_of(&loop_route.points).0, vec![-1]);
        assert!(loop_route.length() > shortest + 5.0);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// Between any two free points of a simulated scene, every class route found has the
        /// word it claims, keeps clear of the inflated obstacles, and is found again (with the
        /// same length) by the single-word search.
        #[test]
        fn class_routes_are_sound(
            k in 0usize..5,
            sy in -6.0f64..6.0,
            gx in -9.5f64..9.5,
            gy in -9.5f64..9.5,
        ) {
            let name = ["sim3", "sim4", "sim5", "sim6", "sim7"][k];
            let scene = Scene::builtin(name).unwrap();
            let nav = Nav::new(&scene, 0.6, 0.3);
            let (s, g) = ([-9.8, sy], [gx, gy]);
            proptest::prop_assume!(nav.point_ok(g, 0.3) && nav.point_ok(s, 0.1));
            let classes = nav.plan_classes(s, g, 6.0, scene.n_obstacles() + 2, 200_000);
            proptest::prop_assert!(!classes.is_empty());
            let shortest = nav.shortest_length(s, g).unwrap();
            proptest::prop_assert!((classes[0].1 - shortest).abs() < 1e-9);
            for (w, len, plan) in &classes {
                proptest::prop_assert_eq!(&nav.word_of(&plan.points), w);
                proptest::prop_assert!(nav.polyline_ok(&plan.points));
                proptest::prop_assert!(*len <= shortest + 6.0 + 1e-9);
                let again = nav.plan_word(s, g, &w.0).unwrap();
                proptest::prop_assert!((again.length() - len).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn atc_graph_is_small_and_routes_exist() {
        let scene = Scene::builtin("atc").unwrap();
        let nav = Nav::new(&scene, 0.5, 0.4);
        assert!(nav.n_nodes() > 20 && nav.n_nodes() < 400, "{}", nav.n_nodes());
        // From the lower right entrance to the left entrance above pillars 5, 4 and 2.
        let plan = nav
            .plan_word([12.5, -7.0], [-36.0, -2.5], &[-5, -4, -2])
            .expect("route");
        assert_eq!(nav.word_of(&plan.points).0, vec![-5, -4, -2]);
        for p in &plan.points {
            assert!(scene.is_free(*p));
        }
    }
}
