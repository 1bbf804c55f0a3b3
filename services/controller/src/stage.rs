//! The controller process: waits until every agent's action of tick t is in, then publishes the
//! commands of tick t to physics.

use boidspe_shared::bus::Bus;
use boidspe_shared::messages::{ACTION, ActionHeader, COMMAND, CommandHeader, ProcessSlot};
use boidspe_shared::scenario::Control;
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::limit::limit;

/// Runs the controller on `bus` until the orchestrator stops it.
pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let s = &ctx.scenario;
    let agents = s.uavs_per_arena() as usize;
    let arenas = s.arena.count as usize;
    let controls: Vec<Control> = s.uav_teams().map(|t| t.control).collect();
    let inlets = (0..agents as u32).map(|a| bus.slice_inlet::<ActionHeader, [f32; 4]>(ACTION.of(a))).collect::<Result<Vec<_>, _>>()?;
    let listeners: Vec<_> = inlets.iter().map(|i| i.listener()).collect();
    let commands_out = bus.slice_outlet::<CommandHeader, [f32; 4]>(&COMMAND, arenas * agents)?;
    let links = StageLinks::new(bus, ProcessSlot::Controller, ctx.scenario.run.poll_spins)?;
    let mut commands = vec![[0.0f32; 4]; arenas * agents];
    let mut received = vec![false; agents];
    let mut waiting = agents;
    let mut tick = 0u64;
    let mut rejected = 0u64;
    let ended = links.serve(
        bus,
        &listeners,
        || {
            for sample in inlets.iter().map(|i| i.receive()).filter_map(Result::transpose) {
                let sample = sample?;
                let header = *sample.user_header();
                let agent = header.agent as usize;
                tracing::trace!(tick = header.tick, agent, "action received");
                if header.tick != tick || agent >= agents || received[agent] || sample.payload().len() != arenas {
                    return Err(StageError::Failure(format!(
                        "unexpected action (tick {}, agent {agent}, {} arenas) at tick {tick}",
                        header.tick,
                        sample.payload().len()
                    )));
                }
                for (arena, action) in sample.payload().iter().enumerate() {
                    let slot = arena * agents + agent;
                    commands[slot] = *action;
                    rejected += u64::from(limit(controls[agent], &mut commands[slot]));
                }
                received[agent] = true;
                waiting -= 1;
                if waiting == 0 {
                    commands_out.publish(CommandHeader { tick }, commands.len(), |i| commands[i])?;
                    tracing::trace!(tick, "commands published");
                    received.fill(false);
                    waiting = agents;
                    tick += 1;
                }
            }
            Ok(tick)
        },
        || Ok(()),
    )?;
    if rejected > 0 {
        tracing::warn!(rejected, "non-finite action components replaced by zero");
    }
    Ok(ended)
}
