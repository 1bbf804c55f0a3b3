//! Regression, in a process of its own (the signal reaches the whole test binary): a stage whose
//! input never ran dry never reached the WaitSet, the only place iceoryx2's SIGTERM handler was
//! installed and read, so SIGTERM killed it by the default action before it could write its
//! checkpoint (seen: the learner of a run whose orchestrator was killed left its replay buffer
//! unclosed). It must end `serve` as terminated.

mod common;

use boidspe_shared::messages::ProcessSlot;
use boidspe_shared::stage::Ended;

#[test]
fn sigterm_ends_a_stage_whose_input_never_runs_dry_as_terminated() {
    let stage = common::flowing_stage("stage-sigterm", ProcessSlot::Learner);
    stage.polls.recv().unwrap();
    // SAFETY: kill takes plain integers; the signal goes to this test process.
    #[allow(unsafe_code)]
    unsafe {
        libc::kill(libc::getpid(), libc::SIGTERM);
    }
    let result =
        stage.ended.recv_timeout(std::time::Duration::from_secs(10)).expect("the stage did not end within 10 s");
    assert_eq!(result, Ok(Ended::Terminated));
}
