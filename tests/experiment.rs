//! The tracking experiment end to end: on a small synthetic dataset (always) and on real ATC
//! (skipped when the shared data is absent); and the fast heatcube against the reference.

mod common;

use common::atc;

use std::sync::Arc;

use hig_env::belief::{
    ground_truth_belief, ground_truth_belief_with_marginals, Belief, BeliefError, HomotopicModel, Measurement,
    ModelConfig,
};
use hig_env::experiment::{
    episode_seed, run_batch, run_batch_indices, run_episode, summarize, EpisodeResult, ExperimentConfig,
    ExperimentError, StopReason,
};
use hig_env::gain::fast::for_belief;
use hig_env::gain::heatcube::build;
use hig_env::gain::homotopic::letter_kls;
use hig_env::gain::{GainKind, MetricWeight, TrajectoryGain};
use hig_env::planner::{nodes_of, MctsConfig, Planner};
use hig_env::rng::{step_rng, Stream};
use hig_env::{eval, Point};

/// A sim3 model (N_C = 1, T = 40) fitted on synthetic walks, and test walks drawn apart.
fn sim3() -> (Arc<HomotopicModel>, Vec<Vec<Point>>) {
    let train = common::sim3_walks(240, 40, 8, 1);
    let model = HomotopicModel::fit(&train, &ModelConfig::default()).unwrap();
    let test = common::sim3_walks(200, 40, 1, 2);
    // Up to three walks of each of the model's classes.
    let mut keep = Vec::new();
    for h in model.classes() {
        keep.extend(
            test.trajectories
                .iter()
                .zip(&test.class_of)
                .filter(|(_, &k)| test.classes[k] == *h)
                .map(|(t, _)| t.clone())
                .take(3),
        );
    }
    assert!(keep.len() >= 8, "{} test walks in the model's classes", keep.len());
    (Arc::new(model), keep)
}

fn comparing(gain: GainKind, planner: Planner) -> ExperimentConfig {
    ExperimentConfig {
        gain,
        planner,
        seed: 11,
        compare: vec![
            Planner::Exact,
            Planner::Mcts(MctsConfig::default()),
            Planner::Mcts(MctsConfig::paper()),
        ],
        ..ExperimentConfig::default()
    }
}

fn strip(rs: &[EpisodeResult]) -> Vec<EpisodeResult> {
    rs.iter().map(EpisodeResult::without_timing).collect()
}

/// Invariants of one episode's record.
fn check_episode(model: &HomotopicModel, truth: &[Point], r: &EpisodeResult, cfg: &ExperimentConfig) {
    let t_len = model.t_len();
    assert_eq!(r.n_measurements, r.measurements.len());
    assert_eq!(r.n_replans, r.replans.len());
    assert_eq!(
        r.n_measurements,
        r.n_replans + 1,
        "one measurement per replanning plus t = 0"
    );
    assert_eq!(
        r.n_detections,
        r.measurements.iter().filter(|m| m.measurement.z.is_some()).count()
    );
    assert_eq!(r.success, r.measurements[1..].iter().any(|m| m.measurement.z.is_some()));
    assert_eq!(r.measurements[0].measurement.t, 0);
    let start = [truth[0][0] + cfg.start_offset[0], truth[0][1] + cfg.start_offset[1]];
    assert_eq!(r.measurements[0].measurement.robot, start);
    for w in r.measurements.windows(2) {
        assert!(
            w[1].measurement.t > w[0].measurement.t,
            "measurement times strictly increase"
        );
    }
    let last = r.measurements.last().unwrap();
    assert_eq!(r.robot_path.len(), last.measurement.t + 1);
    for m in &r.measurements {
        assert_eq!(r.robot_path[m.measurement.t], m.measurement.robot);
        // The measurement is reproducible from the stateless stream of its time.
        let mut rng = step_rng(r.seed, m.measurement.t, Stream::Measurement);
        assert_eq!(
            model
                .sensor()
                .simulate(m.measurement.robot, truth[m.measurement.t], &mut rng),
            m.measurement.z
        );
        let s: f64 = m.weights.iter().sum();
        assert!((s - 1.0).abs() < 1e-9);
        assert!((m.class_belief.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        assert!(m.kl_reward >= 0.0);
    }
    for p in r.robot_path.windows(2) {
        let d = (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]);
        assert!(d <= cfg.motion.step_length() + 1e-9, "robot step {d} m");
    }
    for (p, m) in r.replans.iter().zip(&r.measurements[1..]) {
        assert_eq!(p.target.t, m.measurement.t);
        assert_eq!(p.target.pos, m.measurement.robot);
        assert!(p.n_nodes >= 1 && p.value > 0.0 && p.cube_max > 0.0);
    }
    match r.stop {
        StopReason::End => assert_eq!(last.measurement.t, t_len - 1),
        _ => assert!(last.measurement.t < t_len - 1 || r.stop == StopReason::MaxReplans),
    }
    assert_eq!(r.de.len(), t_len);
    assert!(r.de.iter().all(|d| d.is_finite() && *d >= 0.0));
    assert!((r.ade - eval::mean(&r.de)).abs() < 1e-12);
    assert_eq!(r.map_component, eval::argmax(&last.weights).unwrap());
    let comp = &model.components()[r.map_component];
    assert_eq!(r.map_signature, model.classes()[comp.class]);
    assert_eq!(r.true_signature, model.scene().reduced_signature(truth).unwrap());
    assert_eq!(r.weight_kld.len(), r.n_measurements);
    assert!(r.weight_kld.iter().all(|k| k.is_finite() && *k >= -1e-9));
    assert!(r.variational_divergence.is_finite());
}

#[test]
fn synthetic_episodes_are_sane_and_exact_dominates_mcts() {
    let (model, tests) = sim3();
    let mut n_success = 0;
    let mut n_replans = 0;
    for gain in [GainKind::Homotopic, GainKind::Metric] {
        let cfg = comparing(gain, Planner::Mcts(MctsConfig::default()));
        let res = run_batch(&model, &tests, &cfg).unwrap();
        assert_eq!(res.len(), tests.len());
        for (i, (r, truth)) in res.iter().zip(&tests).enumerate() {
            assert_eq!(r.seed, episode_seed(cfg.seed, i));
            check_episode(&model, truth, r, &cfg);
            n_success += r.success as usize;
            for p in &r.replans {
                n_replans += 1;
                let (exact, tuned, paper) = (p.compared[0], p.compared[1], p.compared[2]);
                assert!(exact >= tuned - 1e-9 && exact >= paper - 1e-9, "{p:?}");
                assert!(exact >= p.value - 1e-9);
                // The acting planner is the tuned MCTS: the same search gives the same return.
                assert_eq!(tuned, p.value);
            }
        }
        let s = summarize(&res);
        assert_eq!(s.episodes, tests.len());
        assert!(s.median_measurements >= 1.0);
    }
    assert!(n_replans > 20, "{n_replans} replannings");
    assert!(n_success > tests.len(), "{n_success} successes over two gains");
}

#[test]
fn batches_are_reproducible_whatever_the_thread_count() {
    let (model, tests) = sim3();
    let cfg = ExperimentConfig {
        gain: GainKind::Metric,
        planner: Planner::Mcts(MctsConfig::paper()),
        seed: 5,
        ..ExperimentConfig::default()
    };
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(|| run_batch(&model, &tests, &cfg).unwrap());
    let three = pool(3).install(|| run_batch(&model, &tests, &cfg).unwrap());
    let again = run_batch(&model, &tests, &cfg).unwrap();
    assert_eq!(strip(&one), strip(&three));
    assert_eq!(strip(&one), strip(&again));
    // A trajectory gets the same episode in any subset, and run_episode with the episode seed
    // reproduces it.
    let sub = run_batch_indices(&model, &tests, &[3, 1], &cfg).unwrap();
    assert_eq!(sub[0].without_timing(), one[3].without_timing());
    assert_eq!(sub[1].without_timing(), one[1].without_timing());
    let single = run_episode(
        &model,
        &tests[3],
        &ExperimentConfig {
            seed: episode_seed(cfg.seed, 3),
            ..cfg.clone()
        },
    )
    .unwrap();
    assert_eq!(single.without_timing(), one[3].without_timing());
    // Another seed gives other measurements.
    let other = run_batch(&model, &tests, &ExperimentConfig { seed: 6, ..cfg.clone() }).unwrap();
    assert_ne!(strip(&other), strip(&one));
}

#[test]
fn exact_planner_runs_and_limits_hold() {
    let (model, tests) = sim3();
    let cfg = comparing(GainKind::Homotopic, Planner::Exact);
    let r = run_episode(&model, &tests[0], &cfg).unwrap();
    for p in &r.replans {
        assert_eq!(p.value, p.compared[0]);
    }
    check_episode(&model, &tests[0], &r, &cfg);
    let capped = ExperimentConfig {
        max_replans: Some(1),
        gain: GainKind::Metric,
        ..cfg.clone()
    };
    let r = run_episode(&model, &tests[0], &capped).unwrap();
    assert!(r.n_replans <= 1);
    assert!(r.n_replans == 0 || r.stop == StopReason::MaxReplans);
    let bad = ExperimentConfig {
        threshold: 1.5,
        ..cfg.clone()
    };
    assert!(matches!(
        run_episode(&model, &tests[0], &bad),
        Err(ExperimentError::InvalidConfig { field: "threshold", .. })
    ));
    assert!(matches!(
        run_episode(&model, &tests[0][..10], &cfg),
        Err(ExperimentError::Trajectory { .. })
    ));
    let mut nan = tests[0].clone();
    nan[4][1] = f64::NAN;
    assert!(matches!(
        run_episode(&model, &nan, &cfg),
        Err(ExperimentError::Trajectory { .. })
    ));
    assert!(run_batch_indices(&model, &tests, &[99], &cfg).is_err());
}

#[test]
fn ground_truth_recovers_the_class_and_metrics_vanish_on_it() {
    let (model, tests) = sim3();
    let mut right = 0;
    for y in &tests {
        let gt = ground_truth_belief(&model, y).unwrap();
        let c = eval::argmax(gt.weights()).unwrap();
        let h = &model.classes()[model.components()[c].class];
        let truth = model.scene().reduced_signature(y).unwrap();
        right += (*h == truth) as usize;
        // Conditioned on every point: the MAP mean follows the trajectory closely.
        let de = eval::displacement_errors(&gt, c, y);
        assert!(eval::mean(&de) < 0.1, "ADE of the ground truth {}", eval::mean(&de));
        assert!(eval::weight_kld(gt.weights(), gt.weights()).abs() < 1e-12);
        assert!(eval::trajectory_variational_divergence(&gt, &gt).abs() < 1e-9);
    }
    // The class is the likelihood's call among the classes compatible with the whole signature
    // (a class and its extensions), so a few walks near a ray may go to a neighbouring class.
    assert!(right * 10 >= tests.len() * 7, "{right} of {}", tests.len());
}

/// The ground truth as it was first defined, kept as the oracle: the online belief updated with a
/// detection `z_t = y_t` taken at `y_t` for every `t` in order.
fn ground_truth_oracle(model: &Arc<HomotopicModel>, truth: &[Point]) -> Result<Belief, BeliefError> {
    let mut b = Belief::new(Arc::clone(model));
    for (t, &y) in truth.iter().enumerate() {
        b.update(y, t, Some(y))?;
    }
    Ok(b)
}

/// Everything a belief exposes, bit for bit (`f64::to_bits` through `PartialEq` on vectors of
/// floats would call NaN unequal; the weights and marginals are never NaN).
fn assert_same_belief(a: &Belief, b: &Belief, what: &str) {
    assert_eq!(a.weights(), b.weights(), "{what}: weights");
    assert_eq!(a.log_weights(), b.log_weights(), "{what}: log weights");
    assert_eq!(a.weight_terms(), b.weight_terms(), "{what}: weight terms");
    assert_eq!(a.homotopic_belief(), b.homotopic_belief(), "{what}: homotopic belief");
    assert_eq!(a.rho(), b.rho(), "{what}: rho");
    assert_eq!(a.is_ood(), b.is_ood(), "{what}: ood");
    assert_eq!(a.measurements(), b.measurements(), "{what}: measurements");
    for k in 0..a.measurements().len() {
        assert_eq!(a.gammas(k), b.gammas(k), "{what}: gammas of measurement {k}");
    }
    for c in 0..a.model().n_components() {
        assert_eq!(
            a.component_marginals(c).unwrap(),
            b.component_marginals(c).unwrap(),
            "{what}: marginals of component {c}"
        );
    }
}

/// The ground truth from the model's kept factors equals the online belief updated at every
/// point, bit for bit: weights, weight terms, gammas and every marginal, on the sim3 model and
/// the ATC model (real data when present, else the 39-component stand-in), for whole
/// trajectories, a prefix, and the errors of bad input (the first bad point in time order).
#[test]
fn ground_truth_equals_the_online_belief_updated_at_every_point() {
    let (sim3_model, sim3_tests) = sim3();
    let (atc_model, atc_tests, _) = common::atc::atc_model_and_tests();
    for (name, model, tests) in [("sim3", sim3_model, sim3_tests), ("atc", atc_model, atc_tests)] {
        for (i, y) in tests.iter().take(6).enumerate() {
            let want = ground_truth_oracle(&model, y).unwrap();
            let fast = ground_truth_belief(&model, y).unwrap();
            assert_same_belief(&fast, &want, &format!("{name} trajectory {i}"));
            let with = ground_truth_belief_with_marginals(&model, y).unwrap();
            assert_same_belief(&with, &want, &format!("{name} trajectory {i}, marginals kept"));
            // The factor installed is the belief's own: a further update (a miss and a
            // detection at the last time) agrees too.
            let (mut a, mut b) = (fast, want);
            let t = model.t_len() - 1;
            let z = [y[t][0] + 0.3, y[t][1] - 0.2];
            for m in [None, Some(z)] {
                a.update([y[t][0] + 1.0, y[t][1]], t, m).unwrap();
                b.update([y[t][0] + 1.0, y[t][1]], t, m).unwrap();
            }
            assert_same_belief(&a, &b, &format!("{name} trajectory {i}, updated further"));
            a.prepare_window(t - 1, false);
            b.prepare_window(t - 1, false);
            for c in 0..model.n_components() {
                assert_eq!(a.joint(c, t - 1).unwrap(), b.joint(c, t - 1).unwrap());
            }
            // A prefix of the trajectory.
            let half = &y[..model.t_len() / 2];
            let want = ground_truth_oracle(&model, half).unwrap();
            assert_same_belief(&ground_truth_belief(&model, half).unwrap(), &want, "prefix");
            assert_same_belief(
                &ground_truth_belief_with_marginals(&model, half).unwrap(),
                &want,
                "prefix",
            );
        }
        // Bad input: the same error as the update gives.
        let y = &tests[0];
        let mut bad = y.clone();
        bad[3] = [f64::NAN, 0.0];
        bad[7] = [1e200, 0.0];
        let mut long = y.clone();
        long.push(y[y.len() - 1]);
        for (what, tr) in [("NaN point", &bad), ("too long", &long)] {
            // Compared as printed (the NaN of the value is unequal to itself).
            let want = format!("{:?}", ground_truth_oracle(&model, tr).unwrap_err());
            let fast = format!("{:?}", ground_truth_belief(&model, tr).unwrap_err());
            let with = format!("{:?}", ground_truth_belief_with_marginals(&model, tr).unwrap_err());
            assert_eq!(fast, want, "{name}: {what}");
            assert_eq!(with, want, "{name}: {what}");
        }
        // A model with another sensor floor gets its own factors.
        let mut other = (*model).clone();
        let mut sensor = *model.sensor();
        sensor.sigma0_sq *= 4.0;
        other.set_sensor(sensor).unwrap();
        let other = Arc::new(other);
        assert_same_belief(
            &ground_truth_belief(&other, y).unwrap(),
            &ground_truth_oracle(&other, y).unwrap(),
            &format!("{name}, another sensor"),
        );
    }
}

/// The calibration records as they were first computed, kept as the oracle: every pair tested
/// with all the Monte Carlo draws of the mixture region and the quantile per test.
fn coverage_oracle(
    model: &Arc<HomotopicModel>,
    truth: &[Point],
    measurements: &[Measurement],
    seed: u64,
) -> hig_env::experiment::Coverage {
    use hig_env::experiment::calibration::{HPD_SAMPLES, LEVEL, WEIGHT_FLOOR};
    let t_len = model.t_len();
    let mut belief = Belief::new(Arc::clone(model));
    let mut out = hig_env::experiment::Coverage::default();
    for (k, m) in measurements.iter().enumerate() {
        belief.update(m.robot, m.t, m.z).unwrap();
        let w = belief.weights().to_vec();
        let map = eval::argmax(&w).unwrap();
        let kept: Vec<usize> = (0..w.len()).filter(|&c| w[c] > w[map] * WEIGHT_FLOOR).collect();
        for (s, &y) in truth.iter().enumerate().take(t_len).skip(m.t + 1) {
            let (mu, cov) = belief.marginal(map, s).unwrap();
            out.pairs += 1;
            out.map_inside += usize::from(eval::in_gaussian_region(y, &mu, &cov, LEVEL));
            let mut mix: eval::Mixture2 = (Vec::new(), Vec::new(), Vec::new());
            for &c in &kept {
                let (mu, cov) = belief.marginal(c, s).unwrap();
                mix.0.push(w[c]);
                mix.1.push(mu);
                mix.2.push(cov);
            }
            let mut rng = step_rng(seed, k * t_len + s, Stream::Evaluation);
            out.mix_inside += usize::from(eval::in_mixture_hpd(y, &mix, LEVEL, HPD_SAMPLES, &mut rng));
        }
    }
    out
}

/// The calibration records (early-stopping mixture test, quantile once) equal the oracle's on
/// the measurements of metric and homotopic MCTS episodes and of a robot sensing from afar.
#[test]
fn calibration_records_equal_the_full_sample_oracle() {
    let (sim3_model, sim3_tests) = sim3();
    let (atc_model, atc_tests, _) = common::atc::atc_model_and_tests();
    let mut pairs = 0;
    for (model, tests) in [(sim3_model, sim3_tests), (atc_model, atc_tests)] {
        for (i, y) in tests.iter().take(3).enumerate() {
            let mut runs: Vec<Vec<Measurement>> = [GainKind::Metric, GainKind::Homotopic]
                .into_iter()
                .map(|gain| {
                    let cfg = ExperimentConfig {
                        gain,
                        seed: i as u64,
                        planner: Planner::Mcts(MctsConfig {
                            iterations: 300,
                            ..MctsConfig::default()
                        }),
                        ground_truth: false,
                        calibration: false,
                        ..ExperimentConfig::default()
                    };
                    let r = run_episode(&model, y, &cfg).unwrap();
                    r.measurements.iter().map(|m| m.measurement).collect()
                })
                .collect();
            // Noisy detections from 3 m away every fifth step, and misses between them.
            runs.push(
                (0..model.t_len())
                    .step_by(5)
                    .map(|t| Measurement {
                        t,
                        robot: [y[t][0] + 3.0, y[t][1]],
                        z: (t % 10 == 0).then_some([y[t][0] + 0.4, y[t][1] - 0.3]),
                    })
                    .collect(),
            );
            for (j, ms) in runs.iter().enumerate() {
                let seed = 17 * i as u64 + j as u64;
                let fast = hig_env::experiment::calibration::coverage(&model, y, ms, seed).unwrap();
                assert_eq!(fast, coverage_oracle(&model, y, ms, seed), "trajectory {i}, run {j}");
                pairs += fast.pairs;
            }
        }
    }
    assert!(pairs > 500, "{pairs} pairs tested");
}

/// The fast heatcube equals the reference within 1e-15 of the maximum, with the same nodes.
fn check_fast_cube(belief: &Belief, t_now: usize) -> usize {
    let model = belief.model();
    let scene = model.scene();
    let mut n = 0;
    for kind in [
        GainKind::Homotopic,
        GainKind::Metric,
        GainKind::Hybrid(MetricWeight::DEFAULT),
        GainKind::Gated(MetricWeight::DEFAULT),
        GainKind::Trajectory(TrajectoryGain::DEFAULT),
        GainKind::Trajectory(TrajectoryGain {
            weight: MetricWeight::new(3.0).unwrap(),
            cost: MetricWeight::new(0.0).unwrap(),
        }),
    ] {
        let fast = for_belief(belief, kind, t_now);
        let mut kls = Vec::new();
        if kind.uses_letters() {
            letter_kls(
                model.classes(),
                belief.homotopic_belief(),
                belief.rho(),
                scene.n_obstacles(),
                &mut kls,
            );
        }
        let slow = build(belief, scene, model.sensor(), kind, &kls, t_now + 1..model.t_len());
        assert_eq!(
            (fast.t_first, fast.n_times, &fast.cells),
            (slow.t_first, slow.n_times, &slow.cells)
        );
        let max = slow.max();
        let diff = fast
            .values
            .iter()
            .zip(&slow.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            diff <= 2e-15 * max,
            "{kind:?} at t = {t_now}: max diff {diff:e}, cube max {max:e}"
        );
        // The same nodes (cell and time); their values agree as the cubes do.
        for threshold in [0.8, 0.3] {
            let (a, b) = (nodes_of(&fast, threshold).unwrap(), nodes_of(&slow, threshold).unwrap());
            let key = |v: &[hig_env::planner::Node]| v.iter().map(|n| (n.cell, n.t)).collect::<Vec<_>>();
            assert_eq!(key(&a), key(&b), "{kind:?} at t = {t_now}, threshold {threshold}");
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    (x.value - y.value).abs() <= 4e-15,
                    "{kind:?}: {} vs {}",
                    x.value,
                    y.value
                );
            }
        }
        n += (max > 0.0) as usize;
    }
    n
}

#[test]
fn fast_heatcube_matches_the_reference_on_atc() {
    let (model, tests, real) = atc::atc_model_and_tests();
    println!("ATC model: {}", if real { "real data" } else { "synthetic stand-in" });
    let mut nonzero = 0;
    for (i, y) in tests.iter().enumerate().take(if real { 12 } else { 6 }) {
        let mut b = Belief::new(Arc::clone(&model));
        let mut t = 0;
        b.update([y[0][0] + 0.01, y[0][1] + 0.01], 0, Some(y[0])).unwrap();
        nonzero += check_fast_cube(&b, 0);
        // Sparse detections and misses along the trajectory, as an episode would take them.
        for (k, dt) in [7usize, 13, 9, 21, 17].into_iter().enumerate() {
            t += dt + i % 3;
            if t >= model.t_len() - 1 {
                break;
            }
            let z = if (k + i) % 4 == 3 { None } else { Some(y[t]) };
            b.update([y[t][0] + 1.5, y[t][1] - 0.5], t, z).unwrap();
            nonzero += check_fast_cube(&b, t);
        }
    }
    assert!(nonzero > 20, "{nonzero} non-zero cubes");
}

#[test]
fn fast_heatcube_matches_the_reference_on_the_synthetic_model() {
    let (model, tests) = sim3();
    for y in tests.iter().take(4) {
        let mut b = Belief::new(Arc::clone(&model));
        check_fast_cube(&b, 0);
        for t in [0, 6, 11, 25] {
            b.update([y[t][0] + 0.5, y[t][1]], t, Some(y[t])).unwrap();
            check_fast_cube(&b, t);
        }
    }
}

#[test]
fn real_atc_episodes() {
    // None only without the data folder, after a skip line (a failure in CI).
    let Some((model, tests)) = atc::real_atc() else {
        return;
    };
    assert_eq!(model.n_components(), 39);
    let idx: Vec<usize> = (0..tests.len()).step_by(tests.len() / 6).take(6).collect();
    for gain in [GainKind::Homotopic, GainKind::Metric] {
        let cfg = comparing(gain, Planner::Mcts(MctsConfig::default()));
        let res = run_batch_indices(&model, &tests, &idx, &cfg).unwrap();
        for (r, &i) in res.iter().zip(&idx) {
            check_episode(&model, &tests[i], r, &cfg);
            for p in &r.replans {
                assert!(p.compared[0] >= p.compared[1] - 1e-9 && p.compared[0] >= p.compared[2] - 1e-9);
            }
        }
        let s = summarize(&res);
        println!("ATC {gain:?}: {s:?}");
        assert!(s.success_pct > 0.0);
    }
}

#[test]
fn runner_and_env_reference_protocol_take_the_same_measurements() {
    use hig_env::data::cache::CachePolicy;
    use hig_env::data::{load_dataset, LoadRequest};
    use hig_env::env::{run_reference, EnvConfig, EnvShared, PlanConfig};
    let scene = hig_env::Scene::builtin("sim3").unwrap();
    let mut req = LoadRequest::for_scene(&scene);
    req.config.cleaning.t_len = 30;
    req.cache = CachePolicy::Off;
    req.data_dir = None;
    let (train, test) = load_dataset(&scene, &req).expect("synthetic sim3 data");
    let model = Arc::new(HomotopicModel::fit(&train, &ModelConfig::default()).unwrap());
    let shared = EnvShared::from_model(EnvConfig::default(), Arc::clone(&model), Arc::new(test.clone())).unwrap();
    let mut compared = 0;
    for (gain, name) in [(GainKind::Homotopic, "homotopic"), (GainKind::Metric, "metric")] {
        for i in (0..test.len()).step_by((test.len() / 5).max(1)).take(5) {
            let seed = episode_seed(17, i);
            let plan = PlanConfig::new(name, "mcts", 5000, 0.8, seed).unwrap();
            let reference = run_reference(&shared, seed, i, &plan).unwrap();
            let cfg = ExperimentConfig {
                gain,
                seed,
                ground_truth: false,
                ..ExperimentConfig::default()
            };
            let ours = run_episode(&model, &test.trajectories[i], &cfg).unwrap();
            let a: Vec<(usize, Point, Option<Point>)> = ours
                .measurements
                .iter()
                .map(|m| (m.measurement.t, m.measurement.robot, m.measurement.z))
                .collect();
            let b: Vec<(usize, Point, Option<Point>)> =
                reference.measurements.iter().map(|m| (m.t, m.robot, m.z)).collect();
            assert_eq!(a, b, "{name} trajectory {i}");
            compared += a.len();
        }
    }
    assert!(compared > 20);
}
