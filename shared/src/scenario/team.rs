//! `[[team]]`: who flies, how, and with which brain.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::arena::{Arena, SPAWN_INSET};
use super::error::{ErrorKind, ScenarioError};
use super::source::{S, Source, below, command, finite3, in_range, opt, positive};
use crate::limits::MAX_UAVS_PER_ARENA;

/// Which side a team plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    Pursuer,
    Evader,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Pursuer => "pursuer",
            Role::Evader => "evader",
        }
    }

    /// 0 for pursuers, 1 for the evader (a per-role topic's instance).
    pub fn index(self) -> u32 {
        match self {
            Role::Pursuer => 0,
            Role::Evader => 1,
        }
    }
}

/// How a team's commands drive the rotors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CommandKind {
    /// The paper's velocity action [v_x, v_y, v_z, v_m] through the DSLPID cascade.
    Velocity,
    /// Four rotor speeds in RPM.
    RotorSpeed,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Team {
    pub role: Role,
    pub count: u32,
    pub control: CommandKind,
    /// m/s at |v_m| = 1.
    pub max_speed: f64,
    pub spawn_min: [f64; 3],
    pub spawn_max: [f64; 3],
    /// Initial horizontal speed along the initial heading, drawn uniformly from this range.
    pub initial_speed: [f64; 2],
    pub brain: Brain,
    /// Seconds between the random brain's direction changes.
    pub random_change_s: f64,
    /// An actor team that learns: it explores, and its transitions go to the learner.
    pub learn: bool,
    /// An actor's initial weights (a `.weights` file a learner wrote); zero weights without one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<PathBuf>,
    /// This team's λ of `[learner] action_penalty`, in its place: a residual actor (its action
    /// added to the module's command) wants one, an actor that is the whole command may not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_penalty: Option<f64>,
    /// Another program in the place of the `policy` process of each of the team's agents (its
    /// arguments; the orchestrator appends `--agent N` and the stage arguments), as
    /// `[learner] command` replaces the learner.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
}

/// What drives an agent: a scripted brain or a learned actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Brain {
    /// Holds its position.
    Hover,
    /// Uniform linear motion at its initial velocity, reflecting off the arena's faces.
    Linear,
    /// A seeded random direction every `random_change_s`, reflecting off the faces.
    Random,
    /// Straight at the evader, full speed.
    PurePursuit,
    /// Away from every pursuer (∝ 1/distance) and from the six faces (∝ 1/distance), at full speed.
    PotentialField,
    /// A learned actor network (`[learner]`): trained while its team learns, else run as loaded.
    Actor,
    /// The program that started the run drives the team's agents in their policies' place: the
    /// Python environments of `python/` (`boidspe.make_vec`), which act as an actor would (its
    /// observation and its action, `[learner] action`).
    External,
}

impl Brain {
    /// Whether the agent's action is an actor's (`[learner] action`) rather than a script's.
    pub fn acts_as_actor(self) -> bool {
        matches!(self, Brain::Actor | Brain::External)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTeam {
    pub(super) role: S<Role>,
    pub(super) count: Option<S<u32>>,
    pub(super) control: Option<S<CommandKind>>,
    pub(super) max_speed: Option<S<f64>>,
    pub(super) spawn_min: Option<S<[f64; 3]>>,
    pub(super) spawn_max: Option<S<[f64; 3]>>,
    pub(super) initial_speed: Option<S<[f64; 2]>>,
    pub(super) brain: Option<S<Brain>>,
    pub(super) random_change_s: Option<S<f64>>,
    pub(super) learn: Option<S<bool>>,
    pub(super) weights: Option<S<PathBuf>>,
    pub(super) action_penalty: Option<S<f64>>,
    pub(super) command: Option<S<Vec<String>>>,
}

pub(super) fn validate_team(source: &Source, index: usize, arena: &Arena, raw: RawTeam) -> Result<Team, ScenarioError> {
    let key = |k: &str| format!("team[{index}].{k}");
    let command = command(source, &key("command"), &raw.command)?;
    let count = raw.count.as_ref().map_or(Ok(1), |v| in_range(source, &key("count"), v, 1..=MAX_UAVS_PER_ARENA))?;
    let max_speed = raw.max_speed.as_ref().map_or(Ok(0.5), |v| in_range(source, &key("max_speed"), v, 0.0..=10.0))?;
    let inset = |b: [f64; 3], sign: f64| b.map(|c| c + sign * SPAWN_INSET);
    let spawn_min =
        raw.spawn_min.as_ref().map_or(Ok(inset(arena.bounds_min, 1.0)), |v| finite3(source, &key("spawn_min"), v))?;
    let spawn_max = match &raw.spawn_max {
        Some(v) => {
            below(source, &key("spawn_max"), &spawn_min, v)?;
            finite3(source, &key("spawn_max"), v)?
        }
        None => inset(arena.bounds_max, -1.0),
    };
    let inside =
        |p: &[f64; 3]| p.iter().enumerate().all(|(a, c)| (arena.bounds_min[a]..=arena.bounds_max[a]).contains(c));
    for (name, corner, span) in [("spawn_min", spawn_min, &raw.spawn_min), ("spawn_max", spawn_max, &raw.spawn_max)] {
        if !inside(&corner) {
            return Err(source.error(
                span.as_ref().map(|s| s.span()),
                &key(name),
                ErrorKind::Inconsistent,
                format!("{corner:?} lies outside the arena bounds {:?}..{:?}", arena.bounds_min, arena.bounds_max),
            ));
        }
    }
    let initial_speed = opt(&raw.initial_speed, [0.0, 0.0]);
    if let Some(s) = &raw.initial_speed
        && !(initial_speed[0] >= 0.0 && initial_speed[0] <= initial_speed[1] && initial_speed[1] <= 10.0)
    {
        return Err(source.error(
            Some(s.span()),
            &key("initial_speed"),
            ErrorKind::OutOfRange,
            format!("{initial_speed:?} must be a range [low, high] with 0 ≤ low ≤ high ≤ 10 m/s"),
        ));
    }
    let role = *raw.role.get_ref();
    let default_brain = if role == Role::Pursuer { Brain::PurePursuit } else { Brain::Linear };
    let brain = opt(&raw.brain, default_brain);
    let learn = opt(&raw.learn, brain == Brain::Actor);
    if learn && brain != Brain::Actor {
        return Err(source.error(
            raw.learn.as_ref().map(|l| l.span()),
            &key("learn"),
            ErrorKind::Inconsistent,
            format!("only an actor learns; this team's brain is {brain:?}"),
        ));
    }
    let control = opt(&raw.control, CommandKind::Velocity);
    if brain.acts_as_actor() && control == CommandKind::RotorSpeed {
        return Err(source.error(
            raw.control.as_ref().map(|c| c.span()),
            &key("control"),
            ErrorKind::Inconsistent,
            "an actor's action is the velocity action; rotor-speed teams are scripted".into(),
        ));
    }
    if brain == Brain::External
        && let Some(c) = &raw.command
    {
        return Err(source.error(
            Some(c.span()),
            &key("command"),
            ErrorKind::Inconsistent,
            "an external brain is the program that started the run; it has no policy process to replace".into(),
        ));
    }
    if let Some(w) = &raw.weights
        && brain != Brain::Actor
    {
        return Err(source.error(
            Some(w.span()),
            &key("weights"),
            ErrorKind::Inconsistent,
            "weights load into an actor brain only".into(),
        ));
    }
    let action_penalty = match &raw.action_penalty {
        Some(v) if brain != Brain::Actor => {
            return Err(source.error(
                Some(v.span()),
                &key("action_penalty"),
                ErrorKind::Inconsistent,
                "only an actor's loss has an action penalty".into(),
            ));
        }
        Some(v) => Some(in_range(source, &key("action_penalty"), v, 0.0..=1e6)?),
        None => None,
    };
    Ok(Team {
        role,
        count,
        brain,
        learn,
        weights: raw.weights.map(|w| w.into_inner()),
        action_penalty,
        command,
        random_change_s: raw
            .random_change_s
            .as_ref()
            .map_or(Ok(1.0), |v| positive(source, &key("random_change_s"), v))?,
        control,
        max_speed,
        spawn_min,
        spawn_max,
        initial_speed,
    })
}
