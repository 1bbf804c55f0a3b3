//! What every process of the pipeline shares: the message contract and topic table, the bus
//! (typed iceoryx2 ports), the scenario file and seeded random streams.

pub mod alloc_count;
pub mod bus;
pub mod messages;
pub mod rng;
pub mod scenario;
pub mod stage;
