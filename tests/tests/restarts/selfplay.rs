//! Self-play through the real processes: the phase machine switches sides at its gates, the
//! frozen side's actor does not change, every switch lands in `phases.csv` and the policy pool,
//! and a stopped run resumes in the phase where it was.

use std::process::{Command, Stdio};

use boidspe_tests::{
    assert_clean, assert_every_episode_once, binary, orchestrator, repo, run_dir, run_dir_of, scratch, signal, up_until,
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

/// Every file of a run that its seed decides: the tables, the pool, the final actors and the
/// learners' replay buffers.
fn seeded_files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut names =
        vec!["phases.csv".to_string(), "episodes.csv".into(), "pursuer.weights".into(), "evader.weights".into()];
    for sub in ["pool", "checkpoint"] {
        let mut found: Vec<String> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .flatten()
            .filter(|e| e.path().is_file())
            .map(|e| format!("{sub}/{}", e.file_name().to_string_lossy()))
            .collect();
        found.sort();
        names.extend(found);
    }
    names.into_iter().map(|n| (n.clone(), std::fs::read(dir.join(&n)).unwrap_or_else(|e| panic!("{n}: {e}")))).collect()
}

#[test]
fn one_seed_gives_the_same_self_play_run_phase_by_phase() {
    let runs = scratch("self-play-twice");
    let scenario = runs.join("tiny.toml");
    let text = std::fs::read_to_string(repo().join(TINY)).unwrap();
    // The frozen side drawn from the pool too, by the learner's win rates against its snapshots.
    let short = text
        .replace("steps = 300000", "steps = 30000")
        .replace("record = false", "record = true")
        .replace("window = 4", "window = 4\nopponent = \"prioritized\"\nopponent_window = 2");
    assert_ne!(short, text);
    std::fs::write(&scenario, short).unwrap();
    let dirs: Vec<std::path::PathBuf> = ["first", "second"]
        .iter()
        .map(|name| {
            let out =
                orchestrator(&["up", scenario.to_str().unwrap(), "--runs-dir", runs.join(name).to_str().unwrap()]);
            let printed = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            assert!(printed.contains("phase 2 pursuer-capture: the frozen evader plays E1 (of E1 0."), "{printed}");
            run_dir(&out)
        })
        .collect();
    let gated: Vec<Vec<String>> = phases(&dirs[0]).into_iter().filter(|r| r[8] == "gate").collect();
    assert!(!gated.is_empty(), "the test needs a phase switch: {gated:?}");
    let opponents = std::fs::read_to_string(dirs[0].join("pool/opponents.csv")).unwrap();
    assert!(opponents.contains("\n2,evader,E1,1-evader-to-goal-evader.weights,\"E1 0."), "{opponents}");
    // Each switch took effect at the tick its gating episode ended: the segment's last recorded
    // tick is that episode's last.
    let episodes: Vec<Vec<String>> = std::fs::read_to_string(dirs[0].join("episodes.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let trajectory = std::fs::read_to_string(dirs[0].join("trajectory.csv")).unwrap();
    let mut segments: Vec<Vec<[u64; 3]>> = vec![Vec::new()];
    for row in trajectory.lines().skip(1) {
        let f: Vec<u64> = row.split(',').take(3).map(|v| v.parse().unwrap()).collect();
        if segments.last().unwrap().last().is_some_and(|last| f[0] < last[0]) {
            segments.push(Vec::new());
        }
        segments.last_mut().unwrap().push([f[0], f[1], f[2]]);
    }
    for (phase, segment) in gated.iter().zip(&segments) {
        let gating = phase[3].parse::<usize>().unwrap() + phase[5].parse::<usize>().unwrap() - 1;
        let (arena, episode): (u64, u64) = (episodes[gating][0].parse().unwrap(), episodes[gating][1].parse().unwrap());
        let ended = segment.iter().filter(|r| r[1] == arena && r[2] == episode).map(|r| r[0]).max().unwrap();
        assert_eq!(
            segment.last().unwrap()[0],
            ended,
            "phase {}: the segment went on past its gating episode",
            phase[0]
        );
    }
    for ((name, first), (_, second)) in seeded_files(&dirs[0]).iter().zip(seeded_files(&dirs[1])) {
        assert!(*first == second, "{name} differs between two runs of one seed");
    }
    assert_eq!(seeded_files(&dirs[0]).len(), seeded_files(&dirs[1]).len());

    // The cross-play table of its pool: the evaders of phases 1 and 3, the pursuers of 2 and 4.
    let out = orchestrator(&["crossplay", dirs[0].to_str().unwrap(), "--episodes", "3"]);
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{printed}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(printed.contains("| | E1 | E3 | rating |"), "{printed}");
    let table = dirs[0].join("crossplay");
    let csv = std::fs::read_to_string(table.join("crossplay.csv")).unwrap();
    assert!(
        csv.starts_with("pursuer,pursuer_phase,evader,evader_phase,episodes,captures,reached\nP2,2,E1,1,3,"),
        "{csv}"
    );
    assert_eq!(std::fs::read_to_string(table.join("ratings.csv")).unwrap().lines().count(), 1 + 4);
    assert!(std::fs::metadata(table.join("crossplay.png")).unwrap().len() > 1000);
    assert_clean(&table.join("pairs/P2-E1"));
    let spread = orchestrator(&["crossplay", dirs[0].to_str().unwrap(), "--episodes", "1", "--spread", "1"]);
    assert!(
        String::from_utf8_lossy(&spread.stdout).contains("| | E3 | rating |\n|---|---:|---:|\n| P4 |"),
        "the last of each"
    );
    // `orchestrator crossplay … | head -1`: a reader that has gone does not make it panic.
    let mut closed = Command::new(binary("orchestrator"))
        .args(["crossplay", dirs[0].to_str().unwrap(), "--episodes", "1", "--spread", "1"])
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(closed.stdout.take());
    let closed = closed.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&closed.stderr);
    // Its tables are files; what it could not print is dropped.
    assert!(closed.status.success() && !stderr.contains("panicked"), "{:?}: {stderr}", closed.status);
    assert_clean(&table.join("pairs/P4-E3"));
    let both = orchestrator(&["crossplay", dirs[0].to_str().unwrap(), "--last", "1", "--spread", "2"]);
    assert_eq!(both.status.code(), Some(2), "--last and --spread exclude each other");
    let refused = orchestrator(&["crossplay", runs.to_str().unwrap()]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not a run directory"));
    let _ = std::fs::remove_dir_all(&runs);
}
