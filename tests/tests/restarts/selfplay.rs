//! Self-play through the real processes: the phase machine switches sides at its gates, the
//! frozen side's actor does not change, every switch lands in `phases.csv` and the policy pool,
//! and a stopped run resumes in the phase where it was.

use boidspe_tests::{
    assert_clean, assert_every_episode_once, orchestrator, repo, run_dir, run_dir_of, scratch, signal, up_until,
};

const TINY: &str = "tests/fixtures/self-play-tiny.toml";

/// `phases.csv` as rows of fields.
fn phases(dir: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("phases.csv")).unwrap();
    text.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn a_self_play_run_switches_sides_at_its_gates_and_resumes_in_its_phase() {
    let runs = scratch("self-play");
    // Stopped in the fourth phase: each side passed a gate, and the pursuers learn again.
    let (mut child, mut stdout, mut seen) =
        up_until(&repo().join(TINY), &runs, "phase 3 evader-escape passed its gate");
    signal(child.id(), libc::SIGINT);
    std::io::Read::read_to_string(&mut stdout, &mut seen).unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130), "{seen}");
    assert!(seen.contains("phase 1 evader-to-goal passed its gate"), "{seen}");
    let dir = run_dir_of(&seen);
    let before = phases(&dir);
    let names: Vec<(&str, &str, &str)> = before.iter().map(|r| (r[1].as_str(), r[2].as_str(), r[8].as_str())).collect();
    assert_eq!(
        names,
        vec![
            ("evader-to-goal", "evader", "gate"),
            ("pursuer-capture", "pursuer", "gate"),
            ("evader-escape", "evader", "gate"),
            ("pursuer-capture", "pursuer", "")
        ],
        "{before:?}"
    );
    // The pool holds each phase's actors (the pursuers have none before they first learn); the
    // side that was frozen came out of its phase as it went in, the side that learned did not.
    let pool = dir.join("pool");
    let read = |name: &str| std::fs::read(pool.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(read("2-pursuer-capture-evader.weights"), read("1-evader-to-goal-evader.weights"), "the frozen evader");
    assert_eq!(
        read("3-evader-escape-pursuer.weights"),
        read("2-pursuer-capture-pursuer.weights"),
        "the frozen pursuer"
    );
    assert_ne!(
        read("3-evader-escape-evader.weights"),
        read("2-pursuer-capture-evader.weights"),
        "the evader learned in phase 3"
    );
    assert_eq!(read("evader.weights"), read("3-evader-escape-evader.weights"), "the pool's latest");
    let pool_table = std::fs::read_to_string(pool.join("pool.csv")).unwrap();
    assert_eq!(pool_table.lines().count(), 1 + 1 + 2 + 2, "{pool_table}");
    assert!(pool_table.contains(",pursuer-capture,evader,false,"), "{pool_table}");

    let out = orchestrator(&["up", "--resume", dir.to_str().unwrap()]);
    let resumed = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{resumed}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(
        resumed.contains("self-play phase 4 pursuer-capture"),
        "it resumes in the phase where it stopped:\n{resumed}"
    );
    assert!(resumed.contains("ends the run: the step budget is spent"), "{resumed}");
    assert!(resumed.contains("# Evaluation: self-play-tiny"), "{resumed}");
    assert_eq!(run_dir(&out), dir);

    // The replayed machine agrees with the one that ran: the finished phases are as they were.
    let after = phases(&dir);
    assert_eq!(after[..3], before[..3]);
    let last = after.last().unwrap();
    assert_eq!(last[1], "done", "{after:?}");
    let episodes: u64 = after.iter().map(|r| r[5].parse::<u64>().unwrap()).sum();
    let steps: u64 = after.iter().map(|r| r[6].parse::<u64>().unwrap()).sum();
    assert!(steps >= 300_000 && last[4].parse::<u64>().unwrap() == steps, "{after:?}");
    assert_every_episode_once(&dir, episodes as usize);
    // Each side's learner went on from its checkpoint when it learned again.
    let log = std::fs::read_to_string(dir.join("stages.log")).unwrap();
    for role in ["evader", "pursuer"] {
        assert!(
            log.lines().any(|l| l.contains("resumed from the checkpoint") && l.contains(&format!("role=\"{role}\""))),
            "{role}:\n{log}"
        );
    }
    assert_clean(&dir);
    let again = orchestrator(&["up", "--resume", dir.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2), "a spent budget has nothing to resume");
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("is complete: self-play spent"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let _ = std::fs::remove_dir_all(&runs);
}
