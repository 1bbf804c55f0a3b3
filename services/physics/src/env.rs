//! Vectorised environments: many independent arenas of one scenario, stepped together, each
//! reset from the scenario seed.

use std::sync::Arc;

use boidspe_shared::rng::{self, Stream};
use boidspe_shared::scenario::{self, Scenario, turned_from_faces};
use rand::Rng;

use crate::arena::{Arena, ArenaError, ArenaSpec, Boundary, ControlMode, InitialState, Obstacle};
use crate::forces::{AeroEffects, Downwash};
use crate::math::{DQuat, DVec3};
use crate::vehicle::Vehicle;

/// Clearance kept between airframes at spawn, beyond touching.
pub const SPAWN_CLEARANCE: f64 = 0.05;

/// m: a UAV spawned nearer a wall than this heads away from it. Spawned 0.12 m from a wall and
/// heading into it at up to 0.5 m/s, its velocity lag carried it into the wall within 0.2 s,
/// before any command could turn it (9 of `train-1v1-linear`'s 500 evaluation episodes).
pub const SPAWN_HEADING_MARGIN: f64 = 0.3;

/// The arena a scenario describes.
pub fn arena_spec(s: &Scenario) -> ArenaSpec {
    let p = &s.physics;
    let attitude_rate = p.attitude_rate;
    ArenaSpec {
        vehicle: Vehicle::cf2x(),
        aero: AeroEffects {
            drag: p.drag,
            ground_effect: p.ground_effect,
            downwash: match p.downwash {
                scenario::Downwash::Off => Downwash::Off,
                scenario::Downwash::Reference => Downwash::Reference,
                scenario::Downwash::Capped => Downwash::Capped,
                scenario::Downwash::Wake => Downwash::Wake,
            },
            base_damping: p.base_damping,
        },
        physics_hz: p.physics_hz,
        control_hz: p.control_hz,
        solver_iterations: p.solver_iterations as usize,
        bounds_min: DVec3::from_array(s.arena.bounds_min),
        bounds_max: DVec3::from_array(s.arena.bounds_max),
        boundary: match s.arena.boundary {
            scenario::Boundary::Colliders => Boundary::Colliders,
            scenario::Boundary::Terminate => Boundary::Terminate,
        },
        obstacles: s
            .arena
            .obstacles
            .iter()
            .map(|o| match *o {
                scenario::Obstacle::Box { center, half_extents } => {
                    Obstacle::Box { center: DVec3::from_array(center), half_extents: DVec3::from_array(half_extents) }
                }
                scenario::Obstacle::Cylinder { center, radius, half_height } => {
                    Obstacle::Cylinder { center: DVec3::from_array(center), radius, half_height }
                }
            })
            .collect(),
        free_axes: s.arena.free_axes(),
        uavs: s
            .teams
            .iter()
            .flat_map(|t| {
                let mode = match (p.flight, t.control) {
                    (scenario::Flight::Kinematic, _) => ControlMode::Kinematic { max_speed: t.max_speed },
                    (scenario::Flight::Quadrotor, scenario::CommandKind::Velocity) => {
                        ControlMode::Velocity { max_speed: t.max_speed, attitude_rate }
                    }
                    (scenario::Flight::Quadrotor, scenario::CommandKind::RotorSpeed) => ControlMode::RotorSpeed,
                };
                std::iter::repeat_n(mode, t.count as usize)
            })
            .collect(),
    }
}

/// Draws initial states: positions uniform in each team's spawn box (resampled until airframes
/// keep [`SPAWN_CLEARANCE`]), headings uniform in [0, 2π), turned away from a wall nearer than
/// [`SPAWN_HEADING_MARGIN`], horizontal speed uniform in the team's range along the heading (the
/// paper's Table 2).
#[derive(Clone, Debug)]
pub struct Spawner {
    seed: u64,
    /// Per UAV: spawn box and speed range.
    boxes: Vec<([f64; 3], [f64; 3], [f64; 2])>,
    min_separation: f64,
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
}

impl Spawner {
    pub fn new(s: &Scenario, vehicle: &Vehicle) -> Self {
        let boxes = s
            .teams
            .iter()
            .flat_map(|t| std::iter::repeat_n((t.spawn_min, t.spawn_max, t.initial_speed), t.count as usize))
            .collect();
        Self {
            seed: s.seed,
            boxes,
            min_separation: 2.0 * vehicle.collision_radius + SPAWN_CLEARANCE,
            bounds_min: s.arena.bounds_min,
            bounds_max: s.arena.bounds_max,
        }
    }

    /// The horizontal unit heading of `yaw`, each component that points into a wall nearer than
    /// [`SPAWN_HEADING_MARGIN`] to `at` turned back.
    fn heading_from(&self, at: DVec3, yaw: f64) -> DVec3 {
        let drawn = [yaw.cos(), yaw.sin(), 0.0];
        DVec3::from_array(turned_from_faces(
            at.to_array(),
            drawn,
            self.bounds_min,
            self.bounds_max,
            SPAWN_HEADING_MARGIN,
        ))
    }

    /// The initial states of episode `episode` of arena `arena`: the same for the same seed,
    /// whatever happened in other arenas or episodes.
    pub fn draw(&self, arena: u64, episode: u64, out: &mut Vec<InitialState>) {
        const TRIES: usize = 1000;
        let mut rng = rng::stream(self.seed, Stream::InitialStates, arena, episode);
        out.clear();
        for &(min, max, speed) in &self.boxes {
            let mut position = DVec3::ZERO;
            for _ in 0..TRIES {
                position = DVec3::new(
                    rng.random_range(min[0]..=max[0]),
                    rng.random_range(min[1]..=max[1]),
                    rng.random_range(min[2]..=max[2]),
                );
                if out.iter().all(|o| o.position.distance(position) >= self.min_separation) {
                    break;
                }
            }
            let heading = self.heading_from(position, rng.random_range(0.0..std::f64::consts::TAU));
            let speed = if speed[0] < speed[1] { rng.random_range(speed[0]..=speed[1]) } else { speed[0] };
            out.push(InitialState {
                position,
                rotation: DQuat::from_rotation_z(heading.y.atan2(heading.x)),
                linvel: heading * speed,
                angvel: DVec3::ZERO,
            });
        }
    }
}

/// All arenas of one physics process.
pub struct Arenas {
    arenas: Vec<Arena>,
    spawner: Spawner,
    /// Episodes started so far, per arena.
    episodes: Vec<u64>,
    /// The global index of the first arena (its pipeline's first): what the seeds use.
    first_arena: u64,
    scratch: Vec<InitialState>,
}

impl Arenas {
    /// `arena.count` arenas of the scenario, each at the initial state of its episode 0.
    pub fn new(s: &Scenario) -> Result<Self, ArenaError> {
        Self::starting_at(s, 0, &vec![0; s.arena.count as usize])
    }

    /// A pipeline's arenas, global arenas `first_arena ..`, with its arena i at the initial state
    /// of its episode `first[i]` (a resumed run).
    pub fn starting_at(s: &Scenario, first_arena: u64, first: &[u64]) -> Result<Self, ArenaError> {
        let spec = Arc::new(arena_spec(s));
        let spawner = Spawner::new(s, &spec.vehicle);
        let arenas = (0..s.arena.count).map(|_| Arena::new(spec.clone())).collect::<Result<Vec<_>, _>>()?;
        debug_assert_eq!(first.len(), arenas.len());
        let mut env = Self { episodes: first.to_vec(), first_arena, arenas, spawner, scratch: Vec::new() };
        for i in 0..env.arenas.len() {
            env.reset(i)?;
        }
        Ok(env)
    }

    pub fn len(&self) -> usize {
        self.arenas.len()
    }

    /// The global index of arena 0 (its pipeline's first).
    pub fn first_arena(&self) -> usize {
        self.first_arena as usize
    }

    pub fn is_empty(&self) -> bool {
        self.arenas.is_empty()
    }

    pub fn uavs_per_arena(&self) -> usize {
        self.arenas[0].uav_count()
    }

    /// Starts arena `index`'s next episode from the seed.
    pub fn reset(&mut self, index: usize) -> Result<(), ArenaError> {
        self.spawner.draw(self.first_arena + index as u64, self.episodes[index], &mut self.scratch);
        self.episodes[index] += 1;
        self.arenas[index].reset(&self.scratch)
    }

    /// Episodes started in arena `index` (the current one included).
    pub fn episode(&self, index: usize) -> u64 {
        self.episodes[index]
    }

    /// One control tick of every arena; `commands` holds `len() × uavs_per_arena()` commands,
    /// arena by arena.
    pub fn step(&mut self, commands: &[[f32; 4]]) {
        debug_assert_eq!(commands.len(), self.arenas.len() * self.uavs_per_arena());
        let n = self.uavs_per_arena();
        for (arena, commands) in self.arenas.iter_mut().zip(commands.chunks_exact(n)) {
            arena.step(commands);
        }
    }

    pub fn arena(&self, index: usize) -> &Arena {
        &self.arenas[index]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Regression: a UAV spawned 0.12 m from a wall, heading into it, hit it within 0.2 s
    /// (`SPAWN_HEADING_MARGIN`). Spawned against the +x wall, every UAV now heads away from it, at
    /// the speed and the y heading it drew; away from the walls, the heading is as drawn.
    #[test]
    fn a_uav_spawned_at_a_wall_does_not_head_into_it() {
        let text = "seed = 3\n[[team]]\nrole = \"pursuer\"\nbrain = \"hover\"\nspawn_min = [2.85, -0.5, 1.0]\n\
            spawn_max = [2.9, 0.5, 2.0]\ninitial_speed = [0.5, 0.5]\n[[team]]\nrole = \"evader\"\nbrain = \"hover\"\n\
            spawn_min = [-0.5, -0.5, 1.0]\nspawn_max = [0.5, 0.5, 2.0]\ninitial_speed = [0.5, 0.5]\n";
        let s = Scenario::parse(text, Path::new("t.toml")).unwrap();
        let spawner = Spawner::new(&s, &Vehicle::cf2x());
        let mut out = Vec::new();
        let mut evader_headings = [0; 2];
        for episode in 0..200 {
            spawner.draw(0, episode, &mut out);
            let [at_wall, free] = [&out[0], &out[1]];
            assert!(at_wall.linvel.x <= 0.0, "{:?}", at_wall.linvel);
            assert!((at_wall.linvel.length() - 0.5).abs() < 1e-12);
            let forward = at_wall.rotation * DVec3::X;
            assert!(forward.distance(at_wall.linvel / 0.5) < 1e-9, "the airframe faces where it flies");
            evader_headings[usize::from(free.linvel.x > 0.0)] += 1;
        }
        assert!(evader_headings.iter().all(|&n| n > 70), "{evader_headings:?}");
    }
}
