//! The orchestrator's side of a run's bus, independent of how the stages run (processes or, in
//! tests, threads): it creates every topic, waits until every stage is ready, starts the tick,
//! collects finished episodes, watches for a stall, and stops the stages.

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use boidspe_shared::bus::{Bus, BusError, IDLE_REPORT, Inlet, Outlet, TopicOwner};
use boidspe_shared::messages::{
    ACTION, ActionHeader, COMMAND, CONTROL, CommandHeader, Control, ControlCommand, EPISODE, EpisodeEnd, FRAME, FrameHeader,
    HEALTH, Health, HealthKind, ProcessSlot, TRANSITION, TransitionHeader, UavState, WEIGHTS, WeightsHeader,
};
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
    ProcessExited { name: String, how: String, slot: ProcessSlot },
    #[error("no progress for {seconds:.1} s at tick {tick}: {culprits} stopped responding")]
    Hung { culprits: String, tick: u64, seconds: f64, slots: Vec<ProcessSlot> },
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
    pub fn failed_slots(&self) -> &[ProcessSlot] {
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

/// Every topic of a run, held so that the services live as long as the run.
struct Topics<S: Service> {
    _frame: TopicOwner<S, [UavState], FrameHeader>,
    _actions: Vec<TopicOwner<S, [[f32; 4]], ActionHeader>>,
    _command: TopicOwner<S, [[f32; 4]], CommandHeader>,
    _episode: TopicOwner<S, EpisodeEnd, ()>,
    _health: Vec<TopicOwner<S, Health, ()>>,
    _control: TopicOwner<S, Control, ()>,
    _transitions: Vec<TopicOwner<S, [f32], TransitionHeader>>,
    _weights: Vec<TopicOwner<S, [f32], WeightsHeader>>,
}

pub struct Conductor<S: Service> {
    bus: Bus<S>,
    // Dropped after the ports below (fields drop in order), which keeps the services alive to the end.
    control: Outlet<S, Control>,
    episodes: Inlet<S, EpisodeEnd>,
    health: Vec<Inlet<S, Health>>,
    _topics: Topics<S>,
    slots: Vec<ProcessSlot>,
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
        let learner = s.learns().then_some(ProcessSlot::Learner);
        let slots: Vec<ProcessSlot> =
            [ProcessSlot::Physics, ProcessSlot::Controller].into_iter().chain((0..agents).map(ProcessSlot::Policy)).chain(learner).collect();
        let learning: Vec<(u32, u32)> =
            s.uav_teams().enumerate().filter(|(_, t)| t.learn).map(|(agent, t)| (agent as u32, t.role.index())).collect();
        let mut roles: Vec<u32> = learning.iter().map(|(_, role)| *role).collect();
        roles.dedup();
        let topics = Topics {
            _frame: bus.create_slice_topic(&FRAME)?,
            _actions: (0..agents).map(|a| bus.create_slice_topic(ACTION.of(a))).collect::<Result<_, _>>()?,
            _command: bus.create_slice_topic(&COMMAND)?,
            _episode: bus.create_topic(&EPISODE)?,
            _health: slots.iter().map(|s| bus.create_topic(HEALTH.of(s.index()))).collect::<Result<_, _>>()?,
            _control: bus.create_topic(&CONTROL)?,
            _transitions: learning.iter().map(|(agent, _)| bus.create_slice_topic(TRANSITION.of(*agent))).collect::<Result<_, _>>()?,
            _weights: roles.iter().map(|role| bus.create_slice_topic(WEIGHTS.of(*role))).collect::<Result<_, _>>()?,
        };
        Ok(Self {
            control: bus.outlet(&CONTROL)?,
            episodes: bus.inlet(&EPISODE)?,
            health: slots.iter().map(|s| bus.inlet(HEALTH.of(s.index()))).collect::<Result<_, _>>()?,
            _topics: topics,
            bus,
            slots,
            stall_timeout: Duration::from_secs_f64(ctx.scenario.run.stall_timeout_s),
        })
    }

    /// Every stage of the run, in slot order.
    pub fn slots(&self) -> &[ProcessSlot] {
        &self.slots
    }

    /// Waits for every stage, starts the tick, hands each finished episode to `on_episode`, and
    /// returns after the last one of the budget, or once `on_episode` breaks (self-play's phase
    /// switch). `watch` is asked at every wake-up.
    pub fn run(
        &self,
        watch: &mut dyn Watch,
        on_episode: &mut dyn FnMut(&EpisodeEnd) -> Result<ControlFlow<()>, RunFailure>,
    ) -> Result<(), RunFailure> {
        let waitset = self.bus.waitset()?;
        let attach = |e: &dyn std::fmt::Debug| BusError::Node(format!("waitset attach: {e:?}"));
        let _episode_guard = waitset.attach_notification(self.episodes.listener()).map_err(|e| attach(&e))?;
        let _health_guards = self
            .health
            .iter()
            .map(|h| waitset.attach_notification(h.listener()).map_err(|e| attach(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut seen: HashMap<u32, StageSeen> = self.slots.iter().map(|s| (s.index(), StageSeen::default())).collect();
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
            self.episodes.drain_notifications()?;
            let now = Instant::now();
            for inlet in &self.health {
                inlet.drain_notifications()?;
            }
            let mut reports = Vec::new();
            for inlet in &self.health {
                while let Some(h) = inlet.receive()? {
                    reports.push(h);
                }
            }
            for h in reports {
                let Some(stage) = seen.get_mut(&h.process) else { continue };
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
            while let Some(end) = self.episodes.receive()? {
                last_progress = now;
                tick = tick.max(end.end_tick);
                if on_episode(&end)?.is_break() || end.last != 0 {
                    return Ok(());
                }
            }
            watch.check()?;
            if !started {
                if seen.values().all(|s| s.ready) {
                    self.control.send(Control { command: ControlCommand::Start as u32 })?;
                    started = true;
                    last_progress = now;
                } else if now.duration_since(began) > STARTUP_TIMEOUT {
                    let missing = self.slots.iter().filter(|s| !seen[&s.index()].ready).map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ");
                    return Err(RunFailure::StartTimeout { missing });
                }
            } else if now.duration_since(last_progress) > self.stall_timeout {
                // Every stage that waits for input reports idle; the silent ones hold the tick.
                let fresh = 2 * IDLE_REPORT;
                let silent: Vec<ProcessSlot> =
                    self.slots.iter().copied().filter(|s| seen[&s.index()].last_idle.is_none_or(|t| now.duration_since(t) > fresh)).collect();
                let culprits: Vec<String> = silent.iter().map(|s| format!("`{s}`")).collect();
                let waiting: Vec<String> = self
                    .slots
                    .iter()
                    .filter_map(|s| seen[&s.index()].last_idle.map(|_| format!("`{s}` at tick {}", seen[&s.index()].tick)))
                    .collect();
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
