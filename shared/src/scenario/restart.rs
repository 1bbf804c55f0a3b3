//! `[restart]`: what a process failure does to a run.

use serde::{Deserialize, Serialize};

use super::error::ScenarioError;
use super::source::{S, Source, in_range, opt};

/// What the orchestrator does when a process of the run fails (exits, is killed, or hangs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// The run ends with exit 1, naming the process.
    Never,
    /// The pipeline restarts from the last episode boundary (see `Restart`), up to the limit.
    OnFailure,
}

/// Restart policy per process kind, and how many restarts a run may take in all.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Restart {
    pub physics: RestartPolicy,
    pub controller: RestartPolicy,
    /// Every policy process.
    pub policy: RestartPolicy,
    pub learner: RestartPolicy,
    /// Restarts over the whole run, all processes together; one more failure ends it.
    pub limit: u32,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRestart {
    pub(super) physics: Option<S<RestartPolicy>>,
    pub(super) controller: Option<S<RestartPolicy>>,
    pub(super) policy: Option<S<RestartPolicy>>,
    pub(super) learner: Option<S<RestartPolicy>>,
    pub(super) limit: Option<S<u32>>,
}

pub(super) fn validate_restart(source: &Source, raw: RawRestart) -> Result<Restart, ScenarioError> {
    Ok(Restart {
        physics: opt(&raw.physics, RestartPolicy::Never),
        controller: opt(&raw.controller, RestartPolicy::Never),
        policy: opt(&raw.policy, RestartPolicy::Never),
        learner: opt(&raw.learner, RestartPolicy::Never),
        limit: raw.limit.as_ref().map_or(Ok(3), |v| in_range(source, "restart.limit", v, 0..=1_000))?,
    })
}
