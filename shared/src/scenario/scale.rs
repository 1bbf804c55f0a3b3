//! `[scale]`: several rollout pipelines feeding one learner.

use serde::{Deserialize, Serialize};

use super::error::{ErrorKind, ScenarioError};
use super::learner::{LearnMode, Learner};
use super::run::Run;
use super::source::{S, Source, in_range};
use crate::limits::MAX_PIPELINES;

/// `[scale]`: rollout pipelines (physics, controller and policies each) feeding the one learner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scale {
    /// Each runs `arena.count` arenas of its own: pipeline p holds the global arenas
    /// p·count … (p+1)·count − 1, and plays its share of `[run] episodes`.
    pub pipelines: u32,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScale {
    pub(super) pipelines: Option<S<u32>>,
}

pub(super) fn validate_scale(
    source: &Source,
    raw: RawScale,
    run: &Run,
    learner: &Learner,
    self_play: bool,
) -> Result<Scale, ScenarioError> {
    let pipelines =
        raw.pipelines.as_ref().map_or(Ok(1), |v| in_range(source, "scale.pipelines", v, 1..=MAX_PIPELINES))?;
    let span = raw.pipelines.as_ref().map(|v| v.span());
    if pipelines > 1 && !learner.command.is_empty() {
        return Err(source.error(
            span,
            "scale.pipelines",
            ErrorKind::Inconsistent,
            "`[learner] command` speaks docs/learner-protocol.md, which has one pipeline's services".into(),
        ));
    }
    if pipelines > 1 && self_play && learner.mode == LearnMode::Deterministic {
        return Err(source.error(
            span,
            "scale.pipelines",
            ErrorKind::Inconsistent,
            "deterministic self-play needs one pipeline: several deliver their episodes to the phase gate in the order they arrive (or set `[learner] mode = \"throughput\"`)".into(),
        ));
    }
    if run.episodes < pipelines {
        return Err(source.error(
            span,
            "scale.pipelines",
            ErrorKind::Inconsistent,
            format!("{pipelines} pipelines cannot share {} episodes", run.episodes),
        ));
    }
    Ok(Scale { pipelines })
}
