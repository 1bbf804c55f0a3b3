//! Flight behaviour of the cf2x model: hover, free fall, velocity steps, aero effects.

mod common;

use boidspe_physics::arena::{ControlMode, Setpoint};
use boidspe_physics::control::AttitudeRate;
use boidspe_physics::fidelity::{FlyOptions, ReferenceMode, Trajectory, fly};
use boidspe_physics::forces::{AeroEffects, Downwash};
use boidspe_physics::math::DVec3;
use boidspe_physics::vehicle::{GRAVITY, Vehicle};
use common::*;

#[test]
fn hover_rpm_is_14468_4_with_aero_off() {
    let mut arena = arena(spec(AeroEffects::NONE, vec![VELOCITY]), &[at(0.0, 0.0, 1.0)]);
    for _ in 0..240 {
        arena.step(&[[0.0; 4]]);
        let s = arena.uav_state(0);
        for rpm in s.rpm {
            assert!((rpm - 14468.4).abs() <= 0.5, "rpm {rpm}");
        }
        assert!((s.body.position - DVec3::Z).length() < 1e-4, "{:?}", s.body.position);
    }
}

#[test]
fn free_fall_matches_semi_implicit_euler_under_g() {
    let mut arena = arena(spec(AeroEffects::NONE, vec![ControlMode::RotorSpeed]), &[at(0.0, 0.0, 2.5)]);
    let dt = 1.0 / 240.0;
    for tick in 1..=24u32 {
        arena.step(&[[0.0; 4]]);
        let n = f64::from(tick * 5);
        let s = arena.uav_state(0).body;
        // v_n = −g n dt, z_n = z0 − g dt² n(n+1)/2: semi-implicit Euler, exact up to f32 rounding.
        assert!((s.linvel.z + GRAVITY * n * dt).abs() < 1e-5, "tick {tick}: vz {}", s.linvel.z);
        assert!(
            (s.position.z - (2.5 - GRAVITY * dt * dt * n * (n + 1.0) / 2.0)).abs() < 1e-5,
            "tick {tick}: z {}",
            s.position.z
        );
    }
}

/// Mean of `f` over the rows with t in [from, to).
fn mean(t: &Trajectory, from: f64, to: f64, f: impl Fn(&boidspe_physics::fidelity::Row) -> f64) -> f64 {
    let rows: Vec<f64> = t.ticks.iter().flatten().filter(|r| r.t >= from && r.t < to).map(f).collect();
    rows.iter().sum::<f64>() / rows.len() as f64
}

#[test]
fn a_velocity_step_settles_as_the_reference_does() {
    let reference = Trajectory::read(&reference("steps_pyb.csv")).unwrap();
    let ours = fly(&reference, &FlyOptions::new(ReferenceMode::Pyb, false)).unwrap();
    // The last half second of each command segment: (0.25, 0, 0), (0, 0.25, 0), (0, 0, −0.2).
    for (from, to, axis, target) in [(1.5, 2.0, 0, 0.25), (3.5, 4.0, 1, 0.25), (4.6, 5.0, 2, -0.2)] {
        let v = |r: &boidspe_physics::fidelity::Row| r.state.linvel.to_array()[axis];
        let (ours, theirs) = (mean(&ours, from, to, v), mean(&reference, from, to, v));
        assert!((ours - theirs).abs() < 0.01, "[{from}, {to}) axis {axis}: ours {ours}, reference {theirs}");
        assert!((ours - target).abs() < 0.03, "[{from}, {to}) axis {axis}: {ours} vs command {target}");
    }
}

#[test]
fn the_physics_rate_attitude_loop_settles_where_the_reference_loop_limit_cycles() {
    let reference = Trajectory::read(&reference("steps_pyb.csv")).unwrap();
    let options = |attitude_rate| FlyOptions { attitude_rate, ..FlyOptions::new(ReferenceMode::Pyb, false) };
    let control = fly(&reference, &options(AttitudeRate::Control)).unwrap();
    let physics = fly(&reference, &options(AttitudeRate::Physics)).unwrap();
    // Angular speed in the last half second of the hover segment, after the descent.
    let spin = |t: &Trajectory| {
        t.ticks.iter().flatten().filter(|r| r.t >= 5.5).map(|r| r.state.angvel.length()).fold(0.0, f64::max)
    };
    let (control, physics) = (spin(&control), spin(&physics));
    assert!(physics < 0.05, "physics-rate loop still turns at {physics} rad/s");
    assert!(control > 4.0 * physics, "reference loop {control} rad/s vs physics-rate {physics} rad/s");
}

#[test]
fn ground_effect_raises_thrust_near_the_floor() {
    let hover = Vehicle::cf2x().hover_rpm() as f32;
    let rise = |aero: AeroEffects| {
        let mut arena = arena(spec(aero, vec![ControlMode::RotorSpeed]), &[at(0.0, 0.0, 0.04)]);
        for _ in 0..12 {
            arena.step(&[[hover; 4]]);
        }
        arena.uav_state(0).body.position.z - 0.04
    };
    let (with, without) = (rise(AeroEffects { ground_effect: true, ..AeroEffects::NONE }), rise(AeroEffects::NONE));
    assert!(without.abs() < 1e-5, "hover RPM alone moved the drone by {without} m");
    assert!(with > 5e-3, "ground effect lifted the drone by only {with} m in 0.25 s");
}

#[test]
fn downwash_pushes_the_lower_of_two_stacked_drones_down() {
    let hover = Vehicle::cf2x().hover_rpm() as f32;
    for rule in [Downwash::Reference, Downwash::Capped, Downwash::Wake] {
        let aero = AeroEffects { downwash: rule, ..AeroEffects::NONE };
        let mut arena = arena(spec(aero, vec![ControlMode::RotorSpeed; 2]), &[at(0.0, 0.0, 1.0), at(0.0, 0.0, 1.4)]);
        for _ in 0..12 {
            arena.step(&[[hover; 4]; 2]);
        }
        let (lower, upper) = (arena.uav_state(0).body.position.z, arena.uav_state(1).body.position.z);
        assert!(lower < 1.0 - 0.05, "{rule:?}: lower drone at {lower}");
        assert!((upper - 1.4).abs() < 1e-5, "{rule:?}: upper drone moved to {upper}");
    }
}

#[test]
fn velocity_setpoints_in_metres_per_second_are_flown() {
    let mut arena = arena(spec(AeroEffects::NONE, vec![VELOCITY]), &[at(0.0, 0.0, 1.0)]);
    for _ in 0..96 {
        arena.step_setpoints(&[Setpoint::Velocity(DVec3::new(0.0, 0.0, 0.3))]);
    }
    let vz = arena.uav_state(0).body.linvel.z;
    assert!((vz - 0.3).abs() < 0.02, "vz {vz}");
}

#[test]
fn a_horizontal_velocity_step_lags_its_command_by_the_lag_the_controller_assumes() {
    // The scenario's default effects; the UAV hovers 1 m up, clear of the ground effect.
    let aero = AeroEffects { drag: true, ground_effect: true, downwash: Downwash::Wake, base_damping: false };
    for command in [DVec3::new(0.5, 0.0, 0.0), DVec3::new(0.0, -0.3, 0.0)] {
        let mut arena = arena(spec(aero, vec![VELOCITY]), &[at(0.0, 0.0, 1.0)]);
        let speeds: Vec<f64> = (0..144)
            .map(|_| {
                arena.step_setpoints(&[Setpoint::Velocity(command)]);
                arena.uav_state(0).body.linvel.dot(command) / command.length()
            })
            .collect();
        // The first moment of the step response, ∫(1 − v/v_final) dt: the lag of a first-order
        // system behind its command. Drag leaves v_final a little short of the command.
        let settled = speeds[96..].iter().sum::<f64>() / 48.0;
        let lag: f64 = speeds.iter().map(|v| (1.0 - v / settled) / 48.0).sum();
        let assumed = boidspe_shared::scenario::QUADROTOR_VELOCITY_LAG_S;
        // The velocity loop's own time constant, and the attitude loop's share on top.
        assert!(lag > assumed && lag < 1.3 * assumed, "{command:?}: flown lag {lag} s, assumed {assumed} s");
    }
}
