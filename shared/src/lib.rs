//! What every process of the pipeline shares: the scenario file and seeded random streams.

pub mod rng;
pub mod scenario;
