//! The `physics` binary: `physics run` is the pipeline stage (started by the orchestrator),
//! `physics fly` replays a reference trajectory offline.

use std::path::PathBuf;
use std::process::ExitCode;

use boidspe_physics::control::AttitudeRate;
use boidspe_physics::fidelity::{Deviation, FlyOptions, ReferenceMode, Trajectory, fly};
use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::stage::{StageArgs, stage_main};
use clap::{Parser, Subcommand};
use iceoryx2::prelude::ipc;

#[derive(Parser)]
#[command(name = "physics", about = "Crazyflie cf2x physics on rapier3d")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The physics stage of a run (the orchestrator starts it).
    Run {
        #[command(flatten)]
        stage: StageArgs,
        /// Time every tick and write timing.json into the run directory.
        #[arg(long)]
        timing: bool,
    },
    /// Fly a gym-pybullet-drones reference CSV through our physics and write the same rows.
    Fly {
        /// Reference trajectory (format: data/pybullet/README.md).
        reference: PathBuf,
        #[arg(long, value_enum)]
        mode: ReferenceMode,
        /// Predict each row from the reference's previous row instead of flying closed loop.
        #[arg(long)]
        one_tick: bool,
        /// Where the attitude loop runs (closed loop only).
        #[arg(long, value_enum, default_value = "control")]
        attitude_rate: AttitudeRate,
        /// rapier solver iterations (its internal sub-steps) per physics step.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
        solver_iterations: u16,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { stage, timing } => stage_main(ProcessSlot::Physics, &stage, |ctx| {
            let bus = ctx.join::<ipc::Service>(ProcessSlot::Physics)?;
            boidspe_physics::stage::run(ctx, &bus, timing.then(boidspe_physics::stage::TickTimer::new))
        }),
        Command::Fly { reference, mode, one_tick, attitude_rate, solver_iterations, out } => {
            let options = FlyOptions { mode, one_tick, attitude_rate, solver_iterations: solver_iterations.into() };
            let result = Trajectory::read(&reference).and_then(|r| {
                let ours = fly(&r, &options)?;
                ours.write(&out)?;
                Ok(Deviation::between(&r, &ours))
            });
            match result {
                Ok(d) => {
                    eprintln!(
                        "max deviation from the reference: position {:.3e} m, velocity {:.3e} m/s, attitude {:.3e} rad, angular velocity {:.3e} rad/s",
                        d.position, d.velocity, d.attitude, d.angvel
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("physics fly: {e}");
                    ExitCode::from(2)
                }
            }
        }
    }
}
