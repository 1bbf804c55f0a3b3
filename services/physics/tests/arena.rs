//! Collisions, determinism, snapshots and isolation of arenas.

mod common;

use boidspe_physics::arena::{Boundary, CollisionCounts, ControlMode, Obstacle};
use boidspe_physics::env::Arenas;
use boidspe_physics::forces::{AeroEffects, Downwash};
use boidspe_physics::math::DVec3;
use boidspe_shared::scenario::Scenario;
use common::*;

const TOWARD_PLUS_X: [f32; 4] = [1.0, 0.0, 0.0, 1.0];
const TOWARD_MINUS_X: [f32; 4] = [-1.0, 0.0, 0.0, 1.0];

#[test]
fn two_drones_flying_into_each_other_collide() {
    let aero = AeroEffects { downwash: Downwash::Capped, ..AeroEffects::PYB_GND_DRAG_DW };
    let mut arena = arena(spec(aero, vec![VELOCITY; 2]), &[at(-0.4, 0.0, 1.0), at(0.4, 0.0, 1.0)]);
    // They meet at 0.5 m/s each after ~0.7 s (the airframes touch 0.12 m apart).
    let first_contact = (0..96).find(|_| {
        arena.step(&[TOWARD_PLUS_X, TOWARD_MINUS_X]);
        arena.collisions().0.uav_uav > 0
    });
    assert!(first_contact.is_some_and(|t| (30..48).contains(&t)), "first contact at tick {first_contact:?}");
    let (counts, touched) = arena.collisions();
    assert_eq!(counts.uav_uav, 1);
    assert_eq!((counts.uav_floor, counts.uav_wall, counts.uav_obstacle), (0, 0, 0), "{counts:?}");
    assert_eq!((touched.any, touched.faces), (0b11, 0));
}

#[test]
fn floor_wall_and_obstacle_contacts_are_classified() {
    let mut s = spec(AeroEffects::NONE, vec![ControlMode::RotorSpeed, VELOCITY, VELOCITY]);
    s.obstacles.push(Obstacle::Box { center: DVec3::new(0.0, 2.0, 1.0), half_extents: DVec3::splat(0.2) });
    // UAV 0 drops onto the floor, UAV 1 flies into the +x wall, UAV 2 into the box.
    let mut arena = arena(s, &[at(0.0, -2.0, 0.3), at(2.7, 0.0, 1.5), at(-0.5, 2.0, 1.0)]);
    for _ in 0..96 {
        arena.step(&[[0.0; 4], TOWARD_PLUS_X, TOWARD_PLUS_X]);
    }
    let (counts, touched) = arena.collisions();
    assert!(counts.uav_floor >= 1 && counts.uav_wall >= 1 && counts.uav_obstacle >= 1, "{counts:?}");
    assert_eq!(counts.uav_uav, 0);
    assert_eq!((touched.any, touched.faces), (0b111, 0b111));
    // A wall stops the drone: it never leaves the box.
    assert_eq!(arena.out_of_bounds(), 0);
    assert!(arena.uav_state(1).body.position.x < 3.0);
}

#[test]
fn without_colliders_leaving_the_box_is_out_of_bounds() {
    let mut s = spec(AeroEffects::NONE, vec![VELOCITY, VELOCITY]);
    s.boundary = Boundary::Terminate;
    let mut arena = arena(s, &[at(2.8, 0.0, 1.5), at(0.0, 0.0, 1.5)]);
    for _ in 0..96 {
        arena.step(&[TOWARD_PLUS_X, [0.0; 4]]);
    }
    assert_eq!(arena.out_of_bounds(), 0b01);
    assert_eq!(arena.collisions().0, CollisionCounts::default());
}

const SCENARIO: &str = r#"
seed = 11
[arena]
count = 3
[[team]]
role = "pursuer"
count = 2
initial_speed = [0.0, 0.5]
[[team]]
role = "evader"
"#;

/// Seeded pseudo-random commands, the same for the same (tick, slot).
fn command(tick: u64, slot: usize) -> [f32; 4] {
    let mut x = tick.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (slot as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    std::array::from_fn(|_| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % 2001) as f32 / 1000.0 - 1.0
    })
}

fn run(env: &mut Arenas, ticks: std::ops::Range<u64>) -> Vec<Vec<u64>> {
    let n = env.len() * env.uavs_per_arena();
    let mut commands = vec![[0.0f32; 4]; n];
    let mut trace = Vec::new();
    for tick in ticks {
        for (slot, c) in commands.iter_mut().enumerate() {
            *c = command(tick, slot);
        }
        env.step(&commands);
        trace.push((0..env.len()).flat_map(|a| bits(env.arena(a))).collect());
    }
    trace
}

fn scenario(text: &str) -> Scenario {
    Scenario::parse(text, std::path::Path::new("test.toml")).unwrap()
}

#[test]
fn the_same_seed_and_commands_give_bit_identical_states() {
    let s = scenario(SCENARIO);
    let (mut a, mut b) = (Arenas::new(&s).unwrap(), Arenas::new(&s).unwrap());
    assert_eq!(run(&mut a, 0..300), run(&mut b, 0..300));
    let mut other_seed = Arenas::new(&scenario(&SCENARIO.replace("seed = 11", "seed = 12"))).unwrap();
    assert_ne!(run(&mut other_seed, 0..1), run(&mut Arenas::new(&s).unwrap(), 0..1));
}

#[test]
fn snapshot_restore_continue_is_bit_identical() {
    let mut arena =
        arena(spec(AeroEffects::PYB_GND_DRAG_DW, vec![VELOCITY; 2]), &[at(-0.4, 0.0, 1.0), at(0.4, 0.05, 1.0)]);
    let step = |arena: &mut boidspe_physics::arena::Arena, ticks: u32| {
        (0..ticks)
            .map(|_| {
                arena.step(&[TOWARD_PLUS_X, TOWARD_MINUS_X]);
                bits(arena)
            })
            .collect::<Vec<_>>()
    };
    // The snapshot lands just before contact, so the continuation runs through the collision.
    step(&mut arena, 30);
    let snapshot = arena.snapshot();
    let first = step(&mut arena, 60);
    let collisions = arena.collisions();
    assert!(collisions.0.uav_uav >= 1, "the continuation must include a contact: {collisions:?}");
    arena.restore(&snapshot);
    assert_eq!(step(&mut arena, 60), first);
    assert_eq!(arena.collisions(), collisions);
}

#[test]
fn arenas_do_not_affect_each_other() {
    let alone = scenario(&SCENARIO.replace("count = 3", "count = 1"));
    let together = scenario(SCENARIO);
    let (mut one, mut three) = (Arenas::new(&alone).unwrap(), Arenas::new(&together).unwrap());
    let uavs = one.uavs_per_arena();
    for tick in 0..300 {
        let commands: Vec<[f32; 4]> = (0..uavs).map(|slot| command(tick, slot)).collect();
        // Arena 0 gets the same commands in both; arenas 1 and 2 get others.
        let mut all = commands.clone();
        all.extend((uavs..3 * uavs).map(|slot| command(tick + 1000, slot)));
        one.step(&commands);
        three.step(&all);
        assert_eq!(bits(one.arena(0)), bits(three.arena(0)), "tick {tick}");
    }
    assert_ne!(bits(three.arena(0)), bits(three.arena(1)));
}

#[test]
fn resets_draw_initial_states_inside_the_spawn_box_apart_from_each_other() {
    let mut env = Arenas::new(&scenario(SCENARIO)).unwrap();
    for episode in 0..50 {
        let states: Vec<_> = env.arena(0).uav_states().collect();
        for (i, s) in states.iter().enumerate() {
            let p = s.body.position;
            assert!(p.cmpge(DVec3::new(-2.9, -2.9, 0.1)).all() && p.cmple(DVec3::new(2.9, 2.9, 2.9)).all(), "{p:?}");
            assert!(s.body.linvel.z == 0.0 && s.body.linvel.length() <= 0.5 + 1e-9);
            for other in &states[i + 1..] {
                assert!(p.distance(other.body.position) >= 0.17, "episode {episode}");
            }
        }
        env.reset(0).unwrap();
    }
    assert_eq!(env.episode(0), 51);
}

#[test]
fn a_one_dimensional_arena_moves_uavs_along_x_only_at_full_speed_along_it() {
    let mut spec = spec(AeroEffects::PYB_GND_DRAG_DW, vec![VELOCITY]);
    spec.free_axes = [true, false, false];
    let mut line = arena(spec, &[at(0.0, 0.5, 1.5)]);
    // A diagonal command, up and sideways too: only its x part is flown, as a unit direction.
    for _ in 0..96 {
        line.step(&[[1.0, 1.0, 1.0, 1.0]]);
    }
    let s = line.uav_state(0).body;
    assert_eq!((s.position.y, s.position.z), (0.5, 1.5), "the locked axes do not move: {s:?}");
    assert!(s.position.x > 0.7, "two seconds toward +x at 0.5 m/s: {s:?}");
    assert!((s.linvel.x - 0.5).abs() < 0.05, "the full speed along x: {s:?}");
}

#[test]
fn kinematic_flight_moves_at_the_commanded_velocity_from_the_first_tick_and_a_wall_still_stops_it() {
    const KINEMATIC: ControlMode = ControlMode::Kinematic { max_speed: 0.5 };
    // Aerodynamics on, to show that they do not act: no downwash from the UAV straight above.
    let mut arena = arena(
        spec(AeroEffects::PYB_GND_DRAG_DW, vec![KINEMATIC; 3]),
        &[at(0.0, 0.0, 1.0), at(0.0, 0.0, 1.5), at(2.5, 1.0, 1.0)],
    );
    for tick in 1..=48u32 {
        // Up and along +y at 0.5 * 0.6 = 0.3 m/s; the one above hovers; the third heads into the +x wall.
        arena.step(&[[0.0, 0.6, 0.8, 0.6], [0.0; 4], TOWARD_PLUS_X]);
        let s = arena.uav_state(0).body;
        let expected = DVec3::new(0.0, 0.18, 0.24) * (f64::from(tick) / 48.0);
        assert!((s.position - DVec3::new(0.0, 0.0, 1.0) - expected).length() < 1e-4, "tick {tick}: {s:?}");
        assert!((s.linvel - DVec3::new(0.0, 0.18, 0.24)).length() < 1e-5, "{s:?}");
    }
    let hovering = arena.uav_state(1).body;
    assert!((hovering.position - DVec3::new(0.0, 0.0, 1.5)).length() < 1e-6, "no gravity, no drift: {hovering:?}");
    // 1 s at 0.5 m/s would reach x = 3.0: the wall stops it, and the contact counts.
    let walled = arena.uav_state(2).body;
    assert!(walled.position.x < 3.0 - 0.05 && walled.position.x > 2.8, "{walled:?}");
    assert!(arena.collisions().0.uav_wall >= 1, "{:?}", arena.collisions());
}
