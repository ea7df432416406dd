//! Drawing walkers: entry and exit points on the gates, a homotopy class, and a route.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::{Gate, RouteChoice, SyntheticConfig};
use super::geom::{dist, left, sub, unit};
use super::nav::{Nav, Plan};
use super::SyntheticError;
use crate::scene::geometry::signed_area;
use crate::{Point, Word};

/// A gate resolved on the scene boundary: the arc `[s0, s0 + len]` of the boundary's
/// arc-length coordinate (taken modulo the perimeter).
#[derive(Debug, Clone, Copy)]
struct Arc {
    s0: f64,
    len: f64,
}

/// The scene boundary as an arc-length parametrised ring with inward normals.
#[derive(Debug, Clone)]
struct Ring {
    pts: Vec<Point>,
    cum: Vec<f64>,
    /// +1 when the boundary is counter-clockwise (interior on the left), -1 otherwise.
    side: f64,
}

impl Ring {
    fn new(pts: &[Point]) -> Ring {
        let n = pts.len();
        let mut cum = vec![0.0];
        for i in 0..n {
            let l = dist(pts[i], pts[(i + 1) % n]);
            cum.push(cum[i] + l);
        }
        Ring {
            pts: pts.to_vec(),
            cum,
            side: if signed_area(pts) >= 0.0 { 1.0 } else { -1.0 },
        }
    }

    fn perimeter(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// Arc-length coordinate of the boundary point nearest to `p`.
    fn project(&self, p: Point) -> f64 {
        let n = self.pts.len();
        let (mut best, mut at) = (f64::INFINITY, 0.0);
        for i in 0..n {
            let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
            let d = sub(b, a);
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * d[0], a[1] + t * d[1]];
            let e = dist(p, q);
            if e < best {
                best = e;
                at = self.cum[i] + t * (self.cum[i + 1] - self.cum[i]);
            }
        }
        at
    }

    /// Boundary point at arc coordinate `s` and the inward unit normal of its edge.
    fn at(&self, s: f64) -> (Point, Point) {
        let per = self.perimeter();
        let s = s.rem_euclid(per);
        let n = self.pts.len();
        let i = self.cum.partition_point(|&c| c <= s).saturating_sub(1).min(n - 1);
        let (a, b) = (self.pts[i], self.pts[(i + 1) % n]);
        let l = (self.cum[i + 1] - self.cum[i]).max(1e-12);
        let t = (s - self.cum[i]) / l;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        let d = unit(sub(b, a)).unwrap_or([1.0, 0.0]);
        let nl = left(d);
        (p, [nl[0] * self.side, nl[1] * self.side])
    }

    fn arc(&self, g: &Gate) -> Arc {
        let per = self.perimeter();
        let (sa, sb) = (self.project(g.a), self.project(g.b));
        let fwd = (sb - sa).rem_euclid(per);
        if fwd <= per / 2.0 {
            Arc { s0: sa, len: fwd }
        } else {
            Arc { s0: sb, len: per - fwd }
        }
    }
}

/// `(entry gate, exit gate)` of a class's rows and their cumulative weights.
type ClassRows = (Vec<(usize, usize)>, Vec<f64>);

/// Class shares and rows of a route table, as cumulative distributions.
#[derive(Debug, Clone)]
struct Table {
    classes: Vec<Word>,
    class_cdf: Vec<f64>,
    /// Per class: `(entry gate, exit gate)` of its rows and their cumulative weights.
    rows: Vec<ClassRows>,
}

fn cdf(weights: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut acc = 0.0;
    weights
        .into_iter()
        .map(|w| {
            acc += w.max(0.0);
            acc
        })
        .collect()
}

fn pick(cdf: &[f64], rng: &mut ChaCha8Rng) -> usize {
    let total = cdf.last().copied().unwrap_or(0.0);
    let u = rng.random::<f64>() * total;
    cdf.partition_point(|&c| c <= u).min(cdf.len().saturating_sub(1))
}

/// Class shares of a route table (see [`RouteChoice::Table`]): proportional to
/// `class_weights` (or the rows' weight sums when it is empty) over the classes that have a
/// row, then each of the `floor_classes` most frequent non-empty classes raised to `floor`
/// and the remaining classes scaled so that the shares sum to one.
pub fn table_shares(
    routes: &[super::config::Route],
    class_weights: &[(Word, f64)],
    floor: f64,
    floor_classes: usize,
) -> Vec<(Word, f64)> {
    let mut classes: Vec<(Word, f64)> = Vec::new();
    for r in routes {
        match classes.iter_mut().find(|(w, _)| *w == r.word) {
            Some(c) => c.1 += r.weight,
            None => classes.push((r.word.clone(), r.weight)),
        }
    }
    if !class_weights.is_empty() {
        for c in &mut classes {
            c.1 = class_weights.iter().find(|(w, _)| *w == c.0).map_or(0.0, |x| x.1);
        }
    }
    let total: f64 = classes.iter().map(|c| c.1).sum();
    for c in &mut classes {
        c.1 /= total.max(1e-300);
    }
    let mut order: Vec<usize> = (0..classes.len()).filter(|&i| !classes[i].0.is_empty()).collect();
    order.sort_by(|&a, &b| {
        classes[b]
            .1
            .total_cmp(&classes[a].1)
            .then(classes[a].0.cmp(&classes[b].0))
    });
    let mut raised = vec![false; classes.len()];
    for &i in order.iter().take(floor_classes) {
        raised[i] = classes[i].1 < floor;
    }
    let fixed: f64 = raised.iter().filter(|&&r| r).count() as f64 * floor;
    let free: f64 = (0..classes.len()).filter(|&i| !raised[i]).map(|i| classes[i].1).sum();
    let scale = if free > 0.0 {
        ((1.0 - fixed) / free).max(0.0)
    } else {
        0.0
    };
    classes
        .into_iter()
        .enumerate()
        .map(|(i, (w, s))| (w, if raised[i] { floor } else { s * scale }))
        .collect()
}

/// Draws walkers' routes for one scene and config.
#[derive(Debug)]
pub(crate) struct Router<'n, 'a> {
    nav: &'n Nav<'a>,
    cfg: &'n SyntheticConfig,
    ring: Ring,
    arcs: Vec<Arc>,
    table: Option<Table>,
}

/// Why drawing a route failed (counted in the generation statistics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Miss {
    /// No free point could be drawn on a gate.
    Point,
    /// No route of the wanted class, or only too winding ones.
    Route,
}

impl<'n, 'a> Router<'n, 'a> {
    pub fn new(nav: &'n Nav<'a>, cfg: &'n SyntheticConfig) -> Result<Self, SyntheticError> {
        let ring = Ring::new(&nav.scene.boundary);
        let arcs = cfg.gates.iter().map(|g| ring.arc(g)).collect();
        let table = match &cfg.routes {
            RouteChoice::Table {
                routes,
                class_weights,
                floor,
                floor_classes,
            } => {
                let sh = table_shares(routes, class_weights, *floor, *floor_classes);
                let classes: Vec<Word> = sh.iter().map(|c| c.0.clone()).collect();
                let class_cdf = cdf(sh.iter().map(|c| c.1));
                let rows = classes
                    .iter()
                    .map(|w| {
                        let rs: Vec<_> = routes.iter().filter(|r| r.word == *w).collect();
                        (
                            rs.iter().map(|r| (r.from, r.to)).collect(),
                            cdf(rs.iter().map(|r| r.weight)),
                        )
                    })
                    .collect();
                if class_cdf.last().copied().unwrap_or(0.0) <= 0.0 {
                    return Err(SyntheticError::InvalidConfig {
                        field: "routes".into(),
                        value: "all class shares are zero".into(),
                    });
                }
                Some(Table {
                    classes,
                    class_cdf,
                    rows,
                })
            }
            RouteChoice::Logit { .. } => None,
        };
        Ok(Router {
            nav,
            cfg,
            ring,
            arcs,
            table,
        })
    }

    /// A free point on gate `g`, `gate_depth` into the domain.
    fn gate_point(&self, g: usize, rng: &mut ChaCha8Rng) -> Option<Point> {
        let arc = self.arcs[g];
        let [d0, d1] = self.cfg.gate_depth;
        for _ in 0..30 {
            let s = arc.s0 + rng.random::<f64>() * arc.len;
            let depth = d0 + rng.random::<f64>() * (d1 - d0);
            let (p, n) = self.ring.at(s);
            let q = [p[0] + depth * n[0], p[1] + depth * n[1]];
            let scene = self.nav.scene;
            if !scene.is_free(q) {
                continue;
            }
            let db = scene.distance_to_boundary(q);
            if db < 0.5 * d0 || db > d1 + 0.05 || db >= 1.9 {
                continue;
            }
            if scene.distance_to_obstacles(q) < self.cfg.clearance || self.nav.wall_distance(q) < 0.5 * d0 {
                continue;
            }
            if self.nav.point_ok(q, (0.5 * d0).min(self.nav.wall_distance(q))) {
                return Some(q);
            }
        }
        None
    }

    /// Draw one walker's route: `(plan, intended class)`.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> Result<(Plan, Word), Miss> {
        let (plan, w) = match &self.cfg.routes {
            RouteChoice::Table { .. } => self.draw_table(rng)?,
            RouteChoice::Logit {
                entries,
                exits,
                temperature,
                slack,
                class_weights,
            } => {
                let mut last = Err(Miss::Route);
                for _ in 0..8 {
                    last = self.draw_logit(rng, entries, exits, *temperature, *slack, class_weights);
                    if last.is_ok() {
                        break;
                    }
                }
                last?
            }
        };
        Ok((self.vary(plan, &w, rng), w))
    }

    fn straight_enough(&self, plan: &Plan) -> bool {
        let (a, b) = (plan.points[0], plan.points[plan.points.len() - 1]);
        dist(a, b) >= self.cfg.min_straightness * plan.length()
    }

    /// At least 1 m long, straight enough, and at most `1 + max_detour` times the shortest
    /// route of any class.
    fn plausible(&self, plan: &Plan, shortest: Option<f64>) -> bool {
        let len = plan.length();
        len >= 1.0
            && self.straight_enough(plan)
            && shortest.is_some_and(|l| len <= (1.0 + self.cfg.max_detour) * l + 1e-9)
    }

    /// Table choice: the class is drawn once, then a row of it; points on the row's gates are
    /// redrawn until the route of the class between them is plausible (a gate may straddle a
    /// ray, so only part of it suits the class). Only a row that fails 12 times is replaced by
    /// another row of the class, so failures barely shift the class and row shares.
    fn draw_table(&self, rng: &mut ChaCha8Rng) -> Result<(Plan, Word), Miss> {
        let t = self.table.as_ref().ok_or(Miss::Route)?;
        let c = pick(&t.class_cdf, rng);
        let (rows, rcdf) = &t.rows[c];
        let word = &t.classes[c];
        let mut miss = Miss::Route;
        for _ in 0..4 {
            let (from, to) = rows[pick(rcdf, rng)];
            for _ in 0..12 {
                let (Some(s), Some(g)) = (self.gate_point(from, rng), self.gate_point(to, rng)) else {
                    miss = Miss::Point;
                    continue;
                };
                let links = self.nav.links(s, g);
                let Some(shortest) = self.nav.shortest_length_via(&links) else {
                    continue;
                };
                if let Some(plan) = self.nav.plan_word_via(&links, &word.0) {
                    if self.plausible(&plan, Some(shortest)) {
                        return Ok((plan, word.clone()));
                    }
                }
            }
        }
        Err(miss)
    }

    fn draw_logit(
        &self,
        rng: &mut ChaCha8Rng,
        entries: &[(usize, f64)],
        exits: &[(usize, f64)],
        temperature: f64,
        slack: f64,
        class_weights: &[(Word, f64)],
    ) -> Result<(Plan, Word), Miss> {
        let from = entries[pick(&cdf(entries.iter().map(|e| e.1)), rng)].0;
        let to = exits[pick(&cdf(exits.iter().map(|e| e.1)), rng)].0;
        let (Some(s), Some(g)) = (self.gate_point(from, rng), self.gate_point(to, rng)) else {
            return Err(Miss::Point);
        };
        let max_len = self.nav.scene.n_obstacles() + 2;
        let found = self.nav.plan_classes(s, g, slack, max_len, 200_000);
        let shortest = found.first().map(|f| f.1);
        let found: Vec<_> = found
            .into_iter()
            .filter(|(_, _, p)| self.plausible(p, shortest))
            .collect();
        let Some(l_min) = found.first().map(|f| f.1) else {
            return Err(Miss::Route);
        };
        let weights: Vec<f64> = found
            .iter()
            .map(|(w, l, _)| {
                let m = class_weights.iter().find(|c| c.0 == *w).map_or(1.0, |c| c.1);
                m * (-(l - l_min) / temperature).exp()
            })
            .collect();
        let k = pick(&cdf(weights.iter().copied()), rng);
        let (w, _, plan) = found.into_iter().nth(k).ok_or(Miss::Route)?;
        Ok((plan, w))
    }

    /// Per-walker variety: push each corner of the route away from what it rounds by a
    /// distance uniform in `[0, spread]` (kept only when the route stays clear and keeps its
    /// class), then let the route meander (see [`super::config::Meander`]).
    fn vary(&self, plan: Plan, word: &Word, rng: &mut ChaCha8Rng) -> Plan {
        let nav = self.nav;
        let mut pts = plan.points;
        for i in 1..pts.len().saturating_sub(1) {
            let d = rng.random::<f64>() * self.cfg.spread;
            let old = pts[i];
            pts[i] = Nav::pushed(old, plan.push[i], d);
            let ok = nav.point_ok(pts[i], nav.wall_clearance)
                && nav.polyline_ok(&pts[i - 1..=i + 1])
                && nav.word_of(&pts) == *word;
            if !ok {
                pts[i] = old;
            }
        }
        if let Some(m) = self.meander(&pts, word, rng) {
            pts = m;
        }
        let push = vec![[0.0, 0.0]; pts.len()];
        Plan { points: pts, push }
    }
}

impl Router<'_, '_> {
    /// The meandering version of `pts` (see [`super::config::Meander`]), or `None` when every
    /// try lost clearance or changed the class.
    fn meander(&self, pts: &[Point], word: &Word, rng: &mut ChaCha8Rng) -> Option<Vec<Point>> {
        let m = self.cfg.meander;
        // Draw everything first so the random stream does not depend on the outcome.
        let z: f64 = StandardNormal.sample(rng);
        let amp = m.amplitude * (m.spread * z - 0.5 * m.spread * m.spread).exp();
        let modes: Vec<(f64, f64, f64)> = (0..3)
            .map(|_| {
                let lambda = m.wavelength[0] + rng.random::<f64>() * (m.wavelength[1] - m.wavelength[0]);
                let phi = rng.random::<f64>() * std::f64::consts::TAU;
                let a: f64 = StandardNormal.sample(rng);
                (lambda, phi, a * (2.0f64 / 3.0).sqrt())
            })
            .collect();
        if amp <= 0.0 {
            return None;
        }
        // Resample the route every metre, with the normal of each piece.
        let mut cum = vec![0.0];
        for w in pts.windows(2) {
            cum.push(cum[cum.len() - 1] + dist(w[0], w[1]));
        }
        let total = cum[cum.len() - 1];
        let n = (total / 1.0).ceil().max(1.0) as usize;
        let mut base = Vec::with_capacity(n + 1);
        for j in 0..=n {
            let s = total * j as f64 / n as f64;
            let i = cum.partition_point(|&c| c <= s).saturating_sub(1).min(pts.len() - 2);
            let (a, b) = (pts[i], pts[i + 1]);
            let l = (cum[i + 1] - cum[i]).max(1e-12);
            let t = ((s - cum[i]) / l).clamp(0.0, 1.0);
            let nrm = left(unit(sub(b, a)).unwrap_or([1.0, 0.0]));
            base.push((s, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], nrm));
        }
        let nav = self.nav;
        let base_wall: Vec<f64> = base.iter().map(|&(_, p, _)| nav.wall_distance(p)).collect();
        let wall_req = |j: usize| nav.wall_clearance.min(0.95 * base_wall[j]);
        let mut scale = amp;
        for _ in 0..3 {
            // Offset of each point, shortened (halved up to three times, then dropped) where
            // it would cost clearance.
            let mut out: Vec<Point> = base
                .iter()
                .enumerate()
                .map(|(j, &(s, p, nrm))| {
                    let taper = (s / 3.0).min((total - s) / 3.0).clamp(0.0, 1.0);
                    let e: f64 = modes
                        .iter()
                        .map(|&(lambda, phi, a)| a * (std::f64::consts::TAU * s / lambda + phi).sin())
                        .sum();
                    let e = taper * scale * e;
                    [1.0, 0.5, 0.25, 0.125]
                        .iter()
                        .map(|f| [p[0] + f * e * nrm[0], p[1] + f * e * nrm[1]])
                        .find(|&q| nav.point_ok(q, wall_req(j)))
                        .unwrap_or(p)
                })
                .collect();
            // Legs that still lose clearance fall back to the planned route at both ends.
            for j in 0..out.len() - 1 {
                let req = wall_req(j).min(wall_req(j + 1));
                if !nav.visible(out[j], out[j + 1], req) {
                    out[j] = base[j].1;
                    out[j + 1] = base[j + 1].1;
                }
            }
            let legs_ok = (0..out.len() - 1).all(|j| nav.visible(out[j], out[j + 1], wall_req(j).min(wall_req(j + 1))));
            if legs_ok && nav.word_of(&out) == *word {
                return Some(out);
            }
            scale *= 0.5;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::config::Route;
    use super::*;

    fn w(s: &str) -> Word {
        s.parse().unwrap()
    }

    #[test]
    fn shares_with_floor() {
        let routes = vec![
            Route {
                word: w("()"),
                from: 0,
                to: 1,
                weight: 80.0,
            },
            Route {
                word: w("(+1)"),
                from: 0,
                to: 1,
                weight: 15.0,
            },
            Route {
                word: w("(+2)"),
                from: 0,
                to: 1,
                weight: 5.0,
            },
        ];
        let sh = table_shares(&routes, &[], 0.0, 0);
        assert!((sh[0].1 - 0.8).abs() < 1e-12 && (sh[2].1 - 0.05).abs() < 1e-12);
        let sh = table_shares(&routes, &[], 0.1, 2);
        // (+2) raised to 0.1; () and (+1) share the remaining 0.9 in ratio 80:15.
        assert!((sh[2].1 - 0.1).abs() < 1e-12);
        assert!((sh[0].1 - 0.9 * 80.0 / 95.0).abs() < 1e-12);
        let total: f64 = sh.iter().map(|c| c.1).sum();
        assert!((total - 1.0).abs() < 1e-12);
        // Class weights replace the row sums; classes without a row are ignored.
        let cw = [(w("()"), 1.0), (w("(+1)"), 1.0), (w("(+2)"), 2.0), (w("(+3)"), 100.0)];
        let sh = table_shares(&routes, &cw, 0.0, 0);
        assert!((sh[0].1 - 0.25).abs() < 1e-12 && (sh[2].1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn ring_arcs() {
        let sq = crate::scene::geometry::axis_box([0.0, 0.0], 20.0, 20.0);
        let r = Ring::new(&sq);
        let a = r.arc(&Gate {
            a: [-10.0, -6.0],
            b: [-10.0, 6.0],
        });
        assert!((a.len - 12.0).abs() < 1e-9);
        let (p, n) = r.at(a.s0 + 6.0);
        assert!((p[0] + 10.0).abs() < 1e-9 && p[1].abs() < 1e-9);
        assert!((n[0] - 1.0).abs() < 1e-12, "inward normal points right: {n:?}");
    }
}
