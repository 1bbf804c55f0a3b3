//! `fault-stage`: a policy process that misbehaves on purpose, for the fault tests (after dora's
//! fault-injection fixtures). A scenario puts it in a team's place with
//! `command = ["<path>/fault-stage", "--fault", "..."]`.
//! - `nan`: acts on every frame like a policy, with non-finite actions (NaN, +∞, −∞ in turn);
//! - `hang`: comes up and reports ready, then never answers again (nor the stop message);
//! - `ignore-sigterm`: hangs the same way and ignores SIGTERM as well.

use std::cell::Cell;
use std::process::ExitCode;

use boidspe_shared::messages::{ACTION, ActionHeader, FRAME, FrameHeader, HealthKind, ProcessSlot, UavState};
use boidspe_shared::stage::{StageArgs, StageLinks, stage_main};
use clap::{Parser, ValueEnum};
use iceoryx2::prelude::ipc;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Fault {
    Nan,
    Hang,
    IgnoreSigterm,
}

#[derive(Parser)]
#[command(name = "fault-stage", about = "A policy process that misbehaves on purpose (test fixture)")]
struct Cli {
    #[arg(long, value_enum)]
    fault: Fault,
    #[command(flatten)]
    stage: StageArgs,
    #[arg(long)]
    agent: u32,
}

const NON_FINITE: [[f32; 4]; 3] =
    [[f32::NAN, 0.0, 0.0, 1.0], [f32::INFINITY, 1.0, f32::NEG_INFINITY, 1.0], [0.0, f32::NAN, f32::INFINITY, f32::NAN]];

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (agent, slot) = (cli.agent, ProcessSlot::Policy(cli.agent));
    stage_main(slot, &cli.stage, |ctx| {
        let bus = ctx.join::<ipc::Service>(slot)?;
        let arenas = ctx.scenario.arena.count;
        let frames = bus.slice_inlet::<FrameHeader, UavState>(&FRAME)?;
        let actions = bus.slice_outlet::<ActionHeader, [f32; 4]>(ACTION.of(agent), arenas as usize)?;
        let links = StageLinks::new(&bus, slot, ctx.scenario.run.poll_spins)?;
        match cli.fault {
            Fault::Nan => {
                let last = Cell::new(0);
                links.serve(
                    &bus,
                    &[frames.listener()],
                    || {
                        while let Some(frame) = frames.receive()? {
                            let tick = frame.user_header().tick;
                            actions.publish(ActionHeader { tick, agent, arenas }, arenas as usize, |a| {
                                NON_FINITE[(tick as usize + a) % 3]
                            })?;
                            last.set(tick);
                        }
                        Ok(last.get())
                    },
                    || Ok(()),
                )
            }
            Fault::Hang | Fault::IgnoreSigterm => {
                if matches!(cli.fault, Fault::IgnoreSigterm) {
                    // SAFETY: installs the ignore disposition; no handler code runs.
                    #[allow(unsafe_code)]
                    unsafe {
                        libc::signal(libc::SIGTERM, libc::SIG_IGN);
                    }
                }
                links.report(HealthKind::Ready, 0)?;
                loop {
                    std::thread::sleep(std::time::Duration::from_secs(1));
                }
            }
        }
    })
}
