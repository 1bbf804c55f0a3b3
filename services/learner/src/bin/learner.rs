//! The `learner` binary: the replay buffer and the training algorithm of a run (the orchestrator
//! starts one when a team learns), or, with `--check`, the check of a scenario's algorithm and
//! its `[learner.<algorithm>]` keys that the orchestrator runs before it starts anything.

use std::path::PathBuf;
use std::process::ExitCode;

use boidspe_learner::config::AlgorithmConfig;
use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::scenario::{Scenario, ScenarioError, read_text};
use boidspe_shared::stage::{EXIT_BAD_INPUT, StageArgs, stage_main};
use clap::Parser;
use iceoryx2::prelude::ipc;

#[derive(Parser)]
#[command(name = "learner", about = "The learner of a boids-pe run: replay buffer and training algorithm")]
struct Cli {
    /// Check SCENARIO's `[learner] algorithm` and its `[learner.<algorithm>]` keys, then exit
    /// (0: valid; 2: not, the error on stderr).
    #[arg(long, value_name = "SCENARIO", exclusive = true)]
    check: Option<PathBuf>,
    #[command(flatten)]
    stage: Option<StageArgs>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match (cli.check, cli.stage) {
        (Some(file), _) => match check(&file) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_BAD_INPUT)
            }
        },
        (None, Some(stage)) => {
            let slot = ProcessSlot::Learner;
            stage_main(slot, &stage, |ctx| boidspe_learner::stage::run(ctx, &ctx.join::<ipc::Service>(slot)?))
        }
        (None, None) => {
            eprintln!("error: give --check SCENARIO, or the stage arguments (--run-id, --scenario, --run-dir)");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

fn check(file: &std::path::Path) -> Result<(), ScenarioError> {
    let text = read_text(file)?;
    let scenario = Scenario::parse(&text, file)?;
    AlgorithmConfig::of(&scenario.learner, &text, file).map(|_| ())
}
