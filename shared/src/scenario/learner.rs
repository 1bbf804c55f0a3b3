//! `[learner]`: the algorithm, its networks, exploration and updates.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::error::{ErrorKind, ScenarioError};
use super::source::{S, Source, command, in_range, opt};
use crate::limits::TRANSITION_DEPTH;

/// How the learner meets the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LearnMode {
    /// Every `sync_ticks` ticks the policies wait for the weights made by `updates_per_sync`
    /// updates on everything up to that tick: one seed, one result, bit for bit.
    Deterministic,
    /// The learner trains without pause; policies take new weights whenever they arrive.
    Throughput,
}

/// What a learned actor's outputs mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionSpace {
    /// a ∈ [−1, 1]³, the velocity max_speed · a with its length capped at max_speed: every output
    /// moves the flown velocity from the start (ours; the policy turns it into the paper's four
    /// numbers before it leaves, so the controller and physics see what they always do).
    Velocity,
    /// The paper's [v_x, v_y, v_z, v_m] ∈ [−1, 1]⁴, max_speed · |v_m| · v/‖v‖ (Sec. 3.5).
    Paper,
}

impl ActionSpace {
    /// Outputs of the actor.
    pub fn dim(self) -> u32 {
        match self {
            Self::Velocity => 3,
            Self::Paper => 4,
        }
    }
}

/// Exploration noise added to a learning actor's action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Exploration {
    /// Independent N(0, σ²) per component and tick.
    Gaussian,
    /// Ornstein–Uhlenbeck: dx = −θx + σ N(0, 1) per tick, reset each episode.
    Ou,
}

/// `[learner]`: the algorithm and its hyper-parameters (defaults: the published ones, the DDPG
/// paper's, Lillicrap et al. 2016, and CleanRL's, where the Boids-PE paper names none, except
/// where scenarios/README.md says why; Adam's ε is PyTorch's 1e-8, not burn's 1e-5).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Learner {
    /// The program that runs as the learner, with its arguments (the stage arguments follow);
    /// empty: the workspace's `learner` binary.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
    /// The built-in learner's algorithm, by the name it goes by there (`ddpg`, `td3`, `sac`):
    /// the learner crate checks it, and its own keys in `[learner.<algorithm>]`.
    pub algorithm: String,
    pub mode: LearnMode,
    /// Widths of the actor's and the critic's two hidden layers.
    pub hidden: [u32; 2],
    pub replay_capacity: u32,
    pub batch_size: u32,
    /// Discount γ.
    pub gamma: f64,
    /// Soft target update rate τ.
    pub tau: f64,
    pub actor_lr: f64,
    pub critic_lr: f64,
    pub adam_epsilon: f64,
    pub action: ActionSpace,
    /// Control ticks each decision of a learned actor is held for: its transitions span them,
    /// their reward summed, and γ discounts per decision.
    pub action_repeat: u32,
    /// m of the other role's UAVs' positions relative to the agent's own that read as 1 in the
    /// observation.
    pub relative_unit_m: f64,
    /// The same for the UAVs of the agent's own role (its teammates).
    pub teammate_unit_m: f64,
    /// Transitions gathered with random velocities before the first update (all agents and
    /// arenas together).
    pub warmup_steps: u32,
    /// s: the warm-up holds each random velocity for a time drawn uniformly from this range, so
    /// that the airframe flies it (its velocity lags a command by about 0.135 s).
    pub warmup_hold_s: [f64; 2],
    /// M: ticks between the meetings of the loop and the learner (deterministic mode), and
    /// between weight publications (throughput mode counts updates instead: `updates_per_sync`).
    pub sync_ticks: u32,
    /// Gradient updates per transition taken (all agents and arenas together; fractions carry
    /// over from one meeting to the next).
    pub updates_per_transition: f64,
    pub exploration: Exploration,
    /// σ of the exploration noise, in action units.
    pub exploration_sigma: f64,
    /// θ of the Ornstein–Uhlenbeck noise.
    pub ou_theta: f64,
    /// λ of the actor's loss term λ·mean ‖a‖² (0: plain DDPG/TD3).
    pub action_penalty: f64,
    /// Publications between two checkpoints of the networks and the replay buffer (and one at
    /// every stop): what a restart after a killed learner goes on from.
    pub checkpoint_every: u32,
    /// `[learner.<name>]`: an algorithm's own keys, as written (`algorithm_keys.rs`).
    #[serde(flatten)]
    pub algorithm_tables: BTreeMap<String, toml::Table>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLearner {
    pub(super) command: Option<S<Vec<String>>>,
    pub(super) algorithm: Option<S<String>>,
    pub(super) mode: Option<S<LearnMode>>,
    pub(super) hidden: Option<S<[u32; 2]>>,
    pub(super) replay_capacity: Option<S<u32>>,
    pub(super) batch_size: Option<S<u32>>,
    pub(super) gamma: Option<S<f64>>,
    pub(super) tau: Option<S<f64>>,
    pub(super) actor_lr: Option<S<f64>>,
    pub(super) critic_lr: Option<S<f64>>,
    pub(super) adam_epsilon: Option<S<f64>>,
    pub(super) action: Option<S<ActionSpace>>,
    pub(super) action_repeat: Option<S<u32>>,
    pub(super) relative_unit_m: Option<S<f64>>,
    pub(super) teammate_unit_m: Option<S<f64>>,
    pub(super) warmup_steps: Option<S<u32>>,
    pub(super) warmup_hold_s: Option<S<[f64; 2]>>,
    pub(super) sync_ticks: Option<S<u32>>,
    pub(super) updates_per_transition: Option<S<f64>>,
    pub(super) exploration: Option<S<Exploration>>,
    pub(super) exploration_sigma: Option<S<f64>>,
    pub(super) ou_theta: Option<S<f64>>,
    pub(super) action_penalty: Option<S<f64>>,
    pub(super) checkpoint_every: Option<S<u32>>,
}

pub(super) fn validate_learner(
    source: &Source,
    raw: RawLearner,
    algorithm_tables: BTreeMap<String, toml::Table>,
) -> Result<Learner, ScenarioError> {
    let key = |k: &str| format!("learner.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64, range: std::ops::RangeInclusive<f64>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let count = |value: &Option<S<u32>>, k: &str, default: u32, range: std::ops::RangeInclusive<u32>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let hidden = opt(&raw.hidden, [64, 64]);
    if let Some(h) = &raw.hidden
        && !hidden.iter().all(|w| (1..=4096).contains(w))
    {
        return Err(source.error(
            Some(h.span()),
            &key("hidden"),
            ErrorKind::OutOfRange,
            format!("{hidden:?}: each width must be in [1, 4096]"),
        ));
    }
    let warmup_hold_s = opt(&raw.warmup_hold_s, [0.5, 1.0]);
    if let Some(h) = &raw.warmup_hold_s
        && !(warmup_hold_s[0] > 0.0 && warmup_hold_s[0] <= warmup_hold_s[1] && warmup_hold_s[1] <= 3600.0)
    {
        return Err(source.error(
            Some(h.span()),
            &key("warmup_hold_s"),
            ErrorKind::OutOfRange,
            format!("{warmup_hold_s:?}: [shortest, longest] with 0 < shortest ≤ longest ≤ 3600"),
        ));
    }
    let command = command(source, &key("command"), &raw.command)?;
    let learner = Learner {
        command,
        algorithm: raw.algorithm.as_ref().map_or_else(|| "ddpg".to_string(), |a| a.get_ref().clone()),
        mode: opt(&raw.mode, LearnMode::Deterministic),
        hidden,
        replay_capacity: count(&raw.replay_capacity, "replay_capacity", 200_000, 1..=50_000_000)?,
        batch_size: count(&raw.batch_size, "batch_size", 256, 1..=65_536)?,
        gamma: number(&raw.gamma, "gamma", 0.95, 0.0..=1.0)?,
        tau: number(&raw.tau, "tau", 0.005, 0.0..=1.0)?,
        actor_lr: number(&raw.actor_lr, "actor_lr", 3e-4, 0.0..=1.0)?,
        critic_lr: number(&raw.critic_lr, "critic_lr", 3e-4, 0.0..=1.0)?,
        adam_epsilon: number(&raw.adam_epsilon, "adam_epsilon", 1e-8, 0.0..=1.0)?,
        action: opt(&raw.action, ActionSpace::Velocity),
        action_repeat: count(&raw.action_repeat, "action_repeat", 4, 1..=1_000)?,
        relative_unit_m: number(&raw.relative_unit_m, "relative_unit_m", 1.0, 1e-4..=100.0)?,
        teammate_unit_m: number(&raw.teammate_unit_m, "teammate_unit_m", 1.0, 1e-4..=100.0)?,
        warmup_steps: count(&raw.warmup_steps, "warmup_steps", 2_500, 0..=u32::MAX)?,
        warmup_hold_s,
        sync_ticks: count(&raw.sync_ticks, "sync_ticks", 48, 1..=(TRANSITION_DEPTH as u32 - 2))?,
        updates_per_transition: number(&raw.updates_per_transition, "updates_per_transition", 1.0, 0.0..=1_000.0)?,
        exploration: opt(&raw.exploration, Exploration::Ou),
        exploration_sigma: number(&raw.exploration_sigma, "exploration_sigma", 0.2, 0.0..=10.0)?,
        ou_theta: number(&raw.ou_theta, "ou_theta", 0.15, 0.0..=1.0)?,
        action_penalty: number(&raw.action_penalty, "action_penalty", 0.0, 0.0..=1e6)?,
        checkpoint_every: count(&raw.checkpoint_every, "checkpoint_every", 100, 1..=10_000_000)?,
        algorithm_tables,
    };
    if learner.batch_size > learner.replay_capacity {
        let span = raw.batch_size.as_ref().or(raw.replay_capacity.as_ref()).map(|s| s.span());
        return Err(source.error(
            span,
            "learner.batch_size",
            ErrorKind::Inconsistent,
            format!("a batch of {} cannot come from a buffer of {}", learner.batch_size, learner.replay_capacity),
        ));
    }
    Ok(learner)
}
