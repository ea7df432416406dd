//! The fit of a [`HomotopicModel`] from a dataset: the settings and data checks, the VOMP on
//! the class words, the shrinkage choice over all classes ([`crate::belief::shrink`]), the
//! per-class selection of `N_C` and the ridge ([`crate::belief::select`]) and EM fit (classes
//! in parallel), and the components (two per fitted Gaussian with a heavy tail).

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{default_components_per_class, ClassFit, Component, HomotopicModel, ModelConfig, MAX_T_LEN};
use crate::belief::em::{fit_gmm_with_target, CovarianceTarget, EmConfig, GmmFit};
use crate::belief::select::{select_class, ClassRequest, ClassSelection, ComponentCount, Ridge};
use crate::belief::shrink::{pooled_covariance, select_shrinkage, Shrinkage, ShrinkageChoice, ALPHAS};
use crate::belief::truth_factors::TruthCache;
use crate::belief::vomp::{check_word, Vomp};
use crate::belief::ModelError;
use crate::data::Dataset;
use crate::{Scene, Word};

/// The shrinkage of a fit with `cfg` on the classes `xts` (data scales `ridge_scales`): see
/// [`ModelConfig::shrinkage`].
fn choose_shrinkage(
    xts: &[DMatrix<f64>],
    ridge_scales: &[f64],
    cfg: &ModelConfig,
) -> Result<ShrinkageChoice, ModelError> {
    let ridges = &cfg.selection.ridges;
    let n_total: usize = xts.iter().map(|x| x.ncols()).sum();
    let can_select = !xts.is_empty() && n_total > xts.len();
    let largest = ridges.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    match (cfg.shrinkage, cfg.reg_covar) {
        (Shrinkage::Auto, Ridge::Fixed(r)) => Ok(ShrinkageChoice::none(r)),
        (Shrinkage::Fixed(a), Ridge::Fixed(r)) => Ok(ShrinkageChoice {
            alpha: a,
            ..ShrinkageChoice::none(r)
        }),
        (Shrinkage::Auto, Ridge::Auto) if can_select => {
            select_shrinkage(xts, ridge_scales, &ALPHAS, ridges, cfg.selection.folds, cfg.seed)
        }
        (Shrinkage::Fixed(a), Ridge::Auto) if can_select => {
            select_shrinkage(xts, ridge_scales, &[a], ridges, cfg.selection.folds, cfg.seed)
        }
        // Too few tracks to cross-validate: no shrinkage, the per-class ridge selection.
        (Shrinkage::Auto, Ridge::Auto) => Ok(ShrinkageChoice::none(largest)),
        (Shrinkage::Fixed(a), Ridge::Auto) => Ok(ShrinkageChoice {
            alpha: a,
            ..ShrinkageChoice::none(largest)
        }),
    }
}

/// Mean per-coordinate variance of samples stored as columns of `xt`.
fn data_scale(xt: &DMatrix<f64>) -> f64 {
    let (d, n) = xt.shape();
    if n < 2 {
        return 0.0;
    }
    let mut total = 0.0;
    for i in 0..d {
        let row = xt.row(i);
        let m = row.mean();
        total += row.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64;
    }
    total / d as f64
}

impl HomotopicModel {
    /// Fit on `dataset` in its built-in scene (see [`HomotopicModel::fit_with_scene`]).
    pub fn fit(dataset: &Dataset, cfg: &ModelConfig) -> Result<HomotopicModel, ModelError> {
        let scene = Scene::builtin(&dataset.scene)?;
        Self::fit_with_scene(dataset, scene, cfg)
    }

    /// Fit the VOMP on the class word of every trajectory and one EM mixture per class
    /// (classes in parallel with rayon).
    pub fn fit_with_scene(dataset: &Dataset, scene: Scene, cfg: &ModelConfig) -> Result<HomotopicModel, ModelError> {
        let fixed_nc = check_config(cfg, &scene)?;
        let fixed_ridge = match cfg.reg_covar {
            Ridge::Auto => None,
            Ridge::Fixed(r) => Some(r),
        };
        check_memory(dataset, &scene, cfg, fixed_nc)?;
        let t_len = dataset.t_len;
        let members = class_members(dataset, &scene)?;
        let labels: Vec<Word> = dataset.class_of.iter().map(|&k| dataset.classes[k].clone()).collect();
        let vomp = Vomp::fit(&labels, scene.n_obstacles(), cfg.vomp)?;
        let class_prior = vomp.class_prior(&dataset.classes);

        let xts = class_matrices(dataset, &members);
        let ridge_scales: Vec<f64> = xts
            .iter()
            .map(|xt| {
                let scale = data_scale(xt);
                if cfg.reg_relative && scale > 0.0 {
                    scale
                } else {
                    1.0
                }
            })
            .collect();
        let shrinkage = choose_shrinkage(&xts, &ridge_scales, cfg)?;
        let all: Vec<Vec<usize>> = xts.iter().map(|x| (0..x.ncols()).collect()).collect();
        let pooled = if shrinkage.alpha > 0.0 {
            pooled_covariance(&xts, &all)
        } else {
            None
        };
        let plan = ClassPlan {
            cfg,
            fixed_nc,
            fixed_ridge,
            shrinkage: &shrinkage,
            pooled: pooled.as_ref(),
        };
        let fitted: Vec<(GmmFit, ClassSelection)> = xts
            .par_iter()
            .enumerate()
            .map(|(k, xt)| plan.fit_class(k, xt, ridge_scales[k], dataset.classes[k].to_string()))
            .collect::<Result<_, _>>()?;
        let (components, fits) = assemble(fitted, &members, &shrinkage);
        let mut model = HomotopicModel {
            scene,
            t_len,
            classes: dataset.classes.clone(),
            vomp,
            class_prior,
            components,
            sensor: cfg.sensor,
            fits,
            shrinkage,
            truth: TruthCache::default(),
            densities: Default::default(),
        };
        model.validate()?;
        model.make_symmetric();
        Ok(model)
    }
}

/// The checks of the fit settings, in order; the fixed `N_C` per class (`None`: chosen).
fn check_config(cfg: &ModelConfig, scene: &Scene) -> Result<Option<usize>, ModelError> {
    cfg.sensor.validate()?;
    if let Ridge::Fixed(r) = cfg.reg_covar {
        if !(r.is_finite() && r >= 0.0) {
            return Err(ModelError::InvalidConfig {
                field: "reg_covar",
                value: r.to_string(),
                reason: "must be finite and >= 0, or auto".into(),
            });
        }
    }
    if let Shrinkage::Fixed(a) = cfg.shrinkage {
        if !(a.is_finite() && (0.0..=1.0).contains(&a)) {
            return Err(ModelError::InvalidConfig {
                field: "shrinkage",
                value: a.to_string(),
                reason: "must be in [0, 1], or auto".into(),
            });
        }
    }
    cfg.selection.validate()?;
    if !(cfg.tol.is_finite() && cfg.tol > 0.0) {
        return Err(ModelError::InvalidConfig {
            field: "tol",
            value: cfg.tol.to_string(),
            reason: "must be finite and > 0".into(),
        });
    }
    if cfg.max_iter == 0 {
        return Err(ModelError::InvalidConfig {
            field: "max_iter",
            value: "0".into(),
            reason: "must be >= 1".into(),
        });
    }
    match cfg.n_components {
        ComponentCount::Auto => Ok(None),
        ComponentCount::Paper => Ok(Some(default_components_per_class(&scene.name))),
        ComponentCount::Fixed(0) => Err(ModelError::InvalidConfig {
            field: "n_components",
            value: "0".into(),
            reason: "must be >= 1".into(),
        }),
        ComponentCount::Fixed(k) => Ok(Some(k)),
    }
}

/// The memory bound of the fit ([`crate::memory::check`]): each component holds a 2T x 2T
/// covariance and its Cholesky factor, EM keeps about two more working copies per component
/// of the class being fitted.
fn check_memory(
    dataset: &Dataset,
    scene: &Scene,
    cfg: &ModelConfig,
    fixed_nc: Option<usize>,
) -> Result<(), ModelError> {
    let dim = 2 * dataset.t_len as u128;
    let per_component = 4 * dim * dim * 8;
    // A selected tail doubles every component.
    let tails = if matches!(cfg.reg_covar, Ridge::Auto) { 2 } else { 1 };
    let max_nc = tails * fixed_nc.unwrap_or(default_components_per_class(&scene.name)).max(1);
    let n_comp = (dataset.classes.len().max(1) * max_nc) as u128;
    crate::memory::check(n_comp, per_component, 0, "mixture component").map_err(|reason| {
        ModelError::InvalidConfig {
            field: "t_len",
            value: dataset.t_len.to_string(),
            reason,
        }
    })?;
    Ok(())
}

/// The checks of the training data, in order; the trajectories of every class.
fn class_members(dataset: &Dataset, scene: &Scene) -> Result<Vec<Vec<usize>>, ModelError> {
    let t_len = dataset.t_len;
    if dataset.is_empty() {
        return Err(ModelError::EmptyData {
            reason: "the dataset has no trajectory".into(),
        });
    }
    if !(2..=MAX_T_LEN).contains(&t_len) {
        return Err(ModelError::InconsistentData {
            reason: format!("t_len = {t_len}, need 2 ..= {MAX_T_LEN} samples per trajectory"),
        });
    }
    if dataset.class_of.len() != dataset.len() {
        return Err(ModelError::InconsistentData {
            reason: format!(
                "{} trajectories but {} class indices",
                dataset.len(),
                dataset.class_of.len()
            ),
        });
    }
    let n_obs = scene.n_obstacles();
    for h in &dataset.classes {
        check_word(h, n_obs)?;
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); dataset.classes.len()];
    for (i, (traj, &k)) in dataset.trajectories.iter().zip(&dataset.class_of).enumerate() {
        if traj.len() != t_len {
            return Err(ModelError::InconsistentData {
                reason: format!("trajectory {i} has {} samples, t_len is {t_len}", traj.len()),
            });
        }
        if let Some((s, p)) = traj
            .iter()
            .enumerate()
            .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(ModelError::NonFinite {
                trajectory: i,
                sample: s,
                value: *p,
            });
        }
        let Some(list) = members.get_mut(k) else {
            return Err(ModelError::InconsistentData {
                reason: format!(
                    "trajectory {i} has class index {k}, only {} classes",
                    dataset.classes.len()
                ),
            });
        };
        list.push(i);
    }
    if let Some(k) = members.iter().position(|m| m.is_empty()) {
        return Err(ModelError::EmptyData {
            reason: format!("class {} has no trajectory", dataset.classes[k]),
        });
    }
    Ok(members)
}

/// The tracks of every class as the columns of a `2T x n_h` matrix.
fn class_matrices(dataset: &Dataset, members: &[Vec<usize>]) -> Vec<DMatrix<f64>> {
    let d = 2 * dataset.t_len;
    members
        .iter()
        .map(|idx| DMatrix::from_fn(d, idx.len(), |r, c| dataset.trajectories[idx[c]][r / 2][r % 2]))
        .collect()
}

/// What every class's fit shares: the settings, the fixed `N_C` and ridge, the model-wide
/// shrinkage and its pooled target covariance.
struct ClassPlan<'a> {
    cfg: &'a ModelConfig,
    fixed_nc: Option<usize>,
    fixed_ridge: Option<f64>,
    shrinkage: &'a ShrinkageChoice,
    pooled: Option<&'a DMatrix<f64>>,
}

impl ClassPlan<'_> {
    /// Select `N_C` and the ridge of class `k` (tracks `xt`, data scale `ridge_scale`, word
    /// `label`) and fit its mixture by EM (ChaCha8 stream `k` of the seed).
    fn fit_class(
        &self,
        k: usize,
        xt: &DMatrix<f64>,
        ridge_scale: f64,
        label: String,
    ) -> Result<(GmmFit, ClassSelection), ModelError> {
        let (cfg, shrinkage) = (self.cfg, self.shrinkage);
        if let Some(n_c) = self.fixed_nc {
            if xt.ncols() < n_c {
                return Err(ModelError::TooFewSamples {
                    class: label,
                    n_samples: xt.ncols(),
                    n_components: n_c,
                });
            }
        }
        let mut selection = select_class(
            xt,
            &ClassRequest {
                n_components: self.fixed_nc,
                ridge: self.fixed_ridge,
                ridge_scale,
                config: &cfg.selection,
                tol: cfg.tol,
                seed: cfg.seed ^ crate::rng::mix64(k as u64 + 1),
            },
        )?;
        if shrinkage.selected {
            // The covariance regularisation of the fit is the model-wide choice.
            selection.ridge = shrinkage.ridge;
            selection.ridge_abs = shrinkage.ridge * ridge_scale;
        }
        let em = EmConfig {
            n_components: selection.n_components,
            ridge: selection.ridge_abs,
            tol: cfg.tol,
            max_iter: cfg.max_iter,
        };
        let target = self.pooled.map(|m| CovarianceTarget {
            matrix: m,
            alpha: shrinkage.alpha,
        });
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(k as u64);
        fit_gmm_with_target(xt, &em, target, &mut rng, &label).map(|f| (f, selection))
    }
}

/// The components and per-class diagnostics of the fitted classes (`members`: their tracks),
/// each Gaussian stored as two components of one mean when `shrinkage` has a tail.
fn assemble(
    fitted: Vec<(GmmFit, ClassSelection)>,
    members: &[Vec<usize>],
    shrinkage: &ShrinkageChoice,
) -> (Vec<Component>, Vec<ClassFit>) {
    let mut components = Vec::with_capacity(fitted.iter().map(|(_, s)| s.n_components).sum());
    let mut fits = Vec::with_capacity(fitted.len());
    for (k, (fit, selection)) in fitted.into_iter().enumerate() {
        fits.push(ClassFit {
            n_samples: members[k].len(),
            ridge: selection.ridge_abs,
            n_iter: fit.n_iter,
            converged: fit.converged,
            lower_bound: fit.lower_bound,
            selection,
        });
        let p = fit.params;
        let (eps, kappa) = (shrinkage.tail_weight, shrinkage.tail_scale);
        for ((w, mean), cov) in p.weights.into_iter().zip(p.means).zip(p.covariances) {
            if eps > 0.0 {
                // The contaminated normal (1 - eps) N(mu, Sigma) + eps N(mu, kappa Sigma) as
                // two components of one mean (docs/DESIGN.md, "Heavy tails").
                components.push(Component {
                    class: k,
                    weight_in_class: w * (1.0 - eps),
                    mean: mean.clone(),
                    cov: cov.clone(),
                });
                components.push(Component {
                    class: k,
                    weight_in_class: w * eps,
                    mean,
                    cov: cov * kappa,
                });
            } else {
                components.push(Component {
                    class: k,
                    weight_in_class: w,
                    mean,
                    cov,
                });
            }
        }
    }
    (components, fits)
}
