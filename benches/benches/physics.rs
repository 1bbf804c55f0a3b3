//! Physics throughput: control ticks per second of one arena with 1, 5, 16 and 64 cf2x UAVs,
//! every aero effect on (drag, ground effect, capped downwash, base damping), 240 Hz physics,
//! 48 Hz reference DSLPID control, one thread.
//!
//! `cargo bench -p boidspe-benches --bench physics [-- --quick]`. Each case warms up for 48 ticks,
//! then runs for `seconds` of wall time (2 s, or 0.2 s with `--quick`) and reports ticks/s,
//! µs/tick and simulated seconds per wall second.

use std::sync::Arc;
use std::time::{Duration, Instant};

use boidspe_physics::arena::{Arena, ArenaSpec, ControlMode, InitialState};
use boidspe_physics::control::AttitudeRate;
use boidspe_physics::forces::{AeroEffects, Downwash};
use boidspe_physics::math::{DQuat, DVec3};

/// The UAVs' speed limit (m/s), the paper's.
const MAX_SPEED: f64 = 0.5;

fn arena(uavs: usize) -> Arena {
    let spec = ArenaSpec::paper(
        AeroEffects { drag: true, ground_effect: true, downwash: Downwash::Capped, base_damping: true },
        vec![ControlMode::Velocity { max_speed: MAX_SPEED, attitude_rate: AttitudeRate::Control }; uavs],
    );
    let mut arena = Arena::new(Arc::new(spec)).expect("valid spec");
    // A 4×4 grid 1 m apart, layers 0.5 m apart: downwash acts between layers.
    let initial: Vec<InitialState> = (0..uavs)
        .map(|i| InitialState {
            position: DVec3::new((i % 4) as f64 - 1.5, ((i / 4) % 4) as f64 - 1.5, 0.5 + 0.5 * (i / 16) as f64),
            rotation: DQuat::IDENTITY,
            linvel: DVec3::ZERO,
            angvel: DVec3::ZERO,
        })
        .collect();
    arena.reset(&initial).expect("one state per UAV");
    arena
}

/// The commands of [`circling`]: m/s along the level circle, its turn period (s), and the gain
/// (1/s) of the command that holds each UAV near where it started.
const CIRCLE_SPEED: f64 = 0.05;
const CIRCLE_PERIOD_S: f64 = 10.0;
const HOLD_GAIN: f64 = 1.0;

/// Slow circles about the UAVs' starting points, so that every UAV moves and none leaves its cell
/// however many seconds a case simulates: a fixed heading takes each into a wall within a minute,
/// and circling commands alone let it drift (DSLPID's velocity law leaves a small force such as
/// ground effect uncorrected: a climb of about 1 mm/s at 0.5 m) into the ceiling within an hour.
fn circling(arena: &Arena, tick: u64, starts: &[DVec3], commands: &mut [[f32; 4]]) {
    let turned = std::f64::consts::TAU * tick as f64 / (48.0 * CIRCLE_PERIOD_S);
    for (i, c) in commands.iter_mut().enumerate() {
        let heading = i as f64 + turned;
        let hold = (starts[i] - arena.uav_state(i).body.position) * HOLD_GAIN;
        let velocity = DVec3::new(heading.cos(), heading.sin(), 0.0) * CIRCLE_SPEED + hold;
        let direction = velocity / velocity.length();
        *c = [
            direction.x as f32,
            direction.y as f32,
            direction.z as f32,
            (velocity.length() / MAX_SPEED).min(1.0) as f32,
        ];
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let budget = Duration::from_secs_f64(if quick { 0.2 } else { 2.0 });
    println!("| UAVs | ticks/s | µs/tick | sim s / wall s |");
    println!("|---:|---:|---:|---:|");
    for uavs in [1usize, 5, 16, 64] {
        let mut arena = arena(uavs);
        let starts: Vec<DVec3> = (0..uavs).map(|i| arena.uav_state(i).body.position).collect();
        let mut commands = vec![[0.0f32; 4]; uavs];
        let mut tick = 0u64;
        let mut step = |arena: &mut Arena| {
            circling(arena, tick, &starts, &mut commands);
            arena.step(std::hint::black_box(&commands));
            tick += 1;
        };
        for _ in 0..48 {
            step(&mut arena);
        }
        let start = Instant::now();
        let mut ticks = 0u64;
        while start.elapsed() < budget {
            for _ in 0..48 {
                step(&mut arena);
            }
            ticks += 48;
        }
        let seconds = start.elapsed().as_secs_f64();
        let rate = ticks as f64 / seconds;
        println!("| {uavs} | {rate:.0} | {:.1} | {:.0} |", 1e6 / rate, rate / 48.0);
    }
}
