//! Regression, in a process of its own (the signal reaches the whole test binary): a stage whose
//! input never ran dry never reached the WaitSet, the only place iceoryx2's SIGTERM handler was
//! installed and read, so SIGTERM killed it by the default action before it could write its
//! checkpoint (seen: the learner of a run whose orchestrator was killed left its replay buffer
//! unclosed). It must end `serve` as terminated.

use boidspe_shared::bus::{Bus, Topology};
use boidspe_shared::messages::{CONTROL, Control, HEALTH, Health, ProcessSlot};
use boidspe_shared::stage::{Ended, StageLinks};
use iceoryx2::prelude::*;

#[test]
fn sigterm_ends_a_stage_whose_input_never_runs_dry_as_terminated() {
    let run = format!("stage-sigterm-{}", std::process::id());
    let topology = Topology { agents: 1, pipelines: 1 };
    let orchestrator = Bus::<local::Service>::join(&run, "orchestrator", topology, 1).unwrap();
    let _control = orchestrator.create_topic::<Control>(&CONTROL).unwrap();
    let _health = orchestrator.create_topic::<Health>(HEALTH.of(ProcessSlot::Learner.index())).unwrap();
    let (polling, polls) = std::sync::mpsc::channel();
    let (done, ended) = std::sync::mpsc::channel();
    let stage_run = run.clone();
    std::thread::spawn(move || {
        let bus = Bus::<local::Service>::join(&stage_run, "learner", topology, 1).unwrap();
        let links = StageLinks::new(&bus, ProcessSlot::Learner, 1_000).unwrap();
        let mut tick = 0;
        // Every poll finds a new tick.
        let result = links.serve(
            &bus,
            &[],
            || {
                tick += 1;
                let _ = polling.send(());
                Ok(tick)
            },
            || Ok(()),
        );
        let _ = done.send(result.map_err(|e| e.to_string()));
    });
    polls.recv().unwrap();
    // SAFETY: kill takes plain integers; the signal goes to this test process.
    #[allow(unsafe_code)]
    unsafe {
        libc::kill(libc::getpid(), libc::SIGTERM);
    }
    let result = ended.recv_timeout(std::time::Duration::from_secs(10)).expect("the stage did not end within 10 s");
    assert_eq!(result, Ok(Ended::Terminated));
}
