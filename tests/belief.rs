//! Integration tests of the homotopic model and the online belief against dense oracles.

mod common;

use std::sync::Arc;

use hig_env::belief::file::{FORMAT_VERSION, HEADER_LEN};
use hig_env::belief::{Belief, BeliefError, HomotopicModel, ModelConfig, ModelError, SensorParams};
use hig_env::{Point, Word};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

/// Full-dimensional Gaussian conditioning of component `c` on `dets` (t, z, noise variance).
fn dense_posterior(
    model: &HomotopicModel,
    c: usize,
    dets: &[(usize, Point, f64)],
) -> (DVector<f64>, DMatrix<f64>, f64) {
    let comp = &model.components()[c];
    let d = model.dim();
    let obs: Vec<usize> = dets.iter().flat_map(|(t, _, _)| [2 * t, 2 * t + 1]).collect();
    let n = obs.len();
    if n == 0 {
        return (comp.mean.clone(), comp.cov.clone(), 0.0);
    }
    let z = DVector::from_iterator(n, dets.iter().flat_map(|(_, z, _)| [z[0], z[1]]));
    let mu_o = DVector::from_iterator(n, obs.iter().map(|&o| comp.mean[o]));
    let mut s = DMatrix::from_fn(n, n, |i, j| comp.cov[(obs[i], obs[j])]);
    for (k, (_, _, r)) in dets.iter().enumerate() {
        s[(2 * k, 2 * k)] += r;
        s[(2 * k + 1, 2 * k + 1)] += r;
    }
    let c_o = DMatrix::from_fn(d, n, |i, j| comp.cov[(i, obs[j])]);
    let chol = s.clone().cholesky().unwrap();
    let innov = &z - &mu_o;
    let gain = chol.solve(&c_o.transpose()).transpose();
    let mean = &comp.mean + &gain * &innov;
    let cov = &comp.cov - &gain * c_o.transpose();
    let quad = innov.dot(&chol.solve(&innov));
    let ll = -0.5 * (quad + chol.ln_determinant() + n as f64 * (2.0 * std::f64::consts::PI).ln());
    (mean, cov, ll)
}

fn noise(model: &HomotopicModel, robot: Point, z: Point) -> f64 {
    model.sensor().noise_var_at(robot, z)
}

#[test]
fn conditioning_matches_dense_oracle() {
    let model = Arc::new(common::synthetic_model(4, 2, 100, 3));
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for &k in &[1usize, 5, 20] {
        let mut belief = Belief::new(Arc::clone(&model));
        let mut dets = Vec::new();
        let mut times: Vec<usize> = (0..k).map(|_| rng.random_range(0..100)).collect();
        times.sort();
        for &t in &times {
            // Measure near component 0's path so the likelihoods are not all negligible.
            let m0 = &model.components()[0].mean;
            let z = [
                m0[2 * t] + rng.random_range(-0.5..0.5),
                m0[2 * t + 1] + rng.random_range(-0.5..0.5),
            ];
            let robot = [z[0] + 1.0, z[1] - 2.0];
            belief.update(robot, t, Some(z)).unwrap();
            dets.push((t, z, noise(&model, robot, z)));
        }
        let terms = belief.weight_terms();
        for c in 0..model.n_components() {
            let (mean, cov, ll) = dense_posterior(&model, c, &dets);
            let scale = cov.diagonal().amax();
            for t in 0..100 {
                let (m, s) = belief.marginal(c, t).unwrap();
                for a in 0..2 {
                    assert!(
                        rel(m[a], mean[2 * t + a], 1.0 + mean[2 * t + a].abs()) < 1e-8,
                        "k={k} c={c} t={t}"
                    );
                    for b in 0..2 {
                        assert!(
                            rel(s[(a, b)], cov[(2 * t + a, 2 * t + b)], scale) < 1e-8,
                            "k={k} c={c} t={t} {} vs {}",
                            s[(a, b)],
                            cov[(2 * t + a, 2 * t + b)]
                        );
                    }
                }
            }
            for t in 0..99 {
                let (m4, s4) = belief.joint(c, t).unwrap();
                for a in 0..4 {
                    assert!(rel(m4[a], mean[2 * t + a], 1.0 + mean[2 * t + a].abs()) < 1e-8);
                    for b in 0..4 {
                        assert!(
                            rel(s4[(a, b)], cov[(2 * t + a, 2 * t + b)], scale) < 1e-8,
                            "joint k={k} c={c} t={t}"
                        );
                    }
                }
            }
            assert!(
                rel(terms.log_likelihood[c], ll, ll.abs()) < 1e-8,
                "k={k} c={c}: {} vs {ll}",
                terms.log_likelihood[c]
            );
        }
    }
}

#[test]
fn gamma_uses_the_posterior_before_each_measurement() {
    let model = Arc::new(common::synthetic_model(3, 2, 50, 5));
    let mut belief = Belief::new(Arc::clone(&model));
    let plan: [(Point, usize, Option<Point>); 4] = [
        ([-9.0, 0.0], 2, Some([-9.2, 0.3])),
        ([-4.0, 1.0], 10, None),
        ([-1.0, -1.0], 20, Some([-1.5, -0.7])),
        ([3.0, 2.0], 30, None),
    ];
    let mut dets = Vec::new();
    let sensor = *model.sensor();
    let mut want_detect = vec![0.0; model.n_components()];
    for (k, &(robot, t, z)) in plan.iter().enumerate() {
        let mut expect = Vec::new();
        for (c, want) in want_detect.iter_mut().enumerate() {
            let (mean, cov, _) = dense_posterior(&model, c, &dets);
            let m = [mean[2 * t], mean[2 * t + 1]];
            let p = [
                cov[(2 * t, 2 * t)],
                cov[(2 * t, 2 * t + 1)],
                cov[(2 * t + 1, 2 * t + 1)],
            ];
            let g = sensor.gamma(robot, m, p);
            *want += if z.is_some() { g.ln() } else { (1.0 - g).ln() };
            expect.push(g);
        }
        belief.update(robot, t, z).unwrap();
        let got = belief.gammas(k).unwrap();
        for (a, b) in got.iter().zip(&expect) {
            assert!((a - b).abs() < 1e-10 * b.max(1e-300) + 1e-300, "{a} vs {b}");
        }
        if let Some(z) = z {
            dets.push((t, z, noise(&model, robot, z)));
        }
    }
    let terms = belief.weight_terms();
    for (a, b) in terms.log_detection.iter().zip(&want_detect) {
        assert!((a - b).abs() < 1e-8 * (1.0 + b.abs()));
    }
    // Weights are the normalised exponential of the summed terms.
    let lw: Vec<f64> = (0..model.n_components())
        .map(|c| {
            terms.log_weight_in_class[c] + terms.log_homotopic[c] + terms.log_likelihood[c] + terms.log_detection[c]
        })
        .collect();
    let m = lw
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let z: f64 = lw.iter().map(|v| (v - m).exp()).sum();
    for (w, l) in belief.weights().iter().zip(&lw) {
        assert!((w - (l - m).exp() / z).abs() < 1e-12);
    }
}

#[test]
fn prior_weights_and_homotopic_factor() {
    let model = Arc::new(common::synthetic_model(13, 3, 100, 1));
    assert_eq!(model.n_components(), 39);
    let belief = Belief::new(Arc::clone(&model));
    let prior = model.prior_weights();
    assert!((prior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for (a, b) in belief.weights().iter().zip(&prior) {
        assert!((a - b).abs() < 1e-12);
    }
    assert_eq!(belief.homotopic_belief(), model.class_prior());
    assert_eq!(belief.rho(), &Word::empty());
    // A detection path crossing ray 1 (x = -3, above y = 1) left to right: rho = (+1).
    let mut b = Belief::new(Arc::clone(&model));
    b.update([-6.0, 4.0], 10, Some([-6.0, 4.0])).unwrap();
    let info = b.update([0.0, 4.0], 40, Some([-1.0, 4.0])).unwrap();
    assert_eq!(info.rho, Word(vec![1]));
    assert!(info.rho_changed && !info.ood);
    for (h, (&p, word)) in b.homotopic_belief().iter().zip(model.classes()).enumerate() {
        if Word(vec![1]).is_prefix_of(word) {
            assert!(p > 0.0, "class {h}");
        } else {
            assert_eq!(p, 0.0, "class {word} must be exactly 0");
        }
    }
    for (c, comp) in model.components().iter().enumerate() {
        if !Word(vec![1]).is_prefix_of(&model.classes()[comp.class]) {
            assert_eq!(b.weights()[c], 0.0);
        }
    }
    let cb = b.class_belief();
    assert!((cb.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn rho_is_the_signature_of_the_detection_polyline() {
    let model = Arc::new(common::synthetic_model(13, 1, 100, 2));
    let scene = model.scene().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..20 {
        let mut b = Belief::new(Arc::clone(&model));
        let mut pts = Vec::new();
        let mut t = 0;
        for _ in 0..8 {
            t += rng.random_range(0..12);
            if t >= 100 {
                break;
            }
            let z = [rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0)];
            if rng.random_bool(0.3) {
                b.update(z, t, None).unwrap();
            } else {
                b.update(z, t, Some(z)).unwrap();
                pts.push(z);
            }
        }
        let want = if pts.is_empty() {
            Word::empty()
        } else {
            scene.reduced_signature(&pts).unwrap()
        };
        assert_eq!(b.rho(), &want);
        assert_eq!(b.detections().len(), pts.len());
        assert!(b.weights().iter().all(|w| w.is_finite()));
    }
}

#[test]
fn out_of_distribution_keeps_the_previous_belief() {
    let model = Arc::new(common::synthetic_model(4, 1, 100, 4)); // classes (), (+1), (+2), (+3)
    let mut b = Belief::new(Arc::clone(&model));
    b.update([-6.0, 4.0], 5, Some([-6.0, 4.0])).unwrap();
    let info = b.update([-1.0, 4.0], 20, Some([-1.0, 4.0])).unwrap();
    assert_eq!(info.rho, Word(vec![1]));
    assert!(!info.ood);
    let before = b.homotopic_belief().to_vec();
    // Crossing ray 2 (x = 0, above y = -3) next gives (+1,+2): no class is compatible.
    let info = b.update([2.0, 4.0], 30, Some([2.0, 4.0])).unwrap();
    assert_eq!(info.rho, Word(vec![1, 2]));
    assert!(info.ood && b.is_ood());
    assert_eq!(b.homotopic_belief(), &before[..]);
    assert!(b.weights().iter().all(|w| w.is_finite()));
    assert!((b.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Going back across ray 2 restores (+1), in distribution again.
    let info = b.update([-1.0, 4.0], 40, Some([-1.0, 4.0])).unwrap();
    assert_eq!(info.rho, Word(vec![1]));
    assert!(!info.ood);
}

#[test]
fn degenerate_numerics_never_give_nan() {
    let base = common::synthetic_model(3, 2, 40, 6);
    // A detection absurdly far from every component: weights still a distribution.
    let model = Arc::new(base.clone());
    let mut b = Belief::new(Arc::clone(&model));
    b.update([0.0, 0.0], 3, Some([0.0, 0.0])).unwrap();
    let info = b.update([1e6, 1e6], 10, Some([1e6, -1e6])).unwrap();
    assert!(!info.degenerate);
    assert!(b.weights().iter().all(|w| w.is_finite() && *w >= 0.0));
    assert!((b.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert!(
        b.weights().iter().filter(|w| **w == 0.0).count() >= 1,
        "underflow to exact 0 is expected"
    );
    for c in 0..model.n_components() {
        for t in 0..40 {
            let (m, s) = b.marginal(c, t).unwrap();
            assert!(m.iter().chain(s.iter()).all(|v| v.is_finite()));
        }
    }
    // A miss with gamma = 1 for every component (huge range): ruled out -> keep and flag.
    let mut wide = base.clone();
    wide.set_sensor(SensorParams {
        range: 1e12,
        ..SensorParams::default()
    })
    .unwrap();
    let wide = Arc::new(wide);
    let mut b = Belief::new(Arc::clone(&wide));
    b.update([0.0, 0.0], 1, Some([-9.5, 1.0])).unwrap();
    let w_before = b.weights().to_vec();
    let info = b.update([0.0, 0.0], 2, None).unwrap();
    assert!(info.degenerate);
    assert_eq!(b.weights(), &w_before[..]);
    // Later evidence still updates normally.
    let info = b.update([0.0, 0.0], 5, Some([-8.0, 1.0])).unwrap();
    assert!(!info.degenerate);
    assert!(b.weights().iter().all(|w| w.is_finite()));
    // Near-singular prior covariances (rank one plus a 1e-14 ridge) and repeated detections
    // at the same time.
    let mut comps = base.components().to_vec();
    for c in &mut comps {
        let v = DVector::from_fn(80, |i, _| 1.0 + 0.01 * i as f64);
        c.cov = &v * v.transpose() + DMatrix::identity(80, 80) * 1e-14;
    }
    let sing = Arc::new(
        HomotopicModel::from_parts(
            base.scene().clone(),
            40,
            base.classes().to_vec(),
            base.vomp().clone(),
            comps,
            SensorParams::default(),
        )
        .unwrap(),
    );
    let mut b = Belief::new(Arc::clone(&sing));
    for (i, t) in [3usize, 3, 10, 10, 11, 30, 39].into_iter().enumerate() {
        b.update([0.0, 0.0], t, Some([-8.0 + i as f64, 0.5 * i as f64]))
            .unwrap();
    }
    assert!(b.weights().iter().all(|w| w.is_finite()));
    for c in 0..sing.n_components() {
        for t in 0..40 {
            let (m, s) = b.marginal(c, t).unwrap();
            assert!(m.iter().chain(s.iter()).all(|v| v.is_finite()));
            assert!(s[(0, 0)] >= 0.0 && s[(1, 1)] >= 0.0 && s.determinant() >= -1e-18);
        }
        for t in 0..39 {
            let (_, s4) = b.joint(c, t).unwrap();
            assert!(s4.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn invalid_updates_are_errors() {
    let model = Arc::new(common::synthetic_model(2, 1, 20, 7));
    let mut b = Belief::new(Arc::clone(&model));
    assert_eq!(
        b.update([0.0, 0.0], 20, None),
        Err(BeliefError::TimeOutOfRange { t: 20, t_len: 20 })
    );
    assert!(matches!(
        b.update([f64::NAN, 0.0], 1, None),
        Err(BeliefError::NonFinite { what: "robot", .. })
    ));
    assert!(matches!(
        b.update([0.0, 0.0], 1, Some([0.0, f64::INFINITY])),
        Err(BeliefError::NonFinite {
            what: "measurement",
            ..
        })
    ));
    b.update([0.0, 0.0], 5, None).unwrap();
    b.update([0.0, 0.0], 5, Some([1.0, 1.0])).unwrap();
    assert_eq!(
        b.update([0.0, 0.0], 4, None),
        Err(BeliefError::TimeOrder { t: 4, last: 5 })
    );
    assert!(matches!(
        b.marginal(2, 0),
        Err(BeliefError::ComponentOutOfRange { c: 2, n: 2 })
    ));
    assert!(matches!(b.joint(0, 19), Err(BeliefError::NoNextTime { .. })));
    assert!(b.joint(0, 18).is_ok());
    // Failed updates changed nothing.
    assert_eq!(b.measurements().len(), 2);
    b.reset();
    assert_eq!(b.measurements().len(), 0);
    assert_eq!(b.weights(), &model.prior_weights()[..]);
}

#[test]
fn beliefs_share_the_model_and_stay_small() {
    let model = Arc::new(common::synthetic_model(13, 3, 100, 8));
    let mut b = Belief::new(Arc::clone(&model));
    for (i, t) in (0..100).step_by(10).enumerate() {
        b.update([0.0, 0.0], t, Some([-9.0 + 2.0 * i as f64, 1.0])).unwrap();
    }
    b.prepare_marginals();
    let bytes = b.heap_bytes();
    assert!(bytes < 1_000_000, "{bytes} bytes per belief");
    let c = b.clone();
    assert_eq!(Arc::strong_count(&model), 3);
    assert_eq!(c.weights(), b.weights());
}

#[test]
fn fit_on_synthetic_walks() {
    let ds = common::sim3_walks(400, 30, 15, 1);
    assert!(ds.classes.len() >= 3, "{:?}", ds.classes);
    let model = HomotopicModel::fit(&ds, &ModelConfig::paper()).unwrap();
    assert_eq!(model.n_components(), ds.classes.len()); // sim: one component per class
    let cfg = ModelConfig {
        seed: 3,
        ..ModelConfig::fixed(2)
    };
    let m2 = HomotopicModel::fit(&ds, &cfg).unwrap();
    assert_eq!(m2.n_components(), 2 * ds.classes.len());
    for h in 0..ds.classes.len() {
        let s: f64 = m2.components_of(h).map(|c| m2.components()[c].weight_in_class).sum();
        assert!((s - 1.0).abs() < 1e-12);
    }
    assert!((m2.prior_weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Reproducible from the seed.
    assert_eq!(HomotopicModel::fit(&ds, &cfg).unwrap(), m2);
    // Relative ridge: 1e-6 times the class data scale.
    for f in m2.fits() {
        assert!(f.ridge > 0.0 && f.ridge < 1e-3);
    }
    // A class with fewer samples than components is a clear error.
    let cfg = ModelConfig::fixed(10_000);
    assert!(matches!(
        HomotopicModel::fit(&ds, &cfg),
        Err(ModelError::TooFewSamples { .. })
    ));
    let mut bad = ds.clone();
    bad.trajectories[3][7] = [f64::NAN, 0.0];
    assert!(matches!(
        HomotopicModel::fit(&bad, &ModelConfig::default()),
        Err(ModelError::NonFinite {
            trajectory: 3,
            sample: 7,
            ..
        })
    ));
    let mut bad = ds.clone();
    bad.scene = "nowhere".into();
    assert!(matches!(
        HomotopicModel::fit(&bad, &ModelConfig::default()),
        Err(ModelError::Scene(_))
    ));
}

#[test]
fn model_files_round_trip_and_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let ds = common::sim3_walks(300, 20, 15, 2);
    let model = HomotopicModel::fit(&ds, &ModelConfig::default()).unwrap();
    let path = dir.path().join("m.hig");
    model.save(&path).unwrap();
    let back = HomotopicModel::load(&path).unwrap();
    assert_eq!(back, model);
    let bytes = std::fs::read(&path).unwrap();
    // Truncated.
    let p = dir.path().join("trunc.hig");
    std::fs::write(&p, &bytes[..bytes.len() - 100]).unwrap();
    match HomotopicModel::load(&p) {
        Err(ModelError::Truncated { path, expected, found }) => {
            assert_eq!(path, p);
            assert_eq!(expected, bytes.len() as u64);
            assert_eq!(found, bytes.len() as u64 - 100);
        }
        other => panic!("{other:?}"),
    }
    std::fs::write(&p, &bytes[..HEADER_LEN - 3]).unwrap();
    assert!(matches!(HomotopicModel::load(&p), Err(ModelError::Truncated { .. })));
    // Another version.
    let mut v = bytes.clone();
    v[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let p = dir.path().join("v2.hig");
    std::fs::write(&p, &v).unwrap();
    match HomotopicModel::load(&p) {
        Err(ModelError::UnsupportedVersion { found, supported, .. }) => {
            assert_eq!((found, supported), (FORMAT_VERSION + 1, FORMAT_VERSION));
        }
        other => panic!("{other:?}"),
    }
    // A flipped payload byte, trailing garbage, another file type, a missing file.
    let mut c = bytes.clone();
    let mid = bytes.len() / 2;
    c[mid] ^= 0x40;
    std::fs::write(&p, &c).unwrap();
    assert!(matches!(HomotopicModel::load(&p), Err(ModelError::Corrupt { .. })));
    let mut c = bytes.clone();
    c.extend_from_slice(b"xx");
    std::fs::write(&p, &c).unwrap();
    assert!(matches!(HomotopicModel::load(&p), Err(ModelError::Corrupt { .. })));
    std::fs::write(&p, b"PK\x03\x04 definitely not a model").unwrap();
    assert!(matches!(
        HomotopicModel::load(&p),
        Err(ModelError::NotAModelFile { .. })
    ));
    let e = HomotopicModel::load(dir.path().join("absent.hig")).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }));
    assert!(e.to_string().contains("absent.hig"));
}

mod properties {
    use super::*;
    use hig_env::belief::gaussian::psd2;
    use proptest::prelude::*;

    fn small_model() -> Arc<HomotopicModel> {
        static MODEL: std::sync::OnceLock<Arc<HomotopicModel>> = std::sync::OnceLock::new();
        Arc::clone(MODEL.get_or_init(|| Arc::new(common::synthetic_model(5, 2, 20, 12))))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn psd_projection(a in -5.0f64..5.0, b in -5.0f64..5.0, d in -5.0f64..5.0) {
            let p = psd2([a, b, d]);
            prop_assert!(p[0] >= -1e-12 && p[2] >= -1e-12);
            prop_assert!(p[0] * p[2] - p[1] * p[1] >= -1e-9);
            let q = psd2(p);
            for i in 0..3 {
                prop_assert!((p[i] - q[i]).abs() < 1e-9);
            }
        }

        #[test]
        fn any_measurement_sequence_keeps_a_proper_belief(
            steps in proptest::collection::vec(
                (0usize..3, -12.0f64..12.0, -12.0f64..12.0, proptest::option::of((-12.0f64..12.0, -12.0f64..12.0))),
                1..25,
            )
        ) {
            let model = small_model();
            let mut b = Belief::new(Arc::clone(&model));
            let mut t = 0;
            for (dt, rx, ry, z) in steps {
                t = (t + dt).min(19);
                b.update([rx, ry], t, z.map(|(x, y)| [x, y])).unwrap();
                let w = b.weights();
                prop_assert!(w.iter().all(|v| v.is_finite() && *v >= 0.0));
                prop_assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9);
                let hb = b.homotopic_belief();
                prop_assert!((hb.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            }
            for c in 0..model.n_components() {
                let m = b.component_marginals(c).unwrap();
                for s in 0..20 {
                    let p = m.cov(s);
                    prop_assert!(m.mean(s).iter().all(|v| v.is_finite()));
                    prop_assert!(p[0] >= 0.0 && p[2] >= 0.0 && p[0] * p[2] - p[1] * p[1] >= -1e-12);
                }
            }
        }
    }
}
