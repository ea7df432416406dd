//! The homotopic belief: the prediction model of the paper (VOMP class prior and homotopic
//! Gaussian mixture, eqs. 1 and 3), the sensor model (eqs. 2, 9, 10) and the online posterior
//! (eqs. 4-5, 11-12).
//!
//! * [`vomp`]: probabilistic suffix tree over signature letters, `P(h)`, `p(h | rho)`.
//! * [`em`]: EM for full-covariance Gaussian mixtures (the per-class fit).
//! * [`model`]: [`HomotopicModel`], fitted from a [`crate::data::Dataset`], saved to files
//!   ([`file`]).
//! * [`sensor`]: detection probability, component-wise `gamma_c`, noise `R(d)`.
//! * [`posterior`]: [`Belief`], exact Gaussian conditioning on the detections with weights
//!   recomputed from all evidence.

pub mod cache;
pub mod em;
mod error;
pub mod file;
pub mod gaussian;
pub mod model;
pub mod posterior;
pub mod sensor;
pub mod vomp;

pub use error::{BeliefError, ModelError};
pub use model::{default_components_per_class, ClassFit, Component, HomotopicModel, ModelConfig};
pub use posterior::{Belief, ComponentMarginals, Measurement, UpdateInfo, WeightTerms};
pub use sensor::{DetectionModel, SensorParams};
pub use vomp::{compatible_mass, homotopic_belief, is_compatible, Vomp, VompConfig};
