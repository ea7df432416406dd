//! What the envs of a batch share ([`EnvShared`]): configuration, scene, prior belief, the
//! split's trajectories, the observation layout and workspace, and the lazily computed
//! ground-truth weights of each trajectory. The single, batch and multi envs read it.

use std::sync::{Arc, OnceLock};

use nalgebra::Vector2;

use super::action::Workspace;
use super::obs::{Normaliser, ObsLayout};
use super::{EnvConfig, EnvError, Posterior};
use crate::data::Dataset;
use crate::gain::GainKind;
use crate::scene::Scene;

/// Everything the envs of a batch share: configuration, scene, prior belief, trajectories.
#[derive(Debug)]
pub struct EnvShared<B: Posterior> {
    /// Configuration.
    pub config: EnvConfig,
    /// The scene.
    pub scene: Arc<Scene>,
    /// The prior belief (a fresh belief of the model).
    pub prior: B,
    /// The trajectories of the split.
    pub data: Arc<Dataset>,
    /// Observation layout.
    pub layout: ObsLayout,
    /// The box the robot moves in.
    pub workspace: Workspace,
    /// Position normaliser (of the workspace box).
    pub norm: Normaliser,
    /// Active sensing cells (grid indices) and their locations.
    pub cells: Vec<usize>,
    /// Locations of `cells`.
    pub points: Vec<Vector2<f64>>,
    /// Class words as the paper prints them, in class order.
    pub class_names: Vec<String>,
    ground_truth: Vec<OnceLock<Vec<f64>>>,
}

impl<B: Posterior> EnvShared<B> {
    /// Check and assemble; `data` must hold at least one trajectory of the model's length.
    pub fn new(config: EnvConfig, scene: Arc<Scene>, prior: B, data: Arc<Dataset>) -> Result<Self, EnvError> {
        config.validate()?;
        let t_len = prior.t_len();
        if t_len < 2 {
            return Err(EnvError::DatasetMismatch(format!(
                "the model has T = {t_len}, need T >= 2"
            )));
        }
        if data.is_empty() {
            return Err(EnvError::DatasetMismatch("the split has no trajectory".into()));
        }
        if let Some((i, tr)) = data.trajectories.iter().enumerate().find(|(_, tr)| tr.len() != t_len) {
            return Err(EnvError::DatasetMismatch(format!(
                "trajectory {i} has {} points, the model has T = {t_len}",
                tr.len()
            )));
        }
        if data.scene != scene.name {
            return Err(EnvError::DatasetMismatch(format!(
                "the split is of scene {:?}, the model of {:?}",
                data.scene, scene.name
            )));
        }
        let gain_cells = if config.gain_map { scene.grid.len() } else { 0 };
        let node_cells = if config.node_map { scene.grid.len() } else { 0 };
        let layout = ObsLayout::new(
            prior.classes().len(),
            prior.n_components(),
            gain_cells,
            node_cells,
            config.class_view,
        );
        let workspace = Workspace::of_scene(&scene);
        let norm = Normaliser::from_bounds(workspace.bounds());
        let cells = scene.grid.active();
        let points = cells
            .iter()
            .map(|&i| {
                let p = scene.grid.point(i);
                Vector2::new(p[0], p[1])
            })
            .collect();
        let class_names = prior.classes().iter().map(|w| w.to_string()).collect();
        let ground_truth = (0..data.len()).map(|_| OnceLock::new()).collect();
        Ok(EnvShared {
            ground_truth,
            config,
            scene,
            prior,
            data,
            layout,
            workspace,
            norm,
            cells,
            points,
            class_names,
        })
    }

    /// Trajectory length T.
    pub fn t_len(&self) -> usize {
        self.prior.t_len()
    }

    /// Component weights of the ground-truth mixture of trajectory `i` (computed once, then
    /// cached; see [`Posterior::ground_truth_weights`]).
    pub fn ground_truth_weights(&self, i: usize) -> &[f64] {
        self.ground_truth[i].get_or_init(|| self.prior.ground_truth_weights(&self.data.trajectories[i]))
    }

    /// Compute the ground-truth weights of every trajectory now (in parallel), so that no
    /// episode end pays for its trajectory's first evaluation (T belief updates, about 5 ms
    /// on ATC).
    pub fn prepare_ground_truth(&self) {
        use rayon::prelude::*;
        (0..self.data.len()).into_par_iter().for_each(|i| {
            self.ground_truth_weights(i);
        });
    }

    /// The gain kind that matches the reward mode (the reward is its realised counterpart).
    pub fn gain_kind(&self) -> GainKind {
        self.config.reward_mode
    }
}
