//! The homotopic prediction model (paper eq. 3 with the VOMP class prior of section 4 of the
//! specification): per class word `h`, `N_C` full-covariance Gaussian components over the
//! interleaved trajectory vector `Y = (x_0, y_0, x_1, y_1, ..., x_{T-1}, y_{T-1})` in `R^{2T}`,
//!
//! `p(Y) = sum_h P(h) sum_{c in h} w_{c|h} N(Y; mu_c, Sigma_c)`,
//!
//! with `P(h)` the VOMP probability of the class word normalised over the classes and the
//! within-class weights `w_{c|h}` summing to 1 per class. The prior mixture weight of component
//! `c` is therefore `pi_c = P(h_c) w_{c|h_c}` ([`HomotopicModel::prior_weights`]).

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::em::{fit_gmm_with_target, CovarianceTarget, EmConfig, GmmFit};
use super::select::{select_class, ClassRequest, ClassSelection, ComponentCount, Ridge, SelectionConfig};
use super::sensor::SensorParams;
use super::shrink::{pooled_covariance, select_shrinkage, Shrinkage, ShrinkageChoice, ALPHAS};
use super::truth::TruthCache;
use super::vomp::{check_word, Vomp, VompConfig};
use super::ModelError;
use crate::data::Dataset;
use crate::{Point, Scene, Word};

pub use crate::data::MAX_T_LEN;

/// One Gaussian component of the homotopic mixture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Index of its class in [`HomotopicModel::classes`].
    pub class: usize,
    /// Weight within its class (the weights of a class sum to 1).
    pub weight_in_class: f64,
    /// Mean, length `2T`, interleaved `x, y` per time.
    pub mean: DVector<f64>,
    /// Covariance, `2T x 2T`, symmetric positive definite (ridge included).
    #[serde(deserialize_with = "checked_matrix")]
    pub cov: DMatrix<f64>,
}

/// Read a matrix stored in nalgebra's serde layout `(data, nrows, ncols)`, refusing sizes whose
/// product overflows or differs from the data length (nalgebra's own reader multiplies
/// unchecked, which a damaged model file could overflow).
fn checked_matrix<'de, D: serde::Deserializer<'de>>(de: D) -> Result<DMatrix<f64>, D::Error> {
    let (data, nrows, ncols): (Vec<f64>, usize, usize) = Deserialize::deserialize(de)?;
    match nrows.checked_mul(ncols) {
        Some(n) if n == data.len() => Ok(DMatrix::from_vec(nrows, ncols, data)),
        _ => Err(serde::de::Error::custom(format!(
            "a {nrows} x {ncols} matrix with {} entries",
            data.len()
        ))),
    }
}

/// Consistency of a scene read from a model file: finite coordinates, polygons of at least
/// three vertices, obstacles numbered 1..n with one ray each from their representative
/// point, and a sensing-grid mask of one entry per cell.
fn check_stored_scene(s: &Scene) -> Result<(), String> {
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    if s.boundary.len() < 3 || !s.boundary.iter().all(finite) {
        return Err("scene boundary is not a finite polygon".into());
    }
    if s.rays.len() != s.obstacles.len() {
        return Err(format!(
            "scene has {} obstacles but {} rays",
            s.obstacles.len(),
            s.rays.len()
        ));
    }
    for (i, (o, r)) in s.obstacles.iter().zip(&s.rays).enumerate() {
        if o.id != i + 1 || r.obstacle != o.id || r.origin != o.rep || !r.top.is_finite() {
            return Err(format!("scene obstacle {} and its ray are inconsistent", i + 1));
        }
        if o.polygon.len() < 3 || !o.polygon.iter().all(finite) || !finite(&o.rep) {
            return Err(format!("scene obstacle {} is not a finite polygon", i + 1));
        }
    }
    let g = &s.grid;
    if !g.xs.iter().chain(&g.ys).all(|v| v.is_finite()) || g.xs.len().checked_mul(g.ys.len()) != Some(g.mask.len()) {
        return Err("scene sensing grid is inconsistent".into());
    }
    Ok(())
}

/// Diagnostics of the EM fit of one class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassFit {
    /// Training trajectories of the class.
    pub n_samples: usize,
    /// Absolute ridge added to the covariance diagonals.
    pub ridge: f64,
    /// EM iterations run.
    pub n_iter: usize,
    /// True when EM reached the tolerance.
    pub converged: bool,
    /// Final mean training log-likelihood.
    pub lower_bound: f64,
    /// How `N_C` and the ridge of the class were chosen, with the criterion's values.
    pub selection: ClassSelection,
}

/// Settings of [`HomotopicModel::fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModelConfig {
    /// Components per class `N_C`: chosen per class by cross-validation (`Auto`, the default;
    /// [`super::select`]), the scene's paper value (`Paper`, [`default_components_per_class`]:
    /// sim 1, ATC 3, THÖR 4) or a fixed count.
    pub n_components: ComponentCount,
    /// Covariance ridge (added to the diagonal): chosen per class from
    /// [`SelectionConfig::ridges`] (`Auto`, the default) or fixed. With `reg_relative` it is
    /// multiplied by the data scale of the class (its mean per-coordinate variance, in m^2).
    pub reg_covar: Ridge,
    /// Shrinkage of every covariance toward the pooled within-class covariance
    /// ([`super::shrink`]): `Auto` (the default) chooses the weight `alpha` together with the
    /// ridge by cross-validation when `reg_covar` is `Auto`, and means no shrinkage when the
    /// ridge is fixed; `Fixed(alpha)` uses that weight. With `reg_covar` `Auto` the components'
    /// heavy tails `(eps, kappa)` are chosen in the same cross-validation (every component
    /// then stored as a narrow and a `kappa` times wider part); a fixed ridge keeps Gaussian
    /// components.
    pub shrinkage: Shrinkage,
    /// Whether the ridge is relative to the data scale (default) or absolute.
    pub reg_relative: bool,
    /// EM tolerance on the mean log-likelihood.
    pub tol: f64,
    /// EM iteration limit.
    pub max_iter: usize,
    /// Seed of the k-means++ initialisation (class `k` uses ChaCha8 stream `k` of this seed)
    /// and of the cross-validation folds.
    pub seed: u64,
    /// Cross-validation settings of the `Auto` choices.
    pub selection: SelectionConfig,
    /// Suffix-tree settings.
    pub vomp: VompConfig,
    /// Sensor parameters stored with the model.
    pub sensor: SensorParams,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            n_components: ComponentCount::Auto,
            reg_covar: Ridge::Auto,
            shrinkage: Shrinkage::Auto,
            reg_relative: true,
            tol: 1e-3,
            max_iter: 100,
            seed: 0,
            selection: SelectionConfig::default(),
            vomp: VompConfig::default(),
            sensor: SensorParams::default(),
        }
    }
}

/// The paper's fixed ridge (relative), for reproductions with a fixed `N_C`.
pub const PAPER_RIDGE: f64 = 1e-6;

impl ModelConfig {
    /// The paper's settings: the scene's fixed `N_C` and the fixed relative ridge 1e-6, no
    /// shrinkage.
    pub fn paper() -> Self {
        ModelConfig {
            n_components: ComponentCount::Paper,
            reg_covar: Ridge::Fixed(PAPER_RIDGE),
            shrinkage: Shrinkage::Fixed(0.0),
            ..ModelConfig::default()
        }
    }

    /// `k` components per class and the paper's fixed ridge, no shrinkage.
    pub fn fixed(k: usize) -> Self {
        ModelConfig {
            n_components: ComponentCount::Fixed(k),
            reg_covar: Ridge::Fixed(PAPER_RIDGE),
            shrinkage: Shrinkage::Fixed(0.0),
            ..ModelConfig::default()
        }
    }
}

/// The paper's components per class for a scene: `atc` 3, `thor` 4, others 1.
pub fn default_components_per_class(scene: &str) -> usize {
    match scene {
        "atc" => 3,
        "thor" => 4,
        _ => 1,
    }
}

/// A fitted homotopic model: scene, class words, VOMP, Gaussian components, sensor.
///
/// Components are stored grouped by class, in class order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HomotopicModel {
    scene: Scene,
    t_len: usize,
    classes: Vec<Word>,
    vomp: Vomp,
    class_prior: Vec<f64>,
    components: Vec<Component>,
    sensor: SensorParams,
    fits: Vec<ClassFit>,
    shrinkage: ShrinkageChoice,
    /// The ground truth's trajectory-free factors ([`super::truth`]), computed on first use.
    #[serde(skip)]
    truth: TruthCache,
}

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
        let fixed_nc = match cfg.n_components {
            ComponentCount::Auto => None,
            ComponentCount::Paper => Some(default_components_per_class(&scene.name)),
            ComponentCount::Fixed(0) => {
                return Err(ModelError::InvalidConfig {
                    field: "n_components",
                    value: "0".into(),
                    reason: "must be >= 1".into(),
                })
            }
            ComponentCount::Fixed(k) => Some(k),
        };
        let fixed_ridge = match cfg.reg_covar {
            Ridge::Auto => None,
            Ridge::Fixed(r) => Some(r),
        };
        // Each component holds a 2T x 2T covariance and its Cholesky factor; EM keeps about two
        // more working copies per component of the class being fitted.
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
        let labels: Vec<Word> = dataset.class_of.iter().map(|&k| dataset.classes[k].clone()).collect();
        let vomp = Vomp::fit(&labels, n_obs, cfg.vomp)?;
        let class_prior = vomp.class_prior(&dataset.classes);

        let d = 2 * t_len;
        let xts: Vec<DMatrix<f64>> = members
            .iter()
            .map(|idx| DMatrix::from_fn(d, idx.len(), |r, c| dataset.trajectories[idx[c]][r / 2][r % 2]))
            .collect();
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
        let fitted: Vec<(GmmFit, ClassSelection)> = xts
            .par_iter()
            .enumerate()
            .map(|(k, xt)| {
                let ridge_scale = ridge_scales[k];
                let label = dataset.classes[k].to_string();
                if let Some(n_c) = fixed_nc {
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
                        n_components: fixed_nc,
                        ridge: fixed_ridge,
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
                let target = pooled.as_ref().map(|m| CovarianceTarget {
                    matrix: m,
                    alpha: shrinkage.alpha,
                });
                let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
                rng.set_stream(k as u64);
                fit_gmm_with_target(xt, &em, target, &mut rng, &label).map(|f| (f, selection))
            })
            .collect::<Result<_, _>>()?;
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
        };
        model.validate()?;
        model.make_symmetric();
        Ok(model)
    }

    /// Assemble a model from given parts (the class prior is computed from `vomp`). Checks
    /// shapes, finiteness, symmetry, positive diagonals and within-class weights.
    pub fn from_parts(
        scene: Scene,
        t_len: usize,
        classes: Vec<Word>,
        vomp: Vomp,
        components: Vec<Component>,
        sensor: SensorParams,
    ) -> Result<HomotopicModel, ModelError> {
        sensor.validate()?;
        let class_prior = vomp.class_prior(&classes);
        let mut model = HomotopicModel {
            scene,
            t_len,
            classes,
            vomp,
            class_prior,
            components,
            sensor,
            fits: Vec::new(),
            shrinkage: ShrinkageChoice::none(0.0),
            truth: TruthCache::default(),
        };
        model.validate()?;
        model.make_symmetric();
        Ok(model)
    }

    /// Make every covariance exactly symmetric, `Sigma_jk = Sigma_kj = (Sigma_jk + Sigma_kj) / 2`
    /// (after [`Self::validate`] has bounded the asymmetry by 1e-9 of the scale), so the belief
    /// may read an entry from whichever of its row or column lies closer in memory.
    pub(crate) fn make_symmetric(&mut self) {
        for c in &mut self.components {
            super::gaussian::symmetrise(&mut c.cov);
        }
    }

    /// Consistency checks shared by construction and loading.
    pub(crate) fn validate(&self) -> Result<(), ModelError> {
        let bad = |reason: String| Err(ModelError::InvalidModel { reason });
        if self.t_len < 2 || self.t_len > MAX_T_LEN {
            return bad(format!("t_len = {}, need 2 ..= {MAX_T_LEN}", self.t_len));
        }
        let d = 2 * self.t_len;
        check_stored_scene(&self.scene).or_else(bad)?;
        self.vomp.check_stored().or_else(bad)?;
        if self.classes.is_empty() {
            return bad("no class".into());
        }
        if self.class_prior.len() != self.classes.len() {
            return bad("class prior and classes differ in length".into());
        }
        if !self.class_prior.iter().all(|p| p.is_finite() && *p >= 0.0) || self.class_prior.iter().sum::<f64>() <= 0.0 {
            return bad(format!("class prior {:?} is not a distribution", self.class_prior));
        }
        for h in &self.classes {
            check_word(h, self.vomp.n_obstacles())?;
        }
        if self.vomp.n_obstacles() != self.scene.n_obstacles() {
            return bad(format!(
                "VOMP alphabet has {} obstacles, scene {} has {}",
                self.vomp.n_obstacles(),
                self.scene.name,
                self.scene.n_obstacles()
            ));
        }
        let mut wsum = vec![0.0; self.classes.len()];
        for (i, c) in self.components.iter().enumerate() {
            if c.class >= self.classes.len() {
                return bad(format!("component {i} has class {} of {}", c.class, self.classes.len()));
            }
            if c.mean.len() != d || c.cov.shape() != (d, d) {
                return bad(format!(
                    "component {i}: mean length {} and covariance {:?}, expected {d} and ({d}, {d})",
                    c.mean.len(),
                    c.cov.shape()
                ));
            }
            if !(c.weight_in_class.is_finite() && c.weight_in_class >= 0.0) {
                return bad(format!("component {i} has weight {}", c.weight_in_class));
            }
            if !c.mean.iter().all(|v| v.is_finite()) || !c.cov.iter().all(|v| v.is_finite()) {
                return bad(format!("component {i} has a non-finite mean or covariance entry"));
            }
            let scale = c.cov.diagonal().amax();
            for j in 0..d {
                if c.cov[(j, j)].is_nan() || c.cov[(j, j)] <= 0.0 {
                    return bad(format!("component {i}: covariance diagonal {j} is {}", c.cov[(j, j)]));
                }
                for k in 0..j {
                    if (c.cov[(j, k)] - c.cov[(k, j)]).abs() > 1e-9 * scale {
                        return bad(format!("component {i}: covariance is not symmetric at ({j}, {k})"));
                    }
                }
            }
            wsum[c.class] += c.weight_in_class;
        }
        for (k, s) in wsum.iter().enumerate() {
            if (s - 1.0).abs() > 1e-9 {
                return bad(format!("within-class weights of class {} sum to {s}", self.classes[k]));
            }
        }
        self.sensor.validate()?;
        Ok(())
    }

    /// The scene (rays are used for the partial signature of the measurements).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Scene name.
    pub fn scene_name(&self) -> &str {
        &self.scene.name
    }

    /// Samples per trajectory `T`.
    pub fn t_len(&self) -> usize {
        self.t_len
    }

    /// Dimension `2T` of the trajectory vector.
    pub fn dim(&self) -> usize {
        2 * self.t_len
    }

    /// Class words.
    pub fn classes(&self) -> &[Word] {
        &self.classes
    }

    /// The fitted suffix tree.
    pub fn vomp(&self) -> &Vomp {
        &self.vomp
    }

    /// `P(h)` normalised over the classes.
    pub fn class_prior(&self) -> &[f64] {
        &self.class_prior
    }

    /// The Gaussian components, grouped by class.
    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// Number of components `K`.
    pub fn n_components(&self) -> usize {
        self.components.len()
    }

    /// Sensor parameters.
    pub fn sensor(&self) -> &SensorParams {
        &self.sensor
    }

    /// The kept ground-truth factors.
    pub(super) fn truth_cache(&self) -> &TruthCache {
        &self.truth
    }

    /// Replace the sensor parameters (validated).
    pub fn set_sensor(&mut self, sensor: SensorParams) -> Result<(), ModelError> {
        sensor.validate()?;
        self.sensor = sensor;
        self.truth = TruthCache::default();
        Ok(())
    }

    /// The covariance shrinkage of the fit (`alpha`, ridge, the criterion's values;
    /// `alpha = 0`, not selected, for models built with `from_parts`).
    pub fn shrinkage(&self) -> &ShrinkageChoice {
        &self.shrinkage
    }

    /// EM diagnostics per class (empty for models built with `from_parts`).
    pub fn fits(&self) -> &[ClassFit] {
        &self.fits
    }

    /// The model selection of every class (`N_C`, ridge, criterion values; empty for models
    /// built with `from_parts`).
    pub fn selection(&self) -> impl Iterator<Item = &ClassSelection> + '_ {
        self.fits.iter().map(|f| &f.selection)
    }

    /// Prior mixture weights `pi_c = P(h_c) w_{c|h_c}` (sum to 1).
    pub fn prior_weights(&self) -> Vec<f64> {
        self.components
            .iter()
            .map(|c| self.class_prior[c.class] * c.weight_in_class)
            .collect()
    }

    /// Indices of the components of class `h`.
    pub fn components_of(&self, h: usize) -> impl Iterator<Item = usize> + '_ {
        self.components
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.class == h)
            .map(|(i, _)| i)
    }

    /// Prior predictive log-likelihood of each trajectory (length `T`),
    /// `ln p(Y) = ln sum_c pi_c N(Y; mu_c, Sigma_c)` (paper eq. 3 with the prior weights
    /// [`Self::prior_weights`]), in nats.
    pub fn log_likelihoods(&self, tracks: &[&[Point]]) -> Result<Vec<f64>, ModelError> {
        let d = self.dim();
        if let Some((i, t)) = tracks.iter().enumerate().find(|(_, t)| t.len() != self.t_len) {
            return Err(ModelError::InconsistentData {
                reason: format!(
                    "trajectory {i} has {} samples, the model has T = {}",
                    t.len(),
                    self.t_len
                ),
            });
        }
        let xt = DMatrix::from_fn(d, tracks.len(), |r, c| tracks[c][r / 2][r % 2]);
        let pi = self.prior_weights();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (c, comp) in self.components.iter().enumerate() {
            if pi[c] <= 0.0 {
                continue;
            }
            let mut lp =
                super::em::log_densities(&xt, &comp.mean, &comp.cov).ok_or_else(|| ModelError::InvalidModel {
                    reason: format!("covariance of component {c} is not positive definite"),
                })?;
            let lw = pi[c].ln();
            for v in &mut lp {
                *v += lw;
            }
            rows.push(lp);
        }
        Ok((0..tracks.len())
            .map(|i| super::gaussian::log_sum_exp(rows.iter().map(|r| r[i])))
            .collect())
    }

    /// Write the model to `path` (see [`super::file`] for the format).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        super::file::save(self, path.as_ref())
    }

    /// Read a model written by [`HomotopicModel::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<HomotopicModel, ModelError> {
        super::file::load(path.as_ref())
    }
}
