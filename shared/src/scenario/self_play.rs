//! `[self_play]`: the paper's phase machine and its gates.

use serde::{Deserialize, Serialize};

use super::arena::Arena;
use super::episode::{Target, check_target};
use super::error::{ErrorKind, ScenarioError};
use super::learner::Learner;
use super::source::{S, Source, in_range, opt};
use super::team::{Brain, Team};

/// How a self-play gate counts its successes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GateForm {
    /// `successes` episodes in a row.
    Consecutive,
    /// `successes` of the last `window` episodes.
    Window,
}

/// Which of its pool the frozen side plays in a phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Opponent {
    /// Its latest actor (the paper's self-play).
    Latest,
    /// One of its last `opponent_window` snapshots, uniformly at random.
    Uniform,
    /// One of its last `opponent_window` snapshots, drawn with weight (1 − x)², x the learning
    /// side's win rate against it in a short evaluation at the phase's start (prioritised
    /// fictitious self-play).
    Prioritized,
}

/// `[self_play]`: the paper's Sec. 3.4. The run alternates which side learns (the other is
/// frozen): the evader learns to reach `goal`, then the pursuers learn to capture it, then the
/// evader learns to escape into `safe_area`, and the last two alternate until `steps` are spent.
/// A phase passes its gate after `successes` (consecutive, or of the last `window` episodes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SelfPlay {
    /// Environment steps (ticks × arenas) of the whole run.
    pub steps: u64,
    pub gate: GateForm,
    pub successes: u32,
    /// Episodes the `window` gate looks back over (`successes` for a consecutive gate).
    pub window: u32,
    pub goal: Target,
    pub safe_area: Target,
    pub opponent: Opponent,
    /// The snapshots of the frozen side that `uniform` and `prioritized` draw from: its last this
    /// many.
    pub opponent_window: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSelfPlay {
    pub(super) steps: S<u64>,
    pub(super) gate: Option<S<GateForm>>,
    pub(super) successes: Option<S<u32>>,
    pub(super) window: Option<S<u32>>,
    pub(super) goal: S<Target>,
    pub(super) safe_area: S<Target>,
    pub(super) opponent: Option<S<Opponent>>,
    pub(super) opponent_window: Option<S<u32>>,
}

pub(super) fn validate_self_play(
    source: &Source,
    raw: S<RawSelfPlay>,
    arena: &Arena,
    teams: &[Team],
    learner: &Learner,
) -> Result<SelfPlay, ScenarioError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let key = |k: &str| format!("self_play.{k}");
    if let Some(t) = teams.iter().position(|t| t.brain != Brain::Actor) {
        return Err(source.error(
            Some(span),
            &format!("team[{t}].brain"),
            ErrorKind::Inconsistent,
            format!(
                "in self-play both sides learn in turn: every team needs brain = \"actor\" (team {t} is {:?})",
                teams[t].brain
            ),
        ));
    }
    if !learner.command.is_empty() {
        return Err(source.error(
            Some(span),
            "learner.command",
            ErrorKind::Inconsistent,
            "self-play resumes the built-in learner from its checkpoint at every phase switch; `[learner] command` cannot".into(),
        ));
    }
    let steps = in_range(source, &key("steps"), &raw.steps, 1..=u64::MAX / 2)?;
    let gate = opt(&raw.gate, GateForm::Window);
    let successes = raw.successes.as_ref().map_or(Ok(5), |v| in_range(source, &key("successes"), v, 1..=100_000))?;
    let window = match (gate, &raw.window) {
        (GateForm::Consecutive, Some(w)) => {
            return Err(source.error(
                Some(w.span()),
                &key("window"),
                ErrorKind::Inconsistent,
                "a consecutive gate has no window".into(),
            ));
        }
        (GateForm::Consecutive, None) => successes,
        (GateForm::Window, w) => {
            let window = w.as_ref().map_or(Ok(successes * 2), |v| in_range(source, &key("window"), v, 1..=100_000))?;
            if window < successes {
                return Err(source.error(
                    w.as_ref().map(|v| v.span()),
                    &key("window"),
                    ErrorKind::Inconsistent,
                    format!("{successes} successes cannot fit in a window of {window} episodes"),
                ));
            }
            window
        }
    };
    for (name, t) in [("goal", &raw.goal), ("safe_area", &raw.safe_area)] {
        check_target(source, &key(name), Some(t.span()), t.get_ref(), arena)?;
    }
    let opponent = opt(&raw.opponent, Opponent::Latest);
    let opponent_window =
        raw.opponent_window.as_ref().map_or(Ok(5), |v| in_range(source, &key("opponent_window"), v, 1..=1000))?;
    Ok(SelfPlay {
        steps,
        gate,
        successes,
        window,
        goal: raw.goal.into_inner(),
        safe_area: raw.safe_area.into_inner(),
        opponent,
        opponent_window,
    })
}
