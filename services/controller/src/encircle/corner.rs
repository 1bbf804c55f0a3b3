//! Corner herding (the default): gates on the edges and diagonal of the ceiling corner nearest the
//! evader, the striker level beside it.

use glam::DVec3;

use super::Encirclement;

/// How much nearer (m) another corner must be to replace the present one, so that the pursuers'
/// gates do not flip back and forth.
const CORNER_HYSTERESIS: f64 = 1.0;

/// Gate `m`'s direction from a corner whose edges point along `inward` (±1 per axis) into the
/// arena: the three edges, the diagonal, then between two edges; past seven, round again.
fn gate_direction(inward: DVec3, m: usize) -> DVec3 {
    let [x, y, z] = [DVec3::X * inward.x, DVec3::Y * inward.y, DVec3::Z * inward.z];
    [x, y, z, x + y + z, x + y, y + z, z + x][m % 7].normalize()
}

/// The corner striker's place near the evader: beside it at its height, on the striker's own side,
/// out of each other's wake.
pub(super) fn strike_place(e: DVec3, at: DVec3, distance: f64) -> DVec3 {
    e + (at - e).with_z(0.0).try_normalize().unwrap_or(DVec3::X) * distance
}

/// m: a corner striker beyond the intercept distance, higher than the evader by more than
/// `WAKE_ABOVE` and nearer than `WAKE_CLEAR` to the vertical through it, makes for `WAKE_CLEAR`
/// beside it at its height: descending straight onto a slow evader, its wake drove the evader into
/// the floor (traced crashes of `train-1v1-linear` once the striker made straight for a drifting
/// evader). Within the intercept distance its place is level beside the evader already.
const WAKE_ABOVE: f64 = 0.1;
const WAKE_CLEAR: f64 = 0.3;

/// Where a corner striker at `at` over the evader at `e` goes to get out of its own wake's way,
/// if it is over it (see [`WAKE_CLEAR`]).
pub(super) fn clear_of_wake(e: DVec3, at: DVec3) -> Option<DVec3> {
    let beside = (at - e).with_z(0.0);
    (at.z - e.z > WAKE_ABOVE && beside.length() < WAKE_CLEAR)
        .then(|| e + beside.try_normalize().unwrap_or(DVec3::X) * WAKE_CLEAR)
}

impl Encirclement {
    /// The herding corner for an evader at `at`: the nearest of the four ceiling corners, inset
    /// from the faces; the present one is kept unless another is clearly nearer. Only ceiling
    /// corners, because at a floor corner the pursuers' downwash presses the evader into the floor.
    pub fn herding_corner(&mut self, at: DVec3) -> DVec3 {
        let inset = self.params.corner_inset;
        let (lo, hi) = (self.bounds_min, self.bounds_max);
        let side = |a: usize, high: bool| {
            if hi[a] - lo[a] <= 2.0 * inset {
                (lo[a] + hi[a]) * 0.5
            } else if high {
                hi[a] - inset
            } else {
                lo[a] + inset
            }
        };
        let best = [(false, false), (false, true), (true, false), (true, true)]
            .map(|(x, y)| DVec3::new(side(0, x), side(1, y), side(2, true)))
            .into_iter()
            .min_by(|a, b| a.distance(at).total_cmp(&b.distance(at)))
            .expect("four candidates");
        let corner = match self.corner {
            Some(current) if current.distance(at) < best.distance(at) + CORNER_HYSTERESIS => current,
            _ => best,
        };
        self.corner = Some(corner);
        corner
    }

    /// The corner layout's gates: on rays from the herding corner (its edges, its diagonal, then
    /// between two edges), farther out than the evader, so that it is always between them and the
    /// corner; as it is squeezed in, they close (to `strike_ring_radius` while one strikes).
    pub(super) fn corner_gates(&mut self, e: DVec3, centre: DVec3, n: usize, striking: bool) {
        let p = self.params;
        let corner = self.herding_corner(e);
        let inward = DVec3::from_array(std::array::from_fn(|a| if corner[a] <= centre[a] { 1.0 } else { -1.0 }));
        let reach = corner.distance(e) + if striking { p.strike_ring_radius } else { p.ring_radius };
        self.gates.extend((0..n).map(|m| corner + gate_direction(inward, m) * (reach * (1 + m / 7) as f64)));
    }
}

#[cfg(test)]
mod tests {
    use boidspe_shared::scenario::{Controller, CourseSpeed};

    use super::super::fixtures::*;
    use super::*;
    use crate::apollonius::interception;
    use crate::boids::Boid;

    #[test]
    fn the_herding_corner_is_the_nearest_ceiling_corner_and_it_sticks() {
        let mut a = arena();
        assert_eq!(a.herding_corner(DVec3::new(1.0, -0.5, 0.5)), DVec3::new(2.6, -2.6, 2.6));
        // Across the middle, but not yet clearly nearer the other corner: kept.
        assert_eq!(a.herding_corner(DVec3::new(-0.3, -0.5, 0.5)), DVec3::new(2.6, -2.6, 2.6));
        assert_eq!(a.herding_corner(DVec3::new(-1.5, -0.5, 0.5)), DVec3::new(-2.6, -2.6, 2.6));
        a.reset();
        assert_eq!(a.herding_corner(DVec3::new(-1.0, 2.0, 1.0)), DVec3::new(-2.6, 2.6, 2.6));
    }

    #[test]
    fn the_gates_stand_on_the_corners_edges_and_diagonal_beyond_the_evader() {
        let mut a = arena();
        let corner = DVec3::new(2.6, -2.6, 2.6);
        let evader = Boid { position: DVec3::new(2.0, -2.0, 2.0), velocity: DVec3::ZERO };
        let reach = evader.position.distance(corner) + PARAMS.ring_radius;
        let ways = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0).normalize(),
        ];
        let gates = ways.map(|w| corner + w * reach);
        let pursuers = each_holds_its_gate(&mut a, evader, gates, [3, 1, 0, 2]);
        let mut out = [DVec3::ZERO; 4];
        // The evader is between the gates and the corner: every gate is farther from the corner.
        assert!(gates.iter().all(|g| g.distance(corner) > evader.position.distance(corner)));
        // While one strikes, the others close to the strike ring.
        let mut tight = Encirclement::new(
            Controller { strike_coverage: 0.0, strike_ring_radius: 0.2, ..PARAMS },
            [-3.0, -3.0, 0.0],
            [3.0, 3.0, 3.0],
            8,
        );
        let plan = tight.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], &mut out);
        let striker = plan.striker.expect("strike_coverage 0 always strikes");
        let reach = evader.position.distance(corner) + 0.2;
        for (i, g) in [3, 1, 0, 2].into_iter().enumerate().filter(|(i, _)| *i != striker) {
            let target = heading(&pursuers, &out, i, evader);
            assert!(target.distance(corner + ways[g] * reach) < 1e-9, "pursuer {i}: {target}");
        }
    }

    #[test]
    fn the_striker_cuts_the_evader_off_beyond_the_intercept_distance_and_flies_level_beside_it_within() {
        let mut a = open_space();
        let evader = Boid { position: DVec3::new(0.0, 0.0, 50.0), velocity: DVec3::new(0.2, 0.0, 0.0) };
        let ring = tetrahedron(0.6).map(|p| Boid { position: evader.position + p, velocity: DVec3::ZERO });
        let mut out = [DVec3::ZERO; 4];
        // Far: the interception point on the evader's course of its Apollonius circle at its top
        // speed (k = 0.8) or, with `course_speed = "commanded"`, at the speed it is commanded
        // (k = 0.4: at a first look, its velocity's).
        let mut pursuers = ring;
        pursuers[2].position = evader.position + DVec3::new(0.35, 0.2, 0.0);
        for (course_speed, k) in [(CourseSpeed::Top, 0.8), (CourseSpeed::Commanded, 0.4)] {
            let mut a = Encirclement::new(Controller { course_speed, ..PARAMS }, [-100.0; 3], [100.0; 3], 8);
            let plan = a.steer(evader.into(), 0.4, &pursuers, &[0.5; 4], &mut out);
            assert!(plan.enclosed && plan.striker == Some(2), "{plan:?}");
            let target = heading(&pursuers, &out, 2, evader);
            let cut = interception(pursuers[2].position, evader.position, evader.velocity, k).unwrap();
            assert!(target.distance(cut) < 1e-9, "{course_speed:?}");
        }
        // The same 0.40 m off, within a longer intercept distance: its place beside the evader.
        let mut longer =
            Encirclement::new(Controller { intercept_distance: 0.5, ..PARAMS }, [-100.0; 3], [100.0; 3], 8);
        longer.steer(evader.into(), 0.4, &pursuers, &[0.5; 4], &mut out);
        let target = heading(&pursuers, &out, 2, evader);
        let beside = evader.position + DVec3::new(0.35, 0.2, 0.0).normalize() * PARAMS.strike_distance;
        assert!(target.distance(beside) < 1e-9, "{target}");
        // Near, and 0.1 m below: beside it at the strike distance, at its height.
        pursuers[2].position = evader.position + DVec3::new(0.0, 0.2, -0.1);
        a.steer(evader.into(), 0.4, &pursuers, &[0.5; 4], &mut out);
        let target = heading(&pursuers, &out, 2, evader);
        assert!(target.distance(evader.position + DVec3::Y * PARAMS.strike_distance) < 1e-9, "{target}");
    }

    fn open_space_meeting_the_commanded_course() -> Encirclement {
        Encirclement::new(Controller { course_speed: CourseSpeed::Commanded, ..PARAMS }, [-100.0; 3], [100.0; 3], 8)
    }

    /// Regression: a linear evader drifting at a tenth of its top speed was met, at the top
    /// speed, far along its course, and the striker flew seconds out of its way (traced timeouts
    /// of `train-1v1-linear`'s module alone). At its commanded speed, the striker heads for the
    /// evader's neighbourhood instead.
    #[test]
    fn at_the_commanded_speed_the_striker_does_not_detour_after_a_drifting_evader() {
        let mut a = open_space_meeting_the_commanded_course();
        let evader = Boid { position: DVec3::new(0.0, 0.0, 50.0), velocity: DVec3::new(-0.03, -0.03, 0.0) };
        let striker = Boid { position: evader.position + DVec3::new(-3.0, 1.0, 0.0), velocity: DVec3::ZERO };
        let mut out = [DVec3::ZERO; 1];
        let plan = a.steer(evader.into(), 0.5, &[striker], &[0.5], &mut out);
        assert_eq!(plan.striker, Some(0));
        let target = heading(&[striker], &out, 0, evader);
        let at_top_speed = interception(striker.position, evader.position, evader.velocity, 1.0).unwrap();
        assert!(at_top_speed.distance(evader.position) > 2.0, "{at_top_speed}");
        assert!(target.distance(evader.position) < 0.5, "{target}");
    }

    /// Regression: a striker straight over a slow evader descended onto it, and its wake drove the
    /// evader into the floor (traced crashes of `train-1v1-linear`). It comes down beside it.
    #[test]
    fn the_striker_does_not_descend_onto_the_evader_in_its_own_wake() {
        let mut a = open_space_meeting_the_commanded_course();
        let evader = Boid { position: DVec3::new(0.0, 0.0, 50.0), velocity: DVec3::new(0.01, 0.0, 0.0) };
        let mut striker = Boid { position: evader.position + DVec3::new(0.0, 0.05, 0.8), velocity: DVec3::ZERO };
        let mut out = [DVec3::ZERO; 1];
        a.steer(evader.into(), 0.5, &[striker], &[0.5], &mut out);
        let target = heading(&[striker], &out, 0, evader);
        assert!(target.distance(evader.position + DVec3::Y * WAKE_CLEAR) < 1e-9, "{target}");
        // Out of the column, or within the intercept distance (holding it from just above): as
        // before, its course and its place beside the evader.
        striker.position = evader.position + DVec3::new(0.0, 0.35, 0.8);
        a.steer(evader.into(), 0.5, &[striker], &[0.5], &mut out);
        let cut = interception(striker.position, evader.position, evader.velocity, 0.02).unwrap();
        assert!(heading(&[striker], &out, 0, evader).distance(cut) < 1e-9);
        let beside = evader.position + DVec3::Y * PARAMS.strike_distance;
        for above in [0.05, 0.2] {
            striker.position = evader.position + DVec3::new(0.0, 0.05, above);
            a.steer(evader.into(), 0.5, &[striker], &[0.5], &mut out);
            assert!(heading(&[striker], &out, 0, evader).distance(beside) < 1e-9, "{above} m above");
        }
    }
}
