//! The `learner` binary: the replay buffer and the training algorithm of a run (the orchestrator
//! starts one when a team learns).

use std::process::ExitCode;

use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::stage::{StageArgs, stage_main};
use clap::Parser;
use iceoryx2::prelude::ipc;

#[derive(Parser)]
#[command(name = "learner", about = "The learner of a boids-pe run: replay buffer and training algorithm")]
struct Cli {
    #[command(flatten)]
    stage: StageArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let slot = ProcessSlot::Learner;
    stage_main(slot, &cli.stage, |ctx| boidspe_learner::stage::run(ctx, &ctx.join::<ipc::Service>(slot)?))
}
