//! The process harness every pipeline stage shares: its command line, its context (the run and
//! the resolved scenario), the wait loop over iceoryx2 (input, control, idle reports), tracing
//! with one span per process, exit codes, and the orphan guard.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::signal::SignalHandler;

use crate::bus::{Bus, BusError, IDLE_REPORT, Inlet, Outlet, RECHECK, Topology};
use crate::hash::fnv1a;
use crate::messages::{CONTROL, Control, ControlCommand, HEALTH, Health, HealthKind, ProcessSlot};
use crate::scenario::{Scenario, ScenarioError};

/// Exit status 1: the run failed at run time.
pub const EXIT_FAILURE: u8 = 1;
/// Exit status 2: bad input (a scenario, an argument).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Why a stage stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error(transparent)]
    BadInput(#[from] ScenarioError),
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("{0}")]
    Failure(String),
}

impl StageError {
    pub fn exit_code(&self) -> u8 {
        match self {
            StageError::BadInput(_) => EXIT_BAD_INPUT,
            _ => EXIT_FAILURE,
        }
    }
}

/// The command line every stage process takes (the orchestrator passes it).
#[derive(Clone, Debug, clap::Args)]
pub struct StageArgs {
    /// Run id: selects the run's iceoryx2 domain.
    #[arg(long)]
    pub run_id: String,
    /// The resolved scenario of the run.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run directory (recordings go there).
    #[arg(long)]
    pub run_dir: PathBuf,
    /// The rollout pipeline this stage belongs to (`[scale] pipelines`; the learner serves all).
    #[arg(long, default_value_t = 0)]
    pub pipeline: u32,
}

/// What a stage knows about its run.
#[derive(Clone, Debug)]
pub struct StageContext {
    pub run_id: String,
    pub scenario: Scenario,
    /// [`fnv1a`] of the resolved scenario's text, carried as a service attribute.
    pub scenario_hash: u64,
    pub run_dir: PathBuf,
    /// The rollout pipeline of this stage: its arenas are the scenario's global arenas
    /// `pipeline × arena.count ..` (the seeds, episode table and resume point use those indices).
    pub pipeline: u32,
}

impl StageContext {
    pub fn load(args: &StageArgs) -> Result<Self, ScenarioError> {
        let text = crate::scenario::read_text(&args.scenario)?;
        let ctx = Self::from_text(&args.run_id, &text, &args.scenario, &args.run_dir)?;
        if args.pipeline >= ctx.scenario.scale.pipelines {
            return Err(ScenarioError {
                file: args.scenario.clone(),
                line: 0,
                key: "scale.pipelines".into(),
                kind: crate::scenario::ErrorKind::Inconsistent,
                message: format!("--pipeline {} of a run of {} pipelines", args.pipeline, ctx.scenario.scale.pipelines),
            });
        }
        Ok(Self { pipeline: args.pipeline, ..ctx })
    }

    /// The context of a run whose resolved scenario is `text`.
    pub fn from_text(
        run_id: &str,
        text: &str,
        file: &std::path::Path,
        run_dir: &std::path::Path,
    ) -> Result<Self, ScenarioError> {
        Ok(Self {
            run_id: run_id.into(),
            scenario: Scenario::parse(text, file)?,
            scenario_hash: fnv1a(text.as_bytes()),
            run_dir: run_dir.into(),
            pipeline: 0,
        })
    }

    pub fn topology(&self) -> Topology {
        Topology { agents: self.scenario.uavs_per_arena() as usize, pipelines: self.scenario.scale.pipelines as usize }
    }

    /// The global index of this pipeline's first arena.
    pub fn first_arena(&self) -> u32 {
        self.scenario.first_arena(self.pipeline)
    }

    pub fn join<S: Service>(&self, slot: ProcessSlot) -> Result<Bus<S>, BusError> {
        let member = crate::messages::Member { pipeline: self.pipeline, slot };
        Ok(Bus::join(&self.run_id, &member.to_string(), self.topology(), self.scenario_hash)?
            .in_pipeline(self.pipeline))
    }
}

/// How a stage's loop ended without error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// The orchestrator said stop.
    Stopped,
    /// SIGTERM or SIGINT.
    Terminated,
}

/// Most input listeners one stage waits on: the controller waits on every agent's actions and the
/// frame, the learner on every learning agent's transitions and the episodes of every pipeline.
pub const MAX_INPUTS: usize = (crate::limits::MAX_PIPELINES * (crate::limits::MAX_UAVS_PER_ARENA + 1)) as usize;

/// A stage's links to the orchestrator: control in, health out.
pub struct StageLinks<S: Service> {
    slot: ProcessSlot,
    /// Polls of the input, each followed by `sched_yield`, before a wait blocks.
    poll_spins: u32,
    control: Inlet<S, Control>,
    health: Outlet<S, Health>,
}

impl<S: Service> StageLinks<S> {
    /// `poll_spins` is the scenario's `run.poll_spins`.
    pub fn new(bus: &Bus<S>, slot: ProcessSlot, poll_spins: u32) -> Result<Self, BusError> {
        Ok(Self { slot, poll_spins, control: bus.inlet(&CONTROL)?, health: bus.outlet(HEALTH.of(slot.index()))? })
    }

    pub fn report(&self, kind: HealthKind, tick: u64) -> Result<(), BusError> {
        self.health.send(Health { process: self.slot.index(), kind: kind as u32, tick })
    }

    /// Reports ready, then waits for `input` until the orchestrator says stop. `on_input` runs
    /// after every wake-up and every quiet [`IDLE_REPORT`] and returns the last tick completed;
    /// `on_start` runs once, on the orchestrator's start. A stage that makes no progress for
    /// [`IDLE_REPORT`] sends an idle report, which is how the orchestrator tells a hung stage from
    /// the ones waiting on it.
    ///
    /// Before it blocks, a stage polls its input up to `poll_spins` times, yielding the core
    /// between polls: in lockstep the next input is usually a few microseconds away, and a
    /// blocking wake-up puts the scheduler's wake-up latency on the critical path of every hop
    /// (`benches/run.sh` and `docs/benchmarks.md` measure the trade-off). Yielding keeps the
    /// spinners from starving the stage that works, so every poll yields; after the spins the
    /// stage blocks, so an idle pipeline costs no CPU.
    ///
    /// Every sample is followed by a notification even while its reader polls (iceoryx2 0.10's
    /// notify is a datagram to each listener): notifying only readers that had counted themselves
    /// asleep was tried and measured no faster with `benches/compare.sh`.
    pub fn serve(
        &self,
        bus: &Bus<S>,
        inputs: &[&Listener<S>],
        mut on_input: impl FnMut() -> Result<u64, StageError>,
        mut on_start: impl FnMut() -> Result<(), StageError>,
    ) -> Result<Ended, StageError>
    where
        Listener<S>: SynchronousMultiplexing,
    {
        if inputs.len() > MAX_INPUTS {
            return Err(StageError::Failure(format!("{} inputs to wait on; at most {MAX_INPUTS}", inputs.len())));
        }
        let waitset = bus.waitset()?;
        let attach = |e: &dyn std::fmt::Debug| BusError::Node(format!("waitset attach: {e:?}"));
        let input_guards = inputs
            .iter()
            .map(|input| waitset.attach_notification(*input).map_err(|e| attach(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let control_guard = waitset.attach_notification(self.control.listener()).map_err(|e| attach(&e))?;
        // Installs iceoryx2's SIGTERM/SIGINT handler now: a stage that never waits (its input always
        // there within its polls) would otherwise die of the default action, its checkpoint unwritten.
        if SignalHandler::termination_requested() {
            return Ok(Ended::Terminated);
        }
        self.report(HealthKind::Ready, 0)?;
        let mut last_tick = 0;
        let mut quiet_since: Option<Instant> = None;
        let mut unannounced = 0u64;
        let mut timeout = IDLE_REPORT;
        let ended = loop {
            let (mut polled, mut stopped) = (false, None);
            for _ in 0..self.poll_spins {
                // A tick that keeps flowing never leaves these polls: the stop and termination
                // must be seen here too (a self-play phase switch stops the run mid-tick).
                if SignalHandler::termination_requested() {
                    stopped = Some(Ended::Terminated);
                    break;
                }
                if let Some(ended) = self.handle_control(&mut on_start)? {
                    stopped = Some(ended);
                    break;
                }
                let tick = match on_input() {
                    Ok(tick) => tick,
                    Err(e) => return self.unless_stopped(e),
                };
                if tick != last_tick {
                    last_tick = tick;
                    quiet_since = None;
                    polled = true;
                    break;
                }
                std::thread::yield_now();
            }
            if let Some(ended) = stopped {
                break ended;
            }
            if polled {
                continue;
            }
            // Notifications only wake the stage; the samples are the truth. Every wake-up, and
            // every quiet interval, looks at control and input alike, so that neither a lost nor a
            // spurious notification can stall the tick.
            // Draining costs a system call, so only the listeners that fired are drained; receiving
            // reads shared memory only, so both inputs are always looked at.
            let (mut fired, mut control_fired) = ([false; MAX_INPUTS], false);
            let result = waitset.wait_and_process_once_with_timeout(
                |id| {
                    for (flag, guard) in fired.iter_mut().zip(&input_guards) {
                        *flag |= id.has_event_from(guard);
                    }
                    control_fired |= id.has_event_from(&control_guard);
                    CallbackProgression::Continue
                },
                timeout,
            );
            match result {
                Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => break Ended::Terminated,
                Ok(_) => {}
                Err(e) => return Err(BusError::Node(format!("waitset: {e:?}")).into()),
            }
            let input_fired = fired.iter().any(|f| *f);
            for (input, _) in inputs.iter().zip(fired).filter(|(_, f)| *f) {
                input.try_wait(|_| {}).map_err(|e| BusError::Node(format!("listener: {e:?}")))?;
            }
            if control_fired {
                self.control.drain_notifications()?;
            }
            if let Some(ended) = self.handle_control(&mut on_start)? {
                break ended;
            }
            let tick = match on_input() {
                Ok(tick) => tick,
                Err(e) => return self.unless_stopped(e),
            };
            // A notification that brought nothing new may have come before its sample.
            timeout = if tick == last_tick && input_fired { RECHECK } else { IDLE_REPORT };
            if tick != last_tick {
                unannounced += u64::from(!input_fired);
                last_tick = tick;
                quiet_since = None;
            } else {
                let since = *quiet_since.get_or_insert_with(Instant::now);
                if since.elapsed() >= IDLE_REPORT {
                    self.report(HealthKind::Idle, last_tick)?;
                    quiet_since = Some(Instant::now());
                }
            }
        };
        if unannounced > 0 {
            tracing::info!(unannounced, "inputs found without their notification");
        }
        Ok(ended)
    }

    /// A stage that fails to pass the tick on after the run was told to stop has stopped: the
    /// stage it feeds may have taken the stop first and gone (seen at self-play's phase switches,
    /// which stop the run mid-tick: the controller's send to an exited physics failed).
    fn unless_stopped(&self, e: StageError) -> Result<Ended, StageError> {
        while let Some(control) = self.control.receive()? {
            if control.command == ControlCommand::Stop as u32 {
                return Ok(Ended::Stopped);
            }
        }
        Err(e)
    }

    fn handle_control(
        &self,
        on_start: &mut impl FnMut() -> Result<(), StageError>,
    ) -> Result<Option<Ended>, StageError> {
        while let Some(control) = self.control.receive()? {
            match control.command {
                c if c == ControlCommand::Start as u32 => on_start()?,
                c if c == ControlCommand::Stop as u32 => return Ok(Some(Ended::Stopped)),
                other => return Err(StageError::Failure(format!("unknown control command {other}"))),
            }
        }
        Ok(None)
    }
}

use iceoryx2::waitset::WaitSetRunResult;

/// Makes the kernel send this process SIGTERM when its parent dies (a stage's orchestrator, or the
/// program that started an orchestrator for its external brain), so that no process outlives the
/// one it serves; exits at once if the parent is already gone. The kernel watches the parent's
/// thread that started this process.
pub fn orphan_guard() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: prctl(PR_SET_PDEATHSIG) takes plain integers and touches no memory of ours.
        #[allow(unsafe_code)]
        let rc = unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong, 0, 0, 0) };
        if rc != 0 {
            tracing::warn!("prctl(PR_SET_PDEATHSIG) failed; this process will not notice its parent dying");
        }
    }
    if std::os::unix::process::parent_id() == 1 {
        tracing::error!("the parent process is gone before this one started");
        std::process::exit(i32::from(EXIT_FAILURE));
    }
}

/// Logs to stderr, `RUST_LOG` or `info`; iceoryx2's own log to warnings only.
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    // Colours only on a terminal: the stages' stderr goes to `stages.log`.
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(ansi)
        .try_init();
    set_log_level(LogLevel::Warn);
}

/// A stage process's `main`: tracing with one span naming the process and the run, the orphan
/// guard, then `body`; exit status 0, 1 (run time) or 2 (bad input).
pub fn stage_main(
    slot: ProcessSlot,
    args: &StageArgs,
    body: impl FnOnce(&StageContext) -> Result<Ended, StageError>,
) -> ExitCode {
    init_tracing();
    let member = crate::messages::Member { pipeline: args.pipeline, slot };
    let span = tracing::info_span!("stage", process = %member, run = %args.run_id);
    let _entered = span.enter();
    orphan_guard();
    let result = StageContext::load(args).map_err(StageError::from).and_then(|ctx| body(&ctx));
    match result {
        Ok(ended) => {
            tracing::debug!(?ended, "stage finished");
            ExitCode::SUCCESS
        }
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
