//! What every process of the pipeline shares: the message contract and topic table, the bus
//! (typed iceoryx2 ports), the scenario file, seeded random streams, and what learning shares across
//! processes (observations, the actor's weights format and forward pass), where a resumed run
//! picks up, and the Zenoh endpoints of a run split across hosts.

pub mod action;
pub mod actor;
pub mod alloc_count;
pub mod bus;
pub mod endpoint;
pub mod exploration;
pub mod hash;
pub mod limits;
pub mod messages;
pub mod observation;
pub mod resume;
pub mod rng;
pub mod scenario;
pub mod stage;
