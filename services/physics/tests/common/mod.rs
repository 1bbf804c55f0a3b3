//! Helpers shared by the physics integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::PathBuf;
use std::sync::Arc;

use boidspe_physics::arena::{Arena, ArenaSpec, ControlMode, InitialState};
use boidspe_physics::control::AttitudeRate;
use boidspe_physics::forces::AeroEffects;
use boidspe_physics::math::{DQuat, DVec3};

/// The reference trajectories copied from gym-pybullet-drones (see `data/pybullet/README.md`).
pub fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/pybullet").join(name)
}

/// The paper's walled 6×6×3 m arena of `modes.len()` UAVs.
pub fn spec(aero: AeroEffects, modes: Vec<ControlMode>) -> ArenaSpec {
    ArenaSpec::paper(aero, modes)
}

pub const VELOCITY: ControlMode = ControlMode::Velocity { max_speed: 0.5, attitude_rate: AttitudeRate::Control };

pub fn at(x: f64, y: f64, z: f64) -> InitialState {
    InitialState { position: DVec3::new(x, y, z), rotation: DQuat::IDENTITY, linvel: DVec3::ZERO, angvel: DVec3::ZERO }
}

pub fn arena(spec: ArenaSpec, initial: &[InitialState]) -> Arena {
    let mut arena = Arena::new(Arc::new(spec)).expect("valid spec");
    arena.reset(initial).expect("one initial state per UAV");
    arena
}

/// Every state component of every UAV as raw bits, for bit-identity checks.
pub fn bits(arena: &Arena) -> Vec<u64> {
    arena
        .uav_states()
        .flat_map(|s| {
            let b = s.body;
            let q = b.rotation;
            [b.position.to_array(), b.linvel.to_array(), b.angvel.to_array(), [q.x, q.y, q.z]]
                .into_iter()
                .flatten()
                .chain([q.w])
                .chain(s.rpm)
                .map(f64::to_bits)
                .collect::<Vec<_>>()
        })
        .collect()
}
