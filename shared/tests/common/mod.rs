//! A stage whose input never runs dry (every poll finds a new tick), under an orchestrator's
//! services: what the regression tests of `StageLinks::serve` stop or terminate.

// Each test binary uses a part of it.
#![allow(dead_code)]

use boidspe_shared::bus::{Bus, Outlet, TopicOwner, Topology};
use boidspe_shared::messages::{CONTROL, Control, HEALTH, Health, ProcessSlot};
use boidspe_shared::stage::{Ended, StageLinks};
use iceoryx2::prelude::*;

pub struct FlowingStage {
    /// Orders to the stage.
    pub control: Outlet<local::Service, Control>,
    /// One message per poll of its input, from the first on.
    pub polls: std::sync::mpsc::Receiver<()>,
    /// How `serve` ended.
    pub ended: std::sync::mpsc::Receiver<Result<Ended, String>>,
    _topics: (TopicOwner<local::Service, Control, ()>, TopicOwner<local::Service, Health, ()>),
    _orchestrator: Bus<local::Service>,
}

/// Starts stage `slot` of a run of its own on a thread; it serves until stopped or terminated.
pub fn flowing_stage(name: &str, slot: ProcessSlot) -> FlowingStage {
    let run = format!("{name}-{}", std::process::id());
    let topology = Topology { agents: 1, pipelines: 1 };
    let orchestrator = Bus::<local::Service>::join(&run, "orchestrator", topology, 1).unwrap();
    let topics = (
        orchestrator.create_topic::<Control>(&CONTROL).unwrap(),
        orchestrator.create_topic::<Health>(HEALTH.of(slot.index())).unwrap(),
    );
    let control = orchestrator.outlet::<Control>(&CONTROL).unwrap();
    let (polling, polls) = std::sync::mpsc::channel();
    let (done, ended) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let bus = Bus::<local::Service>::join(&run, &slot.to_string(), topology, 1).unwrap();
        let links = StageLinks::new(&bus, slot, 1_000).unwrap();
        let mut tick = 0;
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
    FlowingStage { control, polls, ended, _topics: topics, _orchestrator: orchestrator }
}
