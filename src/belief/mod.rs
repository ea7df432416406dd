//! The homotopic belief: the prediction model of the paper (VOMP class prior and homotopic
//! Gaussian mixture, eqs. 1 and 3), the sensor model (eqs. 2, 9, 10) and the online posterior
//! (eqs. 4-5, 11-12).
//!
//! * [`vomp`]: probabilistic suffix tree over signature letters, `P(h)`, `p(h | rho)`.
//! * [`em`]: EM for full-covariance Gaussian mixtures (the per-class fit).
//! * [`component`]: [`Component`], one Gaussian of the mixture.
//! * [`model`]: [`HomotopicModel`], fitted from a [`crate::data::Dataset`], saved to files
//!   ([`mod@file`]).
//! * [`select`]: per-class choice of the number of components and the ridge by
//!   cross-validated held-out log-likelihood.
//! * [`shrink`]: shrinkage of the covariances toward the pooled within-class covariance,
//!   chosen by the same criterion.
//! * [`sensor`]: detection probability, component-wise `gamma_c`, noise `R(d)`.
//! * [`posterior`]: [`Belief`], exact Gaussian conditioning on the detections with weights
//!   recomputed from all evidence (the conditioning maths of one component in
//!   `conditioning.rs`).
//! * [`truth`]: the ground-truth mixture of the evaluation, [`ground_truth_belief`] (its
//!   trajectory-free factors, kept by the model, in `truth_factors.rs`).

pub mod cache;
pub mod component;
mod conditioning;
pub mod em;
mod error;
pub mod file;
pub mod gaussian;
mod memo;
pub mod model;
pub mod posterior;
pub mod select;
pub mod sensor;
pub mod shrink;
pub mod truth;
mod truth_factors;
pub mod view;
pub mod vomp;

pub use component::Component;
pub use error::{BeliefError, ModelError};
pub use model::{default_components_per_class, ClassFit, HomotopicModel, ModelConfig, PAPER_RIDGE};
pub use posterior::{Belief, ComponentMarginals, UpdateInfo, WeightTerms};
pub use select::{Candidate, ClassSelection, ComponentCount, Ridge, SelectionConfig, SelectionMethod};
pub use sensor::{simulate_measurement, DetectionModel, Measurement, SensorParams};
pub use shrink::{Shrinkage, ShrinkageCandidate, ShrinkageChoice};
pub use truth::{ground_truth_belief, ground_truth_belief_with_marginals};
pub use view::MixtureView;
pub use vomp::{compatible_mass, homotopic_belief, homotopic_belief_into, is_compatible, Vomp, VompConfig};
