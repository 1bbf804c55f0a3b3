//! The velocity controller: gym-pybullet-drones' `DSLPIDControl` cascade (position/velocity →
//! collective thrust + attitude → PWM → RPM), gains and clips from `docs/flight-model.md`.
//!
//! [`AttitudeRate::Control`] runs both loops at the control rate (48 Hz), as the reference does.
//! That sampled loop is unstable (attitude-rate gain ≈ 4 per tick for roll/pitch), so any
//! perturbation grows into a torque-saturated limit cycle. [`AttitudeRate::Physics`] runs the
//! attitude loop at every physics sub-step (240 Hz, gain ≈ 0.8) with the same gains, which settles;
//! `physics fly --attitude-rate physics` shows its step response beside the reference's.

use crate::forces::RigidState;
use crate::math::{DMat3, DQuat, DVec3, euler_from_quat};
use crate::vehicle::{GRAVITY, Vehicle};
use boidspe_shared::action::action_velocity;

const P_FOR: DVec3 = DVec3::new(0.4, 0.4, 1.25);
const I_FOR: DVec3 = DVec3::new(0.05, 0.05, 0.05);
const D_FOR: DVec3 = DVec3::new(0.2, 0.2, 0.5);
const P_TOR: DVec3 = DVec3::new(70000.0, 70000.0, 60000.0);
const I_TOR: DVec3 = DVec3::new(0.0, 0.0, 500.0);
const D_TOR: DVec3 = DVec3::new(20000.0, 20000.0, 12000.0);
const PWM2RPM_SCALE: f64 = 0.2685;
const PWM2RPM_CONST: f64 = 4070.3;
const MIN_PWM: f64 = 20000.0;
const MAX_PWM: f64 = 65535.0;
const MAX_TORQUE_PWM: f64 = 3200.0;
/// Rows = motors (current cf2x order), columns = roll, pitch, yaw torque.
const MIXER: [[f64; 3]; 4] = [[-0.5, -0.5, -1.0], [-0.5, 0.5, 1.0], [0.5, 0.5, -1.0], [0.5, -0.5, 1.0]];

/// Where the attitude loop runs: the scenario's own type, so that one name means one thing.
pub use boidspe_shared::scenario::AttitudeRate;

/// What the position loop hands to the attitude loop for the next control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeTarget {
    /// Collective thrust in PWM units.
    pub thrust_pwm: f64,
    pub rotation: DMat3,
}

/// State of one drone's DSLPID controller (integrators and the previous Euler angles).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DslPid {
    integral_pos_e: DVec3,
    integral_rpy_e: DVec3,
    /// Starts at zero, as upstream: a nonzero initial yaw saturates the yaw torque on tick 0.
    last_rpy: DVec3,
}

impl Default for DslPid {
    fn default() -> Self {
        Self::new()
    }
}

impl DslPid {
    pub const fn new() -> Self {
        Self { integral_pos_e: DVec3::ZERO, integral_rpy_e: DVec3::ZERO, last_rpy: DVec3::ZERO }
    }

    /// Position/velocity loop: collective thrust and desired attitude. In velocity mode the caller
    /// passes the current position as `target_pos` and the current yaw as `target_yaw`.
    pub fn position_loop(
        &mut self,
        vehicle: &Vehicle,
        dt: f64,
        state: &RigidState,
        target_pos: DVec3,
        target_yaw: f64,
        target_vel: DVec3,
    ) -> AttitudeTarget {
        let pos_e = target_pos - state.position;
        let vel_e = target_vel - state.linvel;
        let mut integral = (self.integral_pos_e + pos_e * dt).clamp(DVec3::splat(-2.0), DVec3::splat(2.0));
        integral.z = integral.z.clamp(-0.15, 0.15);
        self.integral_pos_e = integral;

        let target_thrust =
            P_FOR * pos_e + I_FOR * integral + D_FOR * vel_e + DVec3::new(0.0, 0.0, vehicle.mass * GRAVITY);
        let body_z = state.rotation * DVec3::Z;
        let scalar_thrust = target_thrust.dot(body_z).max(0.0);
        let thrust_pwm = ((scalar_thrust / (4.0 * vehicle.kf)).sqrt() - PWM2RPM_CONST) / PWM2RPM_SCALE;

        let z_axis = target_thrust / target_thrust.length();
        let x_c = DVec3::new(target_yaw.cos(), target_yaw.sin(), 0.0);
        let y_axis = z_axis.cross(x_c).normalize();
        let x_axis = y_axis.cross(z_axis);
        AttitudeTarget { thrust_pwm, rotation: DMat3::from_cols(x_axis, y_axis, z_axis) }
    }

    /// Attitude loop: rotor RPMs from the thrust and the desired attitude.
    pub fn attitude_loop(&mut self, dt: f64, rotation: DQuat, target: &AttitudeTarget) -> [f64; 4] {
        let current = DMat3::from_quat(rotation);
        let rpy = euler_from_quat(rotation);
        let e = target.rotation.transpose() * current - current.transpose() * target.rotation;
        // vee of the skew matrix: components (2,1), (0,2), (1,0) (row, column).
        let rot_e = DVec3::new(e.y_axis.z, e.z_axis.x, e.x_axis.y);
        let rpy_rates_e = -(rpy - self.last_rpy) / dt;
        self.last_rpy = rpy;
        let mut integral = (self.integral_rpy_e - rot_e * dt).clamp(DVec3::splat(-1500.0), DVec3::splat(1500.0));
        integral.x = integral.x.clamp(-1.0, 1.0);
        integral.y = integral.y.clamp(-1.0, 1.0);
        self.integral_rpy_e = integral;

        let torques = (-P_TOR * rot_e + D_TOR * rpy_rates_e + I_TOR * integral)
            .clamp(DVec3::splat(-MAX_TORQUE_PWM), DVec3::splat(MAX_TORQUE_PWM));
        let mut rpm = [0.0; 4];
        for (motor, row) in MIXER.iter().enumerate() {
            let pwm = target.thrust_pwm + row[0] * torques.x + row[1] * torques.y + row[2] * torques.z;
            rpm[motor] = PWM2RPM_SCALE * pwm.clamp(MIN_PWM, MAX_PWM) + PWM2RPM_CONST;
        }
        rpm
    }
}

/// The paper's velocity action as a target velocity in m/s ([`action_velocity`] times the
/// team's maximum speed).
pub fn velocity_target(action: [f32; 4], max_speed: f64) -> DVec3 {
    action_velocity(action) * max_speed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_target_follows_the_papers_mapping() {
        let v = velocity_target([3.0, 4.0, 0.0, -0.5], 0.5);
        // clipped to (1, 1, 0), magnitude 0.5 · 0.5
        assert!((v - DVec3::new(0.25, 0.25, 0.0) / 2f64.sqrt()).length() < 1e-12, "{v:?}");
        assert_eq!(velocity_target([0.0, 0.0, 0.0, 1.0], 0.5), DVec3::ZERO);
        assert_eq!(velocity_target([f32::NAN, 0.0, f32::INFINITY, 1.0], 0.5), DVec3::ZERO);
    }

    #[test]
    fn level_hover_commands_the_hover_rpm() {
        let vehicle = Vehicle::cf2x();
        let state =
            RigidState { position: DVec3::Z, rotation: DQuat::IDENTITY, linvel: DVec3::ZERO, angvel: DVec3::ZERO };
        let mut pid = DslPid::new();
        let target = pid.position_loop(&vehicle, 1.0 / 48.0, &state, state.position, 0.0, DVec3::ZERO);
        let rpm = pid.attitude_loop(1.0 / 48.0, state.rotation, &target);
        for r in rpm {
            assert!((r - vehicle.hover_rpm()).abs() < 1e-6, "{r}");
        }
    }
}
