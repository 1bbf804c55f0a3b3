//! The run's size limits, which the scenario validates and the message layouts and services are
//! sized by. A leaf: it imports nothing of the crate.

/// Most UAVs in one arena.
pub const MAX_UAVS_PER_ARENA: u32 = 64;
/// Most arenas one physics process steps.
pub const MAX_ARENAS: u32 = 4096;
/// Most rollout pipelines of one run.
pub const MAX_PIPELINES: u32 = 16;
/// Depth of each agent's transition service: in deterministic mode a policy runs at most
/// `learner.sync_ticks` ticks ahead of the learner, which the scenario keeps below this.
pub const TRANSITION_DEPTH: usize = 1024;
