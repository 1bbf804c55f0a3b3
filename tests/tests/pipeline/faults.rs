//! Misbehaving stages, through the `fault-stage` fixture in the evader's policy's place: its
//! non-finite actions never reach physics (counted, the run goes on); a stage that hangs is named
//! and stopped by the ladder within its bounds, SIGTERM or not.

use std::path::{Path, PathBuf};
use std::time::Instant;

use boidspe_orchestrator::supervisor::LADDER_STEP;
use boidspe_tests::{assert_clean, binary, orchestrator, repo, run_dir, scratch};

/// The smoke scenario with the evader's policy replaced by `fault-stage --fault <fault>`, and
/// `run_extra` added to its `[run]`.
fn faulty(runs: &Path, fault: &str, run_extra: &str) -> PathBuf {
    let fixture = binary("fault-stage");
    let text = std::fs::read_to_string(repo().join("scenarios/smoke.toml"))
        .unwrap()
        .replace(
            "role = \"evader\"",
            &format!("role = \"evader\"\ncommand = [\"{}\", \"--fault\", \"{fault}\"]", fixture.display()),
        )
        .replace("[run]\n", &format!("[run]\n{run_extra}"));
    let path = runs.join(format!("{fault}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn non_finite_actions_are_zeroed_and_counted_by_the_controller_and_never_reach_physics() {
    let runs = scratch("faults-nan");
    let scenario = faulty(&runs, "nan", "");
    let out = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let dir = run_dir(&out);
    let log = std::fs::read_to_string(dir.join("stages.log")).unwrap();
    let line = log
        .lines()
        .find(|l| l.contains("non-finite action components replaced by zero"))
        .unwrap_or_else(|| panic!("{log}"));
    let rejected: u64 =
        line.split("rejected=").nth(1).unwrap().split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap();
    let table = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let ticks: f64 = table.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap() * 48.0).sum();
    // Every tick the fixture sends one to three non-finite components.
    assert!(rejected as f64 >= ticks, "{rejected} rejected over {ticks} ticks");
    assert_eq!(table.lines().count(), 1 + 3, "the run went on to its budget:\n{table}");
    let recording = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    assert!(
        !recording.to_lowercase().contains("nan") && !recording.contains("inf"),
        "physics integrated a non-finite value"
    );
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}

/// Runs `fault` with a 1 s stall timeout; returns the exit code, stderr and the seconds it took.
fn hang(fault: &str) -> (Option<i32>, String, f64, PathBuf) {
    let runs = scratch(&format!("faults-{fault}"));
    let scenario = faulty(&runs, fault, "stall_timeout_s = 1.0\n");
    let began = Instant::now();
    let out = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.to_str().unwrap()]);
    let took = began.elapsed().as_secs_f64();
    let dir = run_dir(&out);
    assert_clean(&dir);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), took, runs)
}

/// Start-up, the stall timeout, the two waits of the ladder and slack for a loaded machine.
fn ladder_bound() -> f64 {
    1.0 + 2.0 * LADDER_STEP.as_secs_f64() + 10.0
}

#[test]
fn a_hanging_stage_is_named_and_stopped_by_sigterm_within_the_ladder_s_bounds() {
    let (code, stderr, took, runs) = hang("hang");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("`policy-1` (the others wait") && stderr.contains("stopped responding"), "{stderr}");
    assert!(stderr.contains("`policy-1` did not stop when told: stopped with SIGTERM"), "{stderr}");
    assert!(took < ladder_bound(), "took {took:.1} s");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_hanging_stage_that_ignores_sigterm_is_killed_by_the_ladder_s_last_rung() {
    let (code, stderr, took, runs) = hang("ignore-sigterm");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("`policy-1` did not stop when told: ignored SIGTERM too: killed with SIGKILL"), "{stderr}");
    assert!(took < ladder_bound() && took > 2.0 * LADDER_STEP.as_secs_f64(), "took {took:.1} s");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_hang_under_on_failure_restarts_the_pipeline_until_the_limit_then_ends_the_run() {
    let runs = scratch("faults-hang-restart");
    let scenario = faulty(&runs, "hang", "stall_timeout_s = 1.0\n");
    let text = std::fs::read_to_string(&scenario).unwrap() + "\n[restart]\npolicy = \"on-failure\"\nlimit = 1\n";
    std::fs::write(&scenario, text).unwrap();
    let out = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // The fixture hangs again in every segment: one restart, then the limit ends the run.
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("restart 1 of 1: no progress for") && stderr.contains("`policy-1`"), "{stderr}");
    assert_eq!(stderr.matches("restart ").count(), 1, "{stderr}");
    let dir = run_dir(&out);
    let restarts = std::fs::read_to_string(dir.join("restarts.csv")).unwrap();
    assert_eq!(restarts.lines().count(), 2, "{restarts}");
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}
