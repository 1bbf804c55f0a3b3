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

fn arena(uavs: usize) -> Arena {
    let spec = ArenaSpec::paper(
        AeroEffects { drag: true, ground_effect: true, downwash: Downwash::Capped, base_damping: true },
        vec![ControlMode::Velocity { max_speed: 0.5, attitude_rate: AttitudeRate::Control }; uavs],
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

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let budget = Duration::from_secs_f64(if quick { 0.2 } else { 2.0 });
    println!("| UAVs | ticks/s | µs/tick | sim s / wall s |");
    println!("|---:|---:|---:|---:|");
    for uavs in [1usize, 5, 16, 64] {
        let mut arena = arena(uavs);
        // Slow circles: every UAV moves, none leaves its cell.
        let commands: Vec<[f32; 4]> = (0..uavs).map(|i| [(i as f32).cos(), (i as f32).sin(), 0.0, 0.2]).collect();
        for _ in 0..48 {
            arena.step(&commands);
        }
        let start = Instant::now();
        let mut ticks = 0u64;
        while start.elapsed() < budget {
            for _ in 0..48 {
                arena.step(std::hint::black_box(&commands));
            }
            ticks += 48;
        }
        let seconds = start.elapsed().as_secs_f64();
        let rate = ticks as f64 / seconds;
        println!("| {uavs} | {rate:.0} | {:.1} | {:.0} |", 1e6 / rate, rate / 48.0);
    }
}
