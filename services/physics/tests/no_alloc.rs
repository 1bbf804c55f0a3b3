//! Allocations of the control tick, counted by a global allocator (one test in this binary, so
//! that nothing else allocates meanwhile).
//!
//! rapier 0.36's `PhysicsPipeline::step` itself allocates a few small buffers every step in any
//! scene (its solver's stage-sync cursors, and the modified-bodies list that `add_force` through
//! `RigidBodySet`'s `IndexMut` refills after the pipeline took it). Our code adds none: a tick costs
//! exactly what the bare rapier steps under it cost, and nothing grows with contacts or time.

mod common;

use boidspe_physics::arena::{Boundary, ControlMode};
use boidspe_physics::control::AttitudeRate;
use boidspe_physics::forces::{AeroEffects, Downwash};
use boidspe_shared::alloc_count::CountingAllocator;
use common::*;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = CountingAllocator::allocations();
    f();
    CountingAllocator::allocations() - before
}

/// Allocations of `steps` bare rapier steps of `n` free bodies, forces applied as the arena does.
fn bare_rapier(n: usize, steps: usize) -> u64 {
    use rapier3d::prelude::*;
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let handles: Vec<_> = (0..n)
        .map(|i| {
            let h = bodies
                .insert(RigidBodyBuilder::dynamic().translation(Vector::new(i as f32, 0.0, 1.0)).can_sleep(false));
            colliders.insert_with_parent(
                ColliderBuilder::cylinder(0.0125, 0.06).active_events(ActiveEvents::COLLISION_EVENTS),
                h,
                &mut bodies,
            );
            h
        })
        .collect();
    let params = IntegrationParameters { num_solver_iterations: 1, ..IntegrationParameters::default() };
    let (mut pipeline, mut islands, mut broad, mut narrow) =
        (PhysicsPipeline::new(), IslandManager::new(), BroadPhaseBvh::new(), NarrowPhase::new());
    let (mut ij, mut mj, mut soft, mut ccd) =
        (ImpulseJointSet::new(), MultibodyJointSet::new(), SoftBodySet::new(), CCDSolver::new());
    let mut step = |bodies: &mut RigidBodySet, colliders: &mut ColliderSet| {
        for h in &handles {
            let b = &mut bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_force(Vector::new(0.0, 0.0, 9.8 * b.mass()), false);
        }
        pipeline.step(
            Vector::new(0.0, 0.0, -9.8),
            &params,
            &mut islands,
            &mut broad,
            &mut narrow,
            bodies,
            colliders,
            &mut ij,
            &mut mj,
            &mut soft,
            &mut ccd,
            &(),
            &(),
        );
    };
    for _ in 0..100 {
        step(&mut bodies, &mut colliders);
    }
    allocations_during(|| (0..steps).for_each(|_| step(&mut bodies, &mut colliders)))
}

#[test]
fn ticks_allocate_only_what_rapiers_own_step_does() {
    // Free flight: every allocation of a tick is one of the rapier steps under it.
    for n in [1, 5] {
        let mut s = spec(AeroEffects { downwash: Downwash::Capped, ..AeroEffects::PYB_GND_DRAG_DW }, vec![VELOCITY; n]);
        s.boundary = Boundary::Terminate;
        let initial: Vec<_> = (0..n).map(|i| at(i as f64 - 2.0, 0.0, 1.0)).collect();
        let mut arena = arena(s, &initial);
        let commands = vec![[0.3f32, 0.0, 0.1, 0.5]; n];
        (0..100).for_each(|_| arena.step(&commands));
        let ours = allocations_during(|| (0..100).for_each(|_| arena.step(&commands)));
        let rapier = bare_rapier(n, 500);
        assert_eq!(ours, rapier, "{n} UAVs: 100 ticks allocate {ours} times, their 500 rapier steps {rapier}");
    }

    // Contacts: two drones collide head-on, one drops to the floor, one flies into a wall, with
    // every control mode. New contact pairs cost rapier a few allocations; nothing grows over time.
    let aero = AeroEffects { downwash: Downwash::Capped, ..AeroEffects::PYB_GND_DRAG_DW };
    let physics_rate = ControlMode::Velocity { max_speed: 0.5, attitude_rate: AttitudeRate::Physics };
    let kinematic = ControlMode::Kinematic { max_speed: 0.5 };
    let modes = vec![VELOCITY, VELOCITY, physics_rate, ControlMode::RotorSpeed, VELOCITY, kinematic];
    let initial = [
        at(-0.4, 0.0, 1.0),
        at(0.4, 0.0, 1.0),
        at(0.0, 1.0, 1.0),
        at(0.0, -1.0, 0.5),
        at(2.7, 2.0, 1.5),
        at(-2.7, -2.0, 1.5),
    ];
    let mut arena = arena(spec(aero, modes), &initial);
    let commands = [
        [1.0, 0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0, 1.0],
        [0.0, 0.3, 1.0, 0.5],
        [0.0; 4],
        [1.0, 0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0, 1.0],
    ];
    (0..240).for_each(|_| arena.step(&commands));
    let first = allocations_during(|| (0..240).for_each(|_| arena.step(&commands)));
    let second = allocations_during(|| (0..240).for_each(|_| arena.step(&commands)));
    let (counts, _) = arena.collisions();
    assert!(counts.uav_uav > 0 && counts.uav_floor > 0 && counts.uav_wall > 0, "{counts:?}");
    assert!(second <= first, "allocations grew from {first} to {second} per 240 ticks");
    assert!(first <= 240 * 6 * 4, "{first} allocations in 240 ticks");
}
