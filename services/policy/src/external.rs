//! An external brain (`brain = "external"`): another program in the place of the policy stages of
//! some agents, stepping the run itself. It joins the run that it started, observes each frame as
//! an actor would (`boidspe_shared::observation`) for every agent it drives in every arena, and
//! answers with their actions, turned into the paper's four numbers as an actor's are
//! (`[learner] action`). The Python environments of `python/` are built on it.
//!
//! The tick waits for it: physics publishes frame t, [`ExternalBrain::next_frame`] hands out the
//! observations, rewards and episode ends, [`ExternalBrain::act`] publishes the actions of tick t,
//! and the controller and physics make frame t + 1. Like every stage it reports ready and, while it
//! waits for a frame, idle; while its program works between frames it is silent, which the
//! orchestrator does not count as a stall.

use std::path::Path;
use std::time::{Duration, Instant};

use boidspe_shared::action::{cap_outputs, flown_action};
use boidspe_shared::actor::ActorLayout;
use boidspe_shared::bus::{Bus, BusError, IDLE_REPORT, Inlet, Outlet, SliceInlet, SliceOutlet};
use boidspe_shared::exploration::MAX_ACTION_DIM;
use boidspe_shared::messages::{
    ACTION, ActionHeader, CONTROL, Control, ControlCommand, FRAME, FrameHeader, HEALTH, Health, HealthKind, Member,
    ProcessSlot, UavState,
};
use boidspe_shared::observation::Observer;
use boidspe_shared::scenario::{ActionSpace, Role, Scenario, ScenarioError};
use boidspe_shared::stage::StageContext;
use iceoryx2::prelude::*;

/// How long a wait for a frame blocks before it asks its program whether to go on.
pub const WAIT_SLICE: Duration = Duration::from_millis(50);
/// How long a wait for a frame polls, yielding the core between polls, before it blocks (unless
/// `[run] poll_spins` is 0: no polling). A stage's `poll_spins` polls are over before physics has
/// stepped many arenas, and the blocking wake-up then lands on every step of the program: at 16
/// arenas its steps took about 1.4 times as long as with this (benches/python_env.py).
pub const POLL_BEFORE_BLOCKING: Duration = Duration::from_millis(2);
/// How often the services are looked for while the orchestrator creates them.
const ATTACH_RETRY: Duration = Duration::from_millis(20);

/// Why the external brain cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum ExternalError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("scenario `{0}` has no team with brain = \"external\"")]
    NoExternalTeam(String),
    #[error("the run did not come up within {seconds:.0} s: {last}")]
    AttachTimeout { seconds: f64, last: String },
    #[error("the run has stopped (its episode budget is spent, or its orchestrator stopped it)")]
    Stopped,
    #[error("actions before the first frame: wait for a frame first")]
    NoFrame,
    #[error("actions of {got} numbers; expected {arenas} arenas × {agents} agents × {dim} = {expected}")]
    Shape { got: usize, expected: usize, arenas: usize, agents: usize, dim: usize },
    #[error("action {index} of agent {agent} in arena {arena} is {value}: every action must be finite")]
    NonFinite { arena: usize, agent: u32, index: usize, value: f32 },
    #[error("frame of {arenas} arenas × {uavs} UAVs in {states} states; expected {expected_arenas} × {expected_uavs}")]
    Frame { arenas: u32, uavs: u32, states: usize, expected_arenas: u32, expected_uavs: u32 },
}

/// One agent the external brain drives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExternalAgent {
    /// Its UAV index within an arena.
    pub uav: u32,
    pub role: Role,
    /// Its index among the agents of its role that the brain drives (0, 1, …).
    pub index: u32,
}

impl ExternalAgent {
    /// `pursuer_0`, `evader_0`: how the Python environments name it.
    pub fn name(&self) -> String {
        format!("{}_{}", self.role.name(), self.index)
    }
}

/// The agents of `s` that an external brain drives, in UAV order.
pub fn external_agents(s: &Scenario) -> Vec<ExternalAgent> {
    let mut per_role = [0u32; 2];
    let teams: Vec<_> = s.uav_teams().collect();
    s.external_agents()
        .into_iter()
        .map(|uav| {
            let role = teams[uav as usize].role;
            let index = per_role[role.index() as usize];
            per_role[role.index() as usize] += 1;
            ExternalAgent { uav, role, index }
        })
        .collect()
}

/// What one frame holds for the external brain, written into its caller's buffers (in arena
/// order, then agent order): `obs` and `final_obs` of `arenas × agents × obs_dim`, `reward` of
/// `arenas × agents`, `ended` and `episode` of `arenas`.
#[derive(Debug)]
pub struct FrameOut<'a> {
    pub obs: &'a mut [f32],
    pub reward: &'a mut [f32],
    /// The [`Outcome`](boidspe_shared::messages::Outcome) (as its `u32`) of the episode this tick
    /// ended in the arena, or 0; `obs` is then already the next episode's first observation.
    pub ended: &'a mut [u32],
    /// The observations the ended episodes ended in (Gymnasium's `final_obs`); the rows of
    /// arenas that go on are left as they are.
    pub final_obs: &'a mut [f32],
    /// The arena's episode index that `obs` belongs to.
    pub episode: &'a mut [u32],
}

pub struct ExternalBrain<S: Service> {
    // Ports first: they drop before the bus's node.
    frames: SliceInlet<S, FrameHeader, UavState>,
    actions: Vec<SliceOutlet<S, ActionHeader, [f32; 4]>>,
    health: Vec<Outlet<S, Health>>,
    control: Inlet<S, Control>,
    _bus: Bus<S>,
    agents: Vec<ExternalAgent>,
    observers: Vec<Observer>,
    slots: Vec<ProcessSlot>,
    arenas: u32,
    uavs: u32,
    layout: ActorLayout,
    space: ActionSpace,
    poll_spins: u32,
    /// The tick of the frame handed out and not yet answered.
    pending: Option<u64>,
    last_tick: u64,
    scenario: Scenario,
}

impl<S: Service> ExternalBrain<S> {
    /// Joins run `run_id`, whose orchestrator writes its resolved scenario into `run_dir` and then
    /// creates the run's services: waits for both, up to `timeout`, asking `keep_waiting` between
    /// looks (the program's own checks: its orchestrator alive, no Ctrl-C). Reports every agent
    /// it drives ready.
    pub fn attach<E: From<ExternalError>>(
        run_id: &str,
        run_dir: &Path,
        timeout: Duration,
        mut keep_waiting: impl FnMut() -> Result<(), E>,
    ) -> Result<Self, E> {
        let began = Instant::now();
        let scenario_file = run_dir.join("scenario.toml");
        let mut last = format!("{} not written", scenario_file.display());
        loop {
            if let Ok(text) = std::fs::read_to_string(&scenario_file) {
                match Self::join(run_id, &text, &scenario_file, run_dir) {
                    Ok(brain) => return Ok(brain),
                    Err(ExternalError::Bus(e)) => last = e.to_string(),
                    Err(e) => return Err(e.into()),
                }
            }
            if began.elapsed() > timeout {
                return Err(ExternalError::AttachTimeout { seconds: timeout.as_secs_f64(), last }.into());
            }
            keep_waiting()?;
            std::thread::sleep(ATTACH_RETRY);
        }
    }

    fn join(run_id: &str, text: &str, file: &Path, run_dir: &Path) -> Result<Self, ExternalError> {
        let ctx = StageContext::from_text(run_id, text, file, run_dir)?;
        let s = ctx.scenario.clone();
        let agents = external_agents(&s);
        if agents.is_empty() {
            return Err(ExternalError::NoExternalTeam(s.name));
        }
        let bus = Bus::<S>::join(run_id, "external", ctx.topology(), ctx.scenario_hash)?;
        let arenas = s.arena.count;
        let slots: Vec<ProcessSlot> = agents.iter().map(|a| ProcessSlot::Policy(a.uav)).collect();
        let brain = Self {
            frames: bus.slice_inlet(&FRAME)?,
            actions: agents
                .iter()
                .map(|a| bus.slice_outlet(ACTION.of(a.uav), arenas as usize))
                .collect::<Result<_, _>>()?,
            health: slots.iter().map(|slot| bus.outlet(HEALTH.of(slot.index()))).collect::<Result<_, _>>()?,
            control: bus.inlet(&CONTROL)?,
            _bus: bus,
            observers: agents.iter().map(|a| Observer::of_agent(&s, a.uav as usize)).collect(),
            agents,
            slots,
            arenas,
            uavs: s.uavs_per_arena(),
            layout: ActorLayout::of_scenario(&s),
            space: s.learner.action,
            poll_spins: s.run.poll_spins,
            pending: None,
            last_tick: 0,
            scenario: s,
        };
        brain.report(HealthKind::Ready)?;
        Ok(brain)
    }

    fn report(&self, kind: HealthKind) -> Result<(), BusError> {
        for (outlet, slot) in self.health.iter().zip(&self.slots) {
            outlet.send(Health { process: slot.index(), kind: kind as u32, tick: self.last_tick })?;
        }
        Ok(())
    }

    /// The run's resolved scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn agents(&self) -> &[ExternalAgent] {
        &self.agents
    }

    pub fn arenas(&self) -> usize {
        self.arenas as usize
    }

    pub fn obs_dim(&self) -> usize {
        self.layout.obs_dim as usize
    }

    pub fn action_dim(&self) -> usize {
        self.layout.action_dim as usize
    }

    /// The members of the run this brain plays, as the orchestrator names them.
    pub fn members(&self) -> Vec<Member> {
        self.slots.iter().map(|&slot| Member { pipeline: 0, slot }).collect()
    }

    /// Fails once the orchestrator has said stop.
    fn check_control(&self) -> Result<(), ExternalError> {
        while let Some(c) = self.control.receive()? {
            if c.command == ControlCommand::Stop as u32 {
                return Err(ExternalError::Stopped);
            }
        }
        Ok(())
    }

    /// Waits for the next frame and writes it into `out` (see [`FrameOut`]); returns its tick.
    /// Between waits of [`WAIT_SLICE`] it asks `keep_waiting`, and it reports idle every
    /// [`IDLE_REPORT`], as a stage does.
    pub fn next_frame<E: From<ExternalError>>(
        &mut self,
        out: &mut FrameOut<'_>,
        mut keep_waiting: impl FnMut() -> Result<(), E>,
    ) -> Result<u64, E> {
        let began = Instant::now();
        let mut quiet_since = began;
        loop {
            if let Some(tick) = self.take_frame(out)? {
                return Ok(tick);
            }
            if self.poll_spins > 0 && began.elapsed() < POLL_BEFORE_BLOCKING {
                std::thread::yield_now();
                continue;
            }
            self.check_control()?;
            self.frames
                .listener()
                .timed_wait(|_| {}, WAIT_SLICE)
                .map_err(|e| ExternalError::Bus(BusError::Node(format!("frame listener: {e:?}"))))?;
            if quiet_since.elapsed() >= IDLE_REPORT {
                self.report(HealthKind::Idle).map_err(ExternalError::from)?;
                quiet_since = Instant::now();
            }
            keep_waiting()?;
        }
    }

    fn take_frame(&mut self, out: &mut FrameOut<'_>) -> Result<Option<u64>, ExternalError> {
        let Some(frame) = self.frames.receive()? else { return Ok(None) };
        let header = *frame.user_header();
        let states = frame.payload();
        let (n, arenas) = (self.uavs as usize, self.arenas as usize);
        if header.arenas != self.arenas || header.uavs_per_arena != self.uavs || states.len() != header.len() {
            return Err(ExternalError::Frame {
                arenas: header.arenas,
                uavs: header.uavs_per_arena,
                states: states.len(),
                expected_arenas: self.arenas,
                expected_uavs: self.uavs,
            });
        }
        let (d, k) = (self.obs_dim(), self.agents.len());
        let (states, finals) = states.split_at(n * arenas);
        let mut ended_states = finals.chunks_exact(n);
        for a in 0..arenas {
            let arena = &states[a * n..(a + 1) * n];
            let last = if arena[0].ended != 0 { ended_states.next() } else { None };
            out.ended[a] = arena[0].ended;
            out.episode[a] = arena[0].episode;
            for (j, (agent, observer)) in self.agents.iter().zip(&self.observers).enumerate() {
                let row = (a * k + j) * d..(a * k + j + 1) * d;
                observer.observe(arena, &mut out.obs[row.clone()]);
                out.reward[a * k + j] = arena[agent.uav as usize].reward;
                if let Some(last) = last {
                    observer.observe(last, &mut out.final_obs[row]);
                }
            }
        }
        self.pending = Some(header.tick);
        self.last_tick = header.tick;
        Ok(Some(header.tick))
    }

    /// Publishes the actions of the frame last handed out: `actions` holds each arena's, agent
    /// by agent, `action_dim` numbers each (the actor's outputs, capped as an actor's are). A
    /// wrong length or a non-finite number is refused and nothing is published.
    pub fn act(&mut self, actions: &[f32]) -> Result<(), ExternalError> {
        let tick = self.pending.ok_or(ExternalError::NoFrame)?;
        let (arenas, k, dim) = (self.arenas(), self.agents.len(), self.action_dim());
        let expected = arenas * k * dim;
        if actions.len() != expected {
            return Err(ExternalError::Shape { got: actions.len(), expected, arenas, agents: k, dim });
        }
        if let Some(i) = actions.iter().position(|x| !x.is_finite()) {
            let (arena, j) = (i / (k * dim), i / dim % k);
            return Err(ExternalError::NonFinite {
                arena,
                agent: self.agents[j].uav,
                index: i % dim,
                value: actions[i],
            });
        }
        self.check_control()?;
        for (j, (outlet, agent)) in self.actions.iter().zip(&self.agents).enumerate() {
            let header = ActionHeader { tick, agent: agent.uav, arenas: self.arenas };
            outlet.publish(header, arenas, |a| {
                let mut output = [0.0; MAX_ACTION_DIM];
                let start = (a * k + j) * dim;
                output[..dim].copy_from_slice(&actions[start..start + dim]);
                cap_outputs(self.space, &mut output[..dim]);
                flown_action(self.space, &output[..dim])
            })?;
        }
        self.pending = None;
        Ok(())
    }
}
