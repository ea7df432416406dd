//! The homotopic prediction model (paper eq. 3 with the VOMP class prior of section 4 of the
//! specification): per class word `h`, `N_C` full-covariance Gaussian components over the
//! interleaved trajectory vector `Y = (x_0, y_0, x_1, y_1, ..., x_{T-1}, y_{T-1})` in `R^{2T}`,
//!
//! `p(Y) = sum_h P(h) sum_{c in h} w_{c|h} N(Y; mu_c, Sigma_c)`,
//!
//! with `P(h)` the VOMP probability of the class word normalised over the classes and the
//! within-class weights `w_{c|h}` summing to 1 per class. The prior mixture weight of component
//! `c` is therefore `pi_c = P(h_c) w_{c|h_c}` ([`HomotopicModel::prior_weights`]).
//!
//! The fit from a dataset is in `fit.rs`, the file format in [`super::file`].

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::conditioning::MarginalPieces;
use super::em::DensityFactor;
use super::memo::Memo;
use super::select::{ClassSelection, ComponentCount, Ridge, SelectionConfig};
use super::sensor::SensorParams;
use super::shrink::{Shrinkage, ShrinkageChoice};
use super::truth_factors::{TruthCache, TruthFactors};
use super::vomp::{check_word, Vomp, VompConfig};
use super::ModelError;
use crate::{Point, Scene, Word};

pub use super::component::Component;
pub use crate::data::MAX_T_LEN;

mod fit;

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
    /// The prior covariances' factors of [`Self::log_likelihoods`] (`None`: not positive
    /// definite), computed on first use.
    #[serde(skip)]
    densities: Memo<[Option<DensityFactor>]>,
}

impl HomotopicModel {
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
            densities: Memo::default(),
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
        self.truth = TruthCache::default();
        self.densities = Memo::default();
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

    /// The ground truth's trajectory-free factors ([`super::truth`]), computed on first use.
    pub(super) fn truth_factors(&self) -> &TruthFactors {
        self.truth.factors(&self.components, &self.sensor, self.t_len)
    }

    /// The ground truth's all-times marginal pieces, computed on first use.
    pub(super) fn truth_marginals(&self) -> &[MarginalPieces] {
        self.truth.marginals(&self.components, &self.sensor, self.t_len)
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
        let factors = self
            .densities
            .get_or_init(|| self.components.iter().map(|c| DensityFactor::new(&c.cov)).collect());
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (c, comp) in self.components.iter().enumerate() {
            if pi[c] <= 0.0 {
                continue;
            }
            let mut lp = factors[c]
                .as_ref()
                .and_then(|f| f.log_densities(&xt, &comp.mean))
                .ok_or_else(|| ModelError::InvalidModel {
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
}
