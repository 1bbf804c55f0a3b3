//! Regression: the stop message was looked at only once a stage's input polls ran dry, so a tick
//! that kept flowing (the next input always there within the polls) never stopped; nor did
//! SIGTERM, seen at the same place. A self-play phase switch, which stops a run mid-tick, met it on
//! a loaded machine: every stage of a 4v1 run was killed by the ladder's SIGKILL.

mod common;

use boidspe_shared::messages::{Control, ControlCommand, ProcessSlot};
use boidspe_shared::stage::Ended;

#[test]
fn a_stage_whose_input_never_runs_dry_stops_on_the_stop_message() {
    let stage = common::flowing_stage("stage-flowing", ProcessSlot::Physics);
    stage.polls.recv().unwrap();
    stage.control.send(Control { command: ControlCommand::Stop as u32 }).unwrap();
    let result =
        stage.ended.recv_timeout(std::time::Duration::from_secs(10)).expect("the stage did not stop within 10 s");
    assert_eq!(result, Ok(Ended::Stopped));
}
