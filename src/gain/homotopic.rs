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
use super::MixtureView;
use crate::scene::Ray;
use crate::Word;

/// The information `KL_i` of every letter `i = ±1..±n` that would change the belief, with
/// `belief[k]` the probability of `classes[k]`, written into `out` (cleared first; no
/// allocation once it has grown). Letters with `KL_i = 0` are left out.
///
/// The reduced word `rho i` either drops the last letter of `rho` (when it is `-i`) or appends
/// `i`; the classes compatible with it are those it is a prefix of.
pub fn letter_kls(classes: &[Word], belief: &[f64], rho: &Word, n_obstacles: usize, out: &mut Vec<(i32, f64)>) {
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

    fn kls_of(classes: &[Word], belief: &[f64], rho: &Word, n: usize) -> Vec<(i32, f64)> {
        let mut out = vec![(9, 9.0)];
        letter_kls(classes, belief, rho, n, &mut out);
        out
    }

    /// The definition read literally: reduce `rho i`, sum the classes it is a prefix of.
    fn kls_by_reduction(classes: &[Word], belief: &[f64], rho: &Word, n: usize) -> Vec<(i32, f64)> {
        let mut out = Vec::new();
        for k in 1..=n as i32 {
            for letter in [k, -k] {
                let mut next = rho.clone();
                next.push_reduced(letter);
                let mass: f64 = classes
                    .iter()
                    .zip(belief)
                    .filter(|(h, _)| next.is_prefix_of(h))
                    .map(|(_, &b)| b)
                    .sum();
                if mass > 0.0 && mass < 1.0 && -mass.ln() > 0.0 {
                    out.push((letter, -mass.ln()));
                }
            }
        }
        out
    }

    #[test]
    fn letter_kls_follow_the_reduced_word() {
        let w = |s: &str| s.parse::<Word>().unwrap();
        let classes = vec![w("()"), w("(+1)"), w("(+1,+2)"), w("(-2)"), w("(+1,-3)"), w("(+2,+3)")];
        let belief = [0.1, 0.2, 0.3, 0.15, 0.15, 0.1];
        for rho in ["()", "(+1)", "(+1,+2)", "(-2)", "(+2)"] {
            assert_eq!(
                kls_of(&classes, &belief, &w(rho), 3),
                kls_by_reduction(&classes, &belief, &w(rho), 3),
                "rho {rho}"
            );
        }
    }

    #[test]
    fn kl_of_letters() {
        let classes = vec![Word(vec![1, 2]), Word(vec![1, -2]), Word(vec![-1]), Word(vec![2])];
        let b = [0.4, 0.1, 0.3, 0.2];
        let kls = kls_of(&classes, &b, &Word::empty(), 2);
        let get = |l: i32| kls.iter().find(|(a, _)| *a == l).map(|x| x.1).unwrap_or(0.0);
        assert_relative_eq!(get(1), -(0.5f64).ln());
        assert_relative_eq!(get(-1), -(0.3f64).ln());
        assert_relative_eq!(get(2), -(0.2f64).ln());
        assert_eq!(get(-2), 0.0); // no class starts with -2
                                  // After +1 the belief is restricted to the two +1 classes.
        let b1 = [0.8, 0.2, 0.0, 0.0];
        let kls = kls_of(&classes, &b1, &Word(vec![1]), 2);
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
