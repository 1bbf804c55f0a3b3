//! Scale on one machine: several rollout pipelines (`[scale] pipelines`) feed one learner. Every
//! tick of every arena of every pipeline reaches it, the same seed gives the same weights, a
//! killed process of the second pipeline restarts the run, and training with two pipelines does
//! no worse than with one.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use boidspe_tests::{
    assert_clean, assert_every_episode_once, orchestrator, repo, run_dir, run_dir_of, scratch, signal, up_until,
};

/// The tiny training scenario with one arena in each of two pipelines, `episodes` episodes.
fn two_pipelines(runs: &Path, episodes: usize, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("tests/fixtures/learn-tiny.toml"))
        .unwrap()
        .replace("episodes = 6", &format!("episodes = {episodes}"))
        .replace("count = 2", "count = 1")
        .replace("record = false", "record = true");
    let path = runs.join(format!("two-pipelines-{episodes}.toml"));
    std::fs::write(&path, format!("{text}\n[scale]\npipelines = 2\n{extra}")).unwrap();
    path
}

fn train(scenario: &Path, runs: &Path) -> PathBuf {
    let out = orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "exit {:?}\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    run_dir(&out)
}

/// `inputs.csv` as (pipeline, ticks, transitions) per row.
fn inputs(dir: &Path) -> Vec<(u32, u64, u64)> {
    let text = std::fs::read_to_string(dir.join("inputs.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].parse().unwrap(), f[4].parse().unwrap(), f[5].parse().unwrap())
        })
        .collect()
}

/// The arena column of a recording.
fn recorded_arenas(file: &Path) -> std::collections::BTreeSet<u32> {
    let text = std::fs::read_to_string(file).unwrap();
    text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect()
}

#[test]
fn two_pipelines_feed_one_learner_every_tick_of_every_arena_and_a_seed_gives_one_result() {
    let runs = scratch("scale-two");
    let scenario = two_pipelines(&runs, 7, "");
    let (a, b) = (train(&scenario, &runs), train(&scenario, &runs));
    for file in ["pursuer.weights", "learning.csv", "inputs.csv"] {
        assert!(
            std::fs::read(a.join(file)).unwrap() == std::fs::read(b.join(file)).unwrap(),
            "{file} differs between two runs of one seed"
        );
    }
    // The pipelines' episodes interleave as they arrive; each is the same.
    let sorted = |dir: &Path| {
        let mut rows: Vec<String> =
            std::fs::read_to_string(dir.join("episodes.csv")).unwrap().lines().map(String::from).collect();
        rows.sort();
        rows
    };
    assert_eq!(sorted(&a), sorted(&b));
    let rows = inputs(&a);
    assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), [0, 1], "one input per pipeline: {rows:?}");
    for (pipeline, ticks, transitions) in rows {
        // One transition per tick of its one arena, from its second tick on.
        assert!(ticks > 1 && transitions == ticks - 1, "pipeline {pipeline}: {ticks} ticks, {transitions} transitions");
    }
    // Pipeline 0 plays 4 of the 7 episodes in global arena 0, pipeline 1 the other 3 in arena 1.
    assert_every_episode_once(&a, 7);
    let table = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let in_arena = |arena: &str| table.lines().skip(1).filter(|l| l.split(',').next() == Some(arena)).count();
    assert_eq!((in_arena("0"), in_arena("1")), (4, 3), "{table}");
    assert_eq!(recorded_arenas(&a.join("trajectory.csv")), [0].into());
    assert_eq!(recorded_arenas(&a.join("trajectory.p1.csv")), [1].into());
    assert!(a.join("plots/arena1-episode0.png").is_file(), "the second pipeline's episodes are plotted too");
    assert_clean(&a);
    assert_clean(&b);
    let _ = std::fs::remove_dir_all(&runs);
}

/// The pid of the orchestrator's child `comm` of pipeline `pipeline`.
fn stage_of_pipeline(parent: u32, comm: &str, pipeline: u32) -> Option<u32> {
    let flag = format!("--pipeline\0{pipeline}\0");
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        let (name, rest) = stat.split_once(") ")?;
        let ppid: u32 = rest.split_whitespace().nth(1)?.parse().ok()?;
        let cmdline = String::from_utf8_lossy(&std::fs::read(format!("/proc/{pid}/cmdline")).ok()?).into_owned();
        (ppid == parent && name.ends_with(&format!("({comm}")) && cmdline.contains(&flag)).then_some(pid)
    })
}

#[test]
fn the_second_pipelines_physics_killed_restarts_the_run_which_completes_with_every_episode_once() {
    const EPISODES: usize = 30;
    let runs = scratch("scale-restart");
    let scenario = two_pipelines(&runs, EPISODES, "\n[restart]\nphysics = \"on-failure\"\nlimit = 1\n");
    let (mut child, mut stdout, mut seen) = up_until(&scenario, &runs, &format!("episode 6/{EPISODES} "));
    let deadline = Instant::now() + Duration::from_secs(10);
    let pid = loop {
        if let Some(pid) = stage_of_pipeline(child.id(), "physics", 1) {
            break pid;
        }
        assert!(Instant::now() < deadline, "no physics of pipeline 1");
        std::thread::sleep(Duration::from_millis(5));
    };
    signal(pid, libc::SIGKILL);
    stdout.read_to_string(&mut seen).unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(0), "{seen}\n{stderr}");
    assert!(stderr.contains("restart 1 of 1: process `p1/physics` was killed by signal 9"), "{stderr}");
    let dir = run_dir_of(&seen);
    assert_every_episode_once(&dir, EPISODES);
    let segments: Vec<u32> = std::fs::read_to_string(dir.join("inputs.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l[..1].parse().unwrap())
        .collect();
    assert!(segments.ends_with(&[1, 1]), "the restarted segment's learner served both pipelines: {segments:?}");
    assert_clean(&dir);
    let _ = std::fs::remove_dir_all(&runs);
}

/// Mean pursuer return of each quarter of the run's training episodes, in the order they ended.
fn quarter_returns(dir: &Path) -> [f64; 4] {
    let table = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let returns: Vec<f64> = table.lines().skip(1).map(|l| l.split(',').nth(10).unwrap().parse().unwrap()).collect();
    let q = returns.len() / 4;
    std::array::from_fn(|i| returns[i * q..(i + 1) * q].iter().sum::<f64>() / q as f64)
}

#[test]
fn two_pipelines_train_no_worse_than_one() {
    let runs = scratch("scale-converge");
    let one = repo().join("tests/fixtures/scale-converge.toml");
    let text = std::fs::read_to_string(&one).unwrap().replace("count = 4", "count = 2");
    let two = runs.join("scale-converge-two.toml");
    std::fs::write(&two, format!("{text}\n[scale]\npipelines = 2\n")).unwrap();
    let (a, b) = (train(&one, &runs), train(&two, &runs));
    let (qa, qb) = (quarter_returns(&a), quarter_returns(&b));
    for q in [qa, qb] {
        assert!(q[3] > q[0] + 5.0, "the pursuer learns: mean return per quarter {q:?}");
    }
    assert!(qb[3] >= qa[3] - 0.1 * qa[3].abs(), "two pipelines' last quarter {qb:?}, one pipeline's {qa:?}");
    assert_eq!(inputs(&b).iter().map(|r| r.0).collect::<Vec<_>>(), [0, 1]);
    let _ = std::fs::remove_dir_all(&runs);
}
