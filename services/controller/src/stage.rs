//! The controller process: waits until every agent's action of tick t is in, fuses them with the
//! bio-inspired module when the scenario turns it on (which needs frame t too), then publishes the
//! commands of tick t to physics.

use boidspe_shared::bus::Bus;
use boidspe_shared::messages::{
    ACTION, ActionHeader, COMMAND, CommandHeader, FRAME, FrameHeader, ProcessSlot, UavState,
};
use boidspe_shared::scenario::CommandKind;
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;

use crate::fusion::Fusion;
use crate::limit::limit;

/// Runs the controller on `bus` until the orchestrator stops it.
pub fn run<S: Service>(ctx: &StageContext, bus: &Bus<S>) -> Result<Ended, StageError>
where
    Listener<S>: SynchronousMultiplexing,
{
    let s = &ctx.scenario;
    let agents = s.uavs_per_arena() as usize;
    let arenas = s.arena.count as usize;
    let controls: Vec<CommandKind> = s.uav_teams().map(|t| t.control).collect();
    let inlets = (0..agents as u32)
        .map(|a| bus.slice_inlet::<ActionHeader, [f32; 4]>(ACTION.of(a)))
        .collect::<Result<Vec<_>, _>>()?;
    let listeners: Vec<_> = inlets.iter().map(|i| i.listener()).collect();
    let commands_out = bus.slice_outlet::<CommandHeader, [f32; 4]>(&COMMAND, arenas * agents)?;
    // The module reads frame t once the actions of tick t are in: physics published it before
    // any policy could act on it, so it is waiting by then, and no wake-up is spent on it.
    let mut fusion = Fusion::new(s);
    let frames = fusion.as_ref().map(|_| bus.slice_inlet::<FrameHeader, UavState>(&FRAME)).transpose()?;
    let mut states = vec![UavState::default(); if fusion.is_some() { arenas * agents } else { 0 }];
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
                    if let (Some(fusion), Some(frames)) = (fusion.as_mut(), frames.as_ref()) {
                        read_frame(frames, tick, &mut states)?;
                        for (arena, (arena_states, arena_commands)) in
                            states.chunks_exact(agents).zip(commands.chunks_exact_mut(agents)).enumerate()
                        {
                            fusion.apply(arena, arena_states, arena_commands);
                        }
                    }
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

/// Yields before giving up on a frame that the policies have already acted on.
const FRAME_WAIT_YIELDS: u32 = 1_000_000;

/// Copies frame `tick` into `states`, skipping none: it must be the next frame waiting.
///
/// Physics has published it (the policies acted on it), but one publish delivers to the
/// subscribers one after another: when physics is preempted between a policy's queue and this
/// one, the actions can come first (seen once on a loaded 2-core CI machine). So it waits,
/// yielding the core to physics, instead of failing at once.
fn read_frame<S: Service>(
    frames: &boidspe_shared::bus::SliceInlet<S, FrameHeader, UavState>,
    tick: u64,
    states: &mut [UavState],
) -> Result<(), StageError> {
    frames.drain_notifications()?;
    let mut frame = frames.receive()?;
    for _ in 0..FRAME_WAIT_YIELDS {
        if frame.is_some() {
            break;
        }
        std::thread::yield_now();
        frame = frames.receive()?;
    }
    let Some(frame) = frame else {
        return Err(StageError::Failure(format!("the actions of tick {tick} arrived and its frame did not")));
    };
    let header = *frame.user_header();
    // The states of the episodes that ended follow the arenas' (`FrameHeader`); fusion needs only
    // the arenas'.
    let current = header.len() - header.ended_arenas as usize * header.uavs_per_arena as usize;
    if header.tick != tick || frame.payload().len() != header.len() || current != states.len() {
        return Err(StageError::Failure(format!(
            "frame of tick {} with {} UAV states ({current} of the arenas), expected tick {tick} with {} of the arenas",
            header.tick,
            frame.payload().len(),
            states.len()
        )));
    }
    states.copy_from_slice(&frame.payload()[..current]);
    Ok(())
}
