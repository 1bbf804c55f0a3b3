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
//!   level beside it, on its own side, out of each other's wake. (The controller issue reports,
//!   for a kinematic model of `scenarios/4v1-fast-evader.toml`, 0% for a free-space ring or
//!   tetrahedron of four pursuers and 92–100% for herding the evader into a corner.)
//! - **floor**. The gates are a level ring of radius `ring_radius` around the evader,
//!   `ring_height` above it, evenly spaced from the arena centre's side, kept `corner_inset` off
//!   the walls (not off the floor): it presses the evader down and in, and near a wall it holds
//!   it from the open side without pressing it into the wall. Near the evader the striker flies
//!   straight above it at `strike_distance`. Pinned between the striker and the floor, the
//!   evader's escape is mostly up and down, which leaves it less speed along the floor than the
//!   striker has: this is how most of the corner layout's few captures of the faster evader
//!   happened (with the evader at the floor, not in a corner), made the plan. While it strikes,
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
//!    that course meets its Apollonius circle); nearer, to its place as the layout says;
//! 3. every pursuer flies at the evader's velocity plus a correction toward its target that
//!    saturates beyond `approach_radius`; the striker, at the evader's command as estimated from
//!    how its velocity changes (`[controller] evader_lag_s`), so that it turns when the evader
//!    does instead of a lag later.
//!
//! What this gives in the real physics (rapier, the DSLPID cascade, `scripts/controller-results.sh`
//! → `docs/results/controller.md`): against a linear evader the corner layout's striker shadows it
//! and holds the paper's 5 s capture (86 of 100 episodes against 5 for pure pursuit), and against
//! the random evader, which turns every second, 47 (0 for pure pursuit; 12 for a striker that
//! copies the evader's velocity instead of its estimated command). Against the
//! 1.3× faster potential-field evader the corner layout captures 23 of 100
//! (`4v1-fast-evader-corner.toml`): the evader keeps low, well under the ceiling corner the gates
//! stand on, so the striker closes in mostly alone, and an evader held against the faces at full
//! commanded speed chatters and mostly breaks away, or hits a face, before 0.5 s. The floor layout
//! captures 74 of 100 (pure pursuit 0) with the values `scripts/controller-search.py` found for
//! `4v1-fast-evader-boids.toml` (61 with the hand-set ones before them), 472 of 600 over the
//! README's six seeds. The captures come late (the first approach within 0.3 m at about 13 s,
//! `orchestrator phases`); in the episodes that timed out the evader got as low and as close, as
//! late, and ran along a wall faster than the striker behind it, which the ring, kept off the
//! walls, could not get ahead of: the wall block took the six seeds from 430 to 472, and twelve
//! other seeds from 774 to 918 of 1200 (`scripts/controller-sweep.sh` varies each value the layout
//! reads). The corner scenario sets
//! `intercept_distance = 0.5` (15 at the default 0.1 m, in `docs/results/controller.md` at
//! c7921e4), the floor scenario about the same. The cap layout captures 30 of 100
//! (`4v1-fast-evader-cap.toml`). Flown kinematically (`orchestrator eval --flight kinematic`: each
//! UAV at its commanded velocity) the cap captures 98, the corner layout 42, the floor layout 1 and
//! pure pursuit 18: in a corner the kinematic evader's field turns it
//! back and forth in place, while the flown one, its velocity lagging its command, circles there
//! faster than the striker; and only the flown evader is slowed by the downwash of a pursuer
//! above it, which is what the floor layout uses.
//! Nothing here allocates after construction.

use glam::DVec3;

use crate::apollonius::{interception, ray_to_boundary};
use crate::boids::Boid;
use crate::scenario::{Controller, Herding};

/// Escape directions sampled on the sphere for the coverage test.
pub const ESCAPE_DIRECTIONS: usize = 256;

/// How much nearer (m) another corner must be to replace the present one, so that the pursuers'
/// gates do not flip back and forth.
const CORNER_HYSTERESIS: f64 = 1.0;

/// m: targets stay this far inside the faces (an airframe's radius and a margin).
const TARGET_INSET: f64 = 0.15;

/// Floor herding: an evader lower than `DIVE_HEIGHT` (m) over the floor and sinking faster than
/// `DIVE_SPEED` (m/s) is being driven into the floor by the wake of the striker above it; the
/// striker's place rises by `DIVE_LIFT` (m) until it recovers. Traced in `4v1-fast-evader-boids`:
/// each of the floor layout's crashes was the evader falling at about 1 m/s, the striker 0.3–0.4 m
/// above it (the sweep's seed rows, `docs/results/controller-sweep-4v1-fast-evader-boids.md`,
/// show what the layout captures with the release).
const DIVE_HEIGHT: f64 = 0.45;
const DIVE_SPEED: f64 = 0.3;
const DIVE_LIFT: f64 = 0.3;

/// Floor herding: while a pursuer strikes, an evader within `WALL_BLOCK_NEAR` (m) of a wall that
/// runs along it faster than `WALL_BLOCK_SPEED` (m/s) is blocked ahead. On the line
/// `WALL_BLOCK_OFFSET` (m) off the wall and `ring_height` above the evader, the block is where the
/// first pursuer other than the striker can meet the evader's run (the line's nearest point on
/// that pursuer's Apollonius boundary), or `WALL_BLOCK_AHEAD` (m) ahead of the evader when none
/// can; no farther than the corner, and none once the evader is past the corner's line (the end
/// wall blocks it). The ring gate nearest it moves there, not kept `corner_inset`
/// off the walls, and the nearest pursuer other than the striker takes it. Traced in
/// `4v1-fast-evader-boids`: the episodes that timed out ended with the evader running along a
/// wall at full speed, 0.3 m off it, with the ring (kept off the walls) and the striker trailing.
const WALL_BLOCK_NEAR: f64 = 0.6;
const WALL_BLOCK_SPEED: f64 = 0.3;
const WALL_BLOCK_AHEAD: f64 = 0.6;
const WALL_BLOCK_OFFSET: f64 = 0.3;

/// Half-angle of the cap's ring of gates around the direction away from the corner (10°): nearly
/// all on the far side; in the kinematic model wider caps let the evader out sideways.
pub const CAP_HALF_ANGLE: f64 = std::f64::consts::PI / 18.0;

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
    /// The evader's velocity lag ([`Scenario::evader_lag_s`](crate::scenario::Scenario::evader_lag_s))
    /// in control ticks, and its velocity at the episode's previous tick: what the striker's
    /// estimate of the evader's command needs.
    evader_lag_ticks: f64,
    evader_last_velocity: Option<DVec3>,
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

/// Gate `m`'s direction from a corner whose edges point along `inward` (±1 per axis) into the
/// arena: the three edges, the diagonal, then between two edges; past seven, round again.
fn gate_direction(inward: DVec3, m: usize) -> DVec3 {
    let [x, y, z] = [DVec3::X * inward.x, DVec3::Y * inward.y, DVec3::Z * inward.z];
    [x, y, z, x + y + z, x + y, y + z, z + x][m % 7].normalize()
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
            evader_lag_ticks: 0.0,
            evader_last_velocity: None,
        }
    }

    /// The planner whose striker flies the evader's command as estimated for a horizontal
    /// velocity that lags it by `ticks` control ticks (none by default: the velocity is the command).
    pub fn with_evader_lag_ticks(self, ticks: f64) -> Self {
        Self { evader_lag_ticks: ticks, ..self }
    }

    /// The evader's velocity command as its velocity shows it, were the horizontal velocity to
    /// follow the command with a first-order lag: v + lag · (the change since the last tick), no
    /// faster than the evader flies. Only horizontally: downwash and ground effect push the
    /// evader up and down, which the estimate would take for its command. A pursuer that copies
    /// the observed velocity falls behind at each turn by about the speed change times the lag
    /// (0.135 s, flown); one that copies the command turns with the evader, a tick late.
    fn evader_command(&mut self, velocity: DVec3, evader_speed: f64) -> DVec3 {
        let last = self.evader_last_velocity.replace(velocity);
        if self.evader_lag_ticks == 0.0 {
            return velocity;
        }
        let change = last.map_or(DVec3::ZERO, |last| (velocity - last).with_z(0.0));
        (velocity + change * self.evader_lag_ticks).clamp_length_max(evader_speed)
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

    /// Forgets the episode (a new one starts): the herding corner and the evader's last velocity.
    pub fn reset(&mut self) {
        self.corner = None;
        self.evader_last_velocity = None;
    }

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

    /// The cap's herding corner for an evader at `at`: the nearest of the eight, inset by
    /// `corner_inset` from each face.
    pub fn nearest_corner(&self, at: DVec3) -> DVec3 {
        let (lo, hi, inset) = (self.bounds_min, self.bounds_max, self.params.corner_inset);
        DVec3::from_array(std::array::from_fn(|a| if at[a] - lo[a] <= hi[a] - at[a] { lo[a] + inset } else { hi[a] - inset }))
    }

    /// Floor herding's block ahead of an evader that runs along a wall (see `WALL_BLOCK_NEAR`),
    /// if it does; `ratio(i)` is pursuer i's speed ratio, and `striker` takes no part.
    fn wall_block(&self, evader: Boid, pursuers: &[Boid], ratio: impl Fn(usize) -> f64, striker: usize) -> Option<DVec3> {
        let (e, lo, hi) = (evader.position, self.bounds_min, self.bounds_max);
        // The nearest wall: its axis, the evader's distance to it and the block's line beside it.
        let (wall_axis, distance, line) = [
            (0, e.x - lo.x, lo.x + WALL_BLOCK_OFFSET),
            (0, hi.x - e.x, hi.x - WALL_BLOCK_OFFSET),
            (1, e.y - lo.y, lo.y + WALL_BLOCK_OFFSET),
            (1, hi.y - e.y, hi.y - WALL_BLOCK_OFFSET),
        ]
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let along = 1 - wall_axis;
        let speed = evader.velocity[along];
        // How far the block may stand ahead: no farther than WALL_BLOCK_OFFSET short of the wall
        // the evader runs toward. An evader already nearer that wall is blocked by it; a block
        // would then stand behind it.
        let corner = if speed > 0.0 { hi[along] - WALL_BLOCK_OFFSET } else { lo[along] + WALL_BLOCK_OFFSET };
        let room = (corner - e[along]) * speed.signum();
        if distance >= WALL_BLOCK_NEAR || speed.abs() <= WALL_BLOCK_SPEED || room <= 0.0 {
            return None;
        }
        let mut start = e + DVec3::Z * self.params.ring_height;
        start[wall_axis] = line;
        let mut run = DVec3::ZERO;
        run[along] = speed.signum();
        let met = (0..pursuers.len())
            .filter(|&i| i != striker)
            .filter_map(|i| ray_to_boundary(pursuers[i].position, start, run, ratio(i)))
            .min_by(f64::total_cmp);
        Some(start + run * met.unwrap_or(WALL_BLOCK_AHEAD).min(room))
    }

    /// Steering of every pursuer, each as a velocity in units of its maximum speed (unclamped),
    /// written to `out`. `speeds[i]` is pursuer i's maximum speed, `evader_speed` the evader's.
    pub fn steer(&mut self, evader: Boid, evader_speed: f64, pursuers: &[Boid], speeds: &[f64], out: &mut [DVec3]) -> Plan {
        let n = pursuers.len();
        let p = self.params;
        let e = evader.position;
        let centre = (self.bounds_min + self.bounds_max) * 0.5;
        let ratio = |i: usize| if speeds[i] > 0.0 { evader_speed / speeds[i] } else { f64::INFINITY };
        let coverage = self.coverage(e, (0..n).map(|i| (pursuers[i].position, ratio(i))));
        let enclosed = coverage >= 1.0;
        // A pursuer at least as fast as the evader needs no enclosure to catch it.
        let nearest = (0..n).min_by(|&a, &b| pursuers[a].position.distance(e).total_cmp(&pursuers[b].position.distance(e)));
        let cap_corner = (p.herding == Herding::Cap).then(|| self.nearest_corner(e));
        let striker = match cap_corner {
            Some(corner) => nearest.filter(|&i| e.distance(corner) < p.strike_corner_distance || ratio(i) <= 1.0),
            None => nearest.filter(|&i| coverage >= p.strike_coverage || ratio(i) <= 1.0),
        };

        self.gates.clear();
        let mut block_gate = None;
        match p.herding {
            Herding::Corner => {
                // The gates stand on rays from the corner, farther out than the evader, so that it
                // is always between them and the corner; as it is squeezed in, they close.
                let corner = self.herding_corner(e);
                let inward = DVec3::from_array(std::array::from_fn(|a| if corner[a] <= centre[a] { 1.0 } else { -1.0 }));
                let reach = corner.distance(e) + if striker.is_some() { p.strike_ring_radius } else { p.ring_radius };
                self.gates.extend((0..n).map(|m| corner + gate_direction(inward, m) * (reach * (1 + m / 7) as f64)));
            }
            Herding::Floor => {
                // A level ring around the evader and a little above it, evenly spaced from the
                // arena centre's side: it presses the evader down and in.
                let toward_centre = (centre - e).with_z(0.0).try_normalize().unwrap_or(DVec3::X);
                let phase = toward_centre.y.atan2(toward_centre.x);
                self.gates.extend((0..n).map(|m| {
                    let t = phase + std::f64::consts::TAU * m as f64 / n as f64;
                    e + DVec3::new(t.cos() * p.ring_radius, t.sin() * p.ring_radius, p.ring_height)
                }));
                if let Some(block) = striker.and_then(|s| self.wall_block(evader, pursuers, ratio, s)) {
                    let m = (0..n).min_by(|&a, &b| self.gates[a].distance(block).total_cmp(&self.gates[b].distance(block))).expect("a gate per pursuer");
                    self.gates[m] = block;
                    block_gate = Some(m);
                }
            }
            Herding::Cap => {
                // A cap `ring_radius` out on the side away from the corner, evenly spaced between
                // the pursuers that do not strike: it presses the evader in, the corner's faces
                // do the rest.
                let corner = cap_corner.expect("set for cap herding");
                let away = (e - corner).try_normalize().unwrap_or_else(|| (centre - corner).normalize());
                let (side, up) = away.any_orthonormal_pair();
                let slots = n - usize::from(striker.is_some());
                self.gates.extend((0..slots).map(|m| {
                    let t = std::f64::consts::TAU * m as f64 / slots as f64;
                    let spread = (side * t.cos() + up * t.sin()) * CAP_HALF_ANGLE.sin();
                    e + (away * CAP_HALF_ANGLE.cos() + spread) * p.ring_radius
                }));
            }
        }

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
            if let Some(i) = (0..n).filter(|&i| Some(i) != striker).min_by(|&a, &b| distance(a).total_cmp(&distance(b))) {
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

        let command = self.evader_command(evader.velocity, evader_speed);
        for i in 0..n {
            let at = pursuers[i].position;
            let striking = Some(i) == striker;
            let copied = if striking { command } else { evader.velocity };
            let lead = if speeds[i] > 0.0 { copied / speeds[i] } else { DVec3::ZERO };
            let target = if striking {
                // In the cap, straight for the cornered evader, to its own side of it. Elsewhere,
                // beyond the intercept distance, head for where the evader's present course meets
                // this pursuer's Apollonius circle, when it does. Near: herding to a corner, stay
                // beside the evader at its height (out of each other's wake), on the striker's own
                // side; herding to the floor, straight above it, so that its field points mostly up
                // and down and leaves it less speed along the floor than the striker has (higher
                // while the evader dives into the floor: see `DIVE_HEIGHT`).
                let near = |toward: DVec3| e + toward.try_normalize().unwrap_or(DVec3::X) * p.strike_distance;
                match p.herding {
                    Herding::Cap => near(at - e),
                    Herding::Corner | Herding::Floor => match interception(at, e, evader.velocity, ratio(i)) {
                        Some(cut) if at.distance(e) > p.intercept_distance => cut,
                        _ if p.herding == Herding::Corner => near((at - e).with_z(0.0)),
                        _ => {
                            let diving = e.z - self.bounds_min.z < DIVE_HEIGHT && evader.velocity.z < -DIVE_SPEED;
                            near(DVec3::Z) + DVec3::Z * if diving { DIVE_LIFT } else { 0.0 }
                        }
                    },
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
mod tests {
    use super::*;
    use proptest::prelude::*;

    const PARAMS: Controller = Controller {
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
        evader_lag_s: None,
    };

    /// A box so large that its faces block nothing near the origin.
    fn open_space() -> Encirclement {
        Encirclement::new(PARAMS, [-100.0; 3], [100.0; 3], 8)
    }

    fn arena() -> Encirclement {
        Encirclement::new(PARAMS, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8)
    }

    fn tetrahedron(r: f64) -> [DVec3; 4] {
        [DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.0, -1.0, -1.0), DVec3::new(-1.0, 1.0, -1.0), DVec3::new(-1.0, -1.0, 1.0)]
            .map(|v| v.normalize() * r)
    }

    /// Four pursuers each a little off a different gate, `order[i]` being pursuer i's: each must
    /// steer straight for its own gate, with no striker. Returns the pursuers.
    fn each_holds_its_gate(a: &mut Encirclement, evader: Boid, gates: [DVec3; 4], order: [usize; 4]) -> [Boid; 4] {
        let pursuers = order.map(|g| Boid { position: gates[g] + DVec3::splat(0.05), velocity: DVec3::ZERO });
        let mut out = [DVec3::ZERO; 4];
        let plan = a.steer(evader, 0.65, &pursuers, &[0.5; 4], &mut out);
        assert!(plan.striker.is_none(), "{plan:?}");
        for (i, g) in order.into_iter().enumerate() {
            let target = heading(&pursuers, &out, i, evader);
            assert!(target.distance(gates[g]) < 1e-9, "pursuer {i}: {target}, gate {}", gates[g]);
        }
        pursuers
    }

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
        let ways = [DVec3::new(-1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 0.0, -1.0), DVec3::new(-1.0, 1.0, -1.0).normalize()];
        let gates = ways.map(|w| corner + w * reach);
        let pursuers = each_holds_its_gate(&mut a, evader, gates, [3, 1, 0, 2]);
        let mut out = [DVec3::ZERO; 4];
        // The evader is between the gates and the corner: every gate is farther from the corner.
        assert!(gates.iter().all(|g| g.distance(corner) > evader.position.distance(corner)));
        // While one strikes, the others close to the strike ring.
        let mut tight = Encirclement::new(Controller { strike_coverage: 0.0, strike_ring_radius: 0.2, ..PARAMS }, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let plan = tight.steer(evader, 0.65, &pursuers, &[0.5; 4], &mut out);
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
        // Far: the interception point of its Apollonius circle (k = 0.8) on the evader's course.
        let mut pursuers = ring;
        pursuers[2].position = evader.position + DVec3::new(0.35, 0.2, 0.0);
        let plan = a.steer(evader, 0.4, &pursuers, &[0.5; 4], &mut out);
        assert!(plan.enclosed && plan.striker == Some(2), "{plan:?}");
        let target = heading(&pursuers, &out, 2, evader);
        let cut = interception(pursuers[2].position, evader.position, evader.velocity, 0.8).unwrap();
        assert!(target.distance(cut) < 1e-9);
        // The same 0.40 m off, within a longer intercept distance: its place beside the evader.
        let mut longer = Encirclement::new(Controller { intercept_distance: 0.5, ..PARAMS }, [-100.0; 3], [100.0; 3], 8);
        longer.steer(evader, 0.4, &pursuers, &[0.5; 4], &mut out);
        let target = heading(&pursuers, &out, 2, evader);
        let beside = evader.position + DVec3::new(0.35, 0.2, 0.0).normalize() * PARAMS.strike_distance;
        assert!(target.distance(beside) < 1e-9, "{target}");
        // Near, and 0.1 m below: beside it at the strike distance, at its height.
        pursuers[2].position = evader.position + DVec3::new(0.0, 0.2, -0.1);
        a.steer(evader, 0.4, &pursuers, &[0.5; 4], &mut out);
        let target = heading(&pursuers, &out, 2, evader);
        assert!(target.distance(evader.position + DVec3::Y * PARAMS.strike_distance) < 1e-9, "{target}");
    }

    #[test]
    fn floor_herding_rings_the_evader_from_above_and_strikes_from_straight_above() {
        let floor = Controller { herding: Herding::Floor, ring_radius: 1.0, ring_height: 0.25, ..PARAMS };
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        // The evader low on the −x side: the first gate lies toward the arena centre (+x).
        let evader = Boid { position: DVec3::new(-1.5, 0.0, 0.5), velocity: DVec3::ZERO };
        let gates = [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y].map(|u| evader.position + u + DVec3::Z * 0.25);
        let pursuers = each_holds_its_gate(&mut a, evader, gates, [2, 0, 3, 1]);
        let mut out = [DVec3::ZERO; 4];
        // Near, off to one side and below: the striker's target is straight above the evader.
        let mut striking = Encirclement::new(Controller { strike_coverage: 0.0, ..floor }, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut near = pursuers;
        near[1].position = evader.position + DVec3::new(0.1, 0.1, -0.05);
        let plan = striking.steer(evader, 0.65, &near, &[0.5; 4], &mut out);
        assert_eq!(plan.striker, Some(1), "{plan:?}");
        let target = heading(&near, &out, 1, evader);
        assert!(target.distance(evader.position + DVec3::Z * PARAMS.strike_distance) < 1e-9, "{target}");
    }

    #[test]
    fn the_floor_striker_backs_off_upward_while_the_evader_dives_into_the_floor() {
        let floor = Controller { herding: Herding::Floor, ring_radius: 1.0, strike_coverage: 0.0, intercept_distance: 0.5, ..PARAMS };
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut out = [DVec3::ZERO; 4];
        let place_for = |a: &mut Encirclement, out: &mut [DVec3; 4], height: f64, sinking: f64| {
            let evader = Boid { position: DVec3::new(0.0, 0.0, height), velocity: DVec3::new(0.0, 0.0, -sinking) };
            let mut pursuers = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
                .map(|[x, y]| Boid { position: evader.position + DVec3::new(x, y, 0.25), velocity: DVec3::ZERO });
            pursuers[0].position = evader.position + DVec3::new(0.05, 0.0, 0.3);
            let plan = a.steer(evader, 0.65, &pursuers, &[0.5; 4], out);
            assert_eq!(plan.striker, Some(0), "{plan:?}");
            heading(&pursuers, out.as_slice(), 0, evader) - evader.position
        };
        let above = DVec3::Z * floor.strike_distance;
        // Low and falling fast: the striker's place is DIVE_LIFT higher.
        assert!(place_for(&mut a, &mut out, 0.3, 0.5).distance(above + DVec3::Z * DIVE_LIFT) < 1e-9);
        // Low but sinking slowly, or falling fast but high: straight above at the strike distance.
        assert!(place_for(&mut a, &mut out, 0.3, 0.2).distance(above) < 1e-9);
        assert!(place_for(&mut a, &mut out, 0.6, 0.5).distance(above) < 1e-9);
    }

    #[test]
    fn a_ring_pursuer_blocks_an_evader_that_runs_along_a_wall_while_another_strikes() {
        let floor = Controller { herding: Herding::Floor, ring_radius: 1.0, ring_height: 0.25, corner_inset: 1.0, strike_coverage: 0.0, ..PARAMS };
        // Low, 0.3 m off the −y wall, running +x along it; the striker just above, the others
        // trailing on the open side.
        let running = Boid { position: DVec3::new(0.0, -2.7, 0.3), velocity: DVec3::new(0.6, 0.05, 0.0) };
        let pursuers = [[0.05, -2.7, 0.45], [-0.8, -2.0, 0.6], [-0.3, -1.5, 0.6], [-1.2, -1.8, 0.6]]
            .map(|p| Boid { position: DVec3::from_array(p), velocity: DVec3::ZERO });
        let targets = |evader: Boid| {
            let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
            let mut out = [DVec3::ZERO; 4];
            let plan = a.steer(evader, 0.65, &pursuers, &[0.5; 4], &mut out);
            assert_eq!(plan.striker, Some(0), "{plan:?}");
            (1..4).map(|i| heading(&pursuers, &out, i, evader)).collect::<Vec<_>>()
        };
        // The block: WALL_BLOCK_AHEAD ahead, WALL_BLOCK_OFFSET off the wall (not corner_inset),
        // ring_height above the evader; the nearest non-striker (pursuer 2) takes it.
        let block = DVec3::new(WALL_BLOCK_AHEAD, -3.0 + WALL_BLOCK_OFFSET, 0.3 + 0.25);
        let t = targets(running);
        assert!(t[1].distance(block) < 1e-9, "{t:?}");
        assert!([t[0], t[2]].iter().all(|g| g.y >= -2.0 - 1e-9), "the others stay corner_inset off: {t:?}");
        // Near the corner the block stops WALL_BLOCK_OFFSET short of the other wall.
        let cornered = Boid { position: DVec3::new(2.5, -2.7, 0.3), ..running };
        assert!((targets(cornered)[1].x - (3.0 - WALL_BLOCK_OFFSET)).abs() < 1e-9);
        // A pursuer ahead that can cut the run off: the block is where it meets the evader on the
        // block's line, on its Apollonius circle (1.3 times as far from the line's start as from it).
        let ahead = DVec3::new(1.5, -2.2, 0.6);
        let mut cut_off = pursuers;
        cut_off[3].position = ahead;
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut out = [DVec3::ZERO; 4];
        a.steer(running, 0.65, &cut_off, &[0.5; 4], &mut out);
        let met = heading(&cut_off, &out, 3, running);
        let start = DVec3::new(0.0, -3.0 + WALL_BLOCK_OFFSET, 0.3 + 0.25);
        assert!(met.with_x(0.0).distance(start) < 1e-9 && met.x > 0.0 && met.x < ahead.x, "{met}");
        assert!((met.distance(start) - 1.3 * met.distance(ahead)).abs() < 1e-9, "{met}");
        // Slower than WALL_BLOCK_SPEED along the wall, or farther than WALL_BLOCK_NEAR from it:
        // no block, every ring gate stays corner_inset off the walls.
        for evader in [Boid { velocity: DVec3::new(0.2, 0.5, 0.0), ..running }, Boid { position: DVec3::new(0.0, -2.3, 0.3), ..running }] {
            let t = targets(evader);
            assert!(t.iter().all(|g| g.y >= -2.0 - 1e-9), "{evader:?}: {t:?}");
        }
    }

    #[test]
    fn no_wall_block_stands_behind_an_evader_already_at_the_corner_it_runs_toward() {
        // Regression: the block stopped WALL_BLOCK_OFFSET short of the end wall even when the
        // evader was nearer to it than that, which put the block behind the evader. Captures of
        // 4v1-fast-evader-boids, seeds 13,7,14,8,3,21: 460 of 600 with it, 472 without.
        let floor = Controller { herding: Herding::Floor, ring_radius: 1.0, ring_height: 0.25, corner_inset: 1.0, strike_coverage: 0.0, ..PARAMS };
        // 0.2 m off the −y wall, running +x along it, 0.25 m from the +x wall.
        let pursuers = [[2.75, -2.8, 0.45], [2.0, -2.0, 0.6], [1.5, -1.8, 0.6], [1.8, -1.2, 0.6]]
            .map(|p| Boid { position: DVec3::from_array(p), velocity: DVec3::ZERO });
        let cornered = Boid { position: DVec3::new(2.75, -2.8, 0.3), velocity: DVec3::new(0.6, 0.05, 0.0) };
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut out = [DVec3::ZERO; 4];
        assert_eq!(a.steer(cornered, 0.65, &pursuers, &[0.5; 4], &mut out).striker, Some(0));
        for i in 1..4 {
            let t = heading(&pursuers, &out, i, cornered);
            assert!(t.y >= -2.0 - 1e-9 && t.x <= 2.0 + 1e-9, "pursuer {i} stays corner_inset off: {t}");
        }
    }

    /// Where pursuer `i` (maximum speed 0.5 m/s) heads: its steering, less the evader's velocity
    /// it copies, back in metres (the steering is not yet limited to full speed).
    fn heading(pursuers: &[Boid], out: &[DVec3], i: usize, evader: Boid) -> DVec3 {
        pursuers[i].position + (out[i] - evader.velocity / 0.5) * PARAMS.approach_radius
    }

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
        let nearest_to = |e: DVec3| (0..4).min_by(|&x, &y| pursuers[x].position.distance(e).total_cmp(&pursuers[y].position.distance(e)));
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
        let plan = a.steer(evader, 0.65, &pursuers, &[0.5; 4], &mut out);
        assert!(plan.striker.is_none(), "{plan:?}");
        on_cap(&(0..4).map(|i| heading(&pursuers, &out, i, evader)).collect::<Vec<_>>(), evader.position);
        // 0.5 m out: the nearest strikes, straight at it to its own side; the other three share the cap.
        let evader = Boid { position: corner + away * 0.5, velocity: DVec3::ZERO };
        let plan = a.steer(evader, 0.65, &pursuers, &[0.5; 4], &mut out);
        assert_eq!(plan.striker, nearest_to(evader.position), "{plan:?}");
        let s = plan.striker.unwrap();
        let beside = evader.position + (pursuers[s].position - evader.position).normalize() * PARAMS.strike_distance;
        assert!(heading(&pursuers, &out, s, evader).distance(beside) < 1e-9);
        on_cap(&(0..4).filter(|&i| i != s).map(|i| heading(&pursuers, &out, i, evader)).collect::<Vec<_>>(), evader.position);
    }

    #[test]
    fn the_striker_flies_the_evaders_estimated_command_and_the_others_its_velocity() {
        let planner = |ticks| Encirclement::new(PARAMS, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8).with_evader_lag_ticks(ticks);
        let (mut lagged, mut plain) = (planner(3.0), planner(0.0));
        let centre = DVec3::new(0.0, 0.0, 1.5);
        let pursuers = tetrahedron(0.6).map(|p| Boid { position: centre + p, velocity: DVec3::ZERO });
        // What each pursuer copies beyond the evader's velocity (m/s): the two planners' steering
        // differs by that alone. The evader is no faster than the pursuers, so the nearest strikes.
        let mut extra = |lagged: &mut Encirclement, velocity: DVec3| {
            let evader = Boid { position: centre, velocity };
            let (mut out, mut base) = ([DVec3::ZERO; 4], [DVec3::ZERO; 4]);
            let plan = lagged.steer(evader, 0.5, &pursuers, &[0.5; 4], &mut out);
            plain.steer(evader, 0.5, &pursuers, &[0.5; 4], &mut base);
            (plan.striker.expect("k = 1 strikes"), std::array::from_fn::<DVec3, 4, _>(|i| (out[i] - base[i]) * 0.5))
        };
        let only_the_striker = |(s, extra): (usize, [DVec3; 4]), expected: DVec3| {
            for (i, e) in extra.iter().enumerate() {
                assert!(e.distance(if i == s { expected } else { DVec3::ZERO }) < 1e-9, "pursuer {i} (striker {s}): {e}");
            }
        };
        // No change seen yet: the command is the velocity.
        only_the_striker(extra(&mut lagged, DVec3::new(0.2, 0.0, 0.0)), DVec3::ZERO);
        // It turned, 0.1 m/s more along y and 0.05 up in one tick: three ticks of that change
        // along y, none up.
        only_the_striker(extra(&mut lagged, DVec3::new(0.2, 0.1, 0.05)), DVec3::new(0.0, 0.3, 0.0));
        // A change that would need a command faster than the evader: capped at its speed.
        let velocity = DVec3::new(-0.3, 0.1, 0.05);
        let command = (velocity + DVec3::new(-1.5, 0.0, 0.0)).normalize() * 0.5;
        only_the_striker(extra(&mut lagged, velocity), command - velocity);
        // A new episode forgets the last velocity.
        lagged.reset();
        only_the_striker(extra(&mut lagged, DVec3::new(0.0, 0.4, 0.0)), DVec3::ZERO);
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
            lag in prop::sample::select(vec![0.0, 7.2]),
            turn in prop::sample::select(vec![0.0, 1e-12, 0.4]),
        ) {
            let mut a = Encirclement::new(Controller { herding, ..PARAMS }, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8).with_evader_lag_ticks(lag);
            let e = DVec3::from_array(spot);
            let pursuers: Vec<Boid> = (0..n).map(|i| Boid { position: e + DVec3::X * spread * i as f64, velocity: DVec3::ZERO }).collect();
            // Two ticks, the second after a turn, for the estimate of the evader's command.
            for velocity in [DVec3::ZERO, DVec3::Y * turn] {
                let mut out = vec![DVec3::splat(f64::NAN); n];
                let plan = a.steer(Boid { position: e, velocity }, evader_speed, &pursuers, &vec![speed; n], &mut out);
                prop_assert!(plan.coverage.is_finite());
                for v in &out {
                    prop_assert!(v.is_finite(), "{out:?}");
                }
            }
        }
    }
}
