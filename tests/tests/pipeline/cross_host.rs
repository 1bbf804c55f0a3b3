//! A run split across hosts: two iceoryx2 domains on this machine, as two hosts would have, bridged
//! by the Zenoh link over loopback, the learner in one (`--role learner`) and both rollout
//! pipelines in the other (`--role rollout`). In deterministic mode every transition crosses and
//! the learner waits for them, so the split run must train exactly as the same run on one host.
//! Needs the `link` binary (`./scripts/test.sh` builds it with the `zenoh` feature).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use boidspe_tests::{
    assert_clean, assert_every_episode_once, binary, only_run_dir, orchestrator, read_until, repo, run_dir, run_dir_of,
    scratch, signal, spawn_up,
};

/// The tiny training scenario as two pipelines of one arena each, recorded.
fn two_pipelines(runs: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("tests/fixtures/learn-tiny.toml"))
        .unwrap()
        .replace("count = 2", "count = 1")
        .replace("record = false", "record = true");
    let path = runs.join("split.toml");
    std::fs::write(&path, format!("{text}{extra}\n[scale]\npipelines = 2\n")).unwrap();
    path
}

/// A loopback endpoint on a port that was free a moment ago.
fn loopback_endpoint() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    format!("tcp/127.0.0.1:{port}")
}

/// `orchestrator up` of one host's part, its output piped.
fn host(scenario: &Path, runs: &Path, args: &[&str]) -> Child {
    binary("link");
    spawn_up(scenario.to_str().unwrap(), runs, args)
}

/// Waits for `child`, killed past `within`.
fn wait_within(child: &mut Child, within: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("a host's orchestrator ran past {within:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits for `child` (killed past `within`); its status and output.
fn finish(mut child: Child, within: Duration) -> (std::process::ExitStatus, String, String) {
    let status = wait_within(&mut child, within);
    let (mut out, mut err) = (String::new(), String::new());
    child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    (status, out, err)
}

const WITHIN: Duration = Duration::from_secs(240);

#[test]
fn a_run_split_across_two_domains_over_the_zenoh_link_trains_exactly_as_on_one_host() {
    let runs = scratch("cross-host");
    let scenario = two_pipelines(&runs, "");
    let endpoint = loopback_endpoint();
    let learner = host(&scenario, &runs.join("learner"), &["--role", "learner", "--listen", &endpoint]);
    let rollout = host(&scenario, &runs.join("rollout"), &["--role", "rollout", "--connect", &endpoint]);
    let (status, out, err) = finish(rollout, WITHIN);
    assert!(status.success(), "rollout host: {status:?}\n{out}\n{err}");
    let rollout_dir = run_dir_of(&out);
    let (status, out, err) = finish(learner, WITHIN);
    assert!(status.success(), "learner's host: {status:?}\n{out}\n{err}");
    let learner_dir = run_dir_of(&out);

    let one = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.join("one").to_str().unwrap()]);
    assert!(one.status.success(), "{}", String::from_utf8_lossy(&one.stderr));
    let one = run_dir(&one);
    for file in ["pursuer.weights", "learning.csv", "inputs.csv"] {
        assert!(
            std::fs::read(learner_dir.join(file)).unwrap() == std::fs::read(one.join(file)).unwrap(),
            "{file}: split and one-host runs differ"
        );
    }
    // Every tick of both pipelines crossed: one transition per tick from the second on.
    let inputs = std::fs::read_to_string(learner_dir.join("inputs.csv")).unwrap();
    let rows: Vec<Vec<&str>> = inputs.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.iter().map(|r| r[1]).collect::<Vec<_>>(), ["0", "1"], "{inputs}");
    for r in &rows {
        let (ticks, transitions, missed): (u64, u64, u64) =
            (r[4].parse().unwrap(), r[5].parse().unwrap(), r[6].parse().unwrap());
        assert!(ticks > 1 && transitions == ticks - 1 && missed == 0, "{inputs}");
    }
    // The learner's host tabulates the episodes and evaluates; the recordings stay with the
    // pipelines that played them, on the rollout host, which plots them.
    assert_every_episode_once(&learner_dir, 6);
    assert!(learner_dir.join("eval/eval.md").is_file());
    assert!(!learner_dir.join("trajectory.csv").exists());
    for file in ["trajectory.csv", "trajectory.p1.csv", "plots/arena1-episode0.png"] {
        assert!(rollout_dir.join(file).is_file(), "{file} on the rollout host");
    }
    assert_clean(&learner_dir);
    assert_clean(&rollout_dir);
    assert_clean(&one);
    let _ = std::fs::remove_dir_all(&runs);
}

/// A long deterministic split run (the rollout waits for weights at every meeting), started on
/// both hosts; returns them once the rollout host has played its first episode. At the default
/// stall timeout: at 2 s, on a loaded CI machine, the learner's host once ended the run before
/// its first episode (the rollout host ended with "0 episodes played"), most likely as stalled.
fn split_under_way(runs: &Path) -> (Child, Child, std::io::BufReader<std::process::ChildStdout>) {
    let scenario = two_pipelines(runs, "");
    let text = std::fs::read_to_string(&scenario).unwrap().replace("episodes = 6", "episodes = 400");
    std::fs::write(&scenario, text).unwrap();
    let endpoint = loopback_endpoint();
    let learner = host(&scenario, &runs.join("learner"), &["--role", "learner", "--listen", &endpoint]);
    let mut rollout = host(&scenario, &runs.join("rollout"), &["--role", "rollout", "--connect", &endpoint]);
    let (stdout, _) = read_until(&mut rollout, "episode 1/");
    (learner, rollout, stdout)
}

#[test]
fn a_rollout_host_whose_learners_host_dies_stops_its_stages_and_leaves_nothing_behind() {
    let runs = scratch("cross-host-learner-dies");
    let (mut learner, mut rollout, mut stdout) = split_under_way(&runs);
    signal(learner.id(), libc::SIGKILL);
    learner.wait().unwrap();
    // Keep its output flowing (a full pipe would block it) while it notices.
    let rest = std::thread::spawn(move || {
        let mut rest = String::new();
        let _ = stdout.read_to_string(&mut rest);
        rest
    });
    let status = wait_within(&mut rollout, WITHIN);
    let rest = rest.join().unwrap();
    let mut err = String::new();
    rollout.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("no progress") && err.contains("the learner's host or the link"), "{err}");
    assert_clean(&run_dir_of(&rest));
    // The learner's host was killed: its stages went with it; `clean` removes its memory.
    crate::clean_dead_runs();
    assert_clean(&only_run_dir(&runs.join("learner")));
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn the_learners_host_whose_rollout_host_dies_fails_the_run_naming_the_silent_stages() {
    let runs = scratch("cross-host-rollout-dies");
    let (learner, mut rollout, _stdout) = split_under_way(&runs);
    signal(rollout.id(), libc::SIGKILL);
    rollout.wait().unwrap();
    let (status, out, err) = finish(learner, WITHIN);
    assert_eq!(status.code(), Some(1), "{out}\n{err}");
    // Every remote stage fell silent at once.
    assert!(err.contains("no progress") && err.contains("`physics`") && err.contains("`p1/physics`"), "{err}");
    assert_clean(&run_dir_of(&out));
    crate::clean_dead_runs();
    assert_clean(&only_run_dir(&runs.join("rollout")));
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_split_run_that_cannot_work_is_refused_with_the_reason() {
    let runs = scratch("cross-host-refused");
    let scenario = two_pipelines(&runs, "");
    let s = scenario.to_str().unwrap();
    let smoke = repo().join("scenarios/smoke.toml");
    let awaiting = runs.join("awaiting.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(&awaiting, text.replace("record = true", "record = true\nawait_episodes = true")).unwrap();
    for (args, says) in [
        (vec!["up", s, "--role", "learner"], "needs --listen or --connect"),
        (vec!["up", s, "--listen", "tcp/127.0.0.1:7447"], "give --role learner or --role rollout"),
        (
            vec!["up", s, "--role", "rollout", "--connect", "tcp/127.0.0.1:7447", "--pipelines", "2"],
            "--pipelines 2: scenario `learn-tiny` has pipelines 0..2",
        ),
        (
            vec!["up", s, "--role", "rollout", "--connect", "tcp/127.0.0.1:7447", "--pipelines", "1,1"],
            "names a pipeline twice",
        ),
        (
            vec!["up", s, "--role", "learner", "--listen", "tcp/127.0.0.1:7447", "--pipelines", "0"],
            "give it with --role rollout",
        ),
        (
            vec!["up", smoke.to_str().unwrap(), "--role", "learner", "--listen", "tcp/127.0.0.1:7447"],
            "has no learning team",
        ),
        (
            vec!["up", awaiting.to_str().unwrap(), "--role", "learner", "--listen", "tcp/127.0.0.1:7447"],
            "sets `[run] await_episodes`",
        ),
        (vec!["up", "--resume", runs.to_str().unwrap(), "--role", "learner"], "does not resume"),
        (vec!["up", s, "--role", "learner", "--listen", "foo"], "--listen `foo` is not a Zenoh endpoint"),
        (
            vec!["up", s, "--role", "rollout", "--connect", "tcp/learner-host"],
            "--connect `tcp/learner-host`: the address `learner-host` is not `host:port`",
        ),
    ] {
        let out = orchestrator(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&runs);
}
