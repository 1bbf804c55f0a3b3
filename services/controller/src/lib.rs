//! The controller service: gathers every agent's action of a tick and turns them into the
//! commands physics flies. Today it limits them and passes them through; the Boids and Apollonius
//! module comes with its own issue.

pub mod limit;
pub mod stage;
