//! The whole pipeline in one process (iceoryx2 local services, a thread per stage): the smoke
//! scenario's episodes are the golden ones, and they match what the real processes produce.

use boidspe_shared::messages::Outcome;
use boidspe_shared::scenario::Scenario;
use boidspe_tests::{repo, run_in_process, scratch};

#[test]
fn the_smoke_scenario_gives_its_golden_outcomes_in_one_process() {
    let scenario = Scenario::load(&repo().join("scenarios/smoke.toml")).unwrap();
    let dir = scratch("inproc-smoke");
    let episodes = run_in_process(&scenario, &dir).unwrap();
    let summary: Vec<(u32, u32, u32)> = episodes.iter().map(|e| (e.episode, e.outcome, e.ticks)).collect();
    let (capture, timeout) = (Outcome::Capture as u32, Outcome::Timeout as u32);
    assert_eq!(summary, [(0, capture, 387), (1, timeout, 480), (2, timeout, 480)]);
    assert_eq!(episodes.iter().map(|e| e.last).collect::<Vec<_>>(), [0, 0, 1]);
    let rows: Vec<String> = episodes.iter().map(|e| boidspe_orchestrator::run::episode_row(e, 48)).collect();
    let golden = std::fs::read_to_string(repo().join("tests/golden/smoke-episodes.csv")).unwrap();
    assert_eq!(golden.lines().skip(1).collect::<Vec<_>>(), rows);
    std::fs::remove_dir_all(dir).unwrap();
}
