//! The orchestrator's side of a run's bus, independent of how the stages run (processes or, in
//! tests, threads): it creates every topic of every rollout pipeline, waits until every stage is
//! ready, starts the tick, collects finished episodes, watches for a stall, and stops the stages.
//!
//! A run split across hosts (`orchestrator up --role`) is conducted from the learner's host: its
//! conductor hears the remote stages' health and episodes and sends them control through the link
//! ([`CROSSES_HOSTS`](boidspe_shared::messages::CROSSES_HOSTS)). A rollout host's orchestrator is a
//! [`Follower`]: it creates its pipelines' topics and watches its stages until the run's stop.

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use boidspe_shared::bus::{Bus, BusError, IDLE_REPORT, Inlet, Outlet, TopicOwner};
use boidspe_shared::messages::{
    ACTION, ActionHeader, COMMAND, CONTROL, CommandHeader, Control, ControlCommand, EPISODE, EPISODE_TAKEN, EpisodeEnd,
    EpisodeTaken, FRAME, FrameHeader, HEALTH, Health, HealthKind, Member, ProcessSlot, TRANSITION, TransitionHeader,
    UavState, WEIGHTS, WeightsHeader,
};
use boidspe_shared::resume::ResumePoint;
use boidspe_shared::stage::StageContext;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

/// How long the stages may take to come up.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// How long the learner's host waits for the stages of the other hosts: their orchestrators may be
/// started after it, by hand.
pub const REMOTE_STARTUP_TIMEOUT: Duration = Duration::from_secs(600);
/// How long a rollout host's stages may go on after their pipelines' last episode before their
/// orchestrator stops them itself (the stop message from the learner's host did not come).
pub const FOLLOW_GRACE: Duration = Duration::from_secs(10);
/// How often the conductor looks at its children when nothing arrives.
const POLL: Duration = Duration::from_millis(20);

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    #[error("process `{name}` {how}")]
    ProcessExited { name: String, how: String, slot: Member },
    #[error("no progress for {seconds:.1} s at tick {tick}: {culprits} stopped responding")]
    Hung { culprits: String, tick: u64, seconds: f64, slots: Vec<Member> },
    #[error("{missing} did not come up within {seconds} s")]
    StartTimeout { missing: String, seconds: u64 },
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
    /// With `[run] await_episodes` only.
    _taken: Vec<TopicOwner<S, EpisodeTaken, ()>>,
    _health: Vec<TopicOwner<S, Health, ()>>,
    _control: TopicOwner<S, Control, ()>,
    _transitions: Vec<TopicOwner<S, [f32], TransitionHeader>>,
    _weights: Vec<TopicOwner<S, [f32], WeightsHeader>>,
}

/// What of a run one host holds. The host with the learner conducts the run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hosting {
    /// The learner runs here.
    pub learner: bool,
    /// The rollout pipelines that run here.
    pub pipelines: Vec<u32>,
    /// The Zenoh endpoints of the link to the other hosts; none for a run on one host.
    pub link: Option<Endpoints>,
}

/// Where a link listens and whom it connects to (Zenoh endpoints, e.g. `tcp/10.0.0.1:7447`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Endpoints {
    pub listen: Vec<String>,
    pub connect: Vec<String>,
}

/// Which part of a run this host plays (`orchestrator up --role`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HostPart {
    /// The whole run on this host.
    All,
    /// The learner, and the conductor of the whole run; the rollout pipelines run on other hosts.
    Learner,
    /// Rollout pipelines (physics, controller, policies) of a run whose learner runs on another host.
    Rollout,
}

/// Why a host cannot take the part it was given.
#[derive(Debug, thiserror::Error)]
pub enum HostingError {
    #[error("--listen, --connect and --pipelines split a run across hosts: give --role learner or --role rollout too")]
    SplitWithoutRole,
    #[error("a run split across hosts needs --listen or --connect (Zenoh endpoints, e.g. tcp/0.0.0.0:7447)")]
    NoEndpoint,
    #[error("{flag} {source}")]
    Endpoint { flag: &'static str, source: boidspe_shared::endpoint::EndpointError },
    #[error("scenario `{0}` has no learning team: only a learner's run is split across hosts")]
    NothingLearns(String),
    #[error("scenario `{0}` plays self-play, whose phase switches restart every stage: not supported across hosts")]
    SelfPlay(String),
    #[error(
        "scenario `{0}` sets `[run] await_episodes`: physics would wait for an orchestrator on another host; not supported across hosts"
    )]
    AwaitsEpisodes(String),
    #[error(
        "scenario `{scenario}` restarts {slot} on failure (`[restart]`): a run split across hosts does not restart"
    )]
    Restarts { scenario: String, slot: ProcessSlot },
    #[error("--pipelines names a rollout host's pipelines: give it with --role rollout")]
    PipelinesOnLearner,
    #[error("--pipelines {pipeline}: scenario `{scenario}` has pipelines 0..{count} (`[scale] pipelines`)")]
    NoSuchPipeline { pipeline: u32, scenario: String, count: u32 },
    #[error("--pipelines names a pipeline twice")]
    PipelineTwice,
}

impl Hosting {
    /// What `role` holds of `scenario`, with the link's `endpoints` and, on a rollout host, the
    /// pipelines it plays (all if none are given). Refuses what a split run cannot do, saying why.
    pub fn for_role(
        s: &boidspe_shared::scenario::Scenario,
        role: HostPart,
        endpoints: Endpoints,
        pipelines: Vec<u32>,
    ) -> Result<Self, HostingError> {
        let split = endpoints != Endpoints::default() || !pipelines.is_empty();
        if role == HostPart::All {
            return match split {
                true => Err(HostingError::SplitWithoutRole),
                false => Ok(Self::whole(s)),
            };
        }
        if endpoints == Endpoints::default() {
            return Err(HostingError::NoEndpoint);
        }
        for (flag, endpoint) in
            endpoints.listen.iter().map(|e| ("--listen", e)).chain(endpoints.connect.iter().map(|e| ("--connect", e)))
        {
            boidspe_shared::endpoint::check(endpoint).map_err(|source| HostingError::Endpoint { flag, source })?;
        }
        if !s.learns() {
            return Err(HostingError::NothingLearns(s.name.clone()));
        }
        if s.self_play.is_some() {
            return Err(HostingError::SelfPlay(s.name.clone()));
        }
        if s.run.await_episodes {
            return Err(HostingError::AwaitsEpisodes(s.name.clone()));
        }
        let restarting = [ProcessSlot::Physics, ProcessSlot::Controller, ProcessSlot::Policy(0), ProcessSlot::Learner]
            .into_iter()
            .find(|slot| slot.restart_policy(&s.restart) == boidspe_shared::scenario::RestartPolicy::OnFailure);
        if let Some(slot) = restarting {
            return Err(HostingError::Restarts { scenario: s.name.clone(), slot });
        }
        match role {
            HostPart::Learner if !pipelines.is_empty() => Err(HostingError::PipelinesOnLearner),
            HostPart::Learner => Ok(Self { learner: true, pipelines: Vec::new(), link: Some(endpoints) }),
            _ => {
                let count = s.scale.pipelines;
                if let Some(&pipeline) = pipelines.iter().find(|&&p| p >= count) {
                    return Err(HostingError::NoSuchPipeline { pipeline, scenario: s.name.clone(), count });
                }
                let mut sorted = pipelines.clone();
                sorted.sort_unstable();
                sorted.dedup();
                if sorted.len() != pipelines.len() {
                    return Err(HostingError::PipelineTwice);
                }
                let pipelines = if sorted.is_empty() { (0..count).collect() } else { sorted };
                Ok(Self { learner: false, pipelines, link: Some(endpoints) })
            }
        }
    }

    /// The whole run on this host.
    pub fn whole(scenario: &boidspe_shared::scenario::Scenario) -> Self {
        Self { learner: true, pipelines: (0..scenario.scale.pipelines).collect(), link: None }
    }

    /// Whether `member` runs on this host.
    pub fn runs(&self, member: &Member) -> bool {
        match member.slot {
            ProcessSlot::Learner => self.learner,
            ProcessSlot::Link => self.link.is_some(),
            _ => self.pipelines.contains(&member.pipeline),
        }
    }
}

impl<S: Service> Topics<S> {
    /// Creates the topics of `pipelines` and the run's own (control, weights): every pipeline's on
    /// the conducting host, a rollout host's own on it.
    fn create(
        bus: &Bus<S>,
        s: &boidspe_shared::scenario::Scenario,
        pipelines: &[u32],
        members: &[Member],
    ) -> Result<Self, BusError> {
        let agents = s.uavs_per_arena();
        let learning: Vec<(u32, u32)> = s
            .uav_teams()
            .enumerate()
            .filter(|(_, t)| t.learn)
            .map(|(agent, t)| (agent as u32, t.role.index()))
            .collect();
        let mut roles: Vec<u32> = learning.iter().map(|(_, role)| *role).collect();
        roles.dedup();
        Ok(Self {
            _frame: pipelines
                .iter()
                .map(|&p| bus.create_slice_topic(FRAME.in_pipeline(p)))
                .collect::<Result<_, _>>()?,
            _actions: pipelines
                .iter()
                .flat_map(|&p| (0..agents).map(move |a| ACTION.of(a).in_pipeline(p)))
                .map(|c| bus.create_slice_topic(c))
                .collect::<Result<_, _>>()?,
            _command: pipelines
                .iter()
                .map(|&p| bus.create_slice_topic(COMMAND.in_pipeline(p)))
                .collect::<Result<_, _>>()?,
            _episode: pipelines.iter().map(|&p| bus.create_topic(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?,
            _taken: pipelines
                .iter()
                .filter(|_| s.run.await_episodes)
                .map(|&p| bus.create_topic(EPISODE_TAKEN.in_pipeline(p)))
                .collect::<Result<_, _>>()?,
            _health: members
                .iter()
                .map(|m| bus.create_topic(HEALTH.of(m.slot.index()).in_pipeline(m.pipeline)))
                .collect::<Result<_, _>>()?,
            _control: bus.create_topic(&CONTROL)?,
            _transitions: pipelines
                .iter()
                .flat_map(|&p| learning.iter().map(move |(agent, _)| TRANSITION.of(*agent).in_pipeline(p)))
                .map(|c| bus.create_slice_topic(c))
                .collect::<Result<_, _>>()?,
            _weights: roles.iter().map(|role| bus.create_slice_topic(WEIGHTS.of(*role))).collect::<Result<_, _>>()?,
        })
    }
}

/// Every stage of pipelines `pipelines`, in slot order, then the learner if there is one.
fn stages_of(s: &boidspe_shared::scenario::Scenario, pipelines: &[u32], learner: bool) -> Vec<Member> {
    let agents = s.uavs_per_arena();
    let learner = (learner && s.learns()).then_some(Member { pipeline: 0, slot: ProcessSlot::Learner });
    pipelines
        .iter()
        .flat_map(|&pipeline| {
            [ProcessSlot::Physics, ProcessSlot::Controller]
                .into_iter()
                .chain((0..agents).map(ProcessSlot::Policy))
                .map(move |slot| Member { pipeline, slot })
        })
        .chain(learner)
        .collect()
}

pub struct Conductor<S: Service> {
    bus: Bus<S>,
    // Dropped after the ports below (fields drop in order), which keeps the services alive to the end.
    control: Outlet<S, Control>,
    /// Each pipeline's episodes, and with `[run] await_episodes` the word to its physics that each
    /// was taken.
    episodes: Vec<Inlet<S, EpisodeEnd>>,
    taken: Vec<Outlet<S, EpisodeTaken>>,
    health: Vec<Inlet<S, Health>>,
    _topics: Topics<S>,
    members: Vec<Member>,
    /// The policies that the program that started the run plays (`brain = "external"`): no
    /// process of the run's; their silence is that program's time, not a stall.
    external: Vec<Member>,
    /// The pipelines that play in this segment (a resumed run's others spent their share).
    playing: Vec<bool>,
    stall_timeout: Duration,
    startup_timeout: Duration,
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
    /// Creates every topic of the run (before any stage starts). `remote` says whether some
    /// stages run on other hosts (they may come up later).
    pub fn new(ctx: &StageContext, remote: bool) -> Result<Self, BusError> {
        let bus = Bus::<S>::join(&ctx.run_id, "orchestrator", ctx.topology(), ctx.scenario_hash)?;
        let s = &ctx.scenario;
        let pipelines: Vec<u32> = (0..s.scale.pipelines).collect();
        let members = stages_of(s, &pipelines, true);
        let topics = Topics::create(&bus, s, &pipelines, &members)?;
        let resume =
            ResumePoint::read(&ctx.run_dir, s.total_arenas() as usize).map_err(|e| BusError::Node(e.to_string()))?;
        Ok(Self {
            control: bus.outlet(&CONTROL)?,
            episodes: pipelines.iter().map(|&p| bus.inlet(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?,
            taken: pipelines
                .iter()
                .filter(|_| s.run.await_episodes)
                .map(|&p| bus.outlet(EPISODE_TAKEN.in_pipeline(p)))
                .collect::<Result<_, _>>()?,
            health: members
                .iter()
                .map(|m| bus.inlet(HEALTH.of(m.slot.index()).in_pipeline(m.pipeline)))
                .collect::<Result<_, _>>()?,
            _topics: topics,
            bus,
            external: s
                .external_agents()
                .into_iter()
                .map(|agent| Member { pipeline: 0, slot: ProcessSlot::Policy(agent) })
                .collect(),
            members,
            playing: pipelines.iter().map(|&p| !resume.pipeline_spent(s, p)).collect(),
            stall_timeout: Duration::from_secs_f64(ctx.scenario.run.stall_timeout_s),
            startup_timeout: if remote { REMOTE_STARTUP_TIMEOUT } else { STARTUP_TIMEOUT },
        })
    }

    /// Every stage of the run, pipeline by pipeline in slot order, then the learner.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// The members that the program that started the run plays: no process to start for them.
    pub fn external(&self) -> &[Member] {
        &self.external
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
        let _episode_guards = self
            .episodes
            .iter()
            .map(|e| waitset.attach_notification(e.listener()).map_err(|e| attach(&e)))
            .collect::<Result<Vec<_>, _>>()?;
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
                Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                    return Err(RunFailure::Interrupted);
                }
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
                    // A stage reports idle only from its serving loop: it is ready too. Across
                    // hosts its one ready report may come before the link bridges its health.
                    k if k == HealthKind::Idle as u32 => {
                        stage.ready = true;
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
                    if let Some(taken) = self.taken.get(pipeline) {
                        taken.send(EpisodeTaken { end_tick: end.end_tick, arena: end.arena, reserved: 0 })?;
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
                } else if now.duration_since(began) > self.startup_timeout {
                    let missing = self
                        .members
                        .iter()
                        .filter(|m| !seen[m].ready)
                        .map(|m| match self.external.contains(m) {
                            true => format!("`{m}` (an external brain: its program joins the run)"),
                            false => format!("`{m}`"),
                        })
                        .collect::<Vec<_>>()
                        .join(", ");
                    return Err(RunFailure::StartTimeout { missing, seconds: self.startup_timeout.as_secs() });
                }
            } else if now.duration_since(last_progress) > self.stall_timeout {
                // Every stage that waits for input reports idle; the silent ones hold the tick.
                let fresh = 2 * IDLE_REPORT;
                let silent: Vec<Member> = self
                    .members
                    .iter()
                    .copied()
                    .filter(|m| seen[m].last_idle.is_none_or(|t| now.duration_since(t) > fresh))
                    .collect();
                // Everything else waits on the external brain: its program takes its time.
                if !silent.is_empty() && silent.iter().all(|m| self.external.contains(m)) {
                    last_progress = now;
                    continue;
                }
                let culprits: Vec<String> = silent.iter().map(|m| format!("`{m}`")).collect();
                let waiting: Vec<String> = self
                    .members
                    .iter()
                    .filter_map(|m| seen[m].last_idle.map(|_| format!("`{m}` at tick {}", seen[m].tick)))
                    .collect();
                let culprits = match (culprits.is_empty(), waiting.is_empty()) {
                    (true, _) => format!("no stage (all wait: {})", waiting.join(", ")),
                    (false, true) => culprits.join(", "),
                    (false, false) => format!("{} (the others wait: {})", culprits.join(", "), waiting.join(", ")),
                };
                return Err(RunFailure::Hung {
                    culprits,
                    tick,
                    seconds: now.duration_since(last_progress).as_secs_f64(),
                    slots: silent,
                });
            }
        }
    }

    /// Tells every stage to finish.
    pub fn stop(&self) -> Result<(), BusError> {
        self.control.send(Control { command: ControlCommand::Stop as u32 })
    }
}

/// What a rollout host's [`Follower`] asks of its stages at every wake-up.
pub trait Exits {
    /// Fails when a stage ended badly; `true` once every stage has exited.
    fn exited(&mut self) -> Result<bool, RunFailure>;
}

/// How a rollout host's part of a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Followed {
    /// Every stage exited at the run's stop message.
    Stopped,
    /// The pipelines played their last episodes, but no stop came within [`FOLLOW_GRACE`].
    NoStop,
}

/// A rollout host's orchestrator: the topics of its pipelines and of the run, created before its
/// stages and its link start, and its pipelines' episodes and health, watched until the stop
/// message from the conducting host ends its stages. It cannot tell the stages to stop (its stop
/// would cross to every host); the stop ladder's signals do when the conducting host goes quiet.
pub struct Follower<S: Service> {
    bus: Bus<S>,
    episodes: Vec<Inlet<S, EpisodeEnd>>,
    health: Vec<Inlet<S, Health>>,
    _topics: Topics<S>,
    members: Vec<Member>,
    stall_timeout: Duration,
}

impl<S: Service> Follower<S>
where
    Listener<S>: SynchronousMultiplexing,
{
    /// Creates the topics of `pipelines` (those this host runs) and of the run.
    pub fn new(ctx: &StageContext, pipelines: &[u32]) -> Result<Self, BusError> {
        let bus = Bus::<S>::join(&ctx.run_id, "orchestrator", ctx.topology(), ctx.scenario_hash)?;
        let members = stages_of(&ctx.scenario, pipelines, false);
        let topics = Topics::create(&bus, &ctx.scenario, pipelines, &members)?;
        Ok(Self {
            episodes: pipelines.iter().map(|&p| bus.inlet(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?,
            health: members
                .iter()
                .map(|m| bus.inlet(HEALTH.of(m.slot.index()).in_pipeline(m.pipeline)))
                .collect::<Result<_, _>>()?,
            _topics: topics,
            bus,
            members,
            stall_timeout: Duration::from_secs_f64(ctx.scenario.run.stall_timeout_s),
        })
    }

    /// The stages this host runs, pipeline by pipeline in slot order.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Hands each of this host's finished episodes to `on_episode` until every stage has exited,
    /// or until [`FOLLOW_GRACE`] after the last pipeline's last episode. Fails when the run does
    /// not start within [`REMOTE_STARTUP_TIMEOUT`] or, once started, makes no progress for the
    /// scenario's stall timeout (the conducting host or the link is gone).
    pub fn follow(
        &self,
        stages: &mut dyn Exits,
        on_episode: &mut dyn FnMut(&EpisodeEnd),
    ) -> Result<Followed, RunFailure> {
        let waitset = self.bus.waitset()?;
        let attach = |e: &dyn std::fmt::Debug| BusError::Node(format!("waitset attach: {e:?}"));
        let _guards = self
            .episodes
            .iter()
            .map(|e| e.listener())
            .chain(self.health.iter().map(|h| h.listener()))
            .map(|l| waitset.attach_notification(l).map_err(|e| attach(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut playing = vec![true; self.episodes.len()];
        let mut played_out: Option<Instant> = None;
        let began = Instant::now();
        let (mut started, mut last_progress, mut tick) = (false, began, 0u64);
        loop {
            match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL) {
                Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                    return Err(RunFailure::Interrupted);
                }
                Ok(_) => {}
                Err(e) => return Err(BusError::Node(format!("waitset: {e:?}")).into()),
            }
            let now = Instant::now();
            for inlet in &self.health {
                inlet.drain_notifications()?;
                while let Some(h) = inlet.receive()? {
                    if h.kind == HealthKind::Progress as u32 {
                        (started, last_progress, tick) = (true, now, tick.max(h.tick));
                    }
                }
            }
            for (inlet, playing) in self.episodes.iter().zip(&mut playing) {
                inlet.drain_notifications()?;
                while let Some(end) = inlet.receive()? {
                    (started, last_progress, tick) = (true, now, tick.max(end.end_tick));
                    on_episode(&end);
                    *playing &= end.last == 0;
                }
            }
            if stages.exited()? {
                return Ok(Followed::Stopped);
            }
            if !playing.contains(&true) {
                if played_out.get_or_insert(now).elapsed() > FOLLOW_GRACE {
                    return Ok(Followed::NoStop);
                }
            } else if !started && now.duration_since(began) > REMOTE_STARTUP_TIMEOUT {
                return Err(RunFailure::StartTimeout {
                    missing: "the learner's host (its start)".into(),
                    seconds: REMOTE_STARTUP_TIMEOUT.as_secs(),
                });
            } else if started && now.duration_since(last_progress) > self.stall_timeout {
                let culprits = "the learner's host or the link (this host's stages wait)".into();
                return Err(RunFailure::Hung {
                    culprits,
                    tick,
                    seconds: now.duration_since(last_progress).as_secs_f64(),
                    slots: Vec::new(),
                });
            }
        }
    }
}
