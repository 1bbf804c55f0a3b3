//! The policy process: waits for frame t, publishes this agent's action of tick t for every arena.

use boidspe_shared::bus::Bus;
use boidspe_shared::messages::{ACTION, ActionHeader, FRAME, FrameHeader, ProcessSlot, UavState};
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::brains::{AgentBrain, ArenaView};

/// Runs agent `agent`'s policy on `bus` until the orchestrator stops it.
pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>, agent: u32) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let s = &ctx.scenario;
    let uavs = s.uavs_per_arena();
    if agent >= uavs {
        return Err(StageError::Failure(format!("agent {agent} does not exist: the scenario has {uavs} UAVs per arena")));
    }
    let arenas = s.arena.count;
    let view = ArenaView::new(s);
    let mut brains: Vec<AgentBrain> = (0..arenas).map(|a| AgentBrain::new(s, agent, a)).collect();
    let frames = bus.slice_inlet::<FrameHeader, UavState>(&FRAME)?;
    let actions = bus.slice_outlet::<ActionHeader, [f32; 4]>(ACTION.of(agent), arenas as usize)?;
    let links = StageLinks::new(bus, ProcessSlot::Policy(agent), ctx.scenario.run.poll_spins)?;
    let mut last_tick = 0;
    links.serve(
        bus,
        &[frames.listener()],
        || {
            while let Some(frame) = frames.receive()? {
                let header = *frame.user_header();
                let states = frame.payload();
                let n = uavs as usize;
                if header.arenas != arenas || header.uavs_per_arena != uavs || states.len() != n * arenas as usize {
                    return Err(StageError::Failure(format!(
                        "frame of {} arenas × {} UAVs, expected {arenas} × {uavs}",
                        header.arenas, header.uavs_per_arena
                    )));
                }
                tracing::trace!(tick = header.tick, "frame received");
                let out = ActionHeader { tick: header.tick, agent, arenas };
                actions.publish(out, arenas as usize, |a| brains[a].act(&view, agent as usize, &states[a * n..(a + 1) * n]))?;
                last_tick = header.tick;
            }
            Ok(last_tick)
        },
        || Ok(()),
    )
}
