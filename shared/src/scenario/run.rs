//! `[run]`: the episode budget, recording, stall detection and evaluation.

use serde::{Deserialize, Serialize};

use super::error::ScenarioError;
use super::source::{S, Source, in_range, opt};

/// What `orchestrator up` does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// Episodes to finish, all arenas together; physics stops after the last.
    pub episodes: u32,
    /// Write the per-tick trajectory recording.
    pub record: bool,
    /// Seconds without progress after which the run counts as hung.
    pub stall_timeout_s: f64,
    /// Input polls (each followed by a yield) before a stage blocks; 0 always blocks.
    pub poll_spins: u32,
    /// After a learning run, `up` evaluates what was learned: this many trials of this many
    /// episodes (the paper's protocol is 5 × 20).
    pub eval_trials: u32,
    pub eval_episodes: u32,
    /// Physics holds the next frame, at every tick where an episode ends, until the orchestrator
    /// has taken that tick's episodes: the orchestrator can then stop the run at exactly that tick
    /// (self-play's phase switches in deterministic mode). One round trip per finished episode.
    pub await_episodes: bool,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRun {
    pub(super) episodes: Option<S<u32>>,
    pub(super) record: Option<S<bool>>,
    pub(super) stall_timeout_s: Option<S<f64>>,
    pub(super) poll_spins: Option<S<u32>>,
    pub(super) eval_trials: Option<S<u32>>,
    pub(super) eval_episodes: Option<S<u32>>,
    pub(super) await_episodes: Option<S<bool>>,
}

pub(super) fn validate_run(source: &Source, raw: RawRun) -> Result<Run, ScenarioError> {
    Ok(Run {
        episodes: raw.episodes.as_ref().map_or(Ok(10), |v| in_range(source, "run.episodes", v, 1..=10_000_000))?,
        record: opt(&raw.record, true),
        stall_timeout_s: raw
            .stall_timeout_s
            .as_ref()
            .map_or(Ok(10.0), |v| in_range(source, "run.stall_timeout_s", v, 0.5..=3600.0))?,
        poll_spins: raw
            .poll_spins
            .as_ref()
            .map_or(Ok(DEFAULT_POLL_SPINS), |v| in_range(source, "run.poll_spins", v, 0..=1_000_000))?,
        eval_trials: raw.eval_trials.as_ref().map_or(Ok(5), |v| in_range(source, "run.eval_trials", v, 1..=1_000))?,
        eval_episodes: raw
            .eval_episodes
            .as_ref()
            .map_or(Ok(20), |v| in_range(source, "run.eval_episodes", v, 1..=100_000))?,
        await_episodes: opt(&raw.await_episodes, false),
    })
}

/// Input polls before a stage blocks (measurements: `stage::StageLinks::serve`).
pub const DEFAULT_POLL_SPINS: u32 = 200;
