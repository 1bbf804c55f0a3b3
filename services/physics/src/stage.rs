//! The physics process: waits for the controller's commands of tick t, steps every arena, judges
//! and resets finished episodes, and publishes frame t+1, until its pipeline's share of the run's
//! episode budget is spent (a resumed run: from each arena's next episode, the budget counting the
//! earlier segments).

use std::fs::File;
use std::io::{BufWriter, Write};

use boidspe_shared::bus::{Bus, SliceOutlet};
use boidspe_shared::messages::{
    COMMAND, CommandHeader, EPISODE, EPISODE_TAKEN, EpisodeTaken, FRAME, FrameHeader, HealthKind, ProcessSlot, UavState,
};
use boidspe_shared::resume::{ResumePoint, pipeline_file};
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::arena::Arena;
use crate::env::Arenas;
use crate::episode::{Judge, Rules};
use crate::reward::Rewards;

/// The trajectory recording's file name in the run directory (pipeline 0's; see [`pipeline_file`]).
pub const RECORDING: &str = "trajectory.csv";
/// Its header: one row per UAV per recorded state (`docs/runs.md` gives the meaning of each).
pub const RECORDING_HEADER: &str = "tick,arena,episode,episode_tick,uav,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz";

/// Writes every state physics produces: each episode's initial state and the state after every
/// tick, its last one included.
struct Recorder {
    out: BufWriter<File>,
}

impl Recorder {
    /// A new recording, or for a resumed run more rows for the one its first segment began.
    fn create(ctx: &StageContext, resume: &ResumePoint) -> Result<Self, StageError> {
        let path = ctx.run_dir.join(pipeline_file(RECORDING, ctx.pipeline));
        let (file, new) = resume
            .open_table(&path)
            .map_err(|e| StageError::Failure(format!("cannot open {}: {e}", path.display())))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        if new {
            writeln!(out, "{RECORDING_HEADER}").map_err(write_error)?;
        }
        Ok(Self { out })
    }

    fn record(&mut self, tick: u64, arena_index: usize, episode: u64, arena: &Arena) -> Result<(), StageError> {
        for (uav, s) in arena.uav_states().enumerate() {
            let (p, q, v, w) = (s.body.position, s.body.rotation, s.body.linvel, s.body.angvel);
            writeln!(
                self.out,
                "{tick},{arena_index},{episode},{},{uav},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                arena.tick(),
                p.x as f32,
                p.y as f32,
                p.z as f32,
                q.x as f32,
                q.y as f32,
                q.z as f32,
                q.w as f32,
                v.x as f32,
                v.y as f32,
                v.z as f32,
                w.x as f32,
                w.y as f32,
                w.z as f32,
            )
            .map_err(write_error)?;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<(), StageError> {
        self.out.flush().map_err(write_error)
    }
}

fn write_error(e: std::io::Error) -> StageError {
    StageError::Failure(format!("cannot write the recording: {e}"))
}

/// Entry `index` of the frame: UAV `index % n` of arena `index / n`, in its message form,
/// without the reward fields (`Physics::publish_frame` adds them).
pub fn frame_entry(arenas: &Arenas, index: usize) -> UavState {
    let n = arenas.uavs_per_arena();
    let arena = arenas.arena(index / n);
    let s = arena.uav_state(index % n);
    let (p, q, v, w) = (s.body.position, s.body.rotation, s.body.linvel, s.body.angvel);
    UavState {
        position: [p.x as f32, p.y as f32, p.z as f32],
        orientation: [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
        angvel: [w.x as f32, w.y as f32, w.z as f32],
        linvel: [v.x as f32, v.y as f32, v.z as f32],
        rpm: s.rpm.map(|r| r as f32),
        episode: (arenas.episode(index / n) - 1) as u32,
        episode_tick: arena.tick() as u32,
        reward: 0.0,
        hold: 0.0,
        ended: 0,
    }
}

struct Physics<S: Service> {
    arenas: Arenas,
    rules: Rules,
    judges: Vec<Judge>,
    rewards: Rewards,
    /// Each UAV's reward for the last tick, and how each arena's episode ended with it (0: not).
    uav_rewards: Vec<f32>,
    ended: Vec<u32>,
    /// The states the tick's ended episodes ended in, arena after arena (the frame's tail).
    final_states: Vec<UavState>,
    commands: Vec<[f32; 4]>,
    frames: SliceOutlet<S, FrameHeader, UavState>,
    episodes: boidspe_shared::bus::Outlet<S, boidspe_shared::messages::EpisodeEnd>,
    recorder: Option<Recorder>,
    /// With `[run] await_episodes`: how many of this tick's episodes the orchestrator has yet to
    /// take (the frame waits for them).
    awaits: bool,
    awaiting: u32,
    /// The tick of the last [`release_freed_heap`], and the ticks between two.
    trimmed_at: u64,
    trim_every: u64,
    tick: u64,
    finished_episodes: u64,
    budget: u64,
}

impl<S: Service> Physics<S> {
    fn publish_frame(&self) -> Result<(), StageError> {
        let n = self.arenas.uavs_per_arena();
        let header = FrameHeader {
            tick: self.tick,
            arenas: self.arenas.len() as u32,
            uavs_per_arena: n as u32,
            ended_arenas: (self.final_states.len() / n) as u32,
            reserved: 0,
        };
        let current = self.commands.len();
        self.frames.publish(header, header.len(), |i| {
            if i < current {
                let hold = self.judges[i / n].hold_progress(&self.rules);
                UavState { reward: self.uav_rewards[i], ended: self.ended[i / n], hold, ..frame_entry(&self.arenas, i) }
            } else {
                self.final_states[i - current]
            }
        })?;
        Ok(())
    }

    fn done(&self) -> bool {
        self.finished_episodes >= self.budget
    }

    /// Counts the orchestrator's word on this tick's episodes from `taken`; whether the frame may go.
    fn all_taken(&mut self, taken: Option<&boidspe_shared::bus::Inlet<S, EpisodeTaken>>) -> Result<bool, StageError> {
        let Some(taken) = taken else { return Ok(true) };
        while let Some(t) = taken.receive()? {
            if t.end_tick == self.tick {
                self.awaiting = self.awaiting.saturating_sub(1);
            }
        }
        Ok(self.awaiting == 0)
    }

    /// Applies commands of the current tick; the episodes it ended are sent.
    fn advance(&mut self) -> Result<(), StageError> {
        self.arenas.step(&self.commands);
        self.tick += 1;
        let (n, first) = (self.arenas.uavs_per_arena(), self.arenas.first_arena());
        let mut reset = false;
        self.final_states.clear();
        for a in 0..self.arenas.len() {
            let episode = self.arenas.episode(a) - 1;
            if let Some(r) = &mut self.recorder {
                r.record(self.tick, first + a, episode, self.arenas.arena(a))?;
            }
            let outcome = self.judges[a].observe(&self.rules, self.arenas.arena(a));
            let hold = self.judges[a].hold_progress(&self.rules);
            self.rewards.step(a, self.arenas.arena(a), outcome, hold, &mut self.uav_rewards[a * n..(a + 1) * n]);
            self.ended[a] = outcome.map_or(0, |o| o as u32);
            let Some(outcome) = outcome else { continue };
            if self.done() {
                continue;
            }
            let mut end = self.judges[a].summary(
                &self.rules,
                self.arenas.arena(a),
                (first + a) as u32,
                episode as u32,
                outcome,
                self.tick,
            );
            [end.pursuer_return, end.evader_return] = self.rewards.returns(a);
            self.finished_episodes += 1;
            end.last = u32::from(self.done());
            self.episodes.send(end)?;
            self.awaiting += u32::from(self.awaits);
            if self.done() {
                continue;
            }
            self.final_states.extend((a * n..(a + 1) * n).map(|i| UavState {
                reward: self.uav_rewards[i],
                ended: self.ended[a],
                hold,
                ..frame_entry(&self.arenas, i)
            }));
            self.arenas.reset(a).map_err(|e| StageError::Failure(format!("arena {}: {e}", first + a)))?;
            reset = true;
            self.judges[a] = Judge::default();
            self.rewards.start(a, self.arenas.arena(a));
            if let Some(r) = &mut self.recorder {
                r.record(self.tick, first + a, episode + 1, self.arenas.arena(a))?;
            }
        }
        // At most once a simulated second: with many arenas, resets come every few ticks.
        if reset && self.tick >= self.trimmed_at + self.trim_every {
            release_freed_heap();
            self.trimmed_at = self.tick;
        }
        Ok(())
    }
}

/// An episode's reset clones the pristine world (it allocates; the tick does not) and drops the
/// old one: the heap's freed pages go back to the kernel, so that resident memory stays what is in
/// use (without it a 10⁷-tick soak saw physics' RSS step up once by 132 KiB).
fn release_freed_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free heap memory to the kernel; it touches no live allocation.
    #[allow(unsafe_code)]
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Wall-clock time between consecutive commands, and the part of it physics spends stepping
/// (from the commands' arrival to the next frame's publication; the rest is the frame's way
/// through the policies and the controller), for benchmarks: it reads the clock twice per tick,
/// so runs only measure it when asked (`orchestrator up --timing`).
pub struct TickTimer {
    last: Option<std::time::Instant>,
    periods_ns: Vec<u64>,
    steps_ns: Vec<u64>,
    started: Option<std::time::Instant>,
}

/// Ticks a timer keeps (preallocated, so that timing does not allocate per tick).
const TIMED_TICKS: usize = 1 << 20;

/// The timing summary's file name in the run directory.
pub const TIMING: &str = "timing.json";

impl TickTimer {
    pub fn new() -> Self {
        Self {
            last: None,
            periods_ns: Vec::with_capacity(TIMED_TICKS),
            steps_ns: Vec::with_capacity(TIMED_TICKS),
            started: None,
        }
    }

    fn tick(&mut self) {
        let now = std::time::Instant::now();
        if let Some(last) = self.last
            && self.periods_ns.len() < TIMED_TICKS
        {
            self.periods_ns.push(now.duration_since(last).as_nanos() as u64);
        }
        self.started.get_or_insert(now);
        self.last = Some(now);
    }

    /// The frame of the tick whose commands came last is out.
    fn stepped(&mut self) {
        if let Some(last) = self.last
            && self.steps_ns.len() < TIMED_TICKS
        {
            self.steps_ns.push(last.elapsed().as_nanos() as u64);
        }
    }

    /// `{"ticks": …, "p50_us": …, "p99_us": …, "p999_us": …, "max_us": …, "ticks_per_s": …,
    /// "step_p50_us": …, "step_p99_us": …}`.
    pub fn summary(&self) -> String {
        let sorted = |ns: &[u64]| {
            let mut v = ns.to_vec();
            v.sort_unstable();
            v
        };
        let (periods, steps) = (sorted(&self.periods_ns), sorted(&self.steps_ns));
        let pct =
            |v: &[u64], p: f64| v.get(((v.len() as f64 - 1.0) * p).round() as usize).map_or(0.0, |ns| *ns as f64 / 1e3);
        let elapsed = match (self.started, self.last) {
            (Some(a), Some(b)) => b.duration_since(a).as_secs_f64(),
            _ => 0.0,
        };
        let rate = if elapsed > 0.0 { periods.len() as f64 / elapsed } else { 0.0 };
        format!(
            "{{\"ticks\": {}, \"p50_us\": {:.1}, \"p99_us\": {:.1}, \"p999_us\": {:.1}, \"max_us\": {:.1}, \"ticks_per_s\": {:.0}, \"step_p50_us\": {:.1}, \"step_p99_us\": {:.1}}}\n",
            periods.len(),
            pct(&periods, 0.5),
            pct(&periods, 0.99),
            pct(&periods, 0.999),
            pct(&periods, 1.0),
            rate,
            pct(&steps, 0.5),
            pct(&steps, 0.99),
        )
    }
}

impl Default for TickTimer {
    fn default() -> Self {
        Self::new()
    }
}

/// Runs the physics stage on `bus` until the orchestrator stops it; with `timer`, times every
/// tick and writes [`TIMING`] into the run directory at the end.
pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>, mut timer: Option<TickTimer>) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let scenario = &ctx.scenario;
    let resume = ResumePoint::read(&ctx.run_dir, scenario.total_arenas() as usize)
        .map_err(|e| StageError::Failure(e.to_string()))?;
    let first = ctx.first_arena() as usize;
    let own_episodes = resume.pipeline_episodes(scenario, ctx.pipeline);
    let arenas = Arenas::starting_at(scenario, first as u64, own_episodes)
        .map_err(|e| StageError::Failure(format!("cannot build the arenas: {e}")))?;
    let total = arenas.len() * arenas.uavs_per_arena();
    let command_in = bus.slice_inlet::<CommandHeader, [f32; 4]>(&COMMAND)?;
    let mut rewards = Rewards::new(scenario);
    for a in 0..arenas.len() {
        rewards.start(a, arenas.arena(a));
    }
    let mut physics = Physics {
        rules: Rules::new(scenario),
        judges: vec![Judge::default(); arenas.len()],
        rewards,
        uav_rewards: vec![0.0; total],
        ended: vec![0; arenas.len()],
        final_states: Vec::with_capacity(total),
        commands: vec![[0.0; 4]; total],
        // Every arena may end its episode in the same tick: then the frame holds two states a UAV.
        frames: bus.slice_outlet::<FrameHeader, UavState>(&FRAME, 2 * total)?,
        episodes: bus.outlet(&EPISODE)?,
        recorder: if scenario.run.record { Some(Recorder::create(ctx, &resume)?) } else { None },
        awaits: scenario.run.await_episodes,
        awaiting: 0,
        trimmed_at: 0,
        trim_every: u64::from(scenario.physics.control_hz),
        tick: 0,
        finished_episodes: own_episodes.iter().sum(),
        budget: scenario.pipeline_budget(ctx.pipeline),
        arenas,
    };
    if let Some(r) = &mut physics.recorder {
        for a in 0..physics.arenas.len() {
            r.record(0, first + a, physics.arenas.episode(a) - 1, physics.arenas.arena(a))?;
        }
    }
    let taken = if scenario.run.await_episodes { Some(bus.inlet::<EpisodeTaken>(&EPISODE_TAKEN)?) } else { None };
    let links = StageLinks::new(bus, ProcessSlot::Physics, ctx.scenario.run.poll_spins)?;
    let cell = std::cell::RefCell::new(physics);
    let inputs: Vec<&Listener<S>> =
        std::iter::once(command_in.listener()).chain(taken.iter().map(|t| t.listener())).collect();
    let ended = links.serve(
        bus,
        &inputs,
        || {
            let mut physics = cell.borrow_mut();
            if physics.awaiting > 0 && !physics.done() {
                if !physics.all_taken(taken.as_ref())? {
                    return Ok(physics.tick);
                }
                physics.publish_frame()?;
                if let Some(t) = &mut timer {
                    t.stepped();
                }
            }
            while let Some(sample) = command_in.receive()? {
                let tick = sample.user_header().tick;
                tracing::trace!(tick, "commands received");
                if let Some(t) = &mut timer {
                    t.tick();
                }
                if tick != physics.tick || physics.done() {
                    return Err(StageError::Failure(format!(
                        "commands for tick {tick} while at tick {}",
                        physics.tick
                    )));
                }
                let commands = sample.payload();
                if commands.len() != physics.commands.len() {
                    return Err(StageError::Failure(format!(
                        "{} commands for {} UAVs",
                        commands.len(),
                        physics.commands.len()
                    )));
                }
                physics.commands.copy_from_slice(commands);
                drop(sample);
                physics.advance()?;
                if physics.tick % u64::from(ctx.scenario.physics.control_hz) == 0 {
                    links.report(HealthKind::Progress, physics.tick)?;
                }
                if !physics.done() && physics.all_taken(taken.as_ref())? {
                    physics.publish_frame()?;
                    tracing::trace!(tick = physics.tick, "frame published");
                    if let Some(t) = &mut timer {
                        t.stepped();
                    }
                }
            }
            Ok(physics.tick)
        },
        || {
            // A pipeline that played its share in the earlier segments sits a resumed one out.
            let physics = cell.borrow();
            if physics.done() { Ok(()) } else { physics.publish_frame() }
        },
    )?;
    if let Some(r) = cell.into_inner().recorder {
        r.finish()?;
    }
    if let Some(t) = &timer {
        let path = ctx.run_dir.join(pipeline_file(TIMING, ctx.pipeline));
        std::fs::write(&path, t.summary())
            .map_err(|e| StageError::Failure(format!("cannot write {}: {e}", path.display())))?;
    }
    Ok(ended)
}
