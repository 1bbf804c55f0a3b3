//! The policy process: waits for frame t, publishes this agent's action of tick t for every arena.
//! A learned agent also publishes the tick's transitions and takes its role's weights from the
//! learner; in deterministic mode it acts on frame t only with the weights of version
//! ⌊t / sync_ticks⌋, which the learner makes from every transition up to that tick.

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::bus::Bus;
use boidspe_shared::messages::{
    ACTION, ActionHeader, FRAME, FrameHeader, ProcessSlot, TRANSITION, TransitionHeader, UavState, WEIGHTS,
    WeightsHeader,
};
use boidspe_shared::resume::ResumePoint;
use boidspe_shared::scenario::{Brain, LearnMode};
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::brains::{AgentBrain, ArenaView};
use crate::learned::{LearnedBrain, row_len};

/// What drives the agent.
enum Driver {
    Scripted(Vec<AgentBrain>),
    Learned(Box<LearnedBrain>),
}

/// Runs agent `agent`'s policy on `bus` until the orchestrator stops it.
pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>, agent: u32) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let s = &ctx.scenario;
    let uavs = s.uavs_per_arena();
    if agent >= uavs {
        return Err(StageError::Failure(format!(
            "agent {agent} does not exist: the scenario has {uavs} UAVs per arena"
        )));
    }
    let team = s.uav_teams().nth(agent as usize).expect("agent within the arena").clone();
    if team.brain == Brain::External {
        return Err(StageError::Failure(format!(
            "agent {agent} has an external brain: the program that started the run drives it, not a policy process"
        )));
    }
    let arenas = s.arena.count;
    let (n, me) = (uavs as usize, agent as usize);
    let view = ArenaView::new(s);
    let scripted: Option<Vec<AgentBrain>> =
        (0..arenas).map(|a| AgentBrain::new(s, agent, ctx.first_arena() + a)).collect();
    let mut driver = match scripted {
        Some(brains) => Driver::Scripted(brains),
        None => {
            let resume = ResumePoint::read(&ctx.run_dir, s.total_arenas() as usize)
                .map_err(|e| StageError::Failure(e.to_string()))?;
            Driver::Learned(Box::new(
                LearnedBrain::new(s, agent, ctx.first_arena(), &resume)
                    .map_err(|e| StageError::Failure(e.to_string()))?,
            ))
        }
    };
    let learns = team.learn;
    let frames = bus.slice_inlet::<FrameHeader, UavState>(&FRAME)?;
    let actions = bus.slice_outlet::<ActionHeader, [f32; 4]>(ACTION.of(agent), arenas as usize)?;
    let layout = ActorLayout::of_scenario(s);
    let row = row_len(&layout);
    let transitions = if learns {
        Some(bus.slice_outlet::<TransitionHeader, f32>(TRANSITION.of(agent), arenas as usize * row)?)
    } else {
        None
    };
    let weights =
        if learns { Some(bus.slice_inlet::<WeightsHeader, f32>(WEIGHTS.of(team.role.index()))?) } else { None };
    let sync_ticks = u64::from(s.learner.sync_ticks);
    let deterministic = s.learner.mode == LearnMode::Deterministic;
    // The version frame t needs before the agent acts on it.
    let needed = |tick: u64| if deterministic { tick / sync_ticks } else { 0 };
    let links = StageLinks::new(bus, ProcessSlot::Policy(agent), ctx.scenario.run.poll_spins)?;
    let mut held: Vec<UavState> = Vec::with_capacity(n * arenas as usize);
    let mut held_tick: Option<u64> = None;
    let mut rows = vec![0.0f32; arenas as usize * row];
    let mut refused = 0u64;
    let mut last_tick = 0;
    let mut inputs = vec![frames.listener()];
    if let Some(w) = &weights {
        inputs.push(w.listener());
    }

    let act = |driver: &mut Driver, tick: u64, states: &[UavState]| -> Result<(), StageError> {
        let out = ActionHeader { tick, agent, arenas };
        match driver {
            Driver::Scripted(brains) => {
                actions.publish(out, arenas as usize, |a| brains[a].act(&view, me, &states[a * n..(a + 1) * n]))?
            }
            Driver::Learned(brain) => actions.publish(out, arenas as usize, |a| brain.act(a, tick))?,
        }
        Ok(())
    };
    let ended = links.serve(
        bus,
        &inputs,
        || {
            if let (Some(inlet), Driver::Learned(brain)) = (&weights, &mut driver) {
                while let Some(sample) = inlet.receive()? {
                    let h = *sample.user_header();
                    match brain.load_weights(h.version, h.layout_hash, sample.payload()) {
                        Ok(true) => tracing::debug!(version = h.version, updates = h.updates, "weights applied"),
                        Ok(false) => tracing::debug!(version = h.version, held = ?brain.version, "an older weights version ignored"),
                        Err(e) => {
                            refused += 1;
                            tracing::warn!(version = h.version, refused, "weights refused, the old ones stay: {e}");
                        }
                    }
                }
            }
            if let (Some(tick), Driver::Learned(brain)) = (held_tick, &driver) {
                if brain.version.is_none_or(|v| v < needed(tick)) {
                    return Ok(last_tick);
                }
                act(&mut driver, tick, &held)?;
                held_tick = None;
                last_tick = tick;
            }
            while let Some(frame) = frames.receive()? {
                let header = *frame.user_header();
                let states = frame.payload();
                if header.arenas != arenas || header.uavs_per_arena != uavs || states.len() != header.len() {
                    return Err(StageError::Failure(format!(
                        "frame of {} arenas × {} UAVs (+ {} ended) in {} states, expected {arenas} × {uavs}",
                        header.arenas,
                        header.uavs_per_arena,
                        header.ended_arenas,
                        states.len()
                    )));
                }
                tracing::trace!(tick = header.tick, "frame received");
                let (states, finals) = states.split_at(n * arenas as usize);
                if let Driver::Learned(brain) = &mut driver {
                    let mut count = 0;
                    let mut ended = finals.chunks_exact(n);
                    for a in 0..arenas as usize {
                        let arena = &states[a * n..(a + 1) * n];
                        let last = if arena[me].ended != 0 { ended.next() } else { None };
                        if brain.observe(a, arena, last, me, &mut rows[count * row..(count + 1) * row]) {
                            count += 1;
                        }
                    }
                    if let Some(out) = &transitions {
                        let h = TransitionHeader { tick: header.tick, agent, count: count as u32, obs_dim: layout.obs_dim, action_dim: layout.action_dim };
                        out.publish(h, count * row, |i| rows[i])?;
                    }
                    if learns && brain.version.is_none_or(|v| v < needed(header.tick)) {
                        held.clear();
                        held.extend_from_slice(states);
                        held_tick = Some(header.tick);
                        return Ok(last_tick);
                    }
                }
                act(&mut driver, header.tick, states)?;
                last_tick = header.tick;
            }
            Ok(last_tick)
        },
        || Ok(()),
    );
    if refused > 0 {
        tracing::warn!(refused, "weights blobs refused during the run");
    }
    ended
}
