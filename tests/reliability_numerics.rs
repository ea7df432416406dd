//! Degenerate numerics: near-singular covariances, a component weight underflowing to 0, a
//! miss that rules out every component, a pedestrian standing still, huge coordinates. No NaN
//! may reach a weight, a marginal, an observation or a reward. A property test runs random
//! action sequences on small envs built from such models.

mod common;

use std::sync::Arc;

use hig_env::belief::{Belief, Component, HomotopicModel, ModelConfig, SensorParams, Vomp, VompConfig};
use hig_env::data::{DataSource, Dataset};
use hig_env::env::{ActionMode, EnvConfig, EnvShared, RewardMode, TrackingEnv};
use hig_env::gain::fast::for_belief;
use hig_env::gain::GainKind;
use hig_env::{Point, Scene, Word};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

const T: usize = 8;

fn line(y: f64, t_len: usize) -> Vec<Point> {
    (0..t_len)
        .map(|t| [-9.0 + 18.0 * t as f64 / (t_len - 1) as f64, y])
        .collect()
}

/// A sim3 model with one component per line `ys[k]` (its own class), covariance `cov(k)`.
fn model_with(ys: &[f64], cov: impl Fn(usize) -> DMatrix<f64>, sensor: SensorParams) -> HomotopicModel {
    let scene = Scene::builtin("sim3").unwrap();
    let mut classes: Vec<Word> = Vec::new();
    let mut comps = Vec::new();
    for (k, &y) in ys.iter().enumerate() {
        let h = scene.reduced_signature(&line(y, T)).unwrap();
        let class = match classes.iter().position(|c| *c == h) {
            Some(i) => i,
            None => {
                classes.push(h);
                classes.len() - 1
            }
        };
        comps.push((class, k, y));
    }
    let n_in = |class: usize| comps.iter().filter(|c| c.0 == class).count() as f64;
    let components = comps
        .iter()
        .map(|&(class, k, y)| Component {
            class,
            weight_in_class: 1.0 / n_in(class),
            mean: DVector::from_iterator(2 * T, line(y, T).into_iter().flat_map(|p| [p[0], p[1]])),
            cov: cov(k),
        })
        .collect();
    let words: Vec<Word> = classes
        .iter()
        .flat_map(|h| std::iter::repeat(h.clone()).take(5))
        .collect();
    let vomp = Vomp::fit(&words, scene.n_obstacles(), VompConfig::default()).unwrap();
    HomotopicModel::from_parts(scene, T, classes, vomp, components, sensor).unwrap()
}

/// Squared-exponential covariance of scale `s` and length scale `ell` in time, plus `ridge`.
fn se_cov(s: f64, ell: f64, ridge: f64) -> DMatrix<f64> {
    DMatrix::from_fn(2 * T, 2 * T, |i, j| {
        let (ti, tj) = ((i / 2) as f64, (j / 2) as f64);
        let base = if i % 2 == j % 2 {
            s * (-(ti - tj).powi(2) / (2.0 * ell * ell)).exp()
        } else {
            0.0
        };
        base + if i == j { ridge } else { 0.0 }
    })
}

fn assert_belief_finite(b: &Belief, what: &str) {
    let w = b.weights();
    assert!(w.iter().all(|v| v.is_finite() && *v >= 0.0), "{what}: weights {w:?}");
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{what}: weights {w:?}");
    assert!(b.homotopic_belief().iter().all(|v| v.is_finite()), "{what}");
    assert!(b.class_belief().iter().all(|v| v.is_finite()), "{what}");
    for t in 0..b.model().t_len() {
        for (m, s) in b.marginals_at(t).unwrap() {
            assert!(
                m.iter().chain(s.iter()).all(|v| v.is_finite()),
                "{what}: t = {t}: {m:?} {s:?}"
            );
        }
    }
    for kind in [GainKind::Homotopic, GainKind::Metric] {
        let cube = for_belief(b, kind, 0);
        assert!(
            cube.values.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{what}: heatcube"
        );
    }
}

#[test]
fn near_singular_covariances_keep_the_belief_finite() {
    // Rank one in time (every sample perfectly correlated) with a 1e-12 ridge, and an
    // extremely short length scale: both are numerically singular 2T x 2T matrices.
    let m = model_with(
        &[-6.0, -1.0, 5.0],
        |k| {
            if k == 0 {
                se_cov(1.0, 1e6, 1e-12)
            } else {
                se_cov(0.5, 1e-3, 1e-12)
            }
        },
        SensorParams::default(),
    );
    let mut b = Belief::new(Arc::new(m));
    assert_belief_finite(&b, "prior");
    b.update([-9.0, -6.0], 0, Some([-9.0, -6.0])).unwrap();
    b.update([-6.0, -6.0], 1, Some([-6.5, -5.0])).unwrap();
    b.update([0.0, 0.0], 2, None).unwrap();
    // Two detections of the same time, far apart: the rank-one component cannot fit both.
    b.update([0.0, -1.0], 4, Some([0.0, -1.0])).unwrap();
    b.update([0.0, -1.0], 4, Some([0.0, 3.0])).unwrap();
    assert_belief_finite(&b, "after detections");
}

#[test]
fn a_weight_underflowing_to_zero_stays_zero_and_finite() {
    let m = model_with(&[-6.0, 5.0], |_| se_cov(0.01, 3.0, 1e-6), SensorParams::default());
    let mut b = Belief::new(Arc::new(m));
    // A detection on component 0's line, 11 m from component 1's with a 0.1 m spread:
    // component 1's likelihood is exp(-6000) = 0 in floating point.
    b.update([-9.0, -6.0], 0, Some([-9.0, -6.0])).unwrap();
    let w = b.weights().to_vec();
    assert_eq!(w[1], 0.0, "{w:?}");
    assert!((w[0] - 1.0).abs() < 1e-12);
    assert_belief_finite(&b, "after the underflow");
    // Evidence for the dead component cannot revive it through NaN (0 * inf).
    b.update([-9.0, 5.0], 1, Some([-7.0, 5.0])).unwrap();
    assert_belief_finite(&b, "after contrary evidence");
    b.update([0.0, 0.0], 2, None).unwrap();
    assert_belief_finite(&b, "after a miss");
}

#[test]
fn a_miss_that_rules_out_every_component_is_flagged_and_ignored() {
    // Every component at the same point at t = 3 with a tiny spread, and a sensor with A = 1:
    // gamma_c = 1 for all c, so a miss there has probability 0 under every component.
    let sensor = SensorParams::default();
    let m = model_with(
        &[-6.0, -6.0, -6.0],
        |k| se_cov(1e-20 * (k + 1) as f64, 2.0, 1e-20),
        sensor,
    );
    let mut b = Belief::new(Arc::new(m));
    b.update([-9.0, -6.0], 0, Some([-9.0, -6.0])).unwrap();
    let before = b.weights().to_vec();
    let p = line(-6.0, T)[3];
    let info = b.update(p, 3, None).unwrap();
    assert!(info.degenerate, "{info:?}");
    assert_eq!(b.weights(), &before[..]);
    assert_belief_finite(&b, "after the impossible miss");
}

#[test]
fn huge_coordinates_do_not_produce_nan() {
    let m = model_with(&[-6.0, -1.0], |_| se_cov(1.0, 3.0, 1e-6), SensorParams::default());
    for z in [[1e12, -1e12], [1e150, 1e150], [-1e300, 1e300], [f64::MAX, -f64::MAX]] {
        let mut b = Belief::new(Arc::new(m.clone()));
        b.update([0.0, 0.0], 0, Some([-9.0, -6.0])).unwrap();
        // Coordinates beyond ±1e150 m are refused (the update's products would overflow);
        // merely far ones are taken.
        let huge = z[0].abs() > 1e150;
        for (robot, t, zz) in [([0.0, 0.0], 2, Some(z)), (z, 3, None), (z, 4, Some(z))] {
            match b.update(robot, t, zz) {
                Ok(_) => assert!(!huge, "{z:?}"),
                Err(e) => {
                    assert!(huge, "{z:?}: {e}");
                    assert!(matches!(e, hig_env::belief::BeliefError::TooLarge { .. }), "{e:?}");
                    assert!(e.to_string().contains("coordinates must lie within ±1e150 m"), "{e}");
                }
            }
        }
        b.update([1e150, -1e150], 5, Some([-1e150, 1e150])).unwrap();
        b.update([1e150, -1e150], 6, None).unwrap();
        assert_belief_finite(&b, &format!("z = {z:?}"));
    }
}

/// A sim3 dataset of `n` tracks per `ys` line with per-sample jitter `jitter` (0: exact lines),
/// or all standing at `stand` when given.
fn dataset(ys: &[f64], n: usize, jitter: f64, stand: Option<Point>) -> Dataset {
    let scene = Scene::builtin("sim3").unwrap();
    let mut trajectories = Vec::new();
    let mut labels = Vec::new();
    for (k, &y) in ys.iter().enumerate() {
        for i in 0..n {
            let tr: Vec<Point> = match stand {
                Some(p) => (0..T)
                    .map(|t| [p[0] + jitter * ((t * 7 + i) % 5) as f64, p[1]])
                    .collect(),
                None => line(y, T)
                    .into_iter()
                    .enumerate()
                    .map(|(t, p)| [p[0], p[1] + jitter * (((t + i * 3 + k) % 7) as f64 - 3.0)])
                    .collect(),
            };
            labels.push(scene.reduced_signature(&tr).unwrap());
            trajectories.push(tr);
        }
    }
    let mut classes = labels.clone();
    classes.sort();
    classes.dedup();
    let class_of = labels.iter().map(|w| classes.binary_search(w).unwrap()).collect();
    Dataset {
        scene: "sim3".into(),
        t_len: T,
        trajectories,
        class_of,
        classes,
        source: DataSource::Synthetic,
        cleaning: Default::default(),
    }
}

fn env_for(ds: &Dataset, split: Dataset, config: EnvConfig) -> Arc<EnvShared<Belief>> {
    let model = HomotopicModel::fit(ds, &ModelConfig::default()).unwrap();
    Arc::new(EnvShared::from_model(config, Arc::new(model), Arc::new(split)).unwrap())
}

/// Run every action of `acts` (cycled) over `episodes` episodes and check each output.
fn run_env(sh: &Arc<EnvShared<Belief>>, acts: &[(i64, [f32; 3])], seed: u64, episodes: usize) {
    let mut env = TrackingEnv::new(sh.clone());
    let mut obs = vec![0.0f32; sh.layout.len];
    let mut k = 0;
    for ep in 0..episodes {
        env.reset(seed + ep as u64, None, &mut obs).unwrap();
        check_obs(sh, &obs);
        loop {
            let (a, c) = acts[k % acts.len()];
            k += 1;
            let out = match sh.config.action_mode {
                ActionMode::Discrete => env.step(a, &[], &mut obs).unwrap(),
                ActionMode::Continuous => env.step(0, &c, &mut obs).unwrap(),
            };
            assert!(out.reward.is_finite(), "reward {}", out.reward);
            check_obs(sh, &obs);
            if out.terminated {
                break;
            }
        }
        let m = env.metrics().unwrap();
        assert!(m.ade.is_finite() && m.weight_kld.is_finite(), "{m:?}");
    }
}

fn check_obs(sh: &EnvShared<Belief>, obs: &[f32]) {
    for f in &sh.layout.fields {
        for i in 0..f.len {
            let v = obs[f.offset + i];
            assert!(
                v.is_finite() && v >= f.low[i] && v <= f.high[i],
                "{}[{i}] = {v}",
                f.name
            );
        }
    }
}

fn all_actions() -> Vec<(i64, [f32; 3])> {
    (0..18).map(|a| (a, [0.0, 0.0, 1.0])).collect()
}

#[test]
fn a_pedestrian_standing_still() {
    // Exactly stationary tracks (zero variance before the ridge), and near-zero motion (1e-9 m).
    for jitter in [0.0, 1e-9] {
        let ds = dataset(&[0.0], 6, jitter, Some([0.0, -9.0]));
        assert_eq!(ds.classes, vec![Word::empty()]);
        for reward_mode in [RewardMode::Homotopic, RewardMode::Metric] {
            let cfg = EnvConfig {
                reward_mode,
                ..EnvConfig::default()
            };
            let sh = env_for(&ds, ds.clone(), cfg);
            run_env(&sh, &all_actions(), 0, 2);
        }
    }
}

#[test]
fn an_env_over_huge_or_far_away_trajectories() {
    let ds = dataset(&[-6.0, -1.0], 6, 0.05, None);
    let mut far = ds.clone();
    for (i, tr) in far.trajectories.iter_mut().enumerate() {
        let s = [1e6, 1e12, 1e100][i % 3];
        for p in tr.iter_mut() {
            *p = [p[0] * s, p[1] - s];
        }
    }
    for action_mode in [ActionMode::Discrete, ActionMode::Continuous] {
        let cfg = EnvConfig {
            action_mode,
            ..EnvConfig::default()
        };
        let sh = env_for(&ds, far.clone(), cfg);
        let acts: Vec<(i64, [f32; 3])> = (0..18).map(|a| (a, [1.0, -1.0, 1.0])).collect();
        run_env(&sh, &acts, 3, 3);
    }
}

fn small_env(action_mode: ActionMode, reward_mode: RewardMode) -> Arc<EnvShared<Belief>> {
    let ds = common::sim3_walks(160, T, 8, 5);
    let cfg = EnvConfig {
        action_mode,
        reward_mode,
        measurement_cost: 0.01,
        ..EnvConfig::default()
    };
    env_for(&ds, ds.clone(), cfg)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_action_sequences_never_produce_nan(
        discrete in proptest::collection::vec(0i64..18, 1..40),
        continuous in proptest::collection::vec(
            (-1.0f32..=1.0, -1.0f32..=1.0, -1.0f32..=1.0), 1..40),
        seed in 0u64..1_000_000,
        metric in any::<bool>(),
    ) {
        thread_local! {
            static ENVS: Vec<Arc<EnvShared<Belief>>> = vec![
                small_env(ActionMode::Discrete, RewardMode::Homotopic),
                small_env(ActionMode::Discrete, RewardMode::Metric),
                small_env(ActionMode::Continuous, RewardMode::Homotopic),
                small_env(ActionMode::Continuous, RewardMode::Metric),
            ];
        }
        let acts: Vec<(i64, [f32; 3])> = discrete
            .iter()
            .zip(continuous.iter().cycle())
            .map(|(&a, &(x, y, s))| (a, [x, y, s]))
            .collect();
        ENVS.with(|envs| {
            let r = usize::from(metric);
            run_env(&envs[r], &acts, seed, 2);
            run_env(&envs[2 + r], &acts, seed, 2);
        });
    }
}
