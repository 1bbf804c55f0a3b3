//! Our physics against gym-pybullet-drones' reference trajectories (`data/pybullet/`).
//!
//! One tick (row k predicted from the reference's row k−1) is the sharp test: within 1e-3 m and
//! 1e-3 m/s per tick in both physics modes. Closed loop the reference's own 48 Hz attitude loop is
//! unstable as a sampled loop, so any perturbation grows into a limit cycle (PyBullet against
//! itself with RPMs perturbed by 1e-9 drifts 1–3 cm in hover and up to 10 cm in 10 s of 3-D
//! flight). Hover and ground take off straight and stay within a millimetre; the 3-D steps case is
//! held to 5 cm and 0.1 m/s, half of that self-divergence.

mod common;

use boidspe_physics::fidelity::{Deviation, FlyOptions, ReferenceMode, Trajectory, fly};
use common::reference;

const CASES: [&str; 3] = ["hover", "steps", "ground"];
const MODES: [(ReferenceMode, &str); 2] =
    [(ReferenceMode::Pyb, "pyb"), (ReferenceMode::PybGndDragDw, "pyb_gnd_drag_dw")];

fn deviation(case: &str, mode: ReferenceMode, suffix: &str, one_tick: bool) -> Deviation {
    let theirs = Trajectory::read(&reference(&format!("{case}_{suffix}.csv"))).unwrap();
    let ours = fly(&theirs, &FlyOptions::new(mode, one_tick)).unwrap();
    assert_eq!(ours.ticks.len(), theirs.ticks.len());
    Deviation::between(&theirs, &ours)
}

#[test]
fn one_tick_predictions_are_within_a_millimetre_and_a_millimetre_per_second() {
    for case in CASES {
        for (mode, suffix) in MODES {
            let d = deviation(case, mode, suffix, true);
            assert!(d.position < 1e-3 && d.velocity < 1e-3, "{case} {suffix}: {d:?}");
            // Measured: ≤ 3e-7 m and ≤ 7e-6 m/s; a regression shows long before the bound.
            assert!(d.position < 1e-6 && d.velocity < 1e-4, "{case} {suffix} regressed: {d:?}");
        }
    }
}

#[test]
fn closed_loop_hover_and_ground_stay_within_a_millimetre() {
    for case in ["hover", "ground"] {
        for (mode, suffix) in MODES {
            let d = deviation(case, mode, suffix, false);
            assert!(d.position < 1e-3 && d.velocity < 1e-3, "{case} {suffix}: {d:?}");
        }
    }
}

#[test]
fn closed_loop_steps_stay_within_the_references_own_chaos() {
    for (mode, suffix) in MODES {
        let d = deviation("steps", mode, suffix, false);
        assert!(d.position < 0.05 && d.velocity < 0.1, "steps {suffix}: {d:?}");
    }
}

#[test]
fn physics_fly_writes_the_same_columns_rows_and_order() {
    let out = std::env::temp_dir().join(format!("boidspe-fly-{}.csv", std::process::id()));
    let input = reference("steps_pyb_gnd_drag_dw.csv");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_physics"))
        .args([
            "fly",
            input.to_str().unwrap(),
            "--mode",
            "pyb-gnd-drag-dw",
            "--one-tick",
            "--out",
            out.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let (ours, theirs) = (std::fs::read_to_string(&out).unwrap(), std::fs::read_to_string(&input).unwrap());
    std::fs::remove_file(&out).unwrap();
    assert_eq!(ours.lines().count(), theirs.lines().count());
    for (a, b) in ours.lines().zip(theirs.lines()) {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(a.len(), b.len());
        // tick, t, drone, and the RPM and command columns are copied in one-tick mode.
        for i in [0, 1, 2, 16, 17, 18, 19, 20, 21, 22] {
            assert_eq!(a[i], b[i]);
        }
    }
    let first_data_row = ours.lines().nth(1).unwrap();
    assert_eq!(first_data_row, theirs.lines().nth(1).unwrap(), "row 0 is the reference's");
}

#[test]
fn physics_fly_refuses_a_broken_file_with_exit_2() {
    let bad = std::env::temp_dir().join(format!("boidspe-bad-{}.csv", std::process::id()));
    std::fs::write(&bad, "tick,t,drone\n0,0,0\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_physics"))
        .args(["fly", bad.to_str().unwrap(), "--mode", "pyb", "--out", "/nonexistent/x.csv"])
        .output()
        .unwrap();
    std::fs::remove_file(&bad).unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("the header must be"), "{stderr}");
}

/// A two-drone reference file with contact columns: both hover `gap` m apart for 6 ticks.
fn two_drone_reference(gap: f64) -> Trajectory {
    use boidspe_physics::fidelity::Row;
    use boidspe_physics::forces::RigidState;
    use boidspe_physics::math::{DQuat, DVec3};
    let hover = boidspe_physics::vehicle::Vehicle::cf2x().hover_rpm();
    let ticks = (0..6u64)
        .map(|tick| {
            (0..2)
                .map(|drone| Row {
                    tick,
                    t: tick as f64 / 48.0,
                    drone,
                    state: RigidState {
                        position: DVec3::new(drone as f64 * gap, 0.0, 1.0),
                        rotation: DQuat::IDENTITY,
                        linvel: DVec3::ZERO,
                        angvel: DVec3::ZERO,
                    },
                    rpm: [hover; 4],
                    target_vel: DVec3::ZERO,
                    contact: [0.0, 0.0, f64::NAN],
                })
                .collect()
        })
        .collect();
    Trajectory { ticks, contacts: true }
}

#[test]
fn contact_columns_report_our_own_contacts_between_two_drones() {
    for (gap, touching) in [(0.1, true), (0.5, false)] {
        let reference = two_drone_reference(gap);
        // Round trip through the file format first: the columns are read back.
        let text = reference.to_csv();
        assert!(text.lines().next().unwrap().ends_with(",contact_count,contact_count_max,contact_min_dist"));
        let parsed = Trajectory::parse(&text, std::path::Path::new("two.csv")).unwrap();
        assert!(parsed.contacts);
        let ours = fly(&parsed, &FlyOptions::new(ReferenceMode::Pyb, true)).unwrap();
        for row in ours.ticks.iter().flatten() {
            let [first, most, min_dist] = row.contact;
            if touching {
                // Airframes of radius 0.06 m 0.1 m apart overlap by 2 cm.
                assert!(first >= 1.0 && most >= first && min_dist < 0.0, "tick {}: {:?}", row.tick, row.contact);
            } else {
                assert!(first == 0.0 && most == 0.0 && min_dist.is_nan(), "tick {}: {:?}", row.tick, row.contact);
            }
        }
    }
}
