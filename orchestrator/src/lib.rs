//! The orchestrator: validates a scenario, creates the run's services, spawns and supervises the
//! stage processes, collects episodes, evaluates, reports what a learning run learned, and writes
//! the run directory.

pub mod approach;
pub mod cleanup;
pub mod conductor;
pub mod crossplay;
pub mod eval;
pub mod learning;
pub mod opponents;
pub mod plot;
pub mod recording;
pub mod run;
pub mod selfplay;
pub mod supervisor;
