//! Every type that crosses a process boundary, the one table of topics (service names and QoS)
//! and the protocol version. The layouts are `#[repr(C)]` and self-contained, so that any program
//! that speaks iceoryx2 (the Python bindings included) can read and write them.

use crate::limits::{MAX_UAVS_PER_ARENA, TRANSITION_DEPTH};
use iceoryx2::prelude::ZeroCopySend;

/// Bumped whenever a payload layout or a topic's meaning changes; carried as a service attribute,
/// so that a process of another version cannot attach.
pub const PROTOCOL_VERSION: u32 = 4;

/// One UAV in a frame: the paper's state (position, orientation, angular and linear velocity),
/// the RPMs last applied, where its arena's episode stands, and the reward of the tick that led
/// here.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.UavState.v3")]
pub struct UavState {
    pub position: [f32; 3],
    /// Body → world, (x, y, z, w).
    pub orientation: [f32; 4],
    /// World frame, rad/s.
    pub angvel: [f32; 3],
    /// World frame, m/s.
    pub linvel: [f32; 3],
    pub rpm: [f32; 4],
    /// Episode index of the arena (counts from 0 per arena).
    pub episode: u32,
    /// Control ticks since the episode began (0 on its first frame).
    pub episode_tick: u32,
    /// This UAV's reward for the tick that led to this frame (`[reward]`; 0 on the run's first).
    pub reward: f32,
    /// How far the arena's capture hold has got: consecutive ticks a pursuer has been within the
    /// capture radius, over the ticks the hold needs (0 to 1).
    pub hold: f32,
    /// Non-zero when that tick ended the previous episode: its [`Outcome`] as a `u32`. The state
    /// is then already the next episode's first; the episode's last state follows the arenas in
    /// the frame ([`FrameHeader::ended_arenas`]).
    pub ended: u32,
}

/// Header of a frame: the slice holds `arenas × uavs_per_arena` [`UavState`]s, arena by arena,
/// then, for each of the `ended_arenas` arenas whose episode the tick ended (in arena order, the
/// ones whose states say `ended`), the `uavs_per_arena` states its episode ended in: a learner's
/// o' of the episode's last transition (Gymnasium's `final_obs`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.FrameHeader.v2")]
pub struct FrameHeader {
    pub tick: u64,
    pub arenas: u32,
    pub uavs_per_arena: u32,
    pub ended_arenas: u32,
    pub reserved: u32,
}

impl FrameHeader {
    /// UAV states in a frame of this header.
    pub fn len(&self) -> usize {
        (self.arenas + self.ended_arenas) as usize * self.uavs_per_arena as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Whether an episode that ended with `outcome` (a [`UavState::ended`] value) was cut off by its
/// time limit (truncated: a learner bootstraps from its last state), not ended by what happened
/// in it (terminated).
pub fn truncated(outcome: u32) -> bool {
    outcome == Outcome::Timeout as u32
}

/// Header of one agent's actions for a tick: the slice holds one `[f32; 4]` per arena.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.ActionHeader.v1")]
pub struct ActionHeader {
    pub tick: u64,
    /// The UAV index within an arena this agent drives.
    pub agent: u32,
    pub arenas: u32,
}

/// Header of the controller's commands to physics: the slice holds `arenas × uavs_per_arena`
/// commands (velocity actions in [−1, 1]⁴, or RPMs for rotor-speed teams).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.CommandHeader.v1")]
pub struct CommandHeader {
    pub tick: u64,
}

/// How an episode ended.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Capture = 1,
    Timeout = 2,
    Crash = 3,
    OutOfBounds = 4,
    /// The evader reached its target area (`[episode] evader_target`).
    Reached = 5,
}

impl Outcome {
    pub const ALL: [Self; 5] = [Self::Capture, Self::Timeout, Self::Crash, Self::OutOfBounds, Self::Reached];

    pub fn from_u32(value: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|o| *o as u32 == value)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Capture => "capture",
            Self::Timeout => "timeout",
            Self::Crash => "crash",
            Self::OutOfBounds => "out_of_bounds",
            Self::Reached => "reached",
        }
    }
}

/// One finished episode, published by physics.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.EpisodeEnd.v4")]
pub struct EpisodeEnd {
    pub arena: u32,
    pub episode: u32,
    /// An [`Outcome`] as its `u32`.
    pub outcome: u32,
    /// Global tick at which it ended.
    pub end_tick: u64,
    /// Control ticks it lasted.
    pub ticks: u32,
    /// Simulated seconds from the episode's start to the declared capture (the hold complete);
    /// NaN unless captured.
    pub capture_s: f32,
    /// Smallest pursuer–evader distance over the episode, m.
    pub min_distance: f32,
    /// Collisions per class, in `CollisionClass` order: UAV–UAV, UAV–floor, UAV–wall, UAV–obstacle.
    pub collisions: [u32; 4],
    /// Non-zero on the last episode of the run's budget: physics stops after it.
    pub last: u32,
    /// Sum of the rewards over the episode: the pursuers' mean, and the evader's.
    pub pursuer_return: f32,
    pub evader_return: f32,
    /// The UAVs that touched a face, an obstacle or another UAV over the episode: bit i is the
    /// arena's UAV i (which of them crashed, where `collisions` only counts the contacts).
    pub touched: u64,
    /// Of those, the ones that touched a face or an obstacle.
    pub touched_faces: u64,
}

/// With `[run] await_episodes`: the orchestrator has taken one finished episode (it goes on
/// with the run). Physics holds the frame after a tick whose episodes ended until it has one of
/// these for each of them; a run that stops there (a self-play phase switch) gets none, only the
/// stop.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.EpisodeTaken.v1")]
pub struct EpisodeTaken {
    /// The episode's [`EpisodeEnd::end_tick`] and arena.
    pub end_tick: u64,
    pub arena: u32,
    pub reserved: u32,
}

/// What a process tells the orchestrator about itself.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.Health.v1")]
pub struct Health {
    /// The process's slot: see [`ProcessSlot`].
    pub process: u32,
    /// A [`HealthKind`] as its `u32`.
    pub kind: u32,
    /// Last tick the process completed.
    pub tick: u64,
}

#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HealthKind {
    /// The process has its ports and waits for input.
    Ready = 1,
    /// The process waited for input a whole idle interval: it is not the one holding the tick.
    Idle = 2,
    /// The run moves on: physics completed another simulated second, or the learner has run a
    /// meeting's updates for another [`IDLE_REPORT`](crate::bus::IDLE_REPORT) (a long meeting is
    /// not a stall).
    Progress = 3,
}

/// Which process a [`Health`] report comes from: physics 0, controller 1, policy of agent i at
/// 2 + i, the learner after every possible policy. The link (a run split across hosts) reports
/// none; its index follows the learner's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ProcessSlot {
    Physics,
    Controller,
    Policy(u32),
    Learner,
    /// The bridge of [`CROSSES_HOSTS`] to the other hosts of the run (`orchestrator up --role`).
    Link,
}

impl ProcessSlot {
    /// The scenario's restart policy for the process in this slot.
    pub fn restart_policy(self, restart: &crate::scenario::Restart) -> crate::scenario::RestartPolicy {
        match self {
            ProcessSlot::Physics => restart.physics,
            ProcessSlot::Controller => restart.controller,
            ProcessSlot::Policy(_) => restart.policy,
            ProcessSlot::Learner => restart.learner,
            // A run split across hosts does not restart (`orchestrator up --role`).
            ProcessSlot::Link => crate::scenario::RestartPolicy::Never,
        }
    }

    pub fn index(self) -> u32 {
        match self {
            Self::Physics => 0,
            Self::Controller => 1,
            Self::Policy(agent) => 2 + agent,
            Self::Learner => 2 + MAX_UAVS_PER_ARENA,
            Self::Link => 3 + MAX_UAVS_PER_ARENA,
        }
    }
}

impl std::fmt::Display for ProcessSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Physics => write!(f, "physics"),
            Self::Controller => write!(f, "controller"),
            Self::Policy(agent) => write!(f, "policy-{agent}"),
            Self::Learner => write!(f, "learner"),
            Self::Link => write!(f, "link"),
        }
    }
}

/// One process of a run: its slot in its rollout pipeline (the learner serves them all and
/// counts as pipeline 0's). Named as its services are: `physics`, `policy-1` in pipeline 0,
/// `p1/physics`, `p1/policy-1` in pipeline 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Member {
    pub pipeline: u32,
    pub slot: ProcessSlot,
}

impl std::fmt::Display for Member {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.pipeline {
            0 => write!(f, "{}", self.slot),
            p => write!(f, "p{p}/{}", self.slot),
        }
    }
}

/// Orders from the orchestrator to every process.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.Control.v1")]
pub struct Control {
    /// A [`ControlCommand`] as its `u32`.
    pub command: u32,
}

#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlCommand {
    /// Finish: leave the loop, drop the ports, exit 0.
    Stop = 1,
    /// Every stage is ready: physics publishes the first frame.
    Start = 2,
}

/// Header of one agent's transitions for a tick: the slice holds `count` rows of
/// [`transition_row_len`] floats each, one per arena that had a previous step, in arena order:
/// o (obs_dim), a (action_dim, the actor's own action), r, o' (obs_dim), terminated, truncated
/// (1.0 or 0.0 each, as Gymnasium's). o' of an episode's last transition is the state it ended
/// in, so a truncated one can be bootstrapped from. Published every tick, with `count = 0` when
/// no arena has one, so that the learner sees each tick of each agent.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.TransitionHeader.v2")]
pub struct TransitionHeader {
    /// The tick of o'.
    pub tick: u64,
    pub agent: u32,
    pub count: u32,
    pub obs_dim: u32,
    pub action_dim: u32,
}

/// Floats in one transition row: o, a, r, o', terminated, truncated.
pub fn transition_row_len(obs_dim: usize, action_dim: usize) -> usize {
    2 * obs_dim + action_dim + 3
}

/// Header of an actor's weights: the slice holds them in the flat format of
/// [`crate::actor`] (per layer `[in][out]` row-major, then the biases).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("boidspe.WeightsHeader.v1")]
pub struct WeightsHeader {
    /// 0 for the initial weights, then one more per publication.
    pub version: u64,
    /// [`crate::actor::ActorLayout::hash`] of the layout they fit.
    pub layout_hash: u64,
    /// Updates the learner had done when it exported them.
    pub updates: u64,
    pub obs_dim: u32,
    pub hidden: [u32; 2],
    pub action_dim: u32,
    /// The role whose actor this is ([`crate::scenario::Role::index`]).
    pub role: u32,
    pub reserved: u32,
}

/// A topic: a publish-subscribe service and an event service of the same name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topic {
    pub name: &'static str,
    /// Samples a subscriber keeps; older ones are overwritten (safe overflow).
    pub buffer: usize,
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
    /// One service per rollout pipeline, or one for the run.
    pub scope: Scope,
}

/// Whether a topic belongs to each rollout pipeline (`[scale] pipelines`) or to the whole run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// Physics, policies and controller of one pipeline talk over their own services; the
    /// learner and the orchestrator open every pipeline's.
    Pipeline,
    /// One service for all pipelines: control from the orchestrator, weights from the learner.
    Run,
}

/// A topic, or one instance of a per-agent or per-process topic (a service of its own), in one
/// pipeline for a [`Scope::Pipeline`] topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    pub topic: &'static Topic,
    pub instance: Option<u32>,
    /// The pipeline, where it is not the opener's own (the learner and the orchestrator open
    /// every pipeline's services); ignored for a [`Scope::Run`] topic.
    pub pipeline: Option<u32>,
}

impl Topic {
    /// Instance `instance` of a per-agent ([`ACTION`]) or per-process ([`HEALTH`]) topic.
    pub const fn of(&'static self, instance: u32) -> Channel {
        Channel { topic: self, instance: Some(instance), pipeline: None }
    }

    /// The topic in pipeline `pipeline` (for the processes that open every pipeline's).
    pub const fn in_pipeline(&'static self, pipeline: u32) -> Channel {
        Channel { topic: self, instance: None, pipeline: Some(pipeline) }
    }
}

impl Channel {
    /// This channel in pipeline `pipeline`.
    pub const fn in_pipeline(self, pipeline: u32) -> Self {
        Self { pipeline: Some(pipeline), ..self }
    }

    /// The channel as a process of pipeline `own` opens it: with its pipeline settled.
    pub fn resolved(self, own: u32) -> Self {
        match self.topic.scope {
            Scope::Pipeline => Self { pipeline: Some(self.pipeline.unwrap_or(own)), ..self },
            Scope::Run => Self { pipeline: None, ..self },
        }
    }
}

impl From<&'static Topic> for Channel {
    fn from(topic: &'static Topic) -> Self {
        Channel { topic, instance: None, pipeline: None }
    }
}

/// The service name: pipeline 0's services keep the names of a one-pipeline run (which the
/// Python learner of `docs/learner-protocol.md` opens); pipeline p > 0 inserts `/p<p>` after
/// `boidspe`, e.g. `boidspe/p1/frame`, `boidspe/p1/transition/0`.
impl std::fmt::Display for Channel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.pipeline.filter(|p| *p > 0) {
            Some(p) => {
                write!(f, "boidspe/p{p}/{}", self.topic.name.strip_prefix("boidspe/").unwrap_or(self.topic.name))?
            }
            None => write!(f, "{}", self.topic.name)?,
        }
        match self.instance {
            Some(i) => write!(f, "/{i}"),
            None => Ok(()),
        }
    }
}

/// Physics → policies and controller: the state of every arena, once per tick.
pub const FRAME: Topic = Topic { name: "boidspe/frame", buffer: 2, history: 0, scope: Scope::Pipeline };
/// Policy → controller: one agent's actions for a tick, one service per agent (`ACTION.of(agent)`).
/// Every topic has a single publisher: with several publishers on one service, iceoryx2 0.10 let
/// the subscriber stop seeing one of them after 10⁴–10⁶ samples (measured here: the run stalled).
pub const ACTION: Topic = Topic { name: "boidspe/action", buffer: 2, history: 0, scope: Scope::Pipeline };
/// Controller → physics: every UAV's command for a tick.
pub const COMMAND: Topic = Topic { name: "boidspe/command", buffer: 2, history: 0, scope: Scope::Pipeline };
/// Physics → orchestrator and learner: finished episodes. Deep, so that none is lost while the
/// orchestrator is busy printing; the learner reads the budget's last one of each pipeline (the
/// tick after which that pipeline's transitions end).
pub const EPISODE: Topic = Topic { name: "boidspe/episode", buffer: 4096, history: 0, scope: Scope::Pipeline };
/// Orchestrator → physics, with `[run] await_episodes`: each finished episode taken. As deep as a
/// pipeline has arenas, which is the most a tick can end.
pub const EPISODE_TAKEN: Topic = Topic {
    name: "boidspe/episode-taken",
    buffer: crate::limits::MAX_ARENAS as usize,
    history: 0,
    scope: Scope::Pipeline,
};
/// Each process → orchestrator: readiness, idleness and progress, one service per process
/// (`HEALTH.of(slot.index())`).
pub const HEALTH: Topic = Topic { name: "boidspe/health", buffer: 64, history: 0, scope: Scope::Pipeline };
/// Orchestrator → every process.
pub const CONTROL: Topic = Topic { name: "boidspe/control", buffer: 4, history: 0, scope: Scope::Run };
/// Learning policy → learner: one agent's transitions per tick (`TRANSITION.of(agent)`). Deep:
/// in deterministic mode a policy runs at most `learner.sync_ticks` ticks ahead of the learner
/// (validated ≤ this depth); in throughput mode the oldest are overwritten when the learner lags,
/// and the learner counts the ticks it missed.
pub const TRANSITION: Topic =
    Topic { name: "boidspe/transition", buffer: TRANSITION_DEPTH, history: 0, scope: Scope::Pipeline };
/// Learner → the policies of a role: its actor's weights (`WEIGHTS.of(role.index())`). A
/// policy that connects late still gets the latest.
pub const WEIGHTS: Topic = Topic { name: "boidspe/weights", buffer: 2, history: 1, scope: Scope::Run };

/// The topics that cross hosts when a run is split (`orchestrator up --role learner|rollout`):
/// transitions, finished episodes and health up to the learner's host, whose orchestrator conducts
/// the run; weights and control down to the rollout pipelines. Frames, actions and commands (the
/// tick itself) stay in each host's shared memory. The benchmark's two directions cross too, for
/// the bridge's latency benchmark.
pub const CROSSES_HOSTS: [&Topic; 7] = [&TRANSITION, &EPISODE, &HEALTH, &WEIGHTS, &CONTROL, &BENCH_PING, &BENCH_PONG];

/// Whether the service named `name` (a [`Channel`]'s name) is of a topic that crosses hosts.
pub fn crosses_hosts(name: &str) -> bool {
    let Some(rest) = name.strip_prefix("boidspe/") else { return false };
    // `p<k>/` of a pipeline past the first, then the topic, then `/<instance>`.
    let rest = match rest.split_once('/') {
        Some((p, tail)) if p.len() > 1 && p.starts_with('p') && p[1..].bytes().all(|b| b.is_ascii_digit()) => tail,
        _ => rest,
    };
    let topic = match rest.rsplit_once('/') {
        Some((topic, instance)) if !instance.is_empty() && instance.bytes().all(|b| b.is_ascii_digit()) => topic,
        _ => rest,
    };
    CROSSES_HOSTS.iter().any(|t| t.name.strip_prefix("boidspe/") == Some(topic))
}

/// Benchmarks only: the two directions of the hop benchmark (`benches/benches/hop.rs`).
pub const BENCH_PING: Topic = Topic { name: "boidspe/bench/ping", buffer: 2, history: 0, scope: Scope::Run };
pub const BENCH_PONG: Topic = Topic { name: "boidspe/bench/pong", buffer: 2, history: 0, scope: Scope::Run };

/// Service attribute keys.
pub const ATTR_PROTOCOL: &str = "boidspe.protocol";
pub const ATTR_SCENARIO: &str = "boidspe.scenario";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_topics_that_cross_hosts_are_known_by_their_service_names_in_every_pipeline() {
        for crossing in
            [TRANSITION.of(3), Channel::from(&EPISODE), HEALTH.of(1), WEIGHTS.of(0), Channel::from(&CONTROL)]
        {
            for pipeline in [0, 1, 12] {
                let name = crossing.resolved(pipeline).to_string();
                assert!(crosses_hosts(&name), "{name} crosses hosts");
            }
        }
        for local in [Channel::from(&FRAME), ACTION.of(0), Channel::from(&COMMAND)] {
            for pipeline in [0, 1, 12] {
                let name = local.resolved(pipeline).to_string();
                assert!(!crosses_hosts(&name), "{name} stays on its host");
            }
        }
        for odd in [
            "boidspe/episodes",
            "other/episode",
            "boidspe/px/frame",
            "boidspe/transition/",
            "boidspe/frame/episode",
            "link/wake/1",
        ] {
            assert!(!crosses_hosts(odd), "{odd}");
        }
    }
}
