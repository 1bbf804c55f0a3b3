//! Faults survived: every kind of process killed with SIGKILL in the middle of a training run.
//! With `on-failure` the pipeline restarts from the last episode boundary and the run completes
//! (the learner from its checkpoint and the replay buffer it left); with `never` the run ends with
//! exit 1 naming the process and its signal. Either way nothing of the run is left behind.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use boidspe_learner::replay::Replay;
use boidspe_shared::actor::ActorLayout;
use boidspe_shared::resume::replay_path;
use boidspe_shared::scenario::{Role, Scenario};
use boidspe_tests::{
    assert_clean, assert_every_episode_once, child_named, logged, repo, run_dir_of, scratch, signal, up_until,
};

const EPISODES: usize = 40;

/// The tiny training scenario, longer, checkpointing every 4 publications, with `restart` for
/// every process kind.
fn scenario(runs: &Path, restart: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("tests/fixtures/learn-tiny.toml"))
        .unwrap()
        .replace("episodes = 6", &format!("episodes = {EPISODES}"))
        .replace("[learner]\n", "[learner]\ncheckpoint_every = 4\n");
    let text = format!(
        "{text}\n[restart]\nphysics = \"{restart}\"\ncontroller = \"{restart}\"\npolicy = \"{restart}\"\nlearner = \"{restart}\"\nlimit = 2\n"
    );
    let path = runs.join(format!("restart-{restart}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// A run of `scenario` whose process `comm` gets `before_kill` called on it (its pid) and then
/// SIGKILL once the run has finished 6 episodes. Returns (exit code, stdout, stderr, run dir).
fn kill_mid_run(
    scenario: &Path,
    runs: &Path,
    comm: &str,
    before_kill: impl FnOnce(u32),
) -> (Option<i32>, String, String, PathBuf) {
    let (mut child, mut stdout, mut seen) = up_until(scenario, runs, &format!("episode 6/{EPISODES} "));
    let deadline = Instant::now() + Duration::from_secs(10);
    let pid = loop {
        if let Some(pid) = child_named(child.id(), comm) {
            break pid;
        }
        assert!(Instant::now() < deadline, "no `{comm}` child");
        std::thread::sleep(Duration::from_millis(5));
    };
    before_kill(pid);
    signal(pid, libc::SIGKILL);
    stdout.read_to_string(&mut seen).unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    let code = child.wait().unwrap().code();
    let dir = run_dir_of(&seen);
    (code, seen, stderr, dir)
}

#[test]
fn each_process_kind_killed_mid_training_with_on_failure_restarts_the_pipeline_and_the_run_completes() {
    let runs = scratch("restart-on-failure");
    let scenario = scenario(&runs, "on-failure");
    for (comm, slot) in
        [("physics", "physics"), ("controller", "controller"), ("policy", "policy-"), ("learner", "learner")]
    {
        let (code, stdout, stderr, dir) = kill_mid_run(&scenario, &runs, comm, |_| {});
        assert_eq!(code, Some(0), "{comm}\n{stdout}\n{stderr}");
        assert!(
            stderr.contains("restart 1 of 2: process `") && stderr.contains(slot) && stderr.contains("signal 9"),
            "{comm}: {stderr}"
        );
        let restarts = std::fs::read_to_string(dir.join("restarts.csv")).unwrap();
        assert_eq!(restarts.lines().count(), 2, "{restarts}");
        assert!(restarts.lines().nth(1).unwrap().starts_with("1,"), "{restarts}");
        assert_every_episode_once(&dir, EPISODES);
        assert!(stdout.contains("# Evaluation: learn-tiny"), "{stdout}");
        assert_clean(&dir);
    }
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn each_process_kind_killed_with_never_ends_the_run_with_exit_1_naming_it() {
    let runs = scratch("restart-never");
    let scenario = scenario(&runs, "never");
    for (comm, slot) in [("controller", "`controller`"), ("policy", "`policy-"), ("learner", "`learner`")] {
        let (code, stdout, stderr, dir) = kill_mid_run(&scenario, &runs, comm, |_| {});
        assert_eq!(code, Some(1), "{comm}\n{stdout}\n{stderr}");
        assert!(stderr.contains(slot) && stderr.contains("signal 9"), "{comm}: {stderr}");
        assert!(!dir.join("restarts.csv").exists());
        assert_clean(&dir);
    }
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_learner_killed_mid_training_comes_back_with_every_row_of_its_replay_buffer() {
    let runs = scratch("restart-replay");
    let scenario = scenario(&runs, "on-failure");
    let s = Scenario::load(&scenario).unwrap();
    let layout = ActorLayout::of_scenario(&s);
    let mut before = None;
    let (code, stdout, stderr, dir) = kill_mid_run(&scenario, &runs, "learner", |pid| {
        // Frozen, it writes nothing more: what its buffer holds now is what the kill leaves.
        signal(pid, libc::SIGSTOP);
        let deadline = Instant::now() + Duration::from_secs(5);
        while !std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap().contains(") T ") {
            assert!(Instant::now() < deadline, "the learner did not stop");
            std::thread::sleep(Duration::from_millis(2));
        }
        let run = std::fs::read_dir(&runs).unwrap().flatten().map(|e| e.path()).find(|p| p.is_dir()).unwrap();
        let mut sampler: rand_chacha::ChaCha8Rng = rand::SeedableRng::seed_from_u64(0);
        let (replay, _) = Replay::open(
            &replay_path(&run, Role::Pursuer),
            s.learner.replay_capacity as usize,
            layout.obs_dim as usize,
            layout.action_dim as usize,
            &mut sampler,
        )
        .unwrap();
        before = Some((replay.pushed(), replay.checksum()));
    });
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    let (pushed, checksum) = before.unwrap();
    assert!(pushed > 0);
    let log = std::fs::read_to_string(dir.join("stages.log")).unwrap();
    let resumed = "resumed from the checkpoint";
    assert_eq!(logged(&log, resumed, "transitions"), pushed.to_string(), "the count across the kill");
    assert_eq!(logged(&log, resumed, "replay_checksum"), checksum.to_string(), "the checksum across the kill");
    assert_eq!(logged(&log, resumed, "after_crash"), "true");
    assert_every_episode_once(&dir, EPISODES);
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}
