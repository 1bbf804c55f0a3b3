//! The Crazyflie 2.x "cf2x" vehicle as gym-pybullet-drones models it.
//!
//! Source: `docs/flight-model.md` (the platform's `cf2x.urdf` and `BaseAviary`), units SI,
//! rotor speeds in RPM wherever `kf`/`km` appear.

use crate::math::DVec3;

pub use boidspe_shared::scenario::GRAVITY;

/// Mass, inertia, rotor geometry and aerodynamic coefficients of one quadrotor.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    pub mass: f64,
    /// Principal inertia, body frame (kg m²).
    pub inertia: DVec3,
    /// Rotor positions in the body frame (x forward, y left, z up), in the current upstream motor
    /// order: 0 at (+,−), 1 at (−,−), 2 at (−,+), 3 at (+,+).
    pub rotors: [DVec3; 4],
    /// Sign of each rotor's reaction torque about body z (0 and 2 give −z, 1 and 3 give +z).
    pub yaw_sign: [f64; 4],
    /// Thrust coefficient: f_i = kf · rpm_i².
    pub kf: f64,
    /// Reaction-torque coefficient: τ_i = km · rpm_i².
    pub km: f64,
    pub thrust_to_weight: f64,
    pub collision_radius: f64,
    pub collision_height: f64,
    pub prop_radius: f64,
    /// Drag per (m/s) per (rad/s) of summed rotor speed, on world x, y, z.
    pub drag_coeff: DVec3,
    pub ground_effect_coeff: f64,
    /// Downwash coefficients (c1, c2, c3).
    pub downwash_coeff: [f64; 3],
    /// PyBullet's default multibody damping, linear and quadratic factor (both 0.04).
    pub base_damping: f64,
}

impl Vehicle {
    /// The cf2x. The rotor offset is 0.028 m, the prop-link origins of `cf2x.urdf` where PyBullet
    /// applies the thrust; the nominal arm L/√2 = 0.0397/√2 = 0.02807 m differs by 0.26 %.
    pub fn cf2x() -> Self {
        let a = 0.028;
        Self {
            mass: 0.027,
            inertia: DVec3::new(1.4e-5, 1.4e-5, 2.17e-5),
            rotors: [DVec3::new(a, -a, 0.0), DVec3::new(-a, -a, 0.0), DVec3::new(-a, a, 0.0), DVec3::new(a, a, 0.0)],
            yaw_sign: [-1.0, 1.0, -1.0, 1.0],
            kf: 3.16e-10,
            km: 7.94e-12,
            thrust_to_weight: 2.25,
            collision_radius: 0.06,
            collision_height: 0.025,
            prop_radius: 0.0231348,
            drag_coeff: DVec3::new(9.1785e-7, 9.1785e-7, 10.311e-7),
            ground_effect_coeff: 11.36859,
            downwash_coeff: [2267.18, 0.16, -0.11],
            base_damping: 0.04,
        }
    }

    /// Radius of the rotor footprint: the farthest rotor axis from the centre plus a propeller.
    pub fn frame_radius(&self) -> f64 {
        self.rotors.iter().map(|r| r.length()).fold(0.0, f64::max) + self.prop_radius
    }

    pub fn weight(&self) -> f64 {
        self.mass * GRAVITY
    }

    /// RPM at which the four rotors together carry the weight: sqrt(m g / (4 kf)).
    pub fn hover_rpm(&self) -> f64 {
        (self.weight() / (4.0 * self.kf)).sqrt()
    }

    /// RPM limit from the thrust-to-weight ratio: sqrt(t2w · m g / (4 kf)).
    pub fn max_rpm(&self) -> f64 {
        (self.thrust_to_weight * self.weight() / (4.0 * self.kf)).sqrt()
    }

    /// Rotor height below which the ground-effect formula is clipped (the platform's
    /// `GND_EFF_H_CLIP` = r/4 · sqrt(15 kf rpm_max² c_gnd / T_max) with T_max = 4 kf rpm_max²,
    /// i.e. where ground effect would add 15/4 of a rotor's own thrust): 0.037764 m.
    pub fn ground_effect_h_clip(&self) -> f64 {
        0.25 * self.prop_radius * (15.0 * self.ground_effect_coeff / 4.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use boidspe_shared::scenario::Scenario;
    use std::path::Path;

    /// At the default 0.15 m (3/4 of the radius) the striker held 3 cm from contact, and the bumps
    /// its velocity lag made broke holds: most of the module's failures in the 1v1 tasks.
    #[test]
    fn the_default_strike_distance_leaves_room_to_bump_and_to_drift_within_the_capture_radius() {
        let text = "[episode]\ncapture_radius = 0.2\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n";
        let s = Scenario::parse(text, Path::new("s.toml")).unwrap();
        let contact = 2.0 * Vehicle::cf2x().collision_radius;
        let strike = s.controller.strike_distance;
        let margin = 0.04 - 1e-9;
        assert!(strike - contact >= margin && s.episode.capture_radius - strike >= margin, "{strike} m");
    }
}
