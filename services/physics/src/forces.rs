//! Forces on one quadrotor during one physics sub-step, summed into a single world-frame wrench in
//! f64 (formulas: `docs/flight-model.md`).
//!
//! Deliberate modelling choices, each measured against the reference platform's data:
//! - **Link-frame lag.** PyBullet applies link-frame forces with the link transform cached by the
//!   *previous* physics step, so thrust, ground effect, yaw torque, drag and downwash act along the
//!   body axes of one sub-step earlier (`lagged`). The lever arms of the rotors are the current ones
//!   (Bullet's articulated-body pass computes them from the current pose). This is the largest
//!   single effect in the one-tick comparison (`scripts/physics-results.sh`).
//! - **One wrench.** Per-rotor forces are summed in f64 and handed to rapier as one force and one
//!   torque at the centre of mass; per-rotor `add_force_at_point` in f32 tilts a hovering drone.
//! - **Downwash singularity.** The published formula grows as 1/dz² with no cut-off (758 N at
//!   dz = 1 cm, 2,900× the drone's weight). [`Downwash::Capped`] (the scenario default) limits the
//!   force on the lower drone to the total thrust of the one above, the momentum its wake carries,
//!   and evaluates the formula no closer than [`DOWNWASH_MIN_DZ`]; [`Downwash::Reference`] keeps the
//!   platform's rule (strict dz > 0, no cap) for comparisons.
//! - **Downwash reach.** Capped, the formula still pushes a drone level with another and 0.3–0.4 m
//!   beside it down with the upper drone's full thrust: its peak grows as 1/dz² while its
//!   Gaussian keeps a width of ~0.11 m, so the cap, not the Gaussian, decides the reach: a pursuer
//!   holding beside the evader and a few cm above it pressed the evader into the floor (traced in
//!   `scenarios/paper-4v1-linear-boids.toml`, where downwash off let the same pursuers capture).
//!   [`Downwash::Wake`] (the scenario
//!   default) confines the capped formula to where the lower airframe overlaps the upper drone's
//!   wake column: horizontal offset below twice the airframe radius plus [`WAKE_SPREAD`] × dz.

use crate::math::{DQuat, DVec3, euler_from_quat};
use crate::vehicle::Vehicle;

/// Vertical separation below which the capped downwash rule stops growing the formula.
pub const DOWNWASH_MIN_DZ: f64 = 1e-3;

/// How the downwash of drones above is modelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Downwash {
    Off,
    /// gym-pybullet-drones' formula as published: strict dz > 0, dxy < 10 m, no cap.
    Reference,
    /// The published formula, capped at the upper drone's thrust (see the module docs).
    Capped,
    /// Capped, and zero outside the upper drone's wake column (see the module docs).
    Wake,
}

/// Growth of a rotor wake's radius per metre below the rotor: the spreading rate of a turbulent
/// round jet, whose half-width grows by about 0.1 of the distance travelled (Pope, *Turbulent
/// Flows*, 2000, §5.1: S ≈ 0.094–0.1).
pub const WAKE_SPREAD: f64 = 0.1;

/// Which aerodynamic effects act, beside rotor thrust and reaction torque.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AeroEffects {
    pub drag: bool,
    pub ground_effect: bool,
    pub downwash: Downwash,
    /// PyBullet's default multibody damping on the base: F = −m v (k + k|v|), τ = −J ω (k + k|ω|).
    pub base_damping: bool,
}

impl AeroEffects {
    /// Thrust and reaction torque only, as gym-pybullet-drones' `pyb` mode (which keeps the damping).
    pub const PYB: Self = Self { drag: false, ground_effect: false, downwash: Downwash::Off, base_damping: true };
    /// gym-pybullet-drones' `pyb_gnd_drag_dw` mode.
    pub const PYB_GND_DRAG_DW: Self =
        Self { drag: true, ground_effect: true, downwash: Downwash::Reference, base_damping: true };
    /// No aerodynamic effect and no damping: rotor forces and gravity alone.
    pub const NONE: Self = Self { drag: false, ground_effect: false, downwash: Downwash::Off, base_damping: false };
}

/// Kinematic state of a rigid body, world frame; `rotation` maps body to world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidState {
    pub position: DVec3,
    pub rotation: DQuat,
    pub linvel: DVec3,
    pub angvel: DVec3,
}

/// Force and torque about the centre of mass, world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: DVec3,
    pub torque: DVec3,
}

/// The wrench of the drone's own rotors and of the effects that depend on it alone: thrust,
/// reaction torque, ground effect, drag and base damping.
///
/// `lagged` is the body rotation at the start of the previous sub-step; `drag_rpm` are the RPMs the
/// drag uses (the reference uses the previous sub-step's).
pub fn own_wrench(
    vehicle: &Vehicle,
    aero: &AeroEffects,
    state: &RigidState,
    lagged: DQuat,
    rpm: &[f64; 4],
    drag_rpm: &[f64; 4],
) -> Wrench {
    let lagged_z = lagged * DVec3::Z;
    let mut force = DVec3::ZERO;
    let mut torque = DVec3::ZERO;
    let mut yaw_torque = 0.0;

    let rpy = euler_from_quat(state.rotation);
    let half_pi = std::f64::consts::FRAC_PI_2;
    let ground_effect = aero.ground_effect && rpy.x.abs() < half_pi && rpy.y.abs() < half_pi;
    let h_clip = vehicle.ground_effect_h_clip();

    for ((r, rotor), sign) in rpm.iter().zip(&vehicle.rotors).zip(vehicle.yaw_sign) {
        let rpm2 = r * r;
        let lever = state.rotation * *rotor;
        let mut f = vehicle.kf * rpm2;
        if ground_effect {
            let h = (state.position.z + lever.z).max(h_clip);
            f += vehicle.kf * rpm2 * vehicle.ground_effect_coeff * (vehicle.prop_radius / (4.0 * h)).powi(2);
        }
        let f_world = lagged_z * f;
        force += f_world;
        torque += lever.cross(f_world);
        yaw_torque += sign * vehicle.km * rpm2;
    }
    torque += lagged_z * yaw_torque;

    if aero.drag {
        let omega_sum: f64 = drag_rpm.iter().map(|r| 2.0 * std::f64::consts::PI * r / 60.0).sum();
        let drag_world = -vehicle.drag_coeff * state.linvel * omega_sum;
        // Applied in the (lagged) link frame after rotating into the current body frame.
        force += lagged * (state.rotation.inverse() * drag_world);
    }

    if aero.base_damping {
        let k = vehicle.base_damping;
        force -= vehicle.mass * state.linvel * (k + k * state.linvel.length());
        let body_omega = state.rotation.inverse() * state.angvel;
        torque -= state.rotation * (vehicle.inertia * body_omega) * (k + k * state.angvel.length());
    }

    Wrench { force, torque }
}

/// Magnitude of the downwash force that a drone at `above` with rotor speeds `above_rpm` exerts
/// on a drone at `below` (it acts along the lower drone's body −z). Zero unless `above` is higher.
pub fn downwash_magnitude(vehicle: &Vehicle, rule: Downwash, below: DVec3, above: DVec3, above_rpm: &[f64; 4]) -> f64 {
    let dz = above.z - below.z;
    let dxy = ((above.x - below.x).powi(2) + (above.y - below.y).powi(2)).sqrt();
    if rule == Downwash::Off || dz <= 0.0 || dxy >= 10.0 {
        return 0.0;
    }
    if rule == Downwash::Wake && dxy >= 2.0 * vehicle.frame_radius() + WAKE_SPREAD * dz {
        return 0.0;
    }
    let dz = if rule == Downwash::Reference { dz } else { dz.max(DOWNWASH_MIN_DZ) };
    let [c1, c2, c3] = vehicle.downwash_coeff;
    let alpha = c1 * (vehicle.prop_radius / (4.0 * dz)).powi(2);
    let beta = c2 * dz + c3;
    let magnitude = alpha * (-0.5 * (dxy / beta).powi(2)).exp();
    match rule {
        Downwash::Capped | Downwash::Wake => magnitude.min(vehicle.kf * above_rpm.iter().map(|r| r * r).sum::<f64>()),
        Downwash::Off | Downwash::Reference => magnitude,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level_at(z: f64) -> RigidState {
        RigidState {
            position: DVec3::new(0.0, 0.0, z),
            rotation: DQuat::IDENTITY,
            linvel: DVec3::ZERO,
            angvel: DVec3::ZERO,
        }
    }

    #[test]
    fn hover_rpm_carries_the_weight_exactly() {
        let v = Vehicle::cf2x();
        let rpm = [v.hover_rpm(); 4];
        let w = own_wrench(&v, &AeroEffects::NONE, &level_at(1.0), DQuat::IDENTITY, &rpm, &rpm);
        assert!((w.force.z - v.weight()).abs() < 1e-15);
        assert!(w.torque.length() < 1e-15, "{:?}", w.torque);
    }

    #[test]
    fn ground_effect_matches_the_published_per_rotor_values() {
        // docs/flight-model.md: at hover, 0.0176 N per rotor at h_min, 0.0101 N at 5 cm, 0.0025 N at 10 cm.
        let v = Vehicle::cf2x();
        let rpm = [v.hover_rpm(); 4];
        let aero = AeroEffects { ground_effect: true, ..AeroEffects::NONE };
        for (z, per_rotor) in [(0.0, 0.0176), (0.05, 0.0101), (0.10, 0.0025)] {
            let w = own_wrench(&v, &aero, &level_at(z), DQuat::IDENTITY, &rpm, &rpm);
            let extra = (w.force.z - v.weight()) / 4.0;
            assert!((extra - per_rotor).abs() < 1e-4, "z {z}: {extra}");
        }
    }

    #[test]
    fn downwash_matches_the_published_values_and_the_cap_binds() {
        let v = Vehicle::cf2x();
        let rpm = [v.hover_rpm(); 4];
        let below = DVec3::new(0.0, 0.0, 1.0);
        for (dz, newtons) in [(0.01, 758.0), (0.1, 7.58), (0.4, 0.474), (1.0, 0.0758)] {
            let f = downwash_magnitude(&v, Downwash::Reference, below, below + DVec3::Z * dz, &rpm);
            assert!((f / newtons - 1.0).abs() < 2e-3, "dz {dz}: {f}");
        }
        let capped = downwash_magnitude(&v, Downwash::Capped, below, below + DVec3::Z * 0.01, &rpm);
        assert!((capped - v.weight()).abs() < 1e-12);
        assert_eq!(downwash_magnitude(&v, Downwash::Reference, below, below, &rpm), 0.0);
        assert_eq!(downwash_magnitude(&v, Downwash::Capped, below + DVec3::Z, below, &rpm), 0.0);
    }

    #[test]
    fn the_wake_rule_reaches_only_the_drones_under_the_wake_column() {
        let v = Vehicle::cf2x();
        let rpm = [v.hover_rpm(); 4];
        let below = DVec3::new(0.0, 0.0, 1.0);
        // 0.2 m beside and 2 cm above: the capped formula presses with the full weight, the wake
        // rule not at all.
        let beside = below + DVec3::new(0.2, 0.0, 0.02);
        assert!((downwash_magnitude(&v, Downwash::Capped, below, beside, &rpm) - v.weight()).abs() < 1e-12);
        assert_eq!(downwash_magnitude(&v, Downwash::Wake, below, beside, &rpm), 0.0);
        // Straight above, both rules agree; the column widens with the drop.
        for dz in [0.01, 0.1, 0.4] {
            let above = below + DVec3::Z * dz;
            assert_eq!(
                downwash_magnitude(&v, Downwash::Wake, below, above, &rpm),
                downwash_magnitude(&v, Downwash::Capped, below, above, &rpm)
            );
        }
        let edge = 2.0 * v.frame_radius() + WAKE_SPREAD * 1.0;
        assert!(downwash_magnitude(&v, Downwash::Wake, below, below + DVec3::new(edge - 1e-3, 0.0, 1.0), &rpm) > 0.0);
        assert_eq!(downwash_magnitude(&v, Downwash::Wake, below, below + DVec3::new(edge + 1e-3, 0.0, 1.0), &rpm), 0.0);
    }

    #[test]
    fn drag_opposes_motion_with_the_published_hover_coefficient() {
        // docs/flight-model.md: ≈ 5.6e-3 N per m/s in xy at hover.
        let v = Vehicle::cf2x();
        let rpm = [v.hover_rpm(); 4];
        let mut s = level_at(1.0);
        s.linvel = DVec3::new(1.0, 0.0, 0.0);
        let aero = AeroEffects { drag: true, ..AeroEffects::NONE };
        let w = own_wrench(&v, &aero, &s, DQuat::IDENTITY, &rpm, &rpm);
        assert!((w.force.x + 5.6e-3).abs() < 1e-4, "{}", w.force.x);
    }
}
