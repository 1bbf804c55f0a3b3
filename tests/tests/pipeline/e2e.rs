//! The pipeline as real processes, through `orchestrator up`: the run directory, determinism,
//! a killed stage, broken scenario files, and nothing left behind.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use boidspe_shared::bus::domain_prefix;
use boidspe_shared::scenario::Scenario;
use boidspe_tests::{
    assert_clean, assert_clean_run, child_named, only_run_dir, orchestrator, processes_mentioning, read_until, repo,
    run_dir, run_in_process, scratch, shm_leftovers, signal, spawn_up,
};

fn up(scenario: &str, runs: &Path) -> std::process::Output {
    orchestrator(&["up", scenario, "--runs-dir", runs.to_str().unwrap()])
}

#[test]
fn smoke_runs_as_processes_with_the_golden_episodes_and_leaves_nothing_behind() {
    let runs = scratch("e2e-smoke");
    let out = up("scenarios/smoke.toml", &runs);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    let dir = run_dir(&out);
    assert!(dir.starts_with(&runs), "{}", dir.display());
    let episodes = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let golden = std::fs::read_to_string(repo().join("tests/golden/smoke-episodes.csv")).unwrap();
    assert_eq!(episodes, golden);
    // The resolved scenario parses back to the file it came from.
    let resolved = Scenario::load(&dir.join("scenario.toml")).unwrap();
    assert_eq!(resolved, Scenario::load(&repo().join("scenarios/smoke.toml")).unwrap());
    // One row per UAV per recorded state: the initial state, then every tick of every episode.
    let recording = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let ticks: usize = [387usize, 480, 480].iter().sum();
    let states = 1 + ticks + 2; // episode 0's start, every tick, the starts of episodes 1 and 2
    assert_eq!(recording.lines().count(), 1 + 2 * states);
    assert!(recording.starts_with(boidspe_physics::stage::RECORDING_HEADER));
    // The trajectory plots of every episode, as PNG.
    for episode in 0..3 {
        for suffix in ["", "-top"] {
            let png = std::fs::read(dir.join(format!("plots/arena0-episode{episode}{suffix}.png"))).unwrap();
            assert!(
                png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
                "episode {episode}{suffix}: {} bytes",
                png.len()
            );
        }
    }
    // The approach table of the same recording: the capture's approach, and the one timeout in
    // which the pursuer never came within 0.5 m (episode 2's least distance is 0.86 m).
    let approach = orchestrator(&["approach", dir.to_str().unwrap()]);
    let table = String::from_utf8_lossy(&approach.stdout);
    assert!(approach.status.success(), "{}", String::from_utf8_lossy(&approach.stderr));
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| capture") || l.starts_with("| timeout")).collect();
    let want = [
        "| capture | 1 | 6.9 (6.9–6.9) | 0 | 7.3 (7.3–7.3) | 0 | 1.69 (1.69–1.69) |",
        "| timeout | 2 | 9.2 (9.2–9.2) | 1 | 9.6 (9.6–9.6) | 1 | 1.98 (1.86–2.11) |",
    ];
    assert_eq!(rows, want, "{table}");
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}

/// A flat JSON object of numbers (what `--timing` writes), as (key, value) pairs in order.
fn numbers(json: &str) -> Vec<(String, f64)> {
    json.trim()
        .trim_start_matches('{')
        .trim_end_matches('}')
        .split(',')
        .map(|pair| {
            let (key, value) = pair.split_once(':').unwrap_or_else(|| panic!("not a key and value: {pair}"));
            (key.trim().trim_matches('"').to_string(), value.trim().parse().unwrap_or_else(|e| panic!("{pair}: {e}")))
        })
        .collect()
}

#[test]
fn timing_reports_the_tick_physics_step_memory_and_context_switches_of_every_process() {
    let runs = scratch("e2e-timing");
    let out = orchestrator(&["up", "scenarios/smoke.toml", "--runs-dir", runs.to_str().unwrap(), "--timing"]);
    assert!(out.status.success(), "exit {:?}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    let dir = run_dir(&out);
    let timing: std::collections::HashMap<_, _> =
        numbers(&std::fs::read_to_string(dir.join(boidspe_physics::stage::TIMING)).unwrap()).into_iter().collect();
    // A period between two ticks' commands for every tick but the first (3 episodes, 1347 ticks).
    assert_eq!(timing["ticks"], 1346.0, "{timing:?}");
    // Each step (commands in, next frame out) lies inside the period that ends with the next
    // commands, so each quantile of the steps is below the periods' own.
    assert!(timing["step_p50_us"] > 0.0 && timing["step_p50_us"] < timing["p50_us"], "{timing:?}");
    assert!(timing["step_p99_us"] < timing["p99_us"], "{timing:?}");
    let processes = ["physics", "controller", "policy-0", "policy-1", "orchestrator"];
    for file in [boidspe_orchestrator::run::MEMORY, boidspe_orchestrator::run::SWITCHES] {
        let fields = numbers(&std::fs::read_to_string(dir.join(file)).unwrap());
        assert_eq!(fields.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>(), processes, "{file}");
        // Every process has some memory and has given up its core at least once.
        assert!(fields.iter().all(|(_, n)| *n >= 1.0), "{file}: {fields:?}");
    }
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn plot_or_approach_of_a_directory_that_is_not_a_run_exits_2_naming_the_file() {
    let empty = scratch("e2e-plot-empty");
    for command in ["plot", "approach"] {
        let out = orchestrator(&[command, empty.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{command}: {stderr}");
        assert!(stderr.contains("scenario.toml"), "{command}: {stderr}");
    }
    let out = orchestrator(&["approach", empty.to_str().unwrap(), "--within", "0.5,-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--within: -1"), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&empty);
}

#[test]
fn the_bio_inspired_controller_runs_the_same_as_processes_and_in_one_process() {
    // The Boids + Apollonius twin, two episodes: the controller reads every frame too.
    let runs = scratch("e2e-boids");
    let text = std::fs::read_to_string(repo().join("scenarios/4v1-fast-evader-boids.toml"))
        .unwrap()
        .replace("episodes = 20", "episodes = 2");
    let file = runs.join("boids.toml");
    std::fs::write(&file, &text).unwrap();
    let out = up(file.to_str().unwrap(), &runs);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dir = run_dir(&out);
    let scenario = Scenario::load(&file).unwrap();
    assert!(scenario.controller.uses_states());
    let inproc = scratch("e2e-boids-inproc");
    let episodes = run_in_process(&scenario, &inproc).unwrap();
    let rows: Vec<String> = episodes.iter().map(|e| boidspe_orchestrator::run::episode_row(e, 48)).collect();
    let csv = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().skip(1).collect::<Vec<_>>(), rows);
    assert!(
        std::fs::read(inproc.join("trajectory.csv")).unwrap() == std::fs::read(dir.join("trajectory.csv")).unwrap()
    );
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
    let _ = std::fs::remove_dir_all(&inproc);
}

#[test]
fn the_same_seed_gives_byte_identical_episodes_and_recordings() {
    let runs = scratch("e2e-determinism");
    let (a, b) = (up("scenarios/smoke.toml", &runs), up("scenarios/smoke.toml", &runs));
    assert!(a.status.success() && b.status.success());
    let (da, db) = (run_dir(&a), run_dir(&b));
    assert_ne!(da, db);
    // Physics holding each finished episode's next frame for the orchestrator's word
    // (`await_episodes`, self-play's phase switches) changes nothing of what is played.
    let awaiting = runs.join("smoke-awaiting.toml");
    let smoke = std::fs::read_to_string(repo().join("scenarios/smoke.toml")).unwrap();
    std::fs::write(&awaiting, smoke.replace("episodes = 3\n", "episodes = 3\nawait_episodes = true\n")).unwrap();
    let c = up(awaiting.to_str().unwrap(), &runs);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    let dc = run_dir(&c);
    for file in ["episodes.csv", "trajectory.csv"] {
        let x = std::fs::read(da.join(file)).unwrap();
        assert!(x == std::fs::read(db.join(file)).unwrap(), "{file} differs between two runs of the same seed");
        assert!(x == std::fs::read(dc.join(file)).unwrap(), "{file} differs when physics awaits the orchestrator");
    }
    assert_clean(&dc);
    // And the threads-in-one-process pipeline agrees with the processes.
    let scenario = Scenario::load(&repo().join("scenarios/smoke.toml")).unwrap();
    let inproc = scratch("e2e-inproc");
    let episodes = run_in_process(&scenario, &inproc).unwrap();
    let rows: Vec<String> = episodes.iter().map(|e| boidspe_orchestrator::run::episode_row(e, 48)).collect();
    let csv = std::fs::read_to_string(da.join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().skip(1).collect::<Vec<_>>(), rows);
    let inproc_recording = std::fs::read(inproc.join("trajectory.csv")).unwrap();
    assert!(inproc_recording == std::fs::read(da.join("trajectory.csv")).unwrap(), "in-process recording differs");
    let _ = std::fs::remove_dir_all(&runs);
    let _ = std::fs::remove_dir_all(&inproc);
}

#[test]
fn two_runs_at_once_each_get_the_golden_episodes_and_leave_nothing_behind() {
    let runs = scratch("e2e-concurrent");
    let (a, b) = (spawn_up("scenarios/smoke.toml", &runs, &[]), spawn_up("scenarios/smoke.toml", &runs, &[]));
    let golden = std::fs::read_to_string(repo().join("tests/golden/smoke-episodes.csv")).unwrap();
    for child in [a, b] {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let dir = run_dir(&out);
        assert_eq!(std::fs::read_to_string(dir.join("episodes.csv")).unwrap(), golden);
        assert_clean(&dir);
    }
    let _ = std::fs::remove_dir_all(&runs);
}

/// Starts `orchestrator up` on a long version of the smoke scenario; returns it and its physics
/// child's pid once physics runs.
fn start_long_run(runs: &Path) -> (std::process::Child, u32) {
    let long = runs.join("long.toml");
    let text = std::fs::read_to_string(repo().join("scenarios/smoke.toml"))
        .unwrap()
        .replace("episodes = 3", "episodes = 100000");
    std::fs::write(&long, text).unwrap();
    let child = spawn_up(long.to_str().unwrap(), runs, &[]);
    let deadline = Instant::now() + Duration::from_secs(20);
    let physics = loop {
        if let Some(pid) = child_named(child.id(), "physics") {
            break pid;
        }
        assert!(Instant::now() < deadline, "physics never started");
        std::thread::sleep(Duration::from_millis(20));
    };
    // Let it run a little.
    std::thread::sleep(Duration::from_millis(500));
    (child, physics)
}

#[test]
fn every_interrupting_signal_stops_every_stage_exits_130_and_leaves_nothing_behind() {
    // Ctrl-C, kill, Ctrl-\ and a closed terminal (or a dropped ssh session) alike.
    for (name, sig) in
        [("SIGINT", libc::SIGINT), ("SIGTERM", libc::SIGTERM), ("SIGQUIT", libc::SIGQUIT), ("SIGHUP", libc::SIGHUP)]
    {
        let runs = scratch(&format!("e2e-interrupt-{name}"));
        let (child, _) = start_long_run(&runs);
        signal(child.id(), sig);
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{name}: {stderr}");
        assert!(stderr.contains("interrupted"), "{name}: {stderr}");
        assert_clean(&run_dir(&out));
        let _ = std::fs::remove_dir_all(&runs);
    }
}

#[test]
fn a_reader_that_closes_stdout_stops_the_run_exits_130_and_leaves_nothing_behind() {
    // `orchestrator up … | head -1`: the next line written raises SIGPIPE, and the write fails;
    // the orchestrator once panicked there ("failed printing to stdout: Broken pipe").
    let runs = scratch("e2e-closed-stdout");
    let (mut child, _) = start_long_run(&runs);
    let (stdout, _) = read_until(&mut child, "episode ");
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted") && !stderr.contains("panicked"), "{stderr}");
    assert_clean(&only_run_dir(&runs));
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn killing_physics_mid_run_exits_1_naming_it_with_no_orphans_and_no_shared_memory() {
    let runs = scratch("e2e-kill");
    let (child, physics) = start_long_run(&runs);
    signal(physics, libc::SIGKILL);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("`physics`") && stderr.contains("signal 9"), "{stderr}");
    let dir = run_dir(&out);
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn clean_removes_the_shared_memory_of_a_killed_orchestrator_and_leaves_a_live_run_alone() {
    // A run whose orchestrator is killed outright: its stages exit (they have a parent-death
    // signal), its shared memory stays.
    let dead_runs = scratch("e2e-clean-dead");
    let (dead, _) = start_long_run(&dead_runs);
    // From the kill to this test's `clean`, no other test's `clean` may remove the dead run's memory.
    let cleaning = crate::cleaning();
    signal(dead.id(), libc::SIGKILL);
    let _ = dead.wait_with_output().unwrap();
    let dead_dir = only_run_dir(&dead_runs);
    let dead_id = dead_dir.file_name().unwrap().to_string_lossy().into_owned();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !processes_mentioning(&dead_dir.to_string_lossy()).is_empty() {
        assert!(Instant::now() < deadline, "the stages of a killed orchestrator kept running");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!shm_leftovers(&dead_id).is_empty(), "a SIGKILLed run should leave shared memory for clean to find");
    // Meanwhile another run is in progress.
    let live_runs = scratch("e2e-clean-live");
    let (live, _) = start_long_run(&live_runs);
    let live_id = only_run_dir(&live_runs).file_name().unwrap().to_string_lossy().into_owned();
    let out = orchestrator(&["clean", "--min-age-s", "0"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains(&domain_prefix(&dead_id)));
    assert_clean_run(&dead_id, &dead_dir);
    drop(cleaning);
    // The live run still has its shared memory, keeps going, and stops cleanly.
    assert!(!shm_leftovers(&live_id).is_empty());
    std::thread::sleep(Duration::from_millis(300));
    signal(live.id(), libc::SIGINT);
    let out = live.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert_clean(&run_dir(&out));
    let _ = std::fs::remove_dir_all(&dead_runs);
    let _ = std::fs::remove_dir_all(&live_runs);
}

#[test]
fn every_broken_scenario_exits_2_naming_its_key_and_line() {
    let cases = [
        ("syntax-error.toml", Some(3), "physics"),
        ("unknown-key.toml", Some(3), "physics.control_rate"),
        ("wrong-type.toml", Some(4), "team[0].max_speed"),
        ("out-of-range.toml", Some(3), "episode.capture_radius"),
        ("inconsistent-counts.toml", Some(2), "team"),
        ("inconsistent-rates.toml", Some(4), "physics.control_hz"),
        ("unknown-section.toml", Some(4), "curriculum"),
        ("learn-scripted-brain.toml", Some(6), "team[0].learn"),
        ("learner-batch-over-capacity.toml", Some(3), "learner.batch_size"),
        // The learner's own keys, which the orchestrator asks the learner binary to check.
        ("learner-unknown-algorithm.toml", Some(3), "learner.algorithm"),
        ("learner-td3-out-of-range.toml", Some(5), "learner.td3.policy_delay"),
        ("learner-table-of-another-algorithm.toml", Some(4), "learner.td3"),
        ("controller-all-weights-zero.toml", Some(3), "controller.policy_weight"),
        ("controller-rotor-speed-pursuer.toml", Some(2), "controller"),
        ("empty.toml", None, ""),
    ];
    let runs = scratch("e2e-broken");
    for (file, line, key) in cases {
        let path = format!("tests/broken/{file}");
        for command in ["validate", "up"] {
            let out = if command == "up" { up(&path, &runs) } else { orchestrator(&["validate", &path]) };
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command} {file}: {stderr}");
            match line {
                Some(line) => {
                    assert!(stderr.contains(&format!("{path}:{line}: key `{key}`")), "{command} {file}: {stderr}")
                }
                None => assert!(stderr.contains("no settings"), "{command} {file}: {stderr}"),
            }
        }
    }
    assert_eq!(std::fs::read_dir(&runs).unwrap().count(), 0, "a refused scenario must not create a run directory");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn eval_writes_the_papers_table_and_a_csv_per_trial() {
    let runs = scratch("e2e-eval");
    let out = orchestrator(&[
        "eval",
        "scenarios/smoke.toml",
        "--trials",
        "2",
        "--episodes",
        "2",
        "--runs-dir",
        runs.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dir = run_dir(&out);
    let csv = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "trial,episodes,captures,mean_capture_s");
    assert_eq!(lines.len(), 3);
    for (i, line) in lines[1..].iter().enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!((fields[0], fields[1]), (format!("{}", i + 1).as_str(), "2"), "{line}");
        let captures: u32 = fields[2].parse().unwrap();
        assert_eq!(fields[3].is_empty(), captures == 0, "{line}");
    }
    let table = std::fs::read_to_string(dir.join("eval.md")).unwrap();
    assert!(table.contains("| 2/2 | 10 s |"), "{table}");
    assert!(table.contains("Regenerate: `orchestrator eval scenarios/smoke.toml --trials 2 --episodes 2`"), "{table}");
    let eval_id = dir.file_name().unwrap().to_string_lossy().into_owned();
    for trial in [1, 2] {
        assert_clean_run(&format!("{eval_id}-t{trial}"), &dir.join(format!("trial-{trial}")));
    }
    let _ = std::fs::remove_dir_all(&runs);
}

/// Captures of trial 1 of `orchestrator eval <scenario> --flight kinematic --trials 1 --episodes 10`.
fn kinematic_captures(scenario: &str, runs: &std::path::Path) -> u32 {
    let out = orchestrator(&[
        "eval",
        scenario,
        "--flight",
        "kinematic",
        "--trials",
        "1",
        "--episodes",
        "10",
        "--runs-dir",
        runs.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let dir = run_dir(&out);
    let table = std::fs::read_to_string(dir.join("eval.md")).unwrap();
    assert!(table.contains("- Physics: kinematic flight"), "{table}");
    assert!(
        table.contains(&format!(
            "Regenerate: `orchestrator eval {scenario} --trials 1 --episodes 10 --flight kinematic`"
        )),
        "{table}"
    );
    let resolved = std::fs::read_to_string(dir.join("trial-1/scenario.toml")).unwrap();
    assert!(resolved.contains("flight = \"kinematic\""), "{resolved}");
    let csv = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    csv.lines().nth(1).and_then(|l| l.split(',').nth(2)).and_then(|c| c.parse().ok()).expect("one trial row")
}

#[test]
fn in_the_kinematic_model_the_cap_captures_the_faster_evader_and_pure_pursuit_mostly_does_not() {
    // The controller issue's kinematic model: herding the 1.3x faster evader into a corner
    // captures nearly always, pure pursuit seldom. Deterministic for the scenarios' seeds.
    let runs = scratch("e2e-kinematic");
    let cap = kinematic_captures("scenarios/4v1-fast-evader-cap.toml", &runs);
    let pursuit = kinematic_captures("scenarios/4v1-fast-evader.toml", &runs);
    assert!(cap >= 9 && pursuit <= 4, "cap {cap}, pure pursuit {pursuit} of 10");
    // A rotor-speed team cannot be flown kinematically: refused before any run starts.
    let rotor = runs.join("rotor.toml");
    std::fs::write(&rotor, "[[team]]\nrole = \"pursuer\"\ncontrol = \"rotor-speed\"\n[[team]]\nrole = \"evader\"\n")
        .unwrap();
    let before = std::fs::read_dir(&runs).unwrap().count();
    let out =
        orchestrator(&["eval", rotor.to_str().unwrap(), "--flight", "kinematic", "--runs-dir", runs.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--flight") && stderr.contains("rotor-speed"), "{stderr}");
    assert_eq!(std::fs::read_dir(&runs).unwrap().count(), before, "no run directory for a refused flight");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn another_user_cannot_open_the_shared_memory_of_a_run() {
    use std::os::unix::fs::PermissionsExt;
    use std::os::unix::process::CommandExt;
    let runs = scratch("e2e-other-user");
    let (child, _) = start_long_run(&runs);
    let dir = only_run_dir(&runs);
    let files: Vec<String> = shm_leftovers(&dir.file_name().unwrap().to_string_lossy())
        .into_iter()
        .filter(|f| f.starts_with("/dev/shm/"))
        .collect();
    assert!(!files.is_empty(), "the run has shared memory");
    for file in &files {
        let mode = std::fs::metadata(file).unwrap().permissions().mode();
        assert_eq!(mode & 0o077, 0, "{file}: mode {mode:o}, readable or writable by others");
    }
    // SAFETY: geteuid has no preconditions.
    #[allow(unsafe_code)]
    let root = unsafe { libc::geteuid() } == 0;
    if root {
        // Another user: a uid and gid no account of this machine uses (the kernel needs no account).
        for file in &files {
            let out = Command::new("cat").arg(file).uid(54_321).gid(54_321).output().unwrap();
            assert!(!out.status.success(), "uid 54321 read {file}");
            assert!(
                String::from_utf8_lossy(&out.stderr).contains("Permission denied"),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    } else {
        eprintln!("not root: checked the modes only, not an open by another user");
    }
    signal(child.id(), libc::SIGINT);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}
