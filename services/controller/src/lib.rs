//! The controller service: gathers every agent's action of a tick, fuses the pursuers' with the
//! bio-inspired module (Boids rules and Apollonius encirclement, `fusion`), keeps every command
//! inside what physics accepts, and publishes them.

pub mod apollonius;
pub mod boids;
pub mod encircle;
pub mod fusion;
pub mod limit;
pub mod stage;
