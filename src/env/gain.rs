//! The expected-gain map of the next time step, written into a reusable buffer.
//!
//! The same values as one time slice of [`crate::gain::heatcube::build`]:
//! `HIG(x, t+1) = sum_c w_c gamma_c(x, t+1) G_c(t)` (paper eqs. 6-8) or
//! `MIG(x, t+1) = sum_c w_c gamma_c(x, t+1) 1/2 ln det(I + R_c(x)^(-1) Sigma_c,t+1)` (eq. 14),
//! without allocating.

use nalgebra::Vector2;

use crate::gain::homotopic::expected_kl;
use crate::gain::metric::gaussian_mi;
use crate::gain::{GainKind, GammaTerm, MixtureView, SensorModel};
use crate::scene::Ray;
use crate::Word;

/// Letter informations `KL_i = -ln(sum of belief over classes compatible with rho i)` for the
/// letters `±1..±n` with `0 < KL_i`, written into `out` (cleared first). Same values as
/// [`crate::gain::homotopic::letter_kls`].
pub fn letter_kls_into(classes: &[Word], belief: &[f64], rho: &Word, n_obstacles: usize, out: &mut Vec<(i32, f64)>) {
    out.clear();
    let r = rho.letters();
    let n = r.len();
    for k in 1..=n_obstacles as i32 {
        for letter in [k, -k] {
            let pops = r.last() == Some(&-letter);
            let mass: f64 = classes
                .iter()
                .zip(belief)
                .filter(|(h, _)| {
                    let h = h.letters();
                    if pops {
                        h.len() >= n - 1 && h[..n - 1] == r[..n - 1]
                    } else {
                        h.len() > n && h[..n] == *r && h[n] == letter
                    }
                })
                .map(|(_, &b)| b)
                .sum();
            if mass > 0.0 && mass < 1.0 {
                let kl = -mass.ln();
                if kl > 0.0 {
                    out.push((letter, kl));
                }
            }
        }
    }
}

/// Expected gain at time `t_next >= 1` at each of `points`, scattered to `cells` of `out`
/// (`out` is zeroed first; its other entries stay 0).
#[allow(clippy::too_many_arguments)]
pub fn gain_slice_into<M: MixtureView + ?Sized>(
    view: &M,
    rays: &[Ray],
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    t_next: usize,
    cells: &[usize],
    points: &[Vector2<f64>],
    out: &mut [f64],
) {
    out.fill(0.0);
    if t_next == 0 || t_next >= view.t_len() {
        return;
    }
    for c in 0..view.n_components() {
        let w = view.weight(c);
        if w <= 0.0 {
            continue;
        }
        let a = match kind {
            GainKind::Homotopic => w * expected_kl(view, c, t_next - 1, rays, kls),
            GainKind::Metric => w,
        };
        if a <= 0.0 {
            continue;
        }
        let (mu, s) = view.marginal(c, t_next);
        let g = GammaTerm::new(sensor, mu, &s);
        match kind {
            GainKind::Homotopic => {
                for (&cell, x) in cells.iter().zip(points) {
                    out[cell] += a * g.eval(*x);
                }
            }
            GainKind::Metric => {
                for (&cell, x) in cells.iter().zip(points) {
                    let gam = g.eval(*x);
                    if gam > 0.0 {
                        out[cell] += a * gam * gaussian_mi(&s, sensor.noise_var((x - mu).norm()));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gain::homotopic::letter_kls;

    #[test]
    fn letter_kls_match_the_gain_module() {
        let w = |s: &str| s.parse::<Word>().unwrap();
        let classes = vec![w("()"), w("(+1)"), w("(+1,+2)"), w("(-2)"), w("(+1,-3)"), w("(+2,+3)")];
        let belief = [0.1, 0.2, 0.3, 0.15, 0.15, 0.1];
        let mut out = Vec::new();
        for rho in ["()", "(+1)", "(+1,+2)", "(-2)", "(+2)"] {
            letter_kls_into(&classes, &belief, &w(rho), 3, &mut out);
            assert_eq!(out, letter_kls(&classes, &belief, &w(rho), 3), "rho {rho}");
        }
    }
}
