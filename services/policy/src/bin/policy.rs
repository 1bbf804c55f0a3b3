//! The `policy` binary: one agent's policy stage (the orchestrator starts one per UAV).

use std::process::ExitCode;

use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::stage::{StageArgs, stage_main};
use clap::Parser;
use iceoryx2::prelude::ipc;

#[derive(Parser)]
#[command(name = "policy", about = "One agent's policy stage of a boids-pe run")]
struct Cli {
    #[command(flatten)]
    stage: StageArgs,
    /// The UAV (index within an arena) this process drives.
    #[arg(long)]
    agent: u32,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let slot = ProcessSlot::Policy(cli.agent);
    stage_main(slot, &cli.stage, |ctx| boidspe_policy::stage::run(ctx, &ctx.join::<ipc::Service>(slot)?, cli.agent))
}
