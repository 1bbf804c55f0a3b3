//! The learner and the actor: updates/s of DDPG, TD3 and SAC at the default network and batch
//! (1v1 observation, actor 28 → 64 → 64 → 3, critics 31 → 64 → 64 → 1, batch 256), and the
//! latency of one observation through the actor, the policy's flat f32 forward pass against burn
//! (Flex). `--hidden N` and `--batch B` measure the updates at other sizes.
//!
//! Method: a replay buffer of 10,000 random rows; 20 warm-up updates, then `updates` timed
//! together. Inference: 200 warm-up calls, then each of `calls` timed on its own, back to back
//! (warm caches; the policy at 48 Hz sees colder ones). Prints one line of `key=value`.
//! `cargo bench -p boidspe-benches --bench learner [-- --quick]`.

use std::time::Instant;

use boidspe_learner::algorithm::Algorithm;
use boidspe_learner::build;
use boidspe_learner::config::AlgorithmConfig;
use boidspe_learner::replay::{Batch, Replay, row_len};
use boidspe_shared::actor::{ActorLayout, FlatActor};
use boidspe_shared::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 1v1 scenario of `algorithm`, with `extra` lines in its `[learner]` table, and the
/// algorithm with its keys.
fn scenario(algorithm: &str, extra: &str) -> (Scenario, AlgorithmConfig) {
    let text = format!(
        "[learner]\nalgorithm = \"{algorithm}\"\n{extra}\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\n"
    );
    let file = std::path::Path::new("bench.toml");
    let s = Scenario::parse(&text, file).expect("a valid scenario");
    let algorithm = AlgorithmConfig::of(&s.learner, &text, file).expect("a known algorithm");
    (s, algorithm)
}

fn updates_per_s(algorithm: &str, extra: &str, updates: usize) -> f64 {
    let (s, algorithm) = scenario(algorithm, extra);
    let size = s.learner.batch_size as usize;
    let layout = ActorLayout::of_scenario(&s);
    let (od, ad) = (layout.obs_dim as usize, layout.action_dim as usize);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut replay = Replay::new(10_000, od, ad);
    let mut row = vec![0.0; row_len(od, ad)];
    for _ in 0..10_000 {
        row.iter_mut().for_each(|v| *v = rng.random_range(-1.0..1.0));
        replay.push(&row);
    }
    let mut algo = build(&s.learner, algorithm, layout, 1);
    let mut batch = Batch::with_capacity(size, od, ad);
    let mut step = |algo: &mut Box<dyn Algorithm>| {
        replay.sample(&mut rng, size, &mut batch);
        algo.train(&batch);
    };
    for _ in 0..20 {
        step(&mut algo);
    }
    let began = Instant::now();
    for _ in 0..updates {
        step(&mut algo);
    }
    updates as f64 / began.elapsed().as_secs_f64()
}

fn percentiles(mut ns: Vec<u64>) -> (f64, f64) {
    ns.sort_unstable();
    let at = |p: f64| ns[((ns.len() - 1) as f64 * p).round() as usize] as f64 / 1e3;
    (at(0.5), at(0.99))
}

fn inference(calls: usize) -> [(f64, f64); 2] {
    let (s, algorithm) = scenario("ddpg", "");
    let layout = ActorLayout::of_scenario(&s);
    let algo = build(&s.learner, algorithm, layout, 1);
    let mut weights = Vec::new();
    algo.export_actor(&mut weights);
    let mut flat = FlatActor::zeros(layout);
    flat.load(layout.hash(), &weights).expect("exported weights fit");
    let obs: Vec<f32> = (0..layout.obs_dim).map(|i| (i as f32 * 0.37).sin()).collect();
    let mut out = vec![0.0; layout.action_dim as usize];
    let time = |f: &mut dyn FnMut()| {
        for _ in 0..200 {
            f();
        }
        percentiles(
            (0..calls)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_nanos() as u64
                })
                .collect(),
        )
    };
    let flat_times = time(&mut || flat.act(std::hint::black_box(&obs), &mut out));
    let burn_times = time(&mut || {
        std::hint::black_box(algo.act(std::hint::black_box(&obs), 1));
    });
    [flat_times, burn_times]
}

/// The value after `flag` on the command line.
fn option(flag: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (updates, calls) = if quick { (10, 500) } else { (500, 20_000) };
    let mut extra = String::new();
    if let Some(h) = option("--hidden") {
        extra += &format!("hidden = [{h}, {h}]\n");
    }
    if let Some(b) = option("--batch") {
        extra += &format!("batch_size = {b}\n");
    }
    let ddpg = updates_per_s("ddpg", &extra, updates);
    let td3 = updates_per_s("td3", &extra, updates);
    let sac = updates_per_s("sac", &extra, updates);
    let [(f50, f99), (b50, b99)] = inference(calls);
    println!(
        "ddpg_updates_per_s={ddpg:.1} td3_updates_per_s={td3:.1} sac_updates_per_s={sac:.1} inference_flat_p50_us={f50:.2} inference_flat_p99_us={f99:.2} inference_burn_p50_us={b50:.2} inference_burn_p99_us={b99:.2}"
    );
}
