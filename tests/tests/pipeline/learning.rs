//! Learning through the real processes: a short deterministic training run gives the same
//! weights every time, is evaluated with what it learned, and leaves nothing behind; the second
//! algorithm runs through the same seam.

use std::path::Path;

use boidspe_shared::actor::{ActorLayout, FlatActor, read_weights_file};
use boidspe_shared::observation::UAV_FEATURES;
use boidspe_shared::scenario::Scenario;
use boidspe_tests::{
    assert_every_episode_once, logged, orchestrator, repo, run_dir, run_dir_of, scratch, signal, up_until,
};

const TINY: &str = "tests/fixtures/learn-tiny.toml";

fn train(scenario: &str, runs: &Path) -> std::path::PathBuf {
    let out = orchestrator(&["up", scenario, "--runs-dir", runs.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("# Evaluation: learn-tiny"), "{stdout}");
    run_dir(&out)
}

/// The last line of `learning.csv` as (version, updates).
fn last_publication(dir: &Path) -> (u64, u64) {
    let text = std::fs::read_to_string(dir.join("learning.csv")).unwrap();
    let fields: Vec<u64> =
        text.lines().last().unwrap().split(',').skip(1).take(2).map(|f| f.parse().unwrap()).collect();
    (fields[0], fields[1])
}

#[test]
fn a_deterministic_training_run_gives_the_same_weights_twice_and_evaluates_them() {
    let runs = scratch("learning-determinism");
    let (a, b) = (train(TINY, &runs), train(TINY, &runs));
    let (version, updates) = last_publication(&a);
    assert!(version > 0 && updates > 0, "the learner trained: version {version}, {updates} updates");
    let (hash, weights) = read_weights_file(&a.join("pursuer.weights")).unwrap();
    let s = Scenario::load(&repo().join(TINY)).unwrap();
    assert_eq!(hash, ActorLayout::of_scenario(&s).hash());
    assert_eq!(weights.len(), ActorLayout::of_scenario(&s).param_count());
    assert_eq!(
        std::fs::read(a.join("pursuer.weights")).unwrap(),
        std::fs::read(b.join("pursuer.weights")).unwrap(),
        "same seed, same weights"
    );
    assert_eq!(
        std::fs::read_to_string(a.join("learning.csv")).unwrap(),
        std::fs::read_to_string(b.join("learning.csv")).unwrap()
    );
    for file in ["curve.csv", "learning-curve.png", "eval/eval.md", "checkpoint/pursuer/actor.bpk"] {
        assert!(a.join(file).is_file(), "{file} is missing");
    }
    let png = std::fs::read(a.join("learning-curve.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let eval = std::fs::read_to_string(a.join("eval/eval.md")).unwrap();
    assert!(eval.contains("pursuer actor runs frozen with weights"), "{eval}");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn td3_trains_through_the_same_process_boundary() {
    let runs = scratch("learning-td3");
    let text =
        std::fs::read_to_string(repo().join(TINY)).unwrap().replace("[learner]\n", "[learner]\nalgorithm = \"td3\"\n");
    let scenario = runs.join("learn-tiny-td3.toml");
    std::fs::write(&scenario, text).unwrap();
    let dir = train(scenario.to_str().unwrap(), &runs);
    let (_, updates) = last_publication(&dir);
    assert!(updates > 0);
    assert!(
        std::fs::read_to_string(dir.join("checkpoint/pursuer/algorithm.txt")).unwrap().contains("algorithm_td3 = 1")
    );
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn the_python_learner_takes_the_learner_s_place_and_trains_the_pursuer_to_fly_at_the_evader() {
    let runs = scratch("learning-python");
    let text = std::fs::read_to_string(repo().join("examples/python-learner/train-1v1.toml"))
        .unwrap()
        .replace("episodes = 400", "episodes = 40")
        .replace("eval_trials = 2", "eval_trials = 1")
        .replace("eval_episodes = 20", "eval_episodes = 10");
    let scenario = runs.join("python-short.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    let dir = run_dir(&out);
    let (version, updates) = last_publication(&dir);
    assert!(
        version >= 20 && updates >= 20,
        "the Python learner met the loop and trained: version {version}, {updates} updates"
    );
    let s = Scenario::load(&dir.join("scenario.toml")).unwrap();
    let layout = ActorLayout::of_scenario(&s);
    let (hash, weights) = read_weights_file(&dir.join("pursuer.weights")).unwrap();
    assert_eq!((hash, weights.len()), (layout.hash(), layout.param_count()), "its weights fit the policy");
    let mut actor = FlatActor::zeros(layout);
    actor.load(hash, &weights).unwrap();
    // What it learned, seen through the policy's own forward pass: an untrained actor hovers
    // (zero direction); this one flies toward the evader along each axis, at speed.
    for axis in 0..3 {
        for side in [1.0f32, -1.0] {
            let mut obs = vec![0.0; layout.obs_dim as usize];
            obs[UAV_FEATURES + axis] = 0.3 * side;
            let mut action = [0.0; 4];
            actor.act(&obs, &mut action);
            assert!(action[axis] * side > 0.0, "evader at {side:+} along axis {axis}: action {action:?}");
            assert!(action[3].abs() > 0.3, "speed: action {action:?}");
        }
    }
    let eval = std::fs::read_to_string(dir.join("eval/eval.csv")).unwrap();
    let captures: u32 = eval.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    assert!(captures >= 2, "the evaluation of the trained actor: {captures} captures of 10\n{eval}");
    assert!(stdout.contains("# Evaluation: python-learner-1v1"), "{stdout}");
    let _ = std::fs::remove_dir_all(&runs);
}

/// The tiny training scenario with 24 episodes, written into `runs`.
fn tiny_of_24(runs: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo().join(TINY)).unwrap().replace("episodes = 6", "episodes = 24");
    let scenario = runs.join("resume-tiny.toml");
    std::fs::write(&scenario, text).unwrap();
    scenario
}

#[test]
fn a_training_run_stopped_with_ctrl_c_resumes_from_its_checkpoint_and_replay_buffer() {
    let runs = scratch("learning-resume");
    // Stopped once the learner has trained for a while: after episode 8 of 24.
    let (mut child, mut stdout, mut seen) = up_until(&tiny_of_24(&runs), &runs, "episode 8/24");
    signal(child.id(), libc::SIGINT);
    std::io::Read::read_to_string(&mut stdout, &mut seen).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130), "{seen}");
    let dir = run_dir_of(&seen);
    assert!(seen.contains(&format!("to go on with it: orchestrator up --resume {}", dir.display())), "{seen}");
    let done = std::fs::read_to_string(dir.join("episodes.csv")).unwrap().lines().count() - 1;
    assert!((8..24).contains(&done), "{done} episodes before the stop");
    let (_, updates_before) = last_publication(&dir);
    assert!(updates_before > 0, "the learner trained before the stop");

    let out = orchestrator(&["up", "--resume", dir.to_str().unwrap()]);
    let resumed = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{resumed}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(resumed.contains(&format!("segment 1, {done} of 24 episodes done")), "{resumed}");
    assert!(resumed.contains("# Evaluation: learn-tiny"), "{resumed}");
    assert_eq!(run_dir(&out), dir);

    // The replay buffer came back as it was written: count and checksum.
    let log = std::fs::read_to_string(dir.join("stages.log")).unwrap();
    for key in ["transitions", "replay_checksum", "updates"] {
        assert_eq!(
            logged(&log, "final weights and checkpoint written", key),
            logged(&log, "resumed from the checkpoint", key),
            "{key}"
        );
    }
    // Every episode once, each arena's numbered on from where it stopped; the learner's counts go on.
    assert_every_episode_once(&dir, 24);
    let learning = std::fs::read_to_string(dir.join("learning.csv")).unwrap();
    assert_eq!(learning.lines().filter(|l| l.starts_with("role,")).count(), 1);
    let updates: Vec<u64> = learning.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    assert!(updates.windows(2).all(|w| w[0] <= w[1]), "updates go on, never from 0 again: {updates:?}");
    assert!(*updates.last().unwrap() > updates_before);
    assert_eq!(std::fs::read_to_string(dir.join("wall.csv")).unwrap().lines().count(), 1 + 24);

    // A finished run has nothing left to resume.
    let again = orchestrator(&["up", "--resume", dir.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("is complete: 24 of 24 episodes"));
    let not_a_run = orchestrator(&["up", "--resume", runs.to_str().unwrap()]);
    assert_eq!(not_a_run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&not_a_run.stderr).contains("is not a run directory"));
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_training_run_whose_orchestrator_was_killed_resumes_from_what_its_stages_left() {
    let runs = scratch("learning-orchestrator-killed");
    // Its stdout stays open until the kill: a closed pipe would end it another way.
    let (mut child, _stdout, _) = up_until(&tiny_of_24(&runs), &runs, "episode 8/24");
    signal(child.id(), libc::SIGKILL);
    let _ = child.wait();
    let dir = std::fs::read_dir(&runs).unwrap().flatten().map(|e| e.path()).find(|p| p.is_dir()).unwrap();
    // Its stages get SIGTERM from the kernel (their parent died); the learner checkpoints first.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while !boidspe_tests::processes_mentioning(&dir.to_string_lossy()).is_empty() {
        assert!(std::time::Instant::now() < deadline, "the stages outlived their orchestrator");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = orchestrator(&["up", "--resume", dir.to_str().unwrap()]);
    let resumed = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{resumed}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(resumed.contains("segment 1, "), "{resumed}");
    assert_every_episode_once(&dir, 24);
    let log = std::fs::read_to_string(dir.join("stages.log")).unwrap();
    assert_eq!(
        logged(&log, "resumed from the checkpoint", "after_crash"),
        "false",
        "the learner stopped cleanly on SIGTERM"
    );
    crate::clean_dead_runs();
    let _ = std::fs::remove_dir_all(&runs);
}
