//! Cap herding: a cap on the evader's far side from the nearest of the eight corners presses it
//! into that corner, whose three faces block what the pursuers' Apollonius cones cannot.

use glam::DVec3;

use super::Encirclement;

/// Half-angle of the cap's ring of gates around the direction away from the corner (10°): nearly
/// all on the far side; in the kinematic model wider caps let the evader out sideways.
pub const CAP_HALF_ANGLE: f64 = std::f64::consts::PI / 18.0;

/// The cap striker's place: straight at the cornered evader, to its own side of it.
pub(super) fn strike_place(e: DVec3, at: DVec3, distance: f64) -> DVec3 {
    e + (at - e).try_normalize().unwrap_or(DVec3::X) * distance
}

impl Encirclement {
    /// The cap's herding corner for an evader at `at`: the nearest of the eight, inset by
    /// `corner_inset` from each face.
    pub fn nearest_corner(&self, at: DVec3) -> DVec3 {
        let (lo, hi, inset) = (self.bounds_min, self.bounds_max, self.params.corner_inset);
        DVec3::from_array(std::array::from_fn(|a| {
            if at[a] - lo[a] <= hi[a] - at[a] { lo[a] + inset } else { hi[a] - inset }
        }))
    }

    /// The cap layout's `slots` gates: a cap `ring_radius` out on the evader's side away from the
    /// corner, evenly spaced among the pursuers that do not strike; it presses the evader in, and
    /// the corner's faces do the rest.
    pub(super) fn cap_gates(&mut self, e: DVec3, corner: DVec3, centre: DVec3, slots: usize) {
        let ring_radius = self.params.ring_radius;
        let away = (e - corner).try_normalize().unwrap_or_else(|| (centre - corner).normalize());
        let (side, up) = away.any_orthonormal_pair();
        self.gates.extend((0..slots).map(|m| {
            let t = std::f64::consts::TAU * m as f64 / slots as f64;
            let spread = (side * t.cos() + up * t.sin()) * CAP_HALF_ANGLE.sin();
            e + (away * CAP_HALF_ANGLE.cos() + spread) * ring_radius
        }));
    }
}

#[cfg(test)]
mod tests {
    use boidspe_shared::scenario::{Controller, Herding};

    use super::super::fixtures::*;
    use super::*;
    use crate::boids::Boid;

    #[test]
    fn the_cap_presses_the_evader_into_the_nearest_corner_and_the_nearest_strikes_once_it_is_in() {
        let cap = Controller { herding: Herding::Cap, ring_radius: 1.0, corner_inset: 0.3, ..PARAMS };
        let mut a = Encirclement::new(cap, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        assert_eq!(a.nearest_corner(DVec3::new(1.0, -0.5, 0.5)), DVec3::new(2.7, -2.7, 0.3));
        assert_eq!(a.nearest_corner(DVec3::new(-1.0, 2.0, 2.0)), DVec3::new(-2.7, 2.7, 2.7));
        let corner = DVec3::new(2.7, -2.7, 0.3);
        let away = DVec3::new(-1.0, 1.0, 1.0).normalize();
        let pursuers = [[0.0, 0.0, 1.5], [0.5, 0.0, 1.5], [0.0, 0.5, 1.5], [0.5, 0.5, 1.5]]
            .map(|p| Boid { position: DVec3::from_array(p), velocity: DVec3::ZERO });
        let nearest_to = |e: DVec3| {
            (0..4).min_by(|&x, &y| pursuers[x].position.distance(e).total_cmp(&pursuers[y].position.distance(e)))
        };
        // Targets on a cap on the far side: each ring_radius out, 10° off the way away from the
        // corner, no two alike.
        let on_cap = |targets: &[DVec3], e: DVec3| {
            for (i, t) in targets.iter().enumerate() {
                assert!((t.distance(e) - 1.0).abs() < 1e-9, "{t}");
                assert!(((*t - e).normalize().dot(away) - CAP_HALF_ANGLE.cos()).abs() < 1e-9, "{t}");
                assert!(targets[..i].iter().all(|o| o.distance(*t) > 0.1), "{targets:?}");
            }
        };
        let mut out = [DVec3::ZERO; 4];
        // 1.2 m out of the corner: all four on the cap, no striker.
        let evader = Boid { position: corner + away * 1.2, velocity: DVec3::ZERO };
        let plan = a.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], &mut out);
        assert!(plan.striker.is_none(), "{plan:?}");
        on_cap(&(0..4).map(|i| heading(&pursuers, &out, i, evader)).collect::<Vec<_>>(), evader.position);
        // 0.5 m out: the nearest strikes, straight at it to its own side; the other three share the cap.
        let evader = Boid { position: corner + away * 0.5, velocity: DVec3::ZERO };
        let plan = a.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], &mut out);
        assert_eq!(plan.striker, nearest_to(evader.position), "{plan:?}");
        let s = plan.striker.unwrap();
        let beside = evader.position + (pursuers[s].position - evader.position).normalize() * PARAMS.strike_distance;
        assert!(heading(&pursuers, &out, s, evader).distance(beside) < 1e-9);
        on_cap(
            &(0..4).filter(|&i| i != s).map(|i| heading(&pursuers, &out, i, evader)).collect::<Vec<_>>(),
            evader.position,
        );
    }
}
