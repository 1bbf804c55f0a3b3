//! The in-process reference of the pipeline tick: the same stages (frame building, every agent's
//! brain, the controller's limits, physics with episode judging, rewards and resets) called in one
//! loop of one thread, no bus. Also counts heap allocations per tick.
//!
//! `cargo bench -p boidspe-benches --bench inprocess -- <scenario.toml> <ticks>` prints
//! `p50_us=… p99_us=… ticks_per_s=… allocs_per_tick=…` for `ticks` ticks after 48 of warm-up.

use std::time::Instant;

use boidspe_controller::limit::limit;
use boidspe_physics::env::Arenas;
use boidspe_physics::episode::{Judge, Rules};
use boidspe_physics::reward::Rewards;
use boidspe_physics::stage::frame_entry;
use boidspe_policy::brains::{AgentBrain, ArenaView};
use boidspe_shared::alloc_count::CountingAllocator;
use boidspe_shared::messages::UavState;
use boidspe_shared::scenario::{CommandKind, Scenario};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

struct Loop {
    arenas: Arenas,
    rules: Rules,
    judges: Vec<Judge>,
    rewards: Rewards,
    uav_rewards: Vec<f32>,
    view: ArenaView,
    brains: Vec<Vec<AgentBrain>>,
    controls: Vec<CommandKind>,
    frame: Vec<UavState>,
    commands: Vec<[f32; 4]>,
}

impl Loop {
    fn new(s: &Scenario) -> Self {
        let arenas = Arenas::new(s).expect("a valid scenario");
        let n = arenas.uavs_per_arena();
        let total = arenas.len() * n;
        let mut rewards = Rewards::new(s);
        for a in 0..arenas.len() {
            rewards.start(a, arenas.arena(a));
        }
        Self {
            rules: Rules::new(s),
            judges: vec![Judge::default(); arenas.len()],
            rewards,
            uav_rewards: vec![0.0; total],
            view: ArenaView::new(s),
            brains: (0..n as u32)
                .map(|agent| {
                    (0..arenas.len() as u32)
                        .map(|a| AgentBrain::new(s, agent, a).expect("the benchmark scenarios are scripted"))
                        .collect()
                })
                .collect(),
            controls: s.uav_teams().map(|t| t.control).collect(),
            frame: vec![UavState::default(); total],
            commands: vec![[0.0; 4]; total],
            arenas,
        }
    }

    fn tick(&mut self) {
        let n = self.arenas.uavs_per_arena();
        for (i, entry) in self.frame.iter_mut().enumerate() {
            *entry = UavState { reward: self.uav_rewards[i], ..frame_entry(&self.arenas, i) };
        }
        for (agent, brains) in self.brains.iter_mut().enumerate() {
            for (a, brain) in brains.iter_mut().enumerate() {
                let slot = a * n + agent;
                self.commands[slot] = brain.act(&self.view, agent, &self.frame[a * n..(a + 1) * n]);
                limit(self.controls[agent], &mut self.commands[slot]);
            }
        }
        self.arenas.step(&self.commands);
        for a in 0..self.arenas.len() {
            let outcome = self.judges[a].observe(&self.rules, self.arenas.arena(a));
            let hold = self.judges[a].hold_progress(&self.rules);
            self.rewards.step(a, self.arenas.arena(a), outcome, hold, &mut self.uav_rewards[a * n..(a + 1) * n]);
            if outcome.is_some() {
                self.arenas.reset(a).expect("reset");
                self.judges[a] = Judge::default();
                self.rewards.start(a, self.arenas.arena(a));
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let (Some(path), Some(ticks)) = (args.first(), args.get(1).and_then(|t| t.parse::<usize>().ok())) else {
        eprintln!("usage: inprocess <scenario.toml> <ticks>");
        std::process::exit(2);
    };
    let scenario = Scenario::load(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut pipeline = Loop::new(&scenario);
    for _ in 0..48 {
        pipeline.tick();
    }
    let mut periods = Vec::with_capacity(ticks);
    let allocations_before = CountingAllocator::allocations();
    let start = Instant::now();
    let mut last = start;
    for _ in 0..ticks {
        pipeline.tick();
        let now = Instant::now();
        periods.push(now.duration_since(last).as_nanos() as u64);
        last = now;
    }
    let elapsed = start.elapsed().as_secs_f64();
    // The periods vector was preallocated; what remains is the stages' own allocations.
    let allocations = CountingAllocator::allocations() - allocations_before;
    periods.sort_unstable();
    let pct = |p: f64| periods[((periods.len() - 1) as f64 * p).round() as usize] as f64 / 1e3;
    println!(
        "p50_us={:.1} p99_us={:.1} ticks_per_s={:.0} allocs_per_tick={:.2}",
        pct(0.5),
        pct(0.99),
        ticks as f64 / elapsed,
        allocations as f64 / ticks as f64
    );
}
