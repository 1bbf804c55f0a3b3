//! Regression, in a process of its own (the signal reaches the whole test binary): iceoryx2 0.10
//! zeroes a new shared-memory segment (`zero_memory(true)`) by first clearing the last signal it
//! caught, so a SIGINT that reached the orchestrator while it stopped a self-play segment was lost
//! when it created the next segment's lockstep topics, and the run went on to its end (seen in
//! tests/tests/selfplay.rs). Creating a topic must leave a pending signal pending.

use boidspe_shared::bus::{Bus, Topology, domain_prefix, remove_domain};
use boidspe_shared::messages::{COMMAND, CommandHeader, FRAME, FrameHeader, UavState};
use iceoryx2::prelude::ipc;
use iceoryx2_bb_posix::signal::SignalHandler;

#[test]
fn creating_lockstep_topics_keeps_a_pending_sigint() {
    let run = format!("signal-kept-{}", std::process::id());
    let bus = Bus::<ipc::Service>::join(&run, "orchestrator", Topology { agents: 1, pipelines: 1 }, 1).unwrap();
    // Installs iceoryx2's handler, which records the signal instead of dying of it.
    assert!(!SignalHandler::termination_requested());
    // SAFETY: raise takes a plain integer; the signal goes to this thread before raise returns.
    #[allow(unsafe_code)]
    unsafe {
        libc::raise(libc::SIGINT);
    }
    let topics = (
        bus.create_slice_topic::<FrameHeader, UavState>(&FRAME).unwrap(),
        bus.create_slice_topic::<CommandHeader, [f32; 4]>(&COMMAND).unwrap(),
    );
    let kept = SignalHandler::termination_requested();
    drop((topics, bus));
    remove_domain(&domain_prefix(&run));
    assert!(kept, "the SIGINT that came before the topics were created was lost");
}
