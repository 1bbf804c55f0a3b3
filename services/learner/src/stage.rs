//! The learner process: one algorithm and replay buffer per learning role, fed by the
//! transitions of that role's agents, publishing the role's actor weights.
//!
//! It serves every rollout pipeline (`[scale] pipelines`): one input per learning agent per
//! pipeline, taken pipeline by pipeline, agent by agent, into the role's one replay buffer.
//!
//! Updates are owed by the transitions: once the buffer holds a batch and the warm-up, a role owes
//! ⌊`updates_per_transition` · (transitions pushed − that threshold)⌋ updates in all, and trains
//! what it owes (from its counters alone, so a resumed run owes what the uninterrupted one did).
//!
//! Deterministic mode: transitions are taken tick by tick, input by input, only once every input
//! has delivered the tick; after tick k·M (M = `sync_ticks`) the learner runs the updates owed
//! and publishes version k, which the policies of every pipeline wait for before acting on that
//! tick. A pipeline that has played its share of the episodes stops
//! delivering: its last episode (the learner reads the episodes too) says after which tick, and
//! the others go on without it. Arrival order never matters, so a seed gives one result.
//! Throughput mode: transitions go in as they come, and the learner trains what they owe (at most
//! a meeting's worth at a time, so that it keeps taking inputs) and publishes a new version after
//! each such burst, as fast as it can.
//!
//! On stop it writes each role's final actor (`<role>.weights`) and a checkpoint of the
//! algorithm and its replay buffer (`checkpoint/<role>/`) into the run directory, and
//! `learning.csv` holds a line per publication. A resumed run (`boidspe_shared::resume`) starts
//! from that checkpoint and appends to `learning.csv`; its weights versions count from 0 again
//! with the segment's ticks, its update and transition counts go on. `inputs.csv` counts, per
//! segment, what each input delivered.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use boidspe_shared::actor::{ActorLayout, write_weights_file};
use boidspe_shared::bus::{Bus, IDLE_REPORT, Inlet, SliceInlet, SliceOutlet};
use boidspe_shared::messages::{
    EPISODE, EpisodeEnd, HealthKind, ProcessSlot, TRANSITION, TransitionHeader, WEIGHTS, WeightsHeader,
};
use boidspe_shared::resume::{ResumePoint, checkpoint_dir, replay_path, weights_path};
use boidspe_shared::rng::{self, LearnerDraw, Stream};
use boidspe_shared::scenario::{LearnMode, Role};
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use rand_chacha::ChaCha8Rng;

use crate::algorithm::{Algorithm, TrainStats};
use crate::build;
use crate::config::AlgorithmConfig;
use crate::replay::{Batch, Replay, Restored, row_len};

/// `inputs.csv`'s header: one row per input per segment.
pub const INPUTS_HEADER: &str = "segment,pipeline,agent,role,ticks,transitions,missed,non_finite";

/// `learning.csv`'s header. `actor_mean_abs` and `actor_saturated` describe the actor's outputs
/// on the last batch's observations (mean |a|, and the share with |a| > 0.99): an actor stuck at
/// zero or at its bounds shows there.
pub const LEARNING_HEADER: &str =
    "role,version,updates,transitions,critic_loss,actor_loss,actor_mean_abs,actor_saturated";

/// One learning role.
struct RoleLearner<S: Service> {
    role: Role,
    algorithm: Box<dyn Algorithm>,
    replay: Replay,
    batch: Batch,
    sampling: ChaCha8Rng,
    weights: SliceOutlet<S, WeightsHeader, f32>,
    export: Vec<f32>,
    version: u64,
    /// Weights published by this process, for `checkpoint_every`.
    publications: u64,
    last: TrainStats,
}

/// When a role's updates start and how many its transitions owe.
#[derive(Clone, Copy, Debug)]
struct UpdateSchedule {
    /// Transitions pushed before the first update: a batch and the warm-up.
    threshold: u64,
    per_transition: f64,
    batch_size: usize,
}

impl UpdateSchedule {
    /// Updates owed in all once `pushed` transitions have been pushed.
    fn owed(&self, pushed: u64) -> u64 {
        if pushed < self.threshold {
            0
        } else {
            (self.per_transition * (pushed - self.threshold) as f64).floor() as u64
        }
    }
}

/// Reports progress to the orchestrator at least every [`IDLE_REPORT`] while a meeting's updates
/// run, so that a meeting longer than `run.stall_timeout_s` does not count as a stalled run: the
/// learner is the one stage that works while every other waits.
struct KeepAlive<'a> {
    report: &'a dyn Fn(u64) -> Result<(), StageError>,
    tick: u64,
    last: Instant,
}

impl KeepAlive<'_> {
    fn beat(&mut self) -> Result<(), StageError> {
        if self.last.elapsed() >= IDLE_REPORT {
            (self.report)(self.tick)?;
            self.last = Instant::now();
        }
        Ok(())
    }
}

impl<S: Service> RoleLearner<S> {
    /// Trains the updates the transitions owe, at most `most`; returns how many it ran.
    /// `keep_alive` runs between updates (see [`KeepAlive`]).
    fn train_owed(
        &mut self,
        schedule: &UpdateSchedule,
        most: u64,
        keep_alive: &mut KeepAlive,
    ) -> Result<u64, StageError> {
        let updates = schedule.owed(self.replay.pushed()).saturating_sub(self.algorithm.updates()).min(most);
        for _ in 0..updates {
            self.replay.sample(&mut self.sampling, schedule.batch_size, &mut self.batch);
            self.last = self.algorithm.train(&self.batch);
            keep_alive.beat()?;
        }
        Ok(updates)
    }

    /// (mean |a|, share of |a| > 0.99) of the actor's outputs on the last batch's observations;
    /// empty before the first update.
    fn actor_outputs(&self) -> (String, String) {
        if self.batch.size == 0 {
            return (String::new(), String::new());
        }
        let outputs = self.algorithm.act(&self.batch.obs, self.batch.size);
        let n = outputs.len() as f64;
        let mean_abs = outputs.iter().map(|a| f64::from(a.abs())).sum::<f64>() / n;
        let saturated = outputs.iter().filter(|a| a.abs() > 0.99).count() as f64 / n;
        (format!("{mean_abs:.4}"), format!("{saturated:.4}"))
    }

    fn publish(&mut self, version: u64) -> Result<(), StageError> {
        self.algorithm.export_actor(&mut self.export);
        let layout = self.algorithm.layout();
        let header = WeightsHeader {
            version,
            layout_hash: layout.hash(),
            updates: self.algorithm.updates(),
            obs_dim: layout.obs_dim,
            hidden: layout.hidden,
            action_dim: layout.action_dim,
            role: self.role.index(),
            reserved: 0,
        };
        // The policies stop when the run does, maybe while this still trains: no reader is fine.
        self.weights.offer(header, self.export.len(), |i| self.export[i])?;
        self.version = version;
        Ok(())
    }

    /// Writes the algorithm into `checkpoint/<role>/` (a whole new directory swapped in, so that
    /// a kill while writing leaves the previous one) and checkpoints the replay buffer.
    fn checkpoint(&mut self, run_dir: &Path) -> Result<(), StageError> {
        let dir = checkpoint_dir(run_dir, self.role);
        let (new, old) = (dir.with_extension("new"), dir.with_extension("old"));
        let fail = |what: &str, path: &Path, e: std::io::Error| {
            StageError::Failure(format!("cannot {what} {}: {e}", path.display()))
        };
        let _ = std::fs::remove_dir_all(&new);
        std::fs::create_dir_all(&new).map_err(|e| fail("create", &new, e))?;
        self.algorithm.save(&new).map_err(|e| StageError::Failure(e.to_string()))?;
        let _ = std::fs::remove_dir_all(&old);
        if dir.exists() {
            std::fs::rename(&dir, &old).map_err(|e| fail("move aside", &dir, e))?;
        }
        std::fs::rename(&new, &dir).map_err(|e| fail("move into place", &new, e))?;
        let _ = std::fs::remove_dir_all(&old);
        self.replay.checkpoint(&self.sampling).map_err(|e| StageError::Failure(e.to_string()))
    }
}

/// A role's algorithm, replay buffer and sampler: new in a fresh run, and in a later segment
/// where the role learns for the first time (self-play's pursuers after the first phase); else
/// the replay buffer as the last learner left it (stopped or killed) and the algorithm from its
/// last checkpoint (new if it never wrote one).
fn restore(
    ctx: &StageContext,
    role: Role,
    resume: &ResumePoint,
    mut algorithm: Box<dyn Algorithm>,
    mut sampling: ChaCha8Rng,
) -> Result<(Box<dyn Algorithm>, Replay, ChaCha8Rng), StageError> {
    let l = &ctx.scenario.learner;
    let layout = ActorLayout::of_scenario(&ctx.scenario);
    let (capacity, obs_dim, action_dim) =
        (l.replay_capacity as usize, layout.obs_dim as usize, layout.action_dim as usize);
    let path = replay_path(&ctx.run_dir, role);
    let dir = checkpoint_dir(&ctx.run_dir, role);
    // `up --resume` refuses a run whose learning role has no replay file before any stage starts.
    if resume.is_fresh() || !path.exists() {
        std::fs::create_dir_all(path.parent().expect("in checkpoint/"))
            .map_err(|e| StageError::Failure(format!("cannot create {}: {e}", dir.display())))?;
        let replay =
            Replay::create(&path, capacity, obs_dim, action_dim).map_err(|e| StageError::Failure(e.to_string()))?;
        return Ok((algorithm, replay, sampling));
    }
    let fail = |e: &dyn std::fmt::Display| StageError::Failure(format!("cannot resume: {e}"));
    let (replay, how) = Replay::open(&path, capacity, obs_dim, action_dim, &mut sampling).map_err(|e| fail(&e))?;
    // A kill between the two renames of a checkpoint leaves it under `.old`.
    let saved = [dir.clone(), dir.with_extension("old")].into_iter().find(|d| d.is_dir());
    match &saved {
        Some(d) => algorithm.load(d).map_err(|e| fail(&e))?,
        None => tracing::warn!(role = role.name(), "no checkpoint of the networks yet: they start afresh"),
    }
    let (updates, transitions, checksum) = (algorithm.updates(), replay.pushed(), replay.checksum());
    let after_crash = how == Restored::AfterCrash;
    tracing::info!(
        role = role.name(),
        updates,
        transitions,
        replay_checksum = checksum,
        after_crash,
        "resumed from the checkpoint"
    );
    Ok((algorithm, replay, sampling))
}

/// One learning agent's transitions in one pipeline, staged until the learner takes them.
struct AgentInput {
    pipeline: u32,
    agent: u32,
    /// Index into the role learners.
    role: usize,
    /// (tick, rows) of what arrived and is not taken yet, and their floats.
    ticks: VecDeque<(u64, usize)>,
    rows: VecDeque<f32>,
    /// The tick expected next, and the ticks that never came (overwritten while the learner lagged).
    next_tick: u64,
    missed: u64,
    /// Transitions refused for a non-finite value.
    non_finite: u64,
    /// The last tick the input delivers, once its pipeline has spent its share of the budget.
    end: Option<u64>,
    /// The last tick taken; ticks and transitions taken in all.
    last_taken: u64,
    taken_ticks: u64,
    transitions: u64,
}

impl AgentInput {
    /// Its pipeline is done and every tick it delivered is taken.
    fn finished(&self) -> bool {
        self.ticks.is_empty() && self.end.is_some_and(|end| self.last_taken >= end)
    }
}

pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let s = &ctx.scenario;
    let l = &s.learner;
    let algorithm = AlgorithmConfig::of(l, &s.to_toml(), &ctx.run_dir.join("scenario.toml"))?;
    let layout = ActorLayout::of_scenario(s);
    let (obs_dim, action_dim) = (layout.obs_dim as usize, layout.action_dim as usize);
    let row = row_len(obs_dim, action_dim);
    let teams: Vec<_> = s.uav_teams().collect();
    let resume =
        ResumePoint::read(&ctx.run_dir, s.total_arenas() as usize).map_err(|e| StageError::Failure(e.to_string()))?;
    let mut roles: Vec<RoleLearner<S>> = Vec::new();
    let mut inputs: Vec<AgentInput> = Vec::new();
    let mut inlets: Vec<SliceInlet<S, TransitionHeader, f32>> = Vec::new();
    let pipelines = s.scale.pipelines;
    for (pipeline, (agent, team)) in
        (0..pipelines).flat_map(|p| teams.iter().enumerate().filter(|(_, t)| t.learn).map(move |at| (p, at)))
    {
        let role = match roles.iter().position(|r| r.role == team.role) {
            Some(i) => i,
            None => {
                let index = team.role.index();
                let seed = rng::derive_seed(s.seed, u64::from(index));
                let (algorithm, replay, sampling) = restore(
                    ctx,
                    team.role,
                    &resume,
                    build(&s.learner_of(team), algorithm, layout, seed),
                    rng::stream(seed, Stream::Learner, LearnerDraw::Replay as u64, 0),
                )?;
                roles.push(RoleLearner {
                    role: team.role,
                    algorithm,
                    replay,
                    batch: Batch::with_capacity(l.batch_size as usize, obs_dim, action_dim),
                    sampling,
                    weights: bus.slice_outlet(WEIGHTS.of(index), layout.param_count())?,
                    export: Vec::with_capacity(layout.param_count()),
                    version: 0,
                    publications: 0,
                    last: TrainStats::default(),
                });
                roles.len() - 1
            }
        };
        let rows_per_tick = s.arena.count as usize * row;
        inlets.push(bus.slice_inlet(TRANSITION.of(agent as u32).in_pipeline(pipeline))?);
        inputs.push(AgentInput {
            pipeline,
            agent: agent as u32,
            role,
            ticks: VecDeque::with_capacity(l.sync_ticks as usize + 2),
            rows: VecDeque::with_capacity((l.sync_ticks as usize + 2) * rows_per_tick),
            next_tick: 0,
            missed: 0,
            non_finite: 0,
            end: resume.pipeline_spent(s, pipeline).then_some(0),
            last_taken: 0,
            taken_ticks: 0,
            transitions: 0,
        });
    }
    let episodes: Vec<Inlet<S, EpisodeEnd>> =
        (0..pipelines).map(|p| bus.inlet(EPISODE.in_pipeline(p))).collect::<Result<_, _>>()?;
    if roles.is_empty() {
        return Err(StageError::Failure("no team learns: a learner has nothing to do".into()));
    }
    let log_path = ctx.run_dir.join("learning.csv");
    let (file, new) = resume
        .open_table(&log_path)
        .map_err(|e| StageError::Failure(format!("cannot open {}: {e}", log_path.display())))?;
    let mut log = BufWriter::new(file);
    let write_error = |e: std::io::Error| StageError::Failure(format!("cannot write learning.csv: {e}"));
    if new {
        writeln!(log, "{LEARNING_HEADER}").map_err(write_error)?;
    }
    let schedule = UpdateSchedule {
        threshold: u64::from(l.batch_size.max(l.warmup_steps)),
        per_transition: l.updates_per_transition,
        batch_size: l.batch_size as usize,
    };
    let sync_ticks = u64::from(l.sync_ticks);
    // Throughput mode's burst: what one meeting's transitions owe (at least one update).
    let burst = ((l.updates_per_transition * (sync_ticks * u64::from(s.arena.count) * inputs.len() as u64) as f64)
        .ceil() as u64)
        .max(1);
    let deterministic = l.mode == LearnMode::Deterministic;
    let links = StageLinks::new(bus, ProcessSlot::Learner, s.run.poll_spins)?;
    let listeners: Vec<&Listener<S>> =
        inlets.iter().map(|i| i.listener()).chain(episodes.iter().map(|e| e.listener())).collect();
    let mut progress = 0u64;
    let report = |tick: u64| links.report(HealthKind::Progress, tick).map_err(StageError::from);

    let cell = std::cell::RefCell::new((roles, &mut log));
    let publish = |roles: &mut Vec<RoleLearner<S>>,
                   log: &mut BufWriter<File>,
                   role: usize,
                   version: u64|
     -> Result<(), StageError> {
        let r = &mut roles[role];
        r.publish(version)?;
        let actor = r.last.actor_loss.map_or(String::new(), |a| a.to_string());
        let name = r.role.name();
        let (mean_abs, saturated) = r.actor_outputs();
        writeln!(
            log,
            "{name},{version},{},{},{},{actor},{mean_abs},{saturated}",
            r.algorithm.updates(),
            r.replay.pushed(),
            r.last.critic_loss
        )
        .map_err(write_error)?;
        r.publications += 1;
        if r.publications.is_multiple_of(u64::from(l.checkpoint_every)) {
            log.flush().map_err(write_error)?;
            r.checkpoint(&ctx.run_dir)?;
        }
        Ok(())
    };
    let mut take_inputs = || {
        let (roles, log) = &mut *cell.borrow_mut();
        for (pipeline, inlet) in episodes.iter().enumerate() {
            while let Some(e) = inlet.receive()? {
                if e.last != 0 {
                    // Its frame of the last tick is never published: the transitions end one before.
                    for input in inputs.iter_mut().filter(|i| i.pipeline as usize == pipeline) {
                        input.end = Some(e.end_tick.saturating_sub(1));
                    }
                }
            }
        }
        for (input, inlet) in inputs.iter_mut().zip(&inlets) {
            while let Some(sample) = inlet.receive()? {
                let h = *sample.user_header();
                if h.obs_dim as usize != obs_dim
                    || h.action_dim as usize != action_dim
                    || sample.payload().len() != h.count as usize * row
                {
                    return Err(StageError::Failure(format!(
                        "pipeline {} agent {}: transitions of {} × ({} obs, {} actions) in {} floats, expected rows of {row}",
                        input.pipeline,
                        input.agent,
                        h.count,
                        h.obs_dim,
                        h.action_dim,
                        sample.payload().len()
                    )));
                }
                input.missed += h.tick.saturating_sub(input.next_tick);
                input.next_tick = h.tick + 1;
                input.ticks.push_back((h.tick, h.count as usize));
                input.rows.extend(sample.payload().iter().copied());
            }
        }
        let take = |input: &mut AgentInput, roles: &mut Vec<RoleLearner<S>>| -> Option<u64> {
            let (tick, count) = input.ticks.pop_front()?;
            input.last_taken = tick;
            input.taken_ticks += 1;
            input.transitions += count as u64;
            let replay = &mut roles[input.role].replay;
            for _ in 0..count {
                if !replay.push_if_finite(input.rows.range(..row).copied()) {
                    input.non_finite += 1;
                }
                input.rows.drain(..row);
            }
            Some(tick)
        };
        if deterministic {
            // Tick by tick, once every input that still delivers has delivered it.
            while inputs.iter().any(|i| !i.finished()) && inputs.iter().all(|i| i.finished() || !i.ticks.is_empty()) {
                let mut tick = 0;
                for input in inputs.iter_mut().filter(|i| !i.finished()) {
                    tick = take(input, roles).expect("checked non-empty");
                }
                if tick > 0 && tick.is_multiple_of(sync_ticks) {
                    let mut keep_alive = KeepAlive { report: &report, tick, last: Instant::now() };
                    for role in 0..roles.len() {
                        roles[role].train_owed(&schedule, u64::MAX, &mut keep_alive)?;
                        publish(roles, log, role, tick / sync_ticks)?;
                    }
                }
                progress = tick;
            }
        } else {
            for input in inputs.iter_mut() {
                while take(input, roles).is_some() {}
            }
            let mut keep_alive = KeepAlive { report: &report, tick: progress, last: Instant::now() };
            for role in 0..roles.len() {
                if roles[role].train_owed(&schedule, burst, &mut keep_alive)? > 0 {
                    let next = roles[role].version + 1;
                    publish(roles, log, role, next)?;
                    progress += 1;
                }
            }
        }
        Ok(progress)
    };
    let ended = links.serve(bus, &listeners, &mut take_inputs, || {
        let (roles, log) = &mut *cell.borrow_mut();
        for role in 0..roles.len() {
            publish(roles, log, role, 0)?;
        }
        Ok(())
    })?;
    // What arrived before the stop is taken too: a pipeline's transitions are published before its
    // last episode, and the run is stopped after every pipeline's last one, so they all count.
    take_inputs()?;
    let (mut roles, log) = cell.into_inner();
    log.flush().map_err(write_error)?;
    let counts_path = ctx.run_dir.join("inputs.csv");
    let counts_error = |e: std::io::Error| StageError::Failure(format!("cannot write {}: {e}", counts_path.display()));
    let (file, new) = resume.open_table(&counts_path).map_err(counts_error)?;
    let mut counts = BufWriter::new(file);
    if new {
        writeln!(counts, "{INPUTS_HEADER}").map_err(counts_error)?;
    }
    for input in &inputs {
        let (pipeline, agent) = (input.pipeline, input.agent);
        let role = roles[input.role].role.name();
        let (ticks, transitions, missed, non_finite) =
            (input.taken_ticks, input.transitions, input.missed, input.non_finite);
        writeln!(counts, "{},{pipeline},{agent},{role},{ticks},{transitions},{missed},{non_finite}", resume.segment)
            .map_err(counts_error)?;
        if non_finite > 0 {
            tracing::warn!(pipeline, agent, refused = non_finite, "transitions with a non-finite value refused");
        }
        if missed > 0 {
            tracing::warn!(
                pipeline,
                agent,
                missed,
                "ticks of transitions were overwritten before the learner took them"
            );
        }
    }
    counts.flush().map_err(counts_error)?;
    for r in &mut roles {
        let name = r.role.name();
        let mut weights = Vec::new();
        r.algorithm.export_actor(&mut weights);
        let path = weights_path(&ctx.run_dir, r.role);
        write_weights_file(&path, &layout, &weights)
            .map_err(|e| StageError::Failure(format!("cannot write {}: {e}", path.display())))?;
        r.checkpoint(&ctx.run_dir)?;
        let (updates, transitions) = (r.algorithm.updates(), r.replay.pushed());
        tracing::info!(
            role = name,
            updates,
            transitions,
            replay_checksum = r.replay.checksum(),
            "final weights and checkpoint written"
        );
    }
    Ok(ended)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn updates_are_owed_from_the_threshold_on_and_fractions_carry_over() {
        let schedule = UpdateSchedule { threshold: 100, per_transition: 0.25, batch_size: 32 };
        assert_eq!(schedule.owed(99), 0, "none before the warm-up and a batch");
        assert_eq!(schedule.owed(100), 0);
        assert_eq!(schedule.owed(103), 0, "three transitions owe three quarters of one");
        assert_eq!(schedule.owed(104), 1);
        assert_eq!(schedule.owed(500), 100);
        let often = UpdateSchedule { per_transition: 2.0, ..schedule };
        assert_eq!(often.owed(110), 20);
    }
}
