//! The variable-order Markov process (VOMP) over signature letters: a probabilistic suffix
//! tree (Ron, Singer and Tishby's "amnesic" automaton) of depth `L`, and the homotopic belief
//! `p(h | rho)` it induces over the class words (paper eq. 1).
//!
//! # Model
//!
//! A word `h = (h_0 .. h_{m-1})` is read as the sequence `^ h_0 .. h_{m-1} $`, with a start
//! marker `^` (never predicted) and an end-of-word symbol `$` (never a context). Then
//!
//! `P(h) = prod_{i=0..m} P(s_i | c_i)`,  `s_i = h_i` for `i < m`, `s_m = $`,
//!
//! where `c_i` is the longest suffix (at most `L` symbols) of `^ h_0 .. h_{i-1}` that is a node
//! of the tree (the root, the empty context, always is). Next-symbol probabilities use add-one
//! smoothing over the symbols allowed after the last letter `l`: every letter except `-l`
//! (a reduced word never contains `(l, -l)`) and `$`:
//!
//! `P(a | s) = (N(s a) + 1) / (sum_{b allowed} N(s b) + |allowed|)`,
//!
//! with `N(s a)` the number of times context `s` is followed by `a` in the training words.
//! Every step keeps `P($ | s) > 0`, so `P` is a proper distribution over reduced words: it sums
//! to one over all of them and gives 0 to unreduced words. A proper prefix of a class is a
//! different word with its own (smaller, since it must end) probability, never confused with
//! the class.
//!
//! # Tree growth
//!
//! With the empirical string probability `P_str(s) = N(s) / N_|s|` (occurrences of `s` among all
//! windows of its length in the training sequences), a context `s` is a candidate when
//! `P_str(s) >= epsilon` and its suffix `s[1..]` is a candidate (or `|s| = 1`); a candidate joins
//! the tree, with all its suffixes, when its significance
//!
//! `err(s) = P_str(s) sum_a P(a | s) ln(P(a | s) / P(a | s[1..]))`
//!
//! reaches `epsilon`. Smoothing is applied to the predictions only, not to `P_str`, so contexts
//! never seen in training are never candidates.
//!
//! # Homotopic belief
//!
//! For the class words `H` and a reduced partial signature `rho`,
//! `p(h | rho) = P(h) / sum_{h' in H(rho)} P(h')` for `h in H(rho)` (the classes of which `rho` is
//! a prefix) and exactly 0 otherwise; for `rho = ()` this is `P(h)` normalised over all classes.
//! When no class is compatible the belief is undefined ([`homotopic_belief`] returns `None`; the
//! caller keeps its previous belief and reports the partial signature as out of distribution).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::ModelError;
use crate::Word;

/// Start-of-word marker inside contexts.
const START: i32 = 0;

/// Settings of the suffix tree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VompConfig {
    /// Maximum context length `L` (paper: 2).
    pub depth: usize,
    /// Significance threshold `epsilon` for candidates and for growth (paper: 0.001).
    pub epsilon: f64,
}

impl Default for VompConfig {
    fn default() -> Self {
        VompConfig {
            depth: 2,
            epsilon: 1e-3,
        }
    }
}

/// A fitted probabilistic suffix tree over the letters `±1..±n_obstacles` plus `$`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vomp {
    n_obstacles: usize,
    config: VompConfig,
    /// Tree nodes (contexts, oldest symbol first; `0` is the start marker) with their
    /// next-symbol counts, indexed by [`Vomp::symbol_index`].
    nodes: BTreeMap<Vec<i32>, Vec<u64>>,
}

/// Validate a class word against the alphabet `±1..±n` and reduction.
pub(crate) fn check_word(word: &Word, n_obstacles: usize) -> Result<(), ModelError> {
    if let Some(&a) = word
        .letters()
        .iter()
        .find(|a| a.unsigned_abs() as usize > n_obstacles || **a == 0)
    {
        return Err(ModelError::InvalidWord {
            word: word.to_string(),
            reason: format!("letter {a:+} is outside the alphabet ±1..±{n_obstacles}"),
        });
    }
    if !word.is_reduced() {
        return Err(ModelError::InvalidWord {
            word: word.to_string(),
            reason: "the word is not reduced (it contains a pair (a, -a))".into(),
        });
    }
    Ok(())
}

impl Vomp {
    /// Fit the tree on `words` (one class word per training trajectory, each reduced, letters
    /// in `±1..±n_obstacles`).
    pub fn fit(words: &[Word], n_obstacles: usize, config: VompConfig) -> Result<Vomp, ModelError> {
        if words.is_empty() {
            return Err(ModelError::EmptyData {
                reason: "the VOMP needs at least one training word".into(),
            });
        }
        if n_obstacles == 0 {
            return Err(ModelError::InvalidConfig {
                field: "n_obstacles",
                value: "0".into(),
                reason: "the alphabet needs at least one obstacle".into(),
            });
        }
        if config.depth == 0 || config.depth > 16 {
            return Err(ModelError::InvalidConfig {
                field: "vomp.depth",
                value: config.depth.to_string(),
                reason: "must be in 1..=16".into(),
            });
        }
        if !(config.epsilon.is_finite() && config.epsilon > 0.0 && config.epsilon < 1.0) {
            return Err(ModelError::InvalidConfig {
                field: "vomp.epsilon",
                value: config.epsilon.to_string(),
                reason: "must be in (0, 1)".into(),
            });
        }
        for w in words {
            check_word(w, n_obstacles)?;
        }
        let n_sym = 2 * n_obstacles + 1;
        let depth = config.depth;
        // Next-symbol counts of every context of length <= depth seen in training.
        let mut all: BTreeMap<Vec<i32>, Vec<u64>> = BTreeMap::new();
        // Number of windows of each length 1..=depth over the history strings `^ h`.
        let mut windows = vec![0u64; depth + 1];
        let mut seq = Vec::new();
        for w in words {
            seq.clear();
            seq.push(START);
            seq.extend_from_slice(w.letters());
            for (len, n) in windows.iter_mut().enumerate().skip(1) {
                *n += (seq.len() + 1).saturating_sub(len) as u64;
            }
            for i in 0..seq.len() {
                let next = if i + 1 < seq.len() {
                    Self::index(n_obstacles, seq[i + 1])
                } else {
                    2 * n_obstacles
                };
                for len in 0..=depth.min(i + 1) {
                    let ctx = seq[i + 1 - len..=i].to_vec();
                    all.entry(ctx).or_insert_with(|| vec![0; n_sym])[next] += 1;
                }
            }
        }
        let p_str = |s: &[i32]| -> f64 {
            let n: u64 = all.get(s).map(|c| c.iter().sum()).unwrap_or(0);
            n as f64 / windows[s.len()] as f64
        };
        let mut nodes: BTreeMap<Vec<i32>, Vec<u64>> = BTreeMap::new();
        nodes.insert(
            Vec::new(),
            all.get(&Vec::new()).cloned().unwrap_or_else(|| vec![0; n_sym]),
        );
        let mut stack: Vec<Vec<i32>> = all
            .keys()
            .filter(|k| k.len() == 1 && p_str(k) >= config.epsilon)
            .cloned()
            .collect();
        while let Some(s) = stack.pop() {
            let last = *s.last().unwrap_or(&START);
            let parent = &s[1..];
            let (Some(cs), Some(cp)) = (all.get(&s), all.get(parent)) else {
                continue;
            };
            let mut err = 0.0;
            for a in 0..n_sym {
                let ps = Self::smoothed(n_obstacles, cs, last, a);
                if ps > 0.0 {
                    err += ps * (ps / Self::smoothed(n_obstacles, cp, last, a)).ln();
                }
            }
            err *= p_str(&s);
            if err >= config.epsilon {
                for k in 0..s.len() {
                    let suffix = s[k..].to_vec();
                    if let Some(c) = all.get(&suffix) {
                        nodes.entry(suffix).or_insert_with(|| c.clone());
                    }
                }
            }
            if s.len() < depth && s[0] != START {
                for k in all.keys() {
                    if k.len() == s.len() + 1 && k[1..] == s[..] && p_str(k) >= config.epsilon {
                        stack.push(k.clone());
                    }
                }
            }
        }
        Ok(Vomp {
            n_obstacles,
            config,
            nodes,
        })
    }

    /// Table index of a letter (`+k -> k-1`, `-k -> n+k-1`); `$` is `2n`.
    fn index(n_obstacles: usize, letter: i32) -> usize {
        if letter > 0 {
            letter as usize - 1
        } else {
            n_obstacles + (-letter) as usize - 1
        }
    }

    /// Table index of a letter, or of `$` for `None` (for callers outside this module).
    pub fn symbol_index(&self, letter: Option<i32>) -> usize {
        match letter {
            Some(a) => Self::index(self.n_obstacles, a),
            None => 2 * self.n_obstacles,
        }
    }

    /// Add-one smoothed `P(a | counts)` after last letter `last` (`0`: none), over the allowed
    /// symbols (all but `-last`).
    fn smoothed(n_obstacles: usize, counts: &[u64], last: i32, a: usize) -> f64 {
        let banned = (last != START).then(|| Self::index(n_obstacles, -last));
        if banned == Some(a) {
            return 0.0;
        }
        let total: u64 = counts.iter().sum::<u64>() - banned.map_or(0, |b| counts[b]);
        let n_allowed = counts.len() - usize::from(banned.is_some());
        (counts[a] as f64 + 1.0) / (total as f64 + n_allowed as f64)
    }

    /// The tree node used after `history` (start marker first): its longest suffix that is a node.
    fn context<'a>(&'a self, history: &[i32]) -> &'a [u64] {
        for len in (1..=self.config.depth.min(history.len())).rev() {
            if let Some(c) = self.nodes.get(&history[history.len() - len..]) {
                return c;
            }
        }
        // The root is inserted by `fit` and never removed.
        self.nodes.get(&[][..]).map(|v| v.as_slice()).unwrap_or(&[])
    }

    /// `P(next | word so far)`: probability that the letter `next` (or `$` for `None`) follows
    /// the reduced prefix `prefix`. 0 for letters outside the alphabet or that cancel the last one.
    pub fn next_prob(&self, prefix: &Word, next: Option<i32>) -> f64 {
        if let Some(a) = next {
            if a == 0 || a.unsigned_abs() as usize > self.n_obstacles {
                return 0.0;
            }
        }
        let mut history = Vec::with_capacity(prefix.len() + 1);
        history.push(START);
        history.extend_from_slice(prefix.letters());
        let counts = self.context(&history);
        if counts.is_empty() {
            return 0.0;
        }
        let last = *history.last().unwrap_or(&START);
        Self::smoothed(self.n_obstacles, counts, last, self.symbol_index(next))
    }

    /// `ln P(h)`; `-inf` for unreduced words or letters outside the alphabet.
    pub fn log_prob(&self, word: &Word) -> f64 {
        if check_word(word, self.n_obstacles).is_err() {
            return f64::NEG_INFINITY;
        }
        let mut history = Vec::with_capacity(word.len() + 1);
        history.push(START);
        let mut lp = 0.0;
        for i in 0..=word.len() {
            let counts = self.context(&history);
            if counts.is_empty() {
                return f64::NEG_INFINITY;
            }
            let last = *history.last().unwrap_or(&START);
            let sym = if i < word.len() {
                Self::index(self.n_obstacles, word.letters()[i])
            } else {
                2 * self.n_obstacles
            };
            lp += Self::smoothed(self.n_obstacles, counts, last, sym).ln();
            if i < word.len() {
                history.push(word.letters()[i]);
            }
        }
        lp
    }

    /// `P(h)`, the probability of the whole word `h` (end symbol included).
    pub fn prob(&self, word: &Word) -> f64 {
        self.log_prob(word).exp()
    }

    /// `P(h)` normalised over `classes` (the class prior).
    pub fn class_prior(&self, classes: &[Word]) -> Vec<f64> {
        let lp: Vec<f64> = classes.iter().map(|h| self.log_prob(h)).collect();
        let m = lp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !m.is_finite() {
            return vec![0.0; classes.len()];
        }
        let e: Vec<f64> = lp.iter().map(|&l| (l - m).exp()).collect();
        let s: f64 = e.iter().sum();
        e.into_iter().map(|v| v / s).collect()
    }

    /// Number of obstacles `n` of the alphabet `±1..±n`.
    pub fn n_obstacles(&self) -> usize {
        self.n_obstacles
    }

    /// The settings the tree was grown with.
    pub fn config(&self) -> VompConfig {
        self.config
    }

    /// Consistency of a tree read from a file: every node holds one count per symbol
    /// (`2 n + 1`), the counts of a node sum without overflow, contexts use letters of the
    /// alphabet (or the start marker first) and the root exists.
    pub(crate) fn check_stored(&self) -> Result<(), String> {
        let n_sym = 2 * self.n_obstacles + 1;
        if !self.nodes.contains_key(&[][..]) {
            return Err("the VOMP tree has no root".into());
        }
        for (ctx, counts) in &self.nodes {
            if counts.len() != n_sym {
                return Err(format!(
                    "VOMP context {ctx:?} has {} counts, the alphabet has {n_sym} symbols",
                    counts.len()
                ));
            }
            if counts.iter().try_fold(0u64, |s, &c| s.checked_add(c)).is_none() {
                return Err(format!("VOMP context {ctx:?}: counts overflow"));
            }
            let bad_letter = |(i, &a): (usize, &i32)| {
                (a == START && i != 0) || (a != START && a.unsigned_abs() as usize > self.n_obstacles)
            };
            if ctx.len() > self.config.depth || ctx.iter().enumerate().any(bad_letter) {
                return Err(format!("VOMP context {ctx:?} is not a context of the alphabet"));
            }
        }
        Ok(())
    }

    /// The contexts of the tree (oldest symbol first; `0` is the start marker), root first.
    pub fn contexts(&self) -> Vec<Vec<i32>> {
        self.nodes.keys().cloned().collect()
    }
}

/// True when class word `h` is compatible with the partial signature `rho` (reduced first):
/// `reduce(rho)` is a prefix of `h`.
pub fn is_compatible(h: &Word, rho: &Word) -> bool {
    if rho.is_reduced() {
        rho.is_prefix_of(h)
    } else {
        rho.reduced().is_prefix_of(h)
    }
}

/// The homotopic belief `p(h | rho)` over `classes` (paper eq. 1, normalised over the
/// compatible classes): `prior[h]` renormalised over the classes compatible with `rho`
/// (reduced first), exactly 0 elsewhere. `prior` is `P(h)` (normalised or not) per class.
/// Returns `None` when no class with positive prior is compatible (out of distribution).
pub fn homotopic_belief(prior: &[f64], classes: &[Word], rho: &Word) -> Option<Vec<f64>> {
    let mut b = Vec::with_capacity(classes.len());
    homotopic_belief_into(prior, classes, rho, &mut b).then_some(b)
}

/// [`homotopic_belief`] written into `out` (no allocation when `rho` is reduced and `out` has
/// room); false when out of distribution (then `out` is unspecified).
pub fn homotopic_belief_into(prior: &[f64], classes: &[Word], rho: &Word, out: &mut Vec<f64>) -> bool {
    let reduced;
    let rho = if rho.is_reduced() {
        rho
    } else {
        reduced = rho.reduced();
        &reduced
    };
    out.clear();
    out.extend(
        prior
            .iter()
            .zip(classes)
            .map(|(&p, h)| if rho.is_prefix_of(h) { p } else { 0.0 }),
    );
    let s: f64 = out.iter().sum();
    if !(s > 0.0 && s.is_finite()) {
        return false;
    }
    for v in out.iter_mut() {
        *v /= s;
    }
    true
}

/// Mass of `belief` on the classes compatible with `rho_next` (reduced first). With `belief`
/// the homotopic belief at `rho` and `rho_next = rho · i`, the expected information of the
/// crossing `i` is `KL_i = KL(b_{rho i} || b_rho) = -ln(compatible_mass)` (0 mass: no class is
/// compatible, and the caller takes `KL_i = 0`).
pub fn compatible_mass(belief: &[f64], classes: &[Word], rho_next: &Word) -> f64 {
    let rho = rho_next.reduced();
    belief
        .iter()
        .zip(classes)
        .filter(|(_, h)| rho.is_prefix_of(h))
        .map(|(&b, _)| b)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(v: &[i32]) -> Word {
        Word(v.to_vec())
    }

    fn training() -> Vec<Word> {
        let mut v = Vec::new();
        for _ in 0..40 {
            v.push(w(&[1, 2, 3]));
        }
        for _ in 0..25 {
            v.push(w(&[2]));
        }
        for _ in 0..20 {
            v.push(w(&[1, -2]));
        }
        for _ in 0..15 {
            v.push(w(&[3, -1]));
        }
        v
    }

    /// All reduced words over ±1..±n of length exactly `len`.
    fn reduced_words(n: i32, len: usize) -> Vec<Word> {
        let letters: Vec<i32> = (1..=n).flat_map(|k| [k, -k]).collect();
        let mut out = vec![Word::empty()];
        for _ in 0..len {
            let mut next = Vec::new();
            for p in &out {
                for &a in &letters {
                    if p.last() != Some(-a) {
                        let mut q = p.clone();
                        q.0.push(a);
                        next.push(q);
                    }
                }
            }
            out = next;
        }
        out
    }

    #[test]
    fn next_symbol_distributions_are_proper() {
        let v = Vomp::fit(&training(), 3, VompConfig::default()).unwrap();
        for len in 0..=3 {
            for p in reduced_words(3, len) {
                let mut s = v.next_prob(&p, None);
                for k in 1..=3 {
                    s += v.next_prob(&p, Some(k)) + v.next_prob(&p, Some(-k));
                }
                assert!((s - 1.0).abs() < 1e-12, "prefix {p}: {s}");
                assert!(v.next_prob(&p, None) > 0.0);
                if let Some(l) = p.last() {
                    assert_eq!(v.next_prob(&p, Some(-l)), 0.0);
                }
            }
        }
    }

    #[test]
    fn probabilities_sum_to_one_over_all_words() {
        let v = Vomp::fit(&training(), 3, VompConfig::default()).unwrap();
        // Sum of P over words of length <= n plus the mass of the length-(n+1) prefixes that
        // are still running equals 1 exactly (telescoping); the running mass goes to 0.
        let mut total = 0.0;
        let mut running = Vec::new();
        for len in 0..=7 {
            running.clear();
            for h in reduced_words(3, len) {
                total += v.prob(&h);
                running.push(v.prob(&h) / v.next_prob(&h, None));
            }
        }
        let alive: f64 = running.iter().sum::<f64>() - reduced_words(3, 7).iter().map(|h| v.prob(h)).sum::<f64>();
        assert!((total + alive - 1.0).abs() < 1e-9, "total {total} alive {alive}");
        assert!(alive < 0.03, "mass beyond length 7: {alive}");
        assert!(total > 0.97);
        // Unreduced words and foreign letters have probability 0.
        assert_eq!(v.prob(&w(&[1, -1])), 0.0);
        assert_eq!(v.prob(&w(&[4])), 0.0);
    }

    #[test]
    fn frequent_classes_are_likely_and_prefixes_differ() {
        let v = Vomp::fit(&training(), 3, VompConfig::default()).unwrap();
        let classes = vec![w(&[1, 2, 3]), w(&[2]), w(&[1, -2]), w(&[3, -1])];
        let prior = v.class_prior(&classes);
        assert!((prior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Ordered like the training frequencies 40 > 25 > 20 > 15.
        assert!(
            prior[0] > prior[1] && prior[1] > prior[2] && prior[2] > prior[3],
            "{prior:?}"
        );
        // Words the training data make likely carry most of the mass.
        let mass: f64 = classes.iter().map(|h| v.prob(h)).sum();
        assert!(mass > 0.6, "{mass}");
        // A proper prefix of a class is a different, less likely word.
        assert!(v.prob(&w(&[1, 2])) < 0.05 * v.prob(&w(&[1, 2, 3])));
        assert!(v.prob(&w(&[1])) < v.prob(&w(&[1, -2])));
        // Deeper contexts were grown: `^` and at least one two-symbol context.
        let ctx = v.contexts();
        assert!(ctx.contains(&vec![START]));
        assert!(ctx.iter().any(|c| c.len() == 2), "{ctx:?}");
        assert!(ctx.iter().all(|c| c.len() <= 2));
    }

    #[test]
    fn belief_and_ood() {
        let classes = vec![w(&[1, 2, 3]), w(&[2]), w(&[1, -2]), w(&[3, -1])];
        let prior = [0.4, 0.25, 0.2, 0.15];
        let b0 = homotopic_belief(&prior, &classes, &Word::empty()).unwrap();
        for (a, b) in b0.iter().zip(prior) {
            assert!((a - b).abs() < 1e-15);
        }
        let b = homotopic_belief(&prior, &classes, &w(&[1])).unwrap();
        assert_eq!(b[1], 0.0);
        assert_eq!(b[3], 0.0);
        assert!((b[0] - 0.4 / 0.6).abs() < 1e-15 && (b[2] - 0.2 / 0.6).abs() < 1e-15);
        // rho is reduced before the prefix test.
        assert_eq!(homotopic_belief(&prior, &classes, &w(&[1, 3, -3])).unwrap(), b);
        // Out of distribution.
        assert!(homotopic_belief(&prior, &classes, &w(&[-2])).is_none());
        assert!(homotopic_belief(&prior, &classes, &w(&[1, 2, 3, 1])).is_none());
        // Compatible mass and KL of a crossing.
        assert!((compatible_mass(&b, &classes, &w(&[1, 2])) - 0.4 / 0.6).abs() < 1e-15);
        assert_eq!(compatible_mass(&b, &classes, &w(&[1, 3])), 0.0);
        assert!((compatible_mass(&b0, &classes, &Word::empty()) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn empty_class_gets_the_end_probability() {
        let mut words = training();
        for _ in 0..30 {
            words.push(Word::empty());
        }
        let v = Vomp::fit(&words, 3, VompConfig::default()).unwrap();
        // After `^` the end symbol has been seen 30 times of 130.
        let p = v.prob(&Word::empty());
        assert!((p - 31.0 / (130.0 + 7.0)).abs() < 1e-12, "{p}");
    }

    #[test]
    fn rejects_bad_input() {
        assert!(Vomp::fit(&[], 3, VompConfig::default()).is_err());
        assert!(Vomp::fit(&[w(&[1, -1])], 3, VompConfig::default()).is_err());
        assert!(Vomp::fit(&[w(&[4])], 3, VompConfig::default()).is_err());
        let bad = VompConfig {
            depth: 2,
            epsilon: f64::NAN,
        };
        assert!(Vomp::fit(&[w(&[1])], 3, bad).is_err());
    }
}
