//! Several robots tracking several pedestrians at once, on the single env's pieces.
//!
//! * [`config`]: [`MultiConfig`] (counts, [`RewardSharing`]).
//! * [`layout`]: the per-robot observation ([`MultiLayout`]).
//! * [`mod@env`]: [`MultiEnv`], the state machine, and [`MultiShared`].
//! * [`batch`]: [`MultiBatch`], many multi envs stepped in parallel.
//! * [`plan`]: the team reference policy (sequential allocation on the joint heatcube).
//!
//! Each target is a [`crate::env::target_belief::TargetBelief`] (belief, realised gain, gain map), the
//! actions and the workspace are the single env's, and the measurements come from
//! [`crate::belief::simulate_measurement`] with one seed per (robot, target).

pub mod batch;
pub mod config;
pub mod env;
pub mod layout;
pub mod plan;

pub use batch::MultiBatch;
pub use config::{MultiConfig, RewardSharing, DEFAULT_ROBOTS, DEFAULT_TARGETS, MAX_ROBOTS};
pub use env::{MultiEnv, MultiShared};
pub use layout::MultiLayout;
pub use plan::LATER_ROBOT_FLOOR;
pub use plan::{detection_probability, plan_team, plan_team_keep, KEEP_FLOOR, UNSEEN_WEIGHT};
