//! Floor herding: a ring around the evader and above it that presses it down to the floor, the
//! striker straight above it, and a block ahead of an evader that runs along a wall.

use glam::DVec3;

use super::Encirclement;
use crate::apollonius::ray_to_boundary;
use crate::boids::Boid;

/// Floor herding: an evader lower than `DIVE_HEIGHT` (m) over the floor and sinking faster than
/// `DIVE_SPEED` (m/s) is being driven into the floor by the wake of the striker above it; the
/// striker's place rises by `DIVE_LIFT` (m) until it recovers: traced crashes of the floor layout
/// were the evader falling fast with the striker just above it.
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
/// off the walls, and the nearest pursuer other than the striker takes it: traced timeouts ended
/// with the evader running along a wall at full speed, the ring (kept off the walls) and the
/// striker trailing.
const WALL_BLOCK_NEAR: f64 = 0.6;
const WALL_BLOCK_SPEED: f64 = 0.3;
const WALL_BLOCK_AHEAD: f64 = 0.6;
const WALL_BLOCK_OFFSET: f64 = 0.3;

impl Encirclement {
    /// The floor layout's gates: a level ring around the evader and a little above it, evenly
    /// spaced from the arena centre's side, which presses the evader down and in; while one
    /// strikes, a wall block replaces the ring gate nearest it. Returns the block's gate, if any.
    pub(super) fn floor_gates(
        &mut self,
        evader: Boid,
        pursuers: &[Boid],
        ratio: impl Fn(usize) -> f64,
        centre: DVec3,
        striker: Option<usize>,
    ) -> Option<usize> {
        let (p, e, n) = (self.params, evader.position, pursuers.len());
        let toward_centre = (centre - e).with_z(0.0).try_normalize().unwrap_or(DVec3::X);
        let phase = toward_centre.y.atan2(toward_centre.x);
        self.gates.extend((0..n).map(|m| {
            let t = phase + std::f64::consts::TAU * m as f64 / n as f64;
            e + DVec3::new(t.cos() * p.ring_radius, t.sin() * p.ring_radius, p.ring_height)
        }));
        let block = striker.and_then(|s| self.wall_block(evader, pursuers, ratio, s))?;
        let m = (0..n)
            .min_by(|&a, &b| self.gates[a].distance(block).total_cmp(&self.gates[b].distance(block)))
            .expect("a gate per pursuer");
        self.gates[m] = block;
        Some(m)
    }

    /// The floor striker's place near the evader: straight above it, so that the evader's field
    /// points mostly up and down and leaves it less speed along the floor than the striker has;
    /// higher while the evader dives into the floor (see `DIVE_HEIGHT`).
    pub(super) fn floor_strike_place(&self, evader: Boid) -> DVec3 {
        let e = evader.position;
        let diving = e.z - self.bounds_min.z < DIVE_HEIGHT && evader.velocity.z < -DIVE_SPEED;
        e + DVec3::Z * (self.params.strike_distance + if diving { DIVE_LIFT } else { 0.0 })
    }

    /// Floor herding's block ahead of an evader that runs along a wall (see `WALL_BLOCK_NEAR`),
    /// if it does; `ratio(i)` is pursuer i's speed ratio, and `striker` takes no part.
    fn wall_block(
        &self,
        evader: Boid,
        pursuers: &[Boid],
        ratio: impl Fn(usize) -> f64,
        striker: usize,
    ) -> Option<DVec3> {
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
}

#[cfg(test)]
mod tests {
    use boidspe_shared::scenario::{Controller, Herding};

    use super::super::fixtures::*;
    use super::*;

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
        let mut striking =
            Encirclement::new(Controller { strike_coverage: 0.0, ..floor }, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut near = pursuers;
        near[1].position = evader.position + DVec3::new(0.1, 0.1, -0.05);
        let plan = striking.steer(evader.into(), 0.65, &near, &[0.5; 4], &mut out);
        assert_eq!(plan.striker, Some(1), "{plan:?}");
        let target = heading(&near, &out, 1, evader);
        assert!(target.distance(evader.position + DVec3::Z * PARAMS.strike_distance) < 1e-9, "{target}");
    }

    #[test]
    fn the_floor_striker_backs_off_upward_while_the_evader_dives_into_the_floor() {
        let floor = Controller {
            herding: Herding::Floor,
            ring_radius: 1.0,
            strike_coverage: 0.0,
            intercept_distance: 0.5,
            ..PARAMS
        };
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut out = [DVec3::ZERO; 4];
        let place_for = |a: &mut Encirclement, out: &mut [DVec3; 4], height: f64, sinking: f64| {
            let evader = Boid { position: DVec3::new(0.0, 0.0, height), velocity: DVec3::new(0.0, 0.0, -sinking) };
            let mut pursuers = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
                .map(|[x, y]| Boid { position: evader.position + DVec3::new(x, y, 0.25), velocity: DVec3::ZERO });
            pursuers[0].position = evader.position + DVec3::new(0.05, 0.0, 0.3);
            let plan = a.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], out);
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
        let floor = Controller {
            herding: Herding::Floor,
            ring_radius: 1.0,
            ring_height: 0.25,
            corner_inset: 1.0,
            strike_coverage: 0.0,
            ..PARAMS
        };
        // Low, 0.3 m off the −y wall, running +x along it; the striker just above, the others
        // trailing on the open side.
        let running = Boid { position: DVec3::new(0.0, -2.7, 0.3), velocity: DVec3::new(0.6, 0.05, 0.0) };
        let pursuers = [[0.05, -2.7, 0.45], [-0.8, -2.0, 0.6], [-0.3, -1.5, 0.6], [-1.2, -1.8, 0.6]]
            .map(|p| Boid { position: DVec3::from_array(p), velocity: DVec3::ZERO });
        let targets = |evader: Boid| {
            let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
            let mut out = [DVec3::ZERO; 4];
            let plan = a.steer(evader.into(), 0.65, &pursuers, &[0.5; 4], &mut out);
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
        a.steer(running.into(), 0.65, &cut_off, &[0.5; 4], &mut out);
        let met = heading(&cut_off, &out, 3, running);
        let start = DVec3::new(0.0, -3.0 + WALL_BLOCK_OFFSET, 0.3 + 0.25);
        assert!(met.with_x(0.0).distance(start) < 1e-9 && met.x > 0.0 && met.x < ahead.x, "{met}");
        assert!((met.distance(start) - 1.3 * met.distance(ahead)).abs() < 1e-9, "{met}");
        // Slower than WALL_BLOCK_SPEED along the wall, or farther than WALL_BLOCK_NEAR from it:
        // no block, every ring gate stays corner_inset off the walls.
        for evader in [
            Boid { velocity: DVec3::new(0.2, 0.5, 0.0), ..running },
            Boid { position: DVec3::new(0.0, -2.3, 0.3), ..running },
        ] {
            let t = targets(evader);
            assert!(t.iter().all(|g| g.y >= -2.0 - 1e-9), "{evader:?}: {t:?}");
        }
    }

    #[test]
    fn no_wall_block_stands_behind_an_evader_already_at_the_corner_it_runs_toward() {
        // Regression: the block stopped WALL_BLOCK_OFFSET short of the end wall even when the
        // evader was nearer to it than that, which put the block behind the evader.
        let floor = Controller {
            herding: Herding::Floor,
            ring_radius: 1.0,
            ring_height: 0.25,
            corner_inset: 1.0,
            strike_coverage: 0.0,
            ..PARAMS
        };
        // 0.2 m off the −y wall, running +x along it, 0.25 m from the +x wall.
        let pursuers = [[2.75, -2.8, 0.45], [2.0, -2.0, 0.6], [1.5, -1.8, 0.6], [1.8, -1.2, 0.6]]
            .map(|p| Boid { position: DVec3::from_array(p), velocity: DVec3::ZERO });
        let cornered = Boid { position: DVec3::new(2.75, -2.8, 0.3), velocity: DVec3::new(0.6, 0.05, 0.0) };
        let mut a = Encirclement::new(floor, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 8);
        let mut out = [DVec3::ZERO; 4];
        assert_eq!(a.steer(cornered.into(), 0.65, &pursuers, &[0.5; 4], &mut out).striker, Some(0));
        for i in 1..4 {
            let t = heading(&pursuers, &out, i, cornered);
            assert!(t.y >= -2.0 - 1e-9 && t.x <= 2.0 + 1e-9, "pursuer {i} stays corner_inset off: {t}");
        }
    }
}
