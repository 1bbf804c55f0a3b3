//! The physics service: Crazyflie cf2x quadrotors on rapier3d.
//!
//! - [`vehicle`]: the cf2x constants; [`forces`]: rotor, aero and damping forces as one wrench;
//! - [`control`]: the DSLPID velocity cascade; [`arena`]: one rapier world stepped per control tick;
//! - [`fidelity`]: replaying gym-pybullet-drones reference trajectories (`physics fly`).

pub mod arena;
pub mod fidelity;
pub mod control;
pub mod env;
pub mod forces;
pub mod math;
pub mod vehicle;
