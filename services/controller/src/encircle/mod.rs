//! Encirclement with Apollonius circles: where each pursuer should fly so that together, with the
//! arena's faces, they leave the evader no way out, and which of them closes in.
//!
//! Seen from the evader, a pursuer of a faster evader (k = v_E/v_P > 1) blocks only a cone of
//! half-angle asin(1/k) (50.3° at k = 1.3): four such cones cannot close a sphere in free space,
//! so the arena's faces must block the rest. Three layouts (`[controller] herding`):
//!
//! - **corner** (the default). The herding corner is the ceiling corner nearest the evader, inset
//!   by `corner_inset`, kept until another is clearly nearer (ceiling only: at a floor corner the
//!   pursuers above would press the evader into the floor with their downwash). Four rays lead out
//!   of it: its three edges and its diagonal. The pursuers hold gates on them, `ring_radius`
//!   farther from the corner than the evader, so that the evader is always between the gates and
//!   the corner and the gates close as it is squeezed in (to `strike_ring_radius` while a pursuer
//!   strikes); more pursuers take the rays between two edges. Near the evader the striker flies
//!   level beside it, on its own side, out of each other's wake.
//! - **floor**. The gates are a level ring of radius `ring_radius` around the evader,
//!   `ring_height` above it, evenly spaced from the arena centre's side, kept `corner_inset` off
//!   the walls (not off the floor): it presses the evader down and in, and near a wall it holds
//!   it from the open side without pressing it into the wall. Near the evader the striker flies
//!   straight above it at `strike_distance`. Pinned between the striker and the floor, the
//!   evader's escape is mostly up and down, which leaves it less speed along the floor than the
//!   striker has. While it strikes,
//!   an evader that runs along a wall is blocked ahead, where a ring pursuer can cut it off
//!   (see `WALL_BLOCK_NEAR`).
//! - **cap**. The herding corner is the nearest of all eight, inset by `corner_inset`. The gates
//!   stand on a cap `ring_radius` out from the evader on the side away from the corner, each
//!   [`CAP_HALF_ANGLE`] off that direction: nearly closed, it presses the evader straight in,
//!   where the corner's three faces act as extra pursuers. Once the evader is within
//!   `strike_corner_distance` of the corner the nearest strikes straight at it, to its own side
//!   at `strike_distance`, and the others spread over the cap.
//!
//! Then:
//!
//! 1. each pursuer takes the free gate nearest it, nearest pairs first (in the cap, all but the
//!    striker);
//! 2. in the corner and floor layouts, [`Encirclement::coverage`] samples the evader's escape
//!    directions: blocked by a face within `escape_distance`, or by a pursuer whose Apollonius
//!    circle the evader would meet sooner. Once it reaches `strike_coverage`, or whenever the
//!    nearest pursuer is not slower than the evader, that pursuer strikes: farther from it than
//!    `intercept_distance`, toward its interception point on the evader's present course (where
//!    that course, flown at its top speed or at its estimated command's, `course_speed`, meets
//!    its Apollonius circle; in the corner layout, coming down beside an evader below it);
//!    nearer, to its place as the layout says;
//! 3. every pursuer flies at the evader's velocity plus a correction toward its target that
//!    saturates beyond `approach_radius`; the striker, at the evader's command as estimated from
//!    its tilt ([`EvaderSeen`], `[controller] evader_lag_s`), so that it turns when the evader
//!    does instead of a lag later.
//!
//! What each layout captures, flown and kinematically, is in `docs/results/controller.md`
//! (`scripts/controller-results.sh`); `docs/controller.md` says why the floor layout is the flown
//! scenario's.
//! Nothing here allocates after construction.

use glam::DVec3;

use boidspe_shared::scenario::{Controller, CourseSpeed, GRAVITY, Herding};

use crate::apollonius::{interception, ray_to_boundary};
use crate::boids::Boid;

mod cap;
mod corner;
mod floor;

pub use cap::CAP_HALF_ANGLE;

/// Escape directions sampled on the sphere for the coverage test.
pub const ESCAPE_DIRECTIONS: usize = 256;

/// m: targets stay this far inside the faces (an airframe's radius and a margin).
pub(crate) const TARGET_INSET: f64 = 0.15;

/// s: how far ahead the striker predicts the evader's thrust axis from its angular velocity. The
/// attitude loop turns the airframe toward the thrust its velocity loop asks for about this late
/// (4 control ticks at 48 Hz); of leads of 0 to 4 ticks, 4 let the module hold the random evader
/// best (`docs/controller.md`).
pub const ATTITUDE_LEAD_S: f64 = 4.0 / 48.0;

/// A thrust axis nearer the horizontal than this (its z component; 60° of tilt) is not flight a
/// velocity loop commands: the estimate takes it at this tilt.
const LEAST_THRUST_Z: f64 = 0.5;

/// What the planner sees of the evader: its position and velocity and, for a quadrotor, its
/// attitude, which shows a turn before the velocity does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvaderSeen {
    pub boid: Boid,
    /// Body z axis in the world frame (straight up when level).
    pub thrust_axis: DVec3,
    /// World frame, rad/s.
    pub angvel: DVec3,
}

impl From<Boid> for EvaderSeen {
    /// Level and not turning.
    fn from(boid: Boid) -> Self {
        Self { boid, thrust_axis: DVec3::Z, angvel: DVec3::ZERO }
    }
}

/// What the plan of one tick found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Fraction of the escape directions blocked.
    pub coverage: f64,
    /// Every sampled escape direction is blocked.
    pub enclosed: bool,
    /// The pursuer (index into the pursuers given) that strikes: the nearest, once the coverage
    /// reaches `strike_coverage` or whenever it is not slower than the evader.
    pub striker: Option<usize>,
}

/// The planner of one arena; holds the sampled directions and its scratch space.
#[derive(Clone, Debug)]
pub struct Encirclement {
    /// The scenario's `[controller]` values (ring, corner, escape, strike, approach).
    params: Controller,
    bounds_min: DVec3,
    bounds_max: DVec3,
    directions: Vec<DVec3>,
    /// Scratch of the slot assignment: the gates of this tick, the slot of each pursuer, and
    /// which slots are taken.
    gates: Vec<DVec3>,
    slot_of: Vec<usize>,
    taken: Vec<bool>,
    /// The herding corner of the episode so far.
    corner: Option<DVec3>,
    /// s: the evader's velocity lag ([`Scenario::evader_lag_s`](boidspe_shared::scenario::Scenario::evader_lag_s)),
    /// what the striker's estimate of the evader's command needs.
    evader_lag_s: f64,
}

/// `n` nearly uniform unit vectors (the Fibonacci sphere).
pub fn fibonacci_sphere(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Distance from `at` (inside the box) along unit `u` to the box's faces.
fn distance_to_faces(at: DVec3, u: DVec3, min: DVec3, max: DVec3) -> f64 {
    let mut t = f64::INFINITY;
    for axis in 0..3 {
        let (p, d) = (at[axis], u[axis]);
        if d > 0.0 {
            t = t.min((max[axis] - p).max(0.0) / d);
        } else if d < 0.0 {
            t = t.min((min[axis] - p).min(0.0) / d);
        }
    }
    t
}

impl Encirclement {
    /// A planner for an arena box, for up to `max_pursuers` pursuers.
    pub fn new(params: Controller, bounds_min: [f64; 3], bounds_max: [f64; 3], max_pursuers: usize) -> Self {
        Self {
            params,
            bounds_min: DVec3::from_array(bounds_min),
            bounds_max: DVec3::from_array(bounds_max),
            directions: fibonacci_sphere(ESCAPE_DIRECTIONS),
            gates: Vec::with_capacity(max_pursuers),
            slot_of: Vec::with_capacity(max_pursuers),
            taken: Vec::with_capacity(max_pursuers),
            corner: None,
            evader_lag_s: 0.0,
        }
    }

    /// The planner whose striker flies the evader's command as estimated for a horizontal
    /// velocity that lags it by `seconds` (none by default: the velocity is the command).
    pub fn with_evader_lag_s(self, seconds: f64) -> Self {
        Self { evader_lag_s: seconds, ..self }
    }

    /// The evader's velocity command as its attitude shows it, no faster than the evader flies.
    /// A velocity loop with lag τ = m / D (the DSL law's, `docs/flight-model.md`) asks for the
    /// horizontal thrust D (v_d − v) beside m g, so the thrust axis b it turns to gives
    /// v_d = v + τ g b_xy / b_z; b is taken [`ATTITUDE_LEAD_S`] ahead along the angular velocity,
    /// where the attitude loop is taking it. Only horizontally: downwash and ground effect push
    /// the evader up and down without tilting it. A pursuer that copies the observed velocity
    /// falls behind at each turn by about the speed change times the lag, and one that estimates
    /// the command from the velocity's change sees a turn only once the velocity moves: traced on
    /// the random evader, that let the striker drift into its wake column and lose the hold.
    fn evader_command(&self, seen: EvaderSeen, evader_speed: f64) -> DVec3 {
        let velocity = seen.boid.velocity;
        if self.evader_lag_s == 0.0 {
            return velocity;
        }
        let axis = seen.thrust_axis + seen.angvel.cross(seen.thrust_axis) * ATTITUDE_LEAD_S;
        let tilt = axis.with_z(0.0) / axis.z.max(LEAST_THRUST_Z);
        (velocity + tilt * (self.evader_lag_s * GRAVITY)).clamp_length_max(evader_speed)
    }

    /// The fraction of escape directions from `evader` that are blocked: by a face within the
    /// escape distance, or by a pursuer that would meet the evader sooner. `pursuers` gives each
    /// pursuer's position and speed ratio k = v_E / v_P.
    pub fn coverage<I>(&self, evader: DVec3, pursuers: I) -> f64
    where
        I: Iterator<Item = (DVec3, f64)> + Clone,
    {
        let reach = self.params.escape_distance;
        let blocked = self
            .directions
            .iter()
            .filter(|&&u| {
                distance_to_faces(evader, u, self.bounds_min, self.bounds_max) < reach
                    || pursuers.clone().any(|(p, k)| ray_to_boundary(p, evader, u, k).is_some_and(|t| t < reach))
            })
            .count();
        blocked as f64 / self.directions.len() as f64
    }

    /// Forgets the episode (a new one starts): its herding corner.
    pub fn reset(&mut self) {
        self.corner = None;
    }

    /// Steering of every pursuer, each as a velocity in units of its maximum speed (unclamped),
    /// written to `out`. `speeds[i]` is pursuer i's maximum speed, `evader_speed` the evader's.
    pub fn steer(
        &mut self,
        seen: EvaderSeen,
        evader_speed: f64,
        pursuers: &[Boid],
        speeds: &[f64],
        out: &mut [DVec3],
    ) -> Plan {
        let n = pursuers.len();
        let p = self.params;
        let evader = seen.boid;
        let e = evader.position;
        let centre = (self.bounds_min + self.bounds_max) * 0.5;
        let ratio = |i: usize| if speeds[i] > 0.0 { evader_speed / speeds[i] } else { f64::INFINITY };
        let coverage = self.coverage(e, (0..n).map(|i| (pursuers[i].position, ratio(i))));
        let enclosed = coverage >= 1.0;
        // A pursuer at least as fast as the evader needs no enclosure to catch it.
        let nearest =
            (0..n).min_by(|&a, &b| pursuers[a].position.distance(e).total_cmp(&pursuers[b].position.distance(e)));
        let cap_corner = (p.herding == Herding::Cap).then(|| self.nearest_corner(e));
        let striker = match cap_corner {
            Some(corner) => nearest.filter(|&i| e.distance(corner) < p.strike_corner_distance || ratio(i) <= 1.0),
            None => nearest.filter(|&i| coverage >= p.strike_coverage || ratio(i) <= 1.0),
        };

        self.gates.clear();
        let block_gate = match p.herding {
            Herding::Corner => {
                self.corner_gates(e, centre, n, striker.is_some());
                None
            }
            Herding::Floor => self.floor_gates(evader, pursuers, ratio, centre, striker),
            Herding::Cap => {
                self.cap_gates(e, cap_corner.expect("set for cap herding"), centre, n - usize::from(striker.is_some()));
                None
            }
        };

        // Each pursuer takes the free slot nearest it, nearest pairs first. A layout with a gate
        // per pursuer keeps one for the striker to return to; with one fewer (the cap's, spread
        // over the others), the striker takes none. A wall block goes first, to the nearest
        // pursuer that does not strike.
        let slots = self.gates.len();
        self.slot_of.clear();
        self.slot_of.resize(n, usize::MAX);
        self.taken.clear();
        self.taken.resize(slots, false);
        let gated = |i: usize| slots == n || Some(i) != striker;
        let mut assigned = 0;
        if let Some(m) = block_gate {
            let distance = |i: usize| pursuers[i].position.distance(self.gates[m]);
            if let Some(i) = (0..n).filter(|&i| Some(i) != striker).min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
            {
                self.slot_of[i] = m;
                self.taken[m] = true;
                assigned = 1;
            }
        }
        for _ in assigned..slots {
            let mut best = (f64::INFINITY, usize::MAX, 0);
            for i in (0..n).filter(|&i| self.slot_of[i] == usize::MAX && gated(i)) {
                for m in (0..slots).filter(|&m| !self.taken[m]) {
                    let d = pursuers[i].position.distance(self.gates[m]);
                    if d < best.0 || best.0.is_infinite() {
                        best = (d, i, m);
                    }
                }
            }
            self.slot_of[best.1] = best.2;
            self.taken[best.2] = true;
        }

        let command = self.evader_command(seen, evader_speed);
        // The gates and the coverage assume the evader's top speed (what it could do); the
        // interception point, the speed `course_speed` says (`CourseSpeed`).
        let course_speed = match p.course_speed {
            CourseSpeed::Top => evader_speed,
            CourseSpeed::Commanded => command.length(),
        };
        let course_ratio = |i: usize| if speeds[i] > 0.0 { course_speed / speeds[i] } else { f64::INFINITY };
        for i in 0..n {
            let at = pursuers[i].position;
            let striking = Some(i) == striker;
            let copied = if striking { command } else { evader.velocity };
            let lead = if speeds[i] > 0.0 { copied / speeds[i] } else { DVec3::ZERO };
            let target = if striking {
                // In the cap, straight for the cornered evader. Elsewhere, beyond the intercept
                // distance, head for where the evader's present course meets this pursuer's
                // Apollonius circle (at the speed `course_ratio` takes), when it does, coming
                // down beside the evader in the corner layout; nearer, the layout's place by it.
                let far = at.distance(e) > p.intercept_distance;
                match p.herding {
                    Herding::Cap => cap::strike_place(e, at, p.strike_distance),
                    Herding::Corner | Herding::Floor => {
                        let clearing = (far && p.herding == Herding::Corner).then(|| corner::clear_of_wake(e, at));
                        match (clearing.flatten(), interception(at, e, evader.velocity, course_ratio(i))) {
                            (Some(beside), _) => beside,
                            (None, Some(cut)) if far => cut,
                            _ if p.herding == Herding::Corner => corner::strike_place(e, at, p.strike_distance),
                            _ => self.floor_strike_place(evader),
                        }
                    }
                }
            } else {
                self.gates[self.slot_of[i]]
            };
            // No target inside a face; gates (but a wall block) no nearer than `corner_inset` to
            // the faces of the layout's gate axes.
            let gate_inset = p.corner_inset.max(TARGET_INSET);
            let kept_off = !striking && block_gate.is_none_or(|m| self.slot_of[i] != m);
            let inset = DVec3::from_array(std::array::from_fn(|a| {
                if kept_off && p.herding.gate_inset_axes().contains(&a) { gate_inset } else { TARGET_INSET }
            }));
            let target = target.clamp(self.bounds_min + inset, self.bounds_max - inset);
            out[i] = lead + (target - at) / p.approach_radius;
        }
        Plan { coverage, enclosed, striker }
    }
}

#[cfg(test)]
mod fixtures {
    use super::*;

    pub(super) const PARAMS: Controller = Controller {
        policy_weight: 0.0,
        boids_weight: 0.0,
        apollonius_weight: 1.0,
        k1_separation: 0.0,
        k2_cohesion: 0.0,
        k3_alignment: 0.0,
        separation_radius: 0.3,
        neighbour_radius: 1.5,
        herding: Herding::Corner,
        ring_radius: 0.5,
        strike_ring_radius: 0.5,
        ring_height: 0.25,
        corner_inset: 0.4,
        strike_corner_distance: 0.7,
        escape_distance: 1.0,
        approach_radius: 0.3,
        strike_coverage: 1.0,
        strike_distance: 0.15,
        intercept_distance: 0.3,
        course_speed: CourseSpeed::Top,
        evader_lag_s: None,
        face_brake_s: 0.0,
        policy_handover_m: 0.0,
    };

    /// A box so large that its faces block nothing near the origin.
    pub(super) fn open_space() -> Encirclement {
        Encirclement::new(PARAMS, [-100.0; 3], [100.0; 3], 8)
    }

    pub(super) fn arena() -> Encirclement {
        Encirclement::new(PARAMS, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8)
    }

    pub(super) fn tetrahedron(r: f64) -> [DVec3; 4] {
        [
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(-1.0, -1.0, 1.0),
        ]
        .map(|v| v.normalize() * r)
    }

    /// Four pursuers each a little off a different gate, `order[i]` being pursuer i's: each must
    /// steer straight for its own gate, with no striker. Returns the pursuers.
    pub(super) fn each_holds_its_gate(
        a: &mut Encirclement,
        evader: Boid,
        gates: [DVec3; 4],
        order: [usize; 4],
    ) -> [Boid; 4] {
        let pursuers = order.map(|g| Boid { position: gates[g] + DVec3::splat(0.05), velocity: DVec3::ZERO });
        let mut out = [DVec3::ZERO; 4];
        let plan = a.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], &mut out);
        assert!(plan.striker.is_none(), "{plan:?}");
        for (i, g) in order.into_iter().enumerate() {
            let target = heading(&pursuers, &out, i, evader);
            assert!(target.distance(gates[g]) < 1e-9, "pursuer {i}: {target}, gate {}", gates[g]);
        }
        pursuers
    }

    /// Where pursuer `i` (maximum speed 0.5 m/s) heads: its steering, less the evader's velocity
    /// it copies, back in metres (the steering is not yet limited to full speed).
    pub(super) fn heading(pursuers: &[Boid], out: &[DVec3], i: usize, evader: Boid) -> DVec3 {
        pursuers[i].position + (out[i] - evader.velocity / 0.5) * PARAMS.approach_radius
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn one_pursuer_of_a_faster_evader_blocks_its_cone_only() {
        let c = open_space().coverage(DVec3::ZERO, [(DVec3::new(0.3, 0.0, 0.0), 1.3)].into_iter());
        // The cap of half-angle asin(1/1.3) is (1 − cos 50.3°)/2 = 18.1% of the sphere.
        assert!((c - 0.181).abs() < 0.02, "{c}");
    }

    #[test]
    fn four_pursuers_cannot_close_free_space_around_a_faster_evader() {
        let c = open_space().coverage(DVec3::ZERO, tetrahedron(0.3).into_iter().map(|p| (p, 1.3)));
        assert!(c < 0.9, "{c}");
    }

    #[test]
    fn the_faces_of_a_corner_close_the_ring() {
        let a = arena();
        let corner = DVec3::new(2.7, 2.7, 0.4);
        // Four pursuers on the open side of an evader 0.3 m from two walls and 0.4 m above the floor.
        let axis = (corner - DVec3::new(3.0, 3.0, 0.0)).normalize();
        let (e1, e2) = axis.any_orthonormal_pair();
        let ring: Vec<(DVec3, f64)> = (0..4)
            .map(|m| {
                let t = std::f64::consts::TAU * m as f64 / 4.0;
                (corner + (axis * 0.87f64.cos() + (e1 * t.cos() + e2 * t.sin()) * 0.87f64.sin()) * 0.3, 1.3)
            })
            .collect();
        assert_eq!(a.coverage(corner, ring.iter().copied()), 1.0);
        // The same ring in the middle of the arena leaves gaps.
        let shift = DVec3::new(0.0, 0.0, 1.5) - corner;
        assert!(a.coverage(corner + shift, ring.iter().map(|(p, k)| (*p + shift, *k))) < 0.9);
    }

    #[test]
    fn a_slower_evader_is_enclosed_by_near_pursuers_and_not_by_far_ones() {
        let a = open_space();
        assert_eq!(a.coverage(DVec3::ZERO, tetrahedron(0.3).into_iter().map(|p| (p, 0.8))), 1.0);
        assert!(a.coverage(DVec3::ZERO, tetrahedron(20.0).into_iter().map(|p| (p, 0.8))) < 0.5);
    }

    #[test]
    fn the_striker_flies_the_evaders_command_as_its_tilt_shows_it_and_the_others_its_velocity() {
        const LAG_S: f64 = 0.135;
        let planner = |lag| Encirclement::new(PARAMS, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8).with_evader_lag_s(lag);
        let (mut lagged, mut plain) = (planner(LAG_S), planner(0.0));
        let centre = DVec3::new(0.0, 0.0, 1.5);
        // Within the intercept distance, where the striker's place does not depend on the
        // command (its interception point, farther out, does: `course_ratio`).
        let pursuers = tetrahedron(0.25).map(|p| Boid { position: centre + p, velocity: DVec3::ZERO });
        // What each pursuer copies beyond the evader's velocity (m/s): the two planners' steering
        // differs by that alone. The evader is no faster than the pursuers, so the nearest strikes.
        let mut extra = |velocity: DVec3, thrust_axis: DVec3, angvel: DVec3| {
            let seen = EvaderSeen { boid: Boid { position: centre, velocity }, thrust_axis, angvel };
            let (mut out, mut base) = ([DVec3::ZERO; 4], [DVec3::ZERO; 4]);
            let plan = lagged.steer(seen, 0.5, &pursuers, &[0.5; 4], &mut out);
            plain.steer(seen, 0.5, &pursuers, &[0.5; 4], &mut base);
            (plan.striker.expect("k = 1 strikes"), std::array::from_fn::<DVec3, 4, _>(|i| (out[i] - base[i]) * 0.5))
        };
        let only_the_striker = |(s, extra): (usize, [DVec3; 4]), expected: DVec3| {
            for (i, e) in extra.iter().enumerate() {
                assert!(
                    e.distance(if i == s { expected } else { DVec3::ZERO }) < 1e-9,
                    "pursuer {i} (striker {s}): {e}"
                );
            }
        };
        let velocity = DVec3::new(0.2, 0.0, 0.05);
        // Level and not turning: the command is the velocity.
        only_the_striker(extra(velocity, DVec3::Z, DVec3::ZERO), DVec3::ZERO);
        // Tilted toward +y (tan = 0.1), the velocity loop asks for lag · g · 0.1 more along y;
        // nothing up.
        let tilted = DVec3::new(0.0, 0.1, 1.0).normalize();
        only_the_striker(extra(velocity, tilted, DVec3::ZERO), DVec3::Y * LAG_S * GRAVITY * 0.1);
        // Level but rolling toward −x at 0.6 rad/s: the axis it will have a lead later.
        let rolling = DVec3::new(0.0, -0.6, 0.0);
        only_the_striker(extra(velocity, DVec3::Z, rolling), DVec3::X * (-0.6 * ATTITUDE_LEAD_S * LAG_S * GRAVITY));
        // A tilt that would need a command faster than the evader: capped at its speed, and a
        // thrust axis lying flat is taken at 60°.
        let command = (velocity + DVec3::X * (LAG_S * GRAVITY / LEAST_THRUST_Z)).normalize() * 0.5;
        only_the_striker(extra(velocity, DVec3::X, DVec3::ZERO), command - velocity);
    }

    proptest! {
        #[test]
        fn steering_is_finite_on_degenerate_inputs(
            n in 1usize..6,
            spot in prop::sample::select(vec![[0.0, 0.0, 1.5], [3.0, 3.0, 0.0], [-3.0, 3.0, 3.0], [0.0, 0.0, 0.0]]),
            spread in prop::sample::select(vec![0.0, 1e-12, 0.2]),
            speed in prop::sample::select(vec![0.0, 0.5]),
            evader_speed in prop::sample::select(vec![0.0, 0.3, 0.65]),
            herding in prop::sample::select(vec![Herding::Corner, Herding::Floor, Herding::Cap]),
            lag in prop::sample::select(vec![0.0, 0.15]),
            turn in prop::sample::select(vec![0.0, 1e-12, 0.4]),
        ) {
            let mut a = Encirclement::new(Controller { herding, ..PARAMS }, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8).with_evader_lag_s(lag);
            let e = DVec3::from_array(spot);
            let pursuers: Vec<Boid> = (0..n).map(|i| Boid { position: e + DVec3::X * spread * i as f64, velocity: DVec3::ZERO }).collect();
            // Attitudes for the estimate of the evader's command: level, turning, flat, upside down.
            for thrust_axis in [DVec3::Z, DVec3::new(0.0, turn, 1.0).normalize(), DVec3::X, -DVec3::Z] {
                let mut out = vec![DVec3::splat(f64::NAN); n];
                let seen = EvaderSeen { boid: Boid { position: e, velocity: DVec3::Y * turn }, thrust_axis, angvel: DVec3::X * turn };
                let plan = a.steer(seen, evader_speed, &pursuers, &vec![speed; n], &mut out);
                prop_assert!(plan.coverage.is_finite());
                for v in &out {
                    prop_assert!(v.is_finite(), "{out:?}");
                }
            }
        }
    }
}
