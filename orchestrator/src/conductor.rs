//! The orchestrator's side of a run's bus, independent of how the stages run (processes or, in
//! tests, threads): it creates every topic of every rollout pipeline, waits until every stage is
//! ready, starts the tick, collects finished episodes, watches for a stall, and stops the stages.

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use boidspe_shared::bus::{Bus, BusError, IDLE_REPORT, Inlet, Outlet, TopicOwner};
use boidspe_shared::messages::{
    ACTION, ActionHeader, COMMAND, CONTROL, CommandHeader, Control, ControlCommand, EPISODE, EpisodeEnd, FRAME, FrameHeader,
    HEALTH, Health, HealthKind, Member, ProcessSlot, TRANSITION, TransitionHeader, UavState, WEIGHTS, WeightsHeader,
};
use boidspe_shared::resume::ResumePoint;
use boidspe_shared::stage::StageContext;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

/// How long the stages may take to come up.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// How often the conductor looks at its children when nothing arrives.
const POLL: Duration = Duration::from_millis(20);

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    #[error("process `{name}` {how}")]
    ProcessExited { name: String, how: String, slot: Member },
    #[error("no progress for {seconds:.1} s at tick {tick}: {culprits} stopped responding")]
    Hung { culprits: String, tick: u64, seconds: f64, slots: Vec<Member> },
    #[error("{missing} did not come up within {} s", STARTUP_TIMEOUT.as_secs())]
    StartTimeout { missing: String },
    #[error("interrupted")]
    Interrupted,
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("{0}")]
    Io(String),
}

impl RunFailure {
    /// The processes a failure names: the one that exited, or the ones that stopped responding.
    pub fn failed_slots(&self) -> &[Member] {
        match self {
            RunFailure::ProcessExited { slot, .. } => std::slice::from_ref(slot),
            RunFailure::Hung { slots, .. } => slots,
            _ => &[],
        }
    }
}

/// What the conductor asks of whoever runs the stages, at every wake-up.
pub trait Watch {
    /// Fails when a stage has exited.
    fn check(&mut self) -> Result<(), RunFailure>;
}

/// Threads need no watching beyond the stall detector.
pub struct NoWatch;

impl Watch for NoWatch {
    fn check(&mut self) -> Result<(), RunFailure> {
        Ok(())
    }
}

/// Every topic of a run (those of each pipeline, one after the other), held so that the services
/// live as long as the run.
struct Topics<S: Service> {
    _frame: Vec<TopicOwner<S, [UavState], FrameHeader>>,
    _actions: Vec<TopicOwner<S, [[f32; 4]], ActionHeader>>,
    _command: Vec<TopicOwner<S, [[f32; 4]], CommandHeader>>,
    _episode: Vec<TopicOwner<S, EpisodeEnd, ()>>,
    _health: Vec<TopicOwner<S, Health, ()>>,
    _control: TopicOwner<S, Control, ()>,
    _transitions: Vec<TopicOwner<S, [f32], TransitionHeader>>,
    _weights: Vec<TopicOwner<S, [f32], WeightsHeader>>,
}

pub struct Conductor<S: Service> {
    bus: Bus<S>,
    // Dropped after the ports below (fields drop in order), which keeps the services alive to the end.
    control: Outlet<S, Control>,
    /// Each pipeline's episodes.
    episodes: Vec<Inlet<S, EpisodeEnd>>,
    health: Vec<Inlet<S, Health>>,
    _topics: Topics<S>,
    members: Vec<Member>,
    /// The pipelines that play in this segment (a resumed run's others spent their share).
    playing: Vec<bool>,
    stall_timeout: Duration,
}

/// What the conductor knows of a stage while it waits for it.
#[derive(Clone, Copy, Debug, Default)]
struct StageSeen {
    ready: bool,
    last_idle: Option<Instant>,
    /// Last tick the stage reported completing.
    tick: u64,
}

impl<S: Service> Conductor<S>
where
    Listener<S>: SynchronousMultiplexing,
{
    /// Creates every topic of the run (before any stage starts).
    pub fn new(ctx: &StageContext) -> Result<Self, BusError> {
        let bus = Bus::<S>::join(&ctx.run_id, "orchestrator", ctx.topology(), ctx.scenario_hash)?;
        let s = &ctx.scenario;
        let agents = s.uavs_per_arena();
        let pipelines = 0..s.scale.pipelines;
        let learner = s.learns().then_some(Member { pipeline: 0, slot: ProcessSlot::Learner });
        let members: Vec<Member> = pipelines
            .clone()
            .flat_map(|pipeline| {
                [ProcessSlot::Physics, ProcessSlot::Controller]
                    .into_iter()
                    .chain((0..agents).map(ProcessSlot::Policy))
                    .map(move |slot| Member { pipeline, slot })
            })
            .chain(learner)
            .collect();
        let learning: Vec<(u32, u32)> =
            s.uav_teams().enumerate().filter(|(_, t)| t.learn).map(|(agent, t)| (agent as u32, t.role.index())).collect();
        let mut roles: Vec<u32> = learning.iter().map(|(_, role)| *role).collect();
        roles.dedup();
        let topics = Topics {
            _frame: pipelines.clone().map(|p| bus.create_slice_topic(FRAME.in_pipeline(p))).collect::<Result<_, _>>()?,
            _actions: pipelines
                .clone()
                .flat_map(|p| (0..agents).map(move |a| ACTION.of(a).in_pipeline(p)))
                .map(|c| bus.create_slice_topic(c))
                .collect::<Result<_, _>>()?,
            _command: pipelines.clone().map(|p| bus.create_slice_topic(COMMAND.in_pipeline(p))).collect::<Result<_, _>>()?,
            _episode: pipelines.clone().map(|p| bus.create_topic(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?,
            _health: members.iter().map(|m| bus.create_topic(HEALTH.of(m.slot.index()).in_pipeline(m.pipeline))).collect::<Result<_, _>>()?,
            _control: bus.create_topic(&CONTROL)?,
            _transitions: pipelines
                .clone()
                .flat_map(|p| learning.iter().map(move |(agent, _)| TRANSITION.of(*agent).in_pipeline(p)))
                .map(|c| bus.create_slice_topic(c))
                .collect::<Result<_, _>>()?,
            _weights: roles.iter().map(|role| bus.create_slice_topic(WEIGHTS.of(*role))).collect::<Result<_, _>>()?,
        };
        let resume = ResumePoint::read(&ctx.run_dir, s.total_arenas() as usize).map_err(BusError::Node)?;
        Ok(Self {
            control: bus.outlet(&CONTROL)?,
            episodes: pipelines.clone().map(|p| bus.inlet(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?,
            health: members.iter().map(|m| bus.inlet(HEALTH.of(m.slot.index()).in_pipeline(m.pipeline))).collect::<Result<_, _>>()?,
            _topics: topics,
            bus,
            members,
            playing: pipelines.map(|p| !resume.pipeline_spent(s, p)).collect(),
            stall_timeout: Duration::from_secs_f64(ctx.scenario.run.stall_timeout_s),
        })
    }

    /// Every stage of the run, pipeline by pipeline in slot order, then the learner.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Waits for every stage, starts the tick, hands each finished episode to `on_episode`, and
    /// returns after every pipeline's last one of the budget, or once `on_episode` breaks
    /// (self-play's phase switch). `watch` is asked at every wake-up.
    pub fn run(
        &self,
        watch: &mut dyn Watch,
        on_episode: &mut dyn FnMut(&EpisodeEnd) -> Result<ControlFlow<()>, RunFailure>,
    ) -> Result<(), RunFailure> {
        let waitset = self.bus.waitset()?;
        let attach = |e: &dyn std::fmt::Debug| BusError::Node(format!("waitset attach: {e:?}"));
        let _episode_guards =
            self.episodes.iter().map(|e| waitset.attach_notification(e.listener()).map_err(|e| attach(&e))).collect::<Result<Vec<_>, _>>()?;
        let _health_guards = self
            .health
            .iter()
            .map(|h| waitset.attach_notification(h.listener()).map_err(|e| attach(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut seen: HashMap<Member, StageSeen> = self.members.iter().map(|m| (*m, StageSeen::default())).collect();
        let mut playing = self.playing.clone();
        let began = Instant::now();
        let mut started = false;
        let mut last_progress = Instant::now();
        let mut tick = 0u64;
        loop {
            match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL) {
                Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => return Err(RunFailure::Interrupted),
                Ok(_) => {}
                Err(e) => return Err(BusError::Node(format!("waitset: {e:?}")).into()),
            }
            for inlet in &self.episodes {
                inlet.drain_notifications()?;
            }
            let now = Instant::now();
            for inlet in &self.health {
                inlet.drain_notifications()?;
            }
            let mut reports = Vec::new();
            for (inlet, member) in self.health.iter().zip(&self.members) {
                while let Some(h) = inlet.receive()? {
                    reports.push((*member, h));
                }
            }
            for (member, h) in reports {
                let Some(stage) = seen.get_mut(&member) else { continue };
                match h.kind {
                    k if k == HealthKind::Ready as u32 => stage.ready = true,
                    k if k == HealthKind::Idle as u32 => {
                        stage.last_idle = Some(now);
                        stage.tick = h.tick;
                    }
                    k if k == HealthKind::Progress as u32 => {
                        last_progress = now;
                        tick = tick.max(h.tick);
                    }
                    _ => {}
                }
            }
            for (pipeline, inlet) in self.episodes.iter().enumerate() {
                while let Some(end) = inlet.receive()? {
                    last_progress = now;
                    tick = tick.max(end.end_tick);
                    if on_episode(&end)?.is_break() {
                        return Ok(());
                    }
                    if end.last != 0 {
                        playing[pipeline] = false;
                    }
                }
            }
            if !playing.contains(&true) {
                return Ok(());
            }
            watch.check()?;
            if !started {
                if seen.values().all(|s| s.ready) {
                    self.control.send(Control { command: ControlCommand::Start as u32 })?;
                    started = true;
                    last_progress = now;
                } else if now.duration_since(began) > STARTUP_TIMEOUT {
                    let missing = self.members.iter().filter(|m| !seen[m].ready).map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ");
                    return Err(RunFailure::StartTimeout { missing });
                }
            } else if now.duration_since(last_progress) > self.stall_timeout {
                // Every stage that waits for input reports idle; the silent ones hold the tick.
                let fresh = 2 * IDLE_REPORT;
                let silent: Vec<Member> =
                    self.members.iter().copied().filter(|m| seen[m].last_idle.is_none_or(|t| now.duration_since(t) > fresh)).collect();
                let culprits: Vec<String> = silent.iter().map(|m| format!("`{m}`")).collect();
                let waiting: Vec<String> =
                    self.members.iter().filter_map(|m| seen[m].last_idle.map(|_| format!("`{m}` at tick {}", seen[m].tick))).collect();
                let culprits = match (culprits.is_empty(), waiting.is_empty()) {
                    (true, _) => format!("no stage (all wait: {})", waiting.join(", ")),
                    (false, true) => culprits.join(", "),
                    (false, false) => format!("{} (the others wait: {})", culprits.join(", "), waiting.join(", ")),
                };
                return Err(RunFailure::Hung { culprits, tick, seconds: now.duration_since(last_progress).as_secs_f64(), slots: silent });
            }
        }
    }

    /// Tells every stage to finish.
    pub fn stop(&self) -> Result<(), BusError> {
        self.control.send(Control { command: ControlCommand::Stop as u32 })
    }
}
