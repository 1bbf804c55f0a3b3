//! The contract every `Algorithm` implementation must meet: it learns a toy task, it is
//! deterministic for a seed, save → load resumes training exactly, and its exported weights are
//! what the policy's flat forward pass expects.

use boidspe_learner::algorithm::{Algorithm, build};
use boidspe_learner::replay::{Batch, Replay, row_len};
use boidspe_shared::actor::{ActorLayout, FlatActor};
use boidspe_shared::scenario::{AlgorithmKind, Learner, Scenario};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LAYOUT: ActorLayout = ActorLayout { obs_dim: 3, hidden: [32, 32], action_dim: 4 };

fn config(kind: AlgorithmKind) -> Learner {
    let name = match kind {
        AlgorithmKind::Ddpg => "ddpg",
        AlgorithmKind::Td3 => "td3",
    };
    let text = format!("[learner]\nalgorithm = \"{name}\"\nactor_lr = 1e-3\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n");
    Scenario::parse(&text, std::path::Path::new("conformance.toml")).unwrap().learner
}

/// The toy task, one step long: the best action for observation o is (o₀, o₁, o₂, 0.5) · 0.8,
/// and the reward is minus the squared distance to it.
fn best(o: &[f32]) -> [f32; 4] {
    [0.8 * o[0], 0.8 * o[1], 0.8 * o[2], 0.4]
}

fn toy_replay(seed: u64, rows: usize) -> Replay {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut replay = Replay::new(rows, 3, 4);
    let mut row = vec![0.0; row_len(3, 4)];
    for _ in 0..rows {
        let o: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let a: [f32; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let r = -best(&o).iter().zip(a).map(|(b, a)| (b - a) * (b - a)).sum::<f32>();
        row[..3].copy_from_slice(&o);
        row[3..7].copy_from_slice(&a);
        row[7] = r;
        row[8..11].copy_from_slice(&o);
        row[11] = 1.0;
        replay.push(&row);
    }
    replay
}

fn train(algo: &mut dyn Algorithm, replay: &Replay, rng: &mut ChaCha8Rng, updates: usize) {
    let mut batch = Batch::with_capacity(64, 3, 4);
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
    probes.chunks(3).zip(acts.chunks(4)).map(|(o, a)| best(o).iter().zip(a).map(|(b, a)| (b - a).abs()).sum::<f32>()).sum::<f32>() / 200.0
}

fn each_kind(check: impl Fn(AlgorithmKind)) {
    for kind in [AlgorithmKind::Ddpg, AlgorithmKind::Td3] {
        check(kind);
    }
}

#[test]
fn it_learns_the_toy_task() {
    each_kind(|kind| {
        let mut algo = build(&config(kind), LAYOUT, 1);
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
            let mut algo = build(&config(kind), LAYOUT, seed);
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
        let mut original = build(&config(kind), LAYOUT, 7);
        let mut sampling = ChaCha8Rng::seed_from_u64(3);
        train(original.as_mut(), &replay, &mut sampling, 25);
        original.save(&dir).unwrap();
        let mut restored = build(&config(kind), LAYOUT, 99);
        restored.load(&dir).unwrap();
        assert_eq!(restored.updates(), 25);
        assert_eq!(weights(restored.as_ref()), weights(original.as_ref()));
        let mut twin_sampling = sampling.clone();
        train(original.as_mut(), &replay, &mut sampling, 5);
        train(restored.as_mut(), &replay, &mut twin_sampling, 5);
        assert_eq!(weights(restored.as_ref()), weights(original.as_ref()), "{kind:?}: training goes on identically");
        let other = ActorLayout { hidden: [16, 16], ..LAYOUT };
        assert!(build(&config(kind), other, 7).load(&dir).is_err(), "{kind:?}: a checkpoint of another layout is refused");
        std::fs::remove_dir_all(&dir).unwrap();
    });
}

#[test]
fn exported_weights_drive_the_flat_forward_pass_alike() {
    each_kind(|kind| {
        let mut algo = build(&config(kind), LAYOUT, 5);
        train(algo.as_mut(), &toy_replay(2, 512), &mut ChaCha8Rng::seed_from_u64(3), 10);
        let w = weights(algo.as_ref());
        assert_eq!(w.len(), LAYOUT.param_count());
        let mut flat = FlatActor::zeros(LAYOUT);
        flat.load(LAYOUT.hash(), &w).unwrap();
        let obs = [0.3, -0.7, 0.9];
        let mut out = [0.0; 4];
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
        let mut algo = build(&config, LAYOUT, 1);
        train(algo.as_mut(), &toy_replay(2, 512), &mut ChaCha8Rng::seed_from_u64(3), 300);
        let probes: Vec<f32> = (0..30).flat_map(|i| [i as f32 / 15.0 - 1.0, 0.5, -0.5]).collect();
        let largest = algo.act(&probes, 30).iter().fold(0.0f32, |m, a| m.max(a.abs()));
        assert!(largest < 0.05, "{kind:?}: |a| up to {largest}");
    });
}
