//! Homotopic information gain (paper eqs. 6-8, in the corrected direction of docs/DESIGN.md section 8.1).
//!
//! With `b_rho` the belief over classes given the partial signature `rho`, a crossing of ray
//! letter `i` turns `rho` into the reduced word `rho i` and the belief into `b_{rho i}`, its
//! restriction to the classes compatible with `rho i`, renormalised. Its information is
//! `KL_i = KL(b_{rho i} || b_rho) = -ln( sum over h compatible with rho i of b_rho(h) )`,
//! finite and >= 0, and 0 when no class is compatible (an out-of-distribution crossing).
//! The expected gain of sensing at `x` at time `t + 1` is
//! `HIG(x, t+1) = sum_c w_c gamma_c(x, t+1) G_c(t)` with `G_c(t) = sum_i P_c(i; t -> t+1) KL_i`.

use super::crossing::crossing_probs;
use super::{MixtureView, SensorModel};
use crate::scene::Ray;
use crate::Word;

/// The information `KL_i` of every letter `i = ±1..±n` that would change the belief, with
/// `belief[k]` the probability of `classes[k]`. Letters with `KL_i = 0` are left out.
pub fn letter_kls(classes: &[Word], belief: &[f64], rho: &Word, n_obstacles: usize) -> Vec<(i32, f64)> {
    let mut out = Vec::new();
    for k in 1..=n_obstacles as i32 {
        for letter in [k, -k] {
            let mut next = rho.clone();
            next.push_reduced(letter);
            let mass: f64 = classes
                .iter()
                .zip(belief)
                .filter(|(h, _)| next.is_prefix_of(h))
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
    out
}

/// `G_c(t) = sum_i P_c(i; t -> t+1) KL_i` for component `c` (requires `t + 1 < T`).
pub fn expected_kl<M: MixtureView + ?Sized>(view: &M, c: usize, t: usize, rays: &[Ray], kls: &[(i32, f64)]) -> f64 {
    if kls.is_empty() {
        return 0.0;
    }
    let (m, s) = view.joint(c, t);
    let mut g = 0.0;
    let mut last_ray = usize::MAX;
    let mut probs = (0.0, 0.0);
    for &(letter, kl) in kls {
        let k = letter.unsigned_abs() as usize - 1;
        if k != last_ray {
            probs = crossing_probs(&m, &s, &rays[k]);
            last_ray = k;
        }
        g += kl * if letter > 0 { probs.0 } else { probs.1 };
    }
    g
}

/// `HIG(x, t)`: expected homotopic information of sensing at `x` at time `t >= 1`.
pub fn hig<M: MixtureView + ?Sized>(
    view: &M,
    sensor: &SensorModel,
    rays: &[Ray],
    kls: &[(i32, f64)],
    x: [f64; 2],
    t: usize,
) -> f64 {
    let xv = nalgebra::Vector2::new(x[0], x[1]);
    (0..view.n_components())
        .map(|c| {
            let w = view.weight(c);
            if w <= 0.0 {
                return 0.0;
            }
            let g = expected_kl(view, c, t - 1, rays, kls);
            if g <= 0.0 {
                return 0.0;
            }
            let (mu, s) = view.marginal(c, t);
            w * super::gamma(sensor, xv, mu, &s) * g
        })
        .sum()
}

/// `KL(p || q) = sum_k p_k ln(p_k / q_k)` over the support of `p` (the realised homotopic
/// reward: `p` the belief after a measurement, `q` before). Returns infinity when `p` puts mass
/// where `q` has none.
pub fn kl_divergence(p: &[f64], q: &[f64]) -> f64 {
    p.iter()
        .zip(q)
        .filter(|(&a, _)| a > 0.0)
        .map(|(&a, &b)| if b > 0.0 { a * (a / b).ln() } else { f64::INFINITY })
        .sum::<f64>()
        .max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn kl_of_letters() {
        let classes = vec![Word(vec![1, 2]), Word(vec![1, -2]), Word(vec![-1]), Word(vec![2])];
        let b = [0.4, 0.1, 0.3, 0.2];
        let kls = letter_kls(&classes, &b, &Word::empty(), 2);
        let get = |l: i32| kls.iter().find(|(a, _)| *a == l).map(|x| x.1).unwrap_or(0.0);
        assert_relative_eq!(get(1), -(0.5f64).ln());
        assert_relative_eq!(get(-1), -(0.3f64).ln());
        assert_relative_eq!(get(2), -(0.2f64).ln());
        assert_eq!(get(-2), 0.0); // no class starts with -2
                                  // After +1 the belief is restricted to the two +1 classes.
        let b1 = [0.8, 0.2, 0.0, 0.0];
        let kls = letter_kls(&classes, &b1, &Word(vec![1]), 2);
        assert_eq!(kls.len(), 2);
        let get = |l: i32| kls.iter().find(|(a, _)| *a == l).map(|x| x.1).unwrap_or(0.0);
        assert_relative_eq!(get(2), -(0.8f64).ln());
        assert_relative_eq!(get(-2), -(0.2f64).ln());
        // Crossing back (-1) returns to () whose classes hold all the mass: no information.
        assert_eq!(get(-1), 0.0);
    }

    #[test]
    fn kl_divergence_basics() {
        assert_relative_eq!(kl_divergence(&[0.5, 0.5], &[0.5, 0.5]), 0.0);
        assert_relative_eq!(kl_divergence(&[1.0, 0.0], &[0.25, 0.75]), (4.0f64).ln());
        assert!(kl_divergence(&[0.5, 0.5], &[1.0, 0.0]).is_infinite());
    }
}
