//! The physics service: Crazyflie cf2x quadrotors on rapier3d.
//!
//! - [`vehicle`]: the cf2x constants; [`forces`]: rotor, aero and damping forces as one wrench;
//! - [`control`]: the DSLPID velocity cascade; [`arena`]: one rapier world stepped per control tick;
//! - [`mod@env`]: many arenas of a scenario with seeded resets; [`reward`]: the paper's rewards
//!   (Eqs. 3–7); [`fidelity`]: replaying
//!   gym-pybullet-drones reference trajectories (`physics fly`).
//!
//! Deliberate differences from the reference platform (gym-pybullet-drones on PyBullet):
//! - Downwash is capped at the upper drone's thrust and confined to its wake column by default
//!   ([`forces::Downwash::Wake`]); the published formula is singular as dz → 0 and, capped only,
//!   still presses level neighbours 0.3 m away. `downwash = "capped"` and `"reference"` restore
//!   those.
//! - PyBullet's base damping is off by default (`base_damping = false`): it is an artefact of the
//!   engine, not of the vehicle. `physics fly` turns it on, as the reference data has it.
//! - The attitude loop can run at the physics rate ([`control::AttitudeRate::Physics`]), which
//!   settles where the reference's 48 Hz loop limit-cycles.
//! - Rotor offsets are the URDF's 0.028 m where PyBullet applies thrust, not L/√2 = 0.02807 m.
//! - rapier integrates in f32; forces and control are computed in f64.
//!
//! What is reproduced on purpose, because the reference data has it: the link-frame lag of
//! PyBullet's external forces, drag from the previous sub-step's RPMs (zero after a reset), the
//! DSLPID's zero initial `last_rpy`, and gravity 9.8 m/s².

pub mod arena;
pub mod control;
pub mod env;
pub mod episode;
pub mod fidelity;
pub mod forces;
pub mod math;
pub mod reward;
pub mod stage;
pub mod vehicle;
