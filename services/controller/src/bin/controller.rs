//! The `controller` binary: the controller stage of a run (the orchestrator starts it).

use std::process::ExitCode;

use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::stage::{StageArgs, stage_main};
use clap::Parser;
use iceoryx2::prelude::ipc;

#[derive(Parser)]
#[command(name = "controller", about = "The controller stage of a boids-pe run")]
struct Cli {
    #[command(flatten)]
    stage: StageArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    stage_main(ProcessSlot::Controller, &cli.stage, |ctx| {
        boidspe_controller::stage::run(ctx, &ctx.join::<ipc::Service>(ProcessSlot::Controller)?)
    })
}
