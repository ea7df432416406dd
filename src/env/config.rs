//! Configuration of the tracking environment.

use serde::{Deserialize, Serialize};

use super::EnvError;
use crate::gain::{GainKind, SensorModel};

/// Which realised information gain the reward is: the realised counterpart of a gain kind
/// (docs/DESIGN.md sections 8.4 and 10.2), so the list of reward modes is the list of gain kinds.
///
/// * homotopic: `KL(b_new || b_old)` of the homotopic class belief (eqs. 6-8, realised);
/// * metric: growth of `sum_c w_c 1/2 ln det(Sigma_c,OO + R_O) / det(R_O)` (eq. 14, realised);
/// * hybrid(lambda): the homotopic reward plus `lambda` times the metric one;
/// * gated(lambda): the hybrid reward while a crossing can still change the class belief, the
///   homotopic one once the class is settled;
/// * trajectory(mu, c): the homotopic reward plus `mu` times the growth of `sum_c w_c D_c`, the
///   reduction of the trajectory's mean squared error under component c (section 8.6); the
///   planner's cost `c` is not charged, `measurement_cost` is.
pub type RewardMode = GainKind;

/// Parse a reward mode (a gain kind name); the error names the field.
pub fn parse_reward_mode(s: &str) -> Result<RewardMode, EnvError> {
    s.parse().map_err(|e: crate::gain::GainError| EnvError::InvalidConfig {
        field: "reward_mode",
        value: format!("{s:?}"),
        reason: e.to_string(),
    })
}

/// How actions are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum ActionMode {
    /// `Discrete(18)`: 9 moves (stay, 8 headings at full speed) x {move only, move and sense}.
    #[default]
    Discrete,
    /// `Box(-1, 1, (3,))`: velocity (2, times the robot speed, norm capped at 1) and a sense
    /// logit (sense when > 0).
    Continuous,
}

impl std::str::FromStr for ActionMode {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self, EnvError> {
        match s {
            "discrete" => Ok(ActionMode::Discrete),
            "continuous" => Ok(ActionMode::Continuous),
            other => Err(EnvError::InvalidConfig {
                field: "action_mode",
                value: format!("{other:?}"),
                reason: "expected \"discrete\" or \"continuous\"".into(),
            }),
        }
    }
}

/// Configuration of a [`super::TrackingEnv`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvConfig {
    /// Realised reward.
    pub reward_mode: RewardMode,
    /// Subtracted from the reward of every sensing action (>= 0; 0 in the paper's setting).
    pub measurement_cost: f64,
    /// Action encoding.
    pub action_mode: ActionMode,
    /// Robot speed, metres per time step (the paper: 1).
    pub robot_speed: f64,
    /// The simulated sensor (detection `A exp(-d^2 / 2 r^2)` or a hard disc, noise `R(d)`).
    pub sensor: SensorModel,
    /// Robot start relative to the pedestrian's first position (the reference: (0.01, 0.01)).
    pub start_offset: [f64; 2],
    /// Include the next-step expected-gain map in the observation.
    pub gain_map: bool,
    /// Include the planner's node maps (`node_value`, `node_wait`, [`super::nodes`]) in the
    /// observation.
    #[serde(default)]
    pub node_map: bool,
    /// How the class-indexed observation fields are laid out ([`super::ClassView`]).
    #[serde(default)]
    pub class_view: super::ClassView,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            reward_mode: RewardMode::Homotopic,
            measurement_cost: 0.0,
            action_mode: ActionMode::Discrete,
            robot_speed: 1.0,
            sensor: SensorModel::default(),
            start_offset: [0.01, 0.01],
            gain_map: true,
            node_map: false,
            class_view: super::ClassView::Index,
        }
    }
}

fn bad(field: &'static str, value: f64, reason: &str) -> EnvError {
    EnvError::InvalidConfig {
        field,
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl EnvConfig {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), EnvError> {
        if !(0.0..=crate::gain::MetricWeight::MAX).contains(&self.measurement_cost) {
            return Err(bad(
                "measurement_cost",
                self.measurement_cost,
                "must be a finite number in [0, 1e12]",
            ));
        }
        if !(self.robot_speed.is_finite() && self.robot_speed > 0.0) {
            return Err(bad("robot_speed", self.robot_speed, "must be finite and > 0"));
        }
        if let Err(e) = self.sensor.validate() {
            return Err(EnvError::InvalidConfig {
                field: "sensor",
                value: format!("{:?}", self.sensor),
                reason: e.to_string(),
            });
        }
        for v in self.start_offset {
            if !v.is_finite() {
                return Err(bad("start_offset", v, "must be finite"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_validate() {
        assert_eq!(parse_reward_mode("metric").unwrap(), RewardMode::Metric);
        assert_eq!(
            parse_reward_mode("hybrid:0.5").unwrap(),
            RewardMode::Hybrid(crate::gain::MetricWeight::new(0.5).unwrap())
        );
        let e = parse_reward_mode("kl").unwrap_err().to_string();
        assert!(e.contains("reward_mode = \"kl\""), "{e}");
        assert_eq!("continuous".parse::<ActionMode>().unwrap(), ActionMode::Continuous);
        assert!(EnvConfig::default().validate().is_ok());
        let c = EnvConfig {
            measurement_cost: -1.0,
            ..EnvConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(EnvError::InvalidConfig {
                field: "measurement_cost",
                ..
            })
        ));
    }
}
