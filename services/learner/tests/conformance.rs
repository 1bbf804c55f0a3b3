//! The contract every `Algorithm` implementation must meet: it learns a one-step toy task and a
//! multi-step chase with the real action mapping and time-limit truncation, it is deterministic
//! for a seed, save → load resumes training exactly, and its exported weights are what the
//! policy's flat forward pass expects.

use boidspe_learner::algorithm::Algorithm;
use boidspe_learner::build;
use boidspe_learner::config::{AlgorithmConfig, AlgorithmKind};
use boidspe_learner::replay::{Batch, Replay, row_len};
use boidspe_shared::action::cap_outputs;
use boidspe_shared::actor::{ActorLayout, FlatActor};
use boidspe_shared::exploration::Explorer;
use boidspe_shared::scenario::{Learner, Scenario};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LAYOUT: ActorLayout = ActorLayout { obs_dim: 3, hidden: [32, 32], action_dim: 3 };

/// The defaults of `kind`.
fn defaults(kind: AlgorithmKind) -> Learner {
    let name = kind.name();
    let text =
        format!("[learner]\nalgorithm = \"{name}\"\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n");
    Scenario::parse(&text, std::path::Path::new("conformance.toml")).unwrap().learner
}

/// The defaults with a faster actor, for the one-step toy task.
fn config(kind: AlgorithmKind) -> Learner {
    Learner { actor_lr: 1e-3, ..defaults(kind) }
}

/// The toy task, one step long: the best action for observation o is 0.8 · o, and the reward is
/// minus the squared distance to it.
fn best(o: &[f32]) -> [f32; 3] {
    [0.8 * o[0], 0.8 * o[1], 0.8 * o[2]]
}

fn toy_replay(seed: u64, rows: usize) -> Replay {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut replay = Replay::new(rows, 3, 3);
    let mut row = vec![0.0; row_len(3, 3)];
    for _ in 0..rows {
        let o: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let a: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let r = -best(&o).iter().zip(a).map(|(b, a)| (b - a) * (b - a)).sum::<f32>();
        row[..3].copy_from_slice(&o);
        row[3..6].copy_from_slice(&a);
        row[6] = r;
        row[7..10].copy_from_slice(&o);
        // Terminated, not truncated: every row ends its episode.
        row[10] = 1.0;
        row[11] = 0.0;
        replay.push(&row);
    }
    replay
}

fn train(algo: &mut dyn Algorithm, replay: &Replay, rng: &mut ChaCha8Rng, updates: usize) {
    let mut batch = Batch::with_capacity(64, 3, 3);
    for _ in 0..updates {
        replay.sample(rng, 64, &mut batch);
        algo.train(&batch);
    }
}

fn weights(algo: &dyn Algorithm) -> Vec<f32> {
    let mut w = Vec::new();
    algo.export_actor(&mut w);
    w
}

fn action_error(algo: &dyn Algorithm) -> f32 {
    let probes: Vec<f32> = (0..50).flat_map(|i| [(i as f32 / 25.0) - 1.0, 0.5 - (i % 7) as f32 / 7.0, 0.3]).collect();
    let acts = algo.act(&probes, 50);
    probes
        .chunks(3)
        .zip(acts.chunks(3))
        .map(|(o, a)| best(o).iter().zip(a).map(|(b, a)| (b - a).abs()).sum::<f32>())
        .sum::<f32>()
        / 150.0
}

fn each_kind(check: impl Fn(AlgorithmKind)) {
    for kind in AlgorithmKind::ALL {
        check(kind);
    }
}

#[test]
fn it_learns_the_toy_task() {
    each_kind(|kind| {
        let mut algo = build(&config(kind), AlgorithmConfig::defaults(kind), LAYOUT, 1);
        let replay = toy_replay(2, 4096);
        let before = action_error(algo.as_ref());
        train(algo.as_mut(), &replay, &mut ChaCha8Rng::seed_from_u64(3), 2000);
        let after = action_error(algo.as_ref());
        assert!(after < 0.1 && after < before / 3.0, "{kind:?}: mean action error {before} → {after}");
    });
}

#[test]
fn one_seed_gives_one_network() {
    each_kind(|kind| {
        let replay = toy_replay(2, 512);
        let run = |seed: u64| {
            let mut algo = build(&config(kind), AlgorithmConfig::defaults(kind), LAYOUT, seed);
            train(algo.as_mut(), &replay, &mut ChaCha8Rng::seed_from_u64(3), 30);
            weights(algo.as_ref())
        };
        let a = run(7);
        assert_eq!(a, run(7), "{kind:?}: same seed, same weights");
        assert_ne!(a, run(8), "{kind:?}: another seed, other weights");
    });
}

#[test]
fn save_then_load_resumes_training_exactly() {
    each_kind(|kind| {
        let replay = toy_replay(2, 512);
        let dir = std::env::temp_dir().join(format!("boidspe-conformance-{kind:?}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut original = build(&config(kind), AlgorithmConfig::defaults(kind), LAYOUT, 7);
        let mut sampling = ChaCha8Rng::seed_from_u64(3);
        train(original.as_mut(), &replay, &mut sampling, 25);
        original.save(&dir).unwrap();
        let mut restored = build(&config(kind), AlgorithmConfig::defaults(kind), LAYOUT, 99);
        restored.load(&dir).unwrap();
        assert_eq!(restored.updates(), 25);
        assert!(weights(restored.as_ref()) == weights(original.as_ref()), "{kind:?}: the saved weights come back");
        let mut twin_sampling = sampling.clone();
        train(original.as_mut(), &replay, &mut sampling, 5);
        train(restored.as_mut(), &replay, &mut twin_sampling, 5);
        assert!(weights(restored.as_ref()) == weights(original.as_ref()), "{kind:?}: training goes on identically");
        let other = ActorLayout { hidden: [16, 16], ..LAYOUT };
        assert!(
            build(&config(kind), AlgorithmConfig::defaults(kind), other, 7).load(&dir).is_err(),
            "{kind:?}: a checkpoint of another layout is refused"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    });
}

#[test]
fn exported_weights_drive_the_flat_forward_pass_alike() {
    each_kind(|kind| {
        let mut algo = build(&config(kind), AlgorithmConfig::defaults(kind), LAYOUT, 5);
        train(algo.as_mut(), &toy_replay(2, 512), &mut ChaCha8Rng::seed_from_u64(3), 10);
        let w = weights(algo.as_ref());
        assert_eq!(w.len(), LAYOUT.param_count());
        let mut flat = FlatActor::zeros(LAYOUT);
        flat.load(LAYOUT.hash(), &w).unwrap();
        let obs = [0.3, -0.7, 0.9];
        let mut out = [0.0; 3];
        flat.act(&obs, &mut out);
        let reference = algo.act(&obs, 1);
        for (a, b) in out.iter().zip(&reference) {
            assert!((a - b).abs() < 1e-5, "{kind:?}: flat {out:?} vs burn {reference:?}");
        }
    });
}

#[test]
fn an_action_penalty_keeps_the_actions_small() {
    each_kind(|kind| {
        let mut config = config(kind);
        config.action_penalty = 100.0;
        let mut algo = build(&config, AlgorithmConfig::defaults(kind), LAYOUT, 1);
        train(algo.as_mut(), &toy_replay(2, 512), &mut ChaCha8Rng::seed_from_u64(3), 300);
        let probes: Vec<f32> = (0..30).flat_map(|i| [i as f32 / 15.0 - 1.0, 0.5, -0.5]).collect();
        let largest = algo.act(&probes, 30).iter().fold(0.0f32, |m, a| m.max(a.abs()));
        assert!(largest < 0.05, "{kind:?}: |a| up to {largest}");
    });
}

/// A multi-step task with what the pipeline gives a learner: a point mass chases a target in a
/// box, its velocity lagging the command as the airframe's does, its actions turned into
/// velocities by the policy's own mapping ([`flown_action`]), episodes cut off by a time limit
/// (truncated, bootstrapped from the state they ended in) or ended by reaching the target
/// (terminated). A learner that cannot bootstrap, discount or follow its target networks, or an
/// action mapping with a flat spot, does not learn it within the budget.
mod chase {
    use super::*;
    use boidspe_shared::action::{action_velocity, flown_action};
    use boidspe_shared::scenario::ActionSpace;

    pub const OBS: usize = 6;
    pub const HZ: u32 = 10;
    const DT: f64 = 1.0 / HZ as f64;
    /// The airframe's velocity lag (docs/flight-model.md): the share of the gap closed per step.
    const LAG: f64 = DT / (DT + 0.135);
    const HALF: f64 = 0.5;
    const REACH: f64 = 0.1;
    pub const STEPS: u32 = 30;
    const GAIN: f64 = 10.0;
    const BONUS: f64 = 10.0;

    /// The point mass and its target.
    pub struct Chase {
        position: [f64; 3],
        velocity: [f64; 3],
        target: [f64; 3],
        step: u32,
    }

    pub enum Step {
        Going,
        Reached,
        TimeUp,
    }

    impl Chase {
        pub fn new(rng: &mut ChaCha8Rng) -> Self {
            let mut draw = || std::array::from_fn(|_| rng.random_range(-HALF..HALF));
            Self { position: draw(), velocity: [0.0; 3], target: draw(), step: 0 }
        }

        fn distance(&self) -> f64 {
            (0..3).map(|k| (self.target[k] - self.position[k]).powi(2)).sum::<f64>().sqrt()
        }

        /// Where the target is from here, and the own velocity.
        pub fn observe(&self, out: &mut [f32]) {
            for k in 0..3 {
                out[k] = (self.target[k] - self.position[k]) as f32;
                out[3 + k] = self.velocity[k] as f32;
            }
        }

        /// Flies the actor outputs `a` (of `space`) for one step: (reward, how the episode stands).
        pub fn step(&mut self, space: ActionSpace, a: &[f32]) -> (f32, Step) {
            let before = self.distance();
            let command = action_velocity(flown_action(space, a)).to_array();
            for ((v, p), c) in self.velocity.iter_mut().zip(self.position.iter_mut()).zip(command) {
                *v += LAG * (c - *v);
                *p += *v * DT;
            }
            self.step += 1;
            let after = self.distance();
            let reward = GAIN * (before - after);
            if after < REACH {
                ((reward + BONUS) as f32, Step::Reached)
            } else if self.step >= STEPS {
                (reward as f32, Step::TimeUp)
            } else {
                (reward as f32, Step::Going)
            }
        }
    }
}

/// Trains `algo` on the chase for `steps` environment steps, exploring as the policy process does
/// with `config`'s action and exploration: a warm-up of 500 held random actions, then one update
/// per step. Returns the deterministic actor's reach rate over 100 fresh episodes.
fn chase_reach_rate(algo: &mut dyn Algorithm, config: &Learner, seed: u64, steps: usize) -> f64 {
    use chase::{Chase, HZ, OBS, Step};
    let (ad, batch_size, warmup) = (config.action.dim() as usize, 64, 500);
    let space = config.action;
    let mut explorer = Explorer::new(config, f64::from(HZ));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut replay = Replay::new(steps, OBS, ad);
    let mut batch = Batch::with_capacity(batch_size, OBS, ad);
    let mut row = vec![0.0; row_len(OBS, ad)];
    let mut env = Chase::new(&mut rng);
    let mut obs = [0.0f32; OBS];
    env.observe(&mut obs);
    for step in 0..steps {
        let mut a = vec![0.0; ad];
        if step < warmup {
            explorer.warm_up(&mut rng, &mut a);
        } else {
            a = algo.act(&obs, 1);
            explorer.perturb(&mut rng, &mut a);
        }
        let (reward, how) = env.step(space, &a);
        cap_outputs(space, &mut a);
        row[..OBS].copy_from_slice(&obs);
        row[OBS..OBS + ad].copy_from_slice(&a);
        row[OBS + ad] = reward;
        env.observe(&mut row[OBS + ad + 1..2 * OBS + ad + 1]);
        row[2 * OBS + ad + 1] = f32::from(matches!(how, Step::Reached));
        row[2 * OBS + ad + 2] = f32::from(matches!(how, Step::TimeUp));
        replay.push(&row);
        if matches!(how, Step::Going) {
            obs.copy_from_slice(&row[OBS + ad + 1..2 * OBS + ad + 1]);
        } else {
            env = Chase::new(&mut rng);
            env.observe(&mut obs);
            explorer.reset();
        }
        if step >= warmup {
            replay.sample(&mut rng, batch_size, &mut batch);
            algo.train(&batch);
        }
    }
    let mut reached = 0;
    let episodes = 100;
    for _ in 0..episodes {
        let mut env = Chase::new(&mut rng);
        loop {
            env.observe(&mut obs);
            match env.step(space, &algo.act(&obs, 1)).1 {
                Step::Going => {}
                Step::Reached => {
                    reached += 1;
                    break;
                }
                Step::TimeUp => break,
            }
        }
    }
    f64::from(reached) / f64::from(episodes)
}

#[test]
fn it_learns_the_chase_within_its_budget() {
    each_kind(|kind| {
        let config = defaults(kind);
        let layout = ActorLayout { obs_dim: chase::OBS as u32, hidden: [64, 64], action_dim: config.action.dim() };
        let mut algo = build(&config, AlgorithmConfig::defaults(kind), layout, 11);
        let rate = chase_reach_rate(algo.as_mut(), &config, 12, 6000);
        assert!(rate >= 0.9, "{kind:?}: reached the target in {rate} of the episodes");
    });
}
