//! A stage that stops responding is named. In a test binary of its own: two pipelines on iceoryx2
//! local services in one process interfered with each other (their domains did not keep them apart).

use boidspe_orchestrator::conductor::RunFailure;
use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::scenario::Scenario;
use boidspe_tests::{repo, run_in_process_with, scratch};

#[test]
fn a_stage_that_stops_responding_is_named_after_the_stall_timeout() {
    let mut scenario = Scenario::load(&repo().join("scenarios/smoke.toml")).unwrap();
    scenario.run.stall_timeout_s = 1.0;
    let dir = scratch("inproc-hung");
    let failure = run_in_process_with(&scenario, &dir, Some(ProcessSlot::Policy(0))).unwrap_err();
    let RunFailure::Hung { culprits, tick, .. } = &failure else { panic!("{failure}") };
    assert_eq!(*tick, 0);
    // Only the hung stage is silent; the others report that they wait.
    assert!(culprits.starts_with("`policy-0` (the others wait:"), "{failure}");
    for waiting in ["`physics` at tick 0", "`controller` at tick 0", "`policy-1` at tick 0"] {
        assert!(culprits.contains(waiting), "{failure}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
