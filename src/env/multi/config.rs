//! Configuration of the multi-robot, multi-target env.

use super::super::EnvError;

/// How the measurement gains are paid to the robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RewardSharing {
    /// Every robot receives the team reward: the sum over robots of their own rewards.
    #[default]
    Team,
    /// Each robot receives its own reward: the realised gains of its measurements (of every
    /// target) minus the measurement cost if it sensed.
    PerAgent,
}

impl std::str::FromStr for RewardSharing {
    type Err = EnvError;
    fn from_str(s: &str) -> Result<Self, EnvError> {
        match s {
            "team" => Ok(RewardSharing::Team),
            "agent" => Ok(RewardSharing::PerAgent),
            other => Err(EnvError::InvalidConfig {
                field: "reward",
                value: format!("{other:?}"),
                reason: "expected \"team\" or \"agent\"".into(),
            }),
        }
    }
}

/// Robots of the team by default.
pub const DEFAULT_ROBOTS: usize = 2;

/// Pedestrians tracked at once by default.
pub const DEFAULT_TARGETS: usize = 3;

/// Largest number of robots (each robot's sensing stream is keyed by its index).
pub const MAX_ROBOTS: usize = 64;

/// The multi-env's own settings (the single env's [`crate::env::EnvConfig`] gives the rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MultiConfig {
    /// Robots, `1 ..= MAX_ROBOTS`.
    pub n_robots: usize,
    /// Pedestrians replayed at once, `1 ..=` the split's trajectories.
    pub n_targets: usize,
    /// Team or per-agent rewards.
    pub reward: RewardSharing,
}

impl MultiConfig {
    /// Check the counts against a split of `n_trajectories`; the error names the field.
    pub fn validate(&self, n_trajectories: usize) -> Result<(), EnvError> {
        if !(1..=MAX_ROBOTS).contains(&self.n_robots) {
            return Err(EnvError::InvalidConfig {
                field: "n_robots",
                value: self.n_robots.to_string(),
                reason: format!("must be in 1..={MAX_ROBOTS}"),
            });
        }
        if self.n_targets == 0 || self.n_targets > n_trajectories {
            return Err(EnvError::InvalidConfig {
                field: "n_targets",
                value: self.n_targets.to_string(),
                reason: format!("must be in 1..={n_trajectories} (the trajectories of the split)"),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_checked_and_named() {
        let ok = MultiConfig {
            n_robots: 2,
            n_targets: 3,
            reward: RewardSharing::Team,
        };
        assert!(ok.validate(3).is_ok());
        let e = MultiConfig { n_robots: 0, ..ok }.validate(3).unwrap_err().to_string();
        assert!(e.contains("n_robots = 0"), "{e}");
        let e = MultiConfig { n_targets: 4, ..ok }.validate(3).unwrap_err().to_string();
        assert!(e.contains("n_targets = 4") && e.contains("1..=3"), "{e}");
        assert_eq!("agent".parse::<RewardSharing>().unwrap(), RewardSharing::PerAgent);
        assert!("all"
            .parse::<RewardSharing>()
            .unwrap_err()
            .to_string()
            .contains("reward"));
    }
}
