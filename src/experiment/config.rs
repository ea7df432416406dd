//! Settings of a tracking experiment.

use crate::belief::SensorParams;
use crate::gain::GainKind;
use crate::planner::{Motion, Planner, DEFAULT_THRESHOLD};
use crate::Point;

use super::ExperimentError;

/// Settings of [`super::run_episode`] and [`super::run_batch`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentConfig {
    /// The expected gain of the heatcube (homotopic: eqs. 6-8; metric: eq. 14).
    pub gain: GainKind,
    /// The planner over the OPTW nodes.
    pub planner: Planner,
    /// Node threshold as a fraction of the heatcube's maximum (0.8 as in the reference runs).
    pub threshold: f64,
    /// Robot speed and time step (1 m per step).
    pub motion: Motion,
    /// Offset of the robot's start from the pedestrian's first position (the reference's
    /// `(0.01, 0.01)`).
    pub start_offset: Point,
    /// Seed of the experiment: episode `i` of a batch uses [`super::episode_seed`]`(seed, i)`.
    pub seed: u64,
    /// Sensor used instead of the model's, by the belief and by the simulated sensor alike
    /// (`None`: the model's).
    pub sensor: Option<SensorParams>,
    /// Stop after this many replannings (`None`: no limit).
    pub max_replans: Option<usize>,
    /// Planners also run at every replanning, on the same nodes, to compare their returns with
    /// the planner that acts (their plans are recorded, not executed).
    pub compare: Vec<Planner>,
    /// Compute the ground-truth mixture and the metrics that need it (weight KLD, variational
    /// divergence). Costs about as much as the episode itself on ATC.
    pub ground_truth: bool,
    /// Compute the calibration metrics (posterior-predictive coverage, prior predictive
    /// log-likelihood; [`super::calibration`]).
    pub calibration: bool,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        ExperimentConfig {
            gain: GainKind::Homotopic,
            planner: Planner::default(),
            threshold: DEFAULT_THRESHOLD,
            motion: Motion::default(),
            start_offset: [0.01, 0.01],
            seed: 0,
            sensor: None,
            max_replans: None,
            compare: Vec::new(),
            ground_truth: true,
            calibration: true,
        }
    }
}

impl ExperimentConfig {
    /// Check every field.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |field: &'static str, value: String, reason: &str| ExperimentError::InvalidConfig {
            field,
            value,
            reason: reason.to_string(),
        };
        if !(self.threshold.is_finite() && (0.0..=1.0).contains(&self.threshold)) {
            return Err(bad("threshold", self.threshold.to_string(), "must be in [0, 1]"));
        }
        if !(self.start_offset[0].is_finite() && self.start_offset[1].is_finite()) {
            return Err(bad(
                "start_offset",
                format!("{:?}", self.start_offset),
                "must be finite",
            ));
        }
        self.motion
            .validate()
            .map_err(|e| bad("motion", format!("{:?}", self.motion), &e.to_string()))?;
        for (i, p) in std::iter::once(&self.planner).chain(&self.compare).enumerate() {
            if let Planner::Mcts(c) = p {
                c.validate().map_err(|e| {
                    bad(
                        if i == 0 { "planner" } else { "compare" },
                        format!("{c:?}"),
                        &e.to_string(),
                    )
                })?;
            }
        }
        if let Some(s) = &self.sensor {
            s.validate()
                .map_err(|e| bad("sensor", format!("{s:?}"), &e.to_string()))?;
        }
        Ok(())
    }
}
