//! The seam between the learner process and its algorithm: anything that trains an actor from
//! batches of transitions, exports its weights in the flat format, and saves and loads itself.
//! `[learner] algorithm` picks the implementation ([`crate::build`]); `tests/conformance.rs`
//! holds every implementation to the same contract.

use std::path::Path;

use boidspe_shared::actor::ActorLayout;

use crate::config::AlgorithmKind;
use crate::replay::Batch;

/// What one update reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrainStats {
    pub critic_loss: f32,
    /// `None` on updates that leave the actor alone (TD3's delayed updates).
    pub actor_loss: Option<f32>,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot {what} {path}: {detail}")]
    Io { what: &'static str, path: String, detail: String },
    #[error("checkpoint {path} is not of this algorithm and layout: {detail}")]
    Mismatch { path: String, detail: String },
}

pub trait Algorithm: Send {
    fn kind(&self) -> AlgorithmKind;

    fn layout(&self) -> ActorLayout;

    /// One gradient update on `batch`.
    fn train(&mut self, batch: &Batch) -> TrainStats;

    /// Updates done so far (restored by [`Algorithm::load`]).
    fn updates(&self) -> u64;

    /// The actor's actions for `rows` observations, through burn: the reference that the flat
    /// forward pass of the policy process is checked against.
    fn act(&self, obs: &[f32], rows: usize) -> Vec<f32>;

    /// The actor's weights in the flat format (`boidspe_shared::actor`), into `out`.
    fn export_actor(&self, out: &mut Vec<f32>);

    /// Writes networks, target networks, optimiser states and counters into `dir`.
    fn save(&self, dir: &Path) -> Result<(), CheckpointError>;

    /// Restores what [`Algorithm::save`] wrote; training then goes on exactly as it would have.
    fn load(&mut self, dir: &Path) -> Result<(), CheckpointError>;
}
