//! Soft Actor-Critic (Haarnoja et al. 2018, with the automatic temperature of its second paper):
//! twin critics and their targets, a squashed Gaussian actor a = tanh(μ(o) + σ(o)·ε), and the
//! temperature α moved so that the policy's entropy stays near −action_dim.
//!
//! critics: minimise (Q_i(o, a) − y)², y = r + γ (1 − terminated) (min_i Q'_i(o', a') − α log π(a'|o')),
//!          a' ~ π(·|o');
//! actor: minimise α log π(a|o) − min_i Q_i(o, a), a ~ π(·|o) reparameterised;
//! α: minimise −log α · (log π(a|o) + H̄), H̄ = −action_dim, by Adam on log α from α = 1.
//!
//! The policies run the deterministic mean tanh(μ(o)): its layers are the flat actor layout's,
//! so the exported weights are those of any other algorithm; the log σ head stays here.

use std::path::Path;

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::rng::{self, LearnerDraw, Stream};
use boidspe_shared::scenario::Learner;
use burn::module::Module;
use burn::nn::Linear;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::algorithm::{Algorithm, CheckpointError, TrainStats};
use crate::checkpoint::{
    STREAM_KEYS, load_counters, load_module, load_optimizer, save_counters, save_module, save_optimizer,
    stream_counters, stream_from,
};
use crate::config::AlgorithmKind;
use crate::nets::{FINAL_INIT, dense, export, matrix, values};
use crate::replay::Batch;
use crate::training::{BatchTensors, TwinCritic, action_penalty, adam, devices, flown, mse};

/// log σ lies in [LOG_STD_MIN, LOG_STD_MAX] (a tanh rescaled, as CleanRL's SAC does).
const LOG_STD_MIN: f32 = -5.0;
const LOG_STD_MAX: f32 = 2.0;
/// Keeps log(1 − tanh²) finite where the squashing saturates.
const SQUASH_EPSILON: f32 = 1e-6;
/// Adam's learning rate for log α: CleanRL's SAC default (its `q_lr`). At the critics' rate the
/// temperature stays near its start of 1 for thousands of updates, and the entropy term then
/// outweighs the chase test's rewards.
const ALPHA_LR: f64 = 1e-3;

/// The Gaussian actor: the flat layout's three layers give μ, a fourth head log σ.
#[derive(Module, Debug)]
pub struct GaussianActor {
    l1: Linear,
    l2: Linear,
    mean: Linear,
    log_std: Linear,
}

impl GaussianActor {
    fn new(layout: &ActorLayout, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let [(i1, o1), (i2, o2), (i3, o3)] = layout.layers();
        Self {
            l1: dense(rng, i1, o1, None, device),
            l2: dense(rng, i2, o2, None, device),
            mean: dense(rng, i3, o3, Some(FINAL_INIT), device),
            log_std: dense(rng, i3, o3, Some(FINAL_INIT), device),
        }
    }

    fn hidden(&self, obs: Tensor<2>) -> Tensor<2> {
        relu(self.l2.forward(relu(self.l1.forward(obs))))
    }

    /// A reparameterised sample for `noise` ~ N(0, I) and its log-probability `[batch, 1]`.
    fn sample(&self, obs: Tensor<2>, noise: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let h = self.hidden(obs);
        let mean = self.mean.forward(h.clone());
        let log_std = self
            .log_std
            .forward(h)
            .tanh()
            .add_scalar(1.0)
            .mul_scalar(0.5 * (LOG_STD_MAX - LOG_STD_MIN))
            .add_scalar(LOG_STD_MIN);
        let action = mean.add(log_std.clone().exp().mul(noise.clone())).tanh();
        // log N(u; μ, σ) = −ε²/2 − log σ − log √(2π), less the squashing's log-Jacobian.
        let gaussian =
            noise.powi_scalar(2).mul_scalar(-0.5).sub(log_std).sub_scalar(0.5 * (2.0 * std::f32::consts::PI).ln());
        let squash = action.clone().powi_scalar(2).neg().add_scalar(1.0 + SQUASH_EPSILON).log();
        (action, gaussian.sub(squash).sum_dim(1))
    }

    /// The deterministic action tanh(μ(o)).
    fn mean_action(&self, obs: Tensor<2>) -> Tensor<2> {
        self.mean.forward(self.hidden(obs)).tanh()
    }
}

/// Adam on one number (log α), by hand: burn's optimisers step modules.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ScalarAdam {
    value: f64,
    m: f64,
    v: f64,
    steps: u64,
}

impl ScalarAdam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;

    fn step(&mut self, gradient: f64, lr: f64, epsilon: f64) {
        self.steps += 1;
        self.m = Self::BETA1 * self.m + (1.0 - Self::BETA1) * gradient;
        self.v = Self::BETA2 * self.v + (1.0 - Self::BETA2) * gradient * gradient;
        let t = self.steps as i32;
        let (m_hat, v_hat) = (self.m / (1.0 - Self::BETA1.powi(t)), self.v / (1.0 - Self::BETA2.powi(t)));
        self.value -= lr * m_hat / (v_hat.sqrt() + epsilon);
    }
}

pub struct Sac {
    config: Learner,
    layout: ActorLayout,
    train_device: Device,
    plain_device: Device,
    actor: GaussianActor,
    critics: TwinCritic,
    critics_target: TwinCritic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    log_alpha: ScalarAdam,
    target_entropy: f64,
    noise: ChaCha8Rng,
    /// Reused buffer of the samples' noise.
    noise_values: Vec<f32>,
    updates: u64,
}

impl Sac {
    pub fn new(config: &Learner, layout: ActorLayout, seed: u64) -> Self {
        let (train_device, plain_device) = devices();
        let mut init = rng::stream(seed, Stream::Learner, LearnerDraw::Init as u64, 0);
        let actor = GaussianActor::new(&layout, &mut init, &train_device);
        let critics = TwinCritic::new(&layout, &mut init, &train_device);
        Self {
            critics_target: critics.valid(),
            actor,
            critics,
            actor_optimizer: adam(config),
            critic_optimizer: adam(config),
            log_alpha: ScalarAdam { value: 0.0, m: 0.0, v: 0.0, steps: 0 },
            target_entropy: -f64::from(layout.action_dim),
            noise: rng::stream(seed, Stream::Learner, LearnerDraw::TargetNoise as u64, 0),
            noise_values: Vec::new(),
            config: config.clone(),
            layout,
            train_device,
            plain_device,
            updates: 0,
        }
    }

    fn counters(&self) -> [(&'static str, u64); 2] {
        [("algorithm_sac", 1), ("layout", self.layout.hash())]
    }

    /// Standard normal noise for `rows` actions, on `device`.
    fn draw_noise(&mut self, rows: usize, device: &Device) -> Tensor<2> {
        let d = self.layout.action_dim as usize;
        self.noise_values.clear();
        let noise = &mut self.noise;
        self.noise_values.extend((0..rows * d).map(|_| -> f32 { StandardNormal.sample(noise) }));
        matrix(&self.noise_values, rows, d, device)
    }

    fn alpha(&self) -> f32 {
        self.log_alpha.value.exp() as f32
    }
}

impl Algorithm for Sac {
    fn kind(&self) -> AlgorithmKind {
        AlgorithmKind::Sac
    }

    fn layout(&self) -> ActorLayout {
        self.layout
    }

    fn train(&mut self, batch: &Batch) -> TrainStats {
        let t = BatchTensors::new(batch, &self.layout, &self.train_device, &self.plain_device);
        let n = batch.size;
        let alpha = self.alpha();

        let next_noise = self.draw_noise(n, &self.plain_device.clone());
        let (next_action, next_log_prob) = self.actor.valid().sample(t.next_obs.clone(), next_noise);
        let next_action = flown(next_action, self.config.action);
        let q1 = self.critics_target.q1.forward(t.next_obs.clone(), next_action.clone());
        let q2 = self.critics_target.q2.forward(t.next_obs.clone(), next_action);
        let soft_next = q1.min_pair(q2).sub(next_log_prob.mul_scalar(alpha));
        let y = t.target(soft_next, self.config.gamma as f32, &self.train_device);
        let critic_loss = mse(self.critics.q1.forward(t.obs.clone(), t.actions.clone()), y.clone())
            .add(mse(self.critics.q2.forward(t.obs.clone(), t.actions.clone()), y));
        let critic_loss_value = values(critic_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critics);
        self.critics = self.critic_optimizer.step(self.config.critic_lr, self.critics.clone(), grads);

        let noise = self.draw_noise(n, &self.train_device.clone());
        let (action, log_prob) = self.actor.sample(t.obs.clone(), noise);
        let seen = flown(action.clone(), self.config.action);
        let q = self.critics.q1.forward(t.obs.clone(), seen.clone()).min_pair(self.critics.q2.forward(t.obs, seen));
        let log_prob_values = values(log_prob.clone().inner());
        let actor_loss = log_prob.mul_scalar(alpha).sub(q).mean().add(action_penalty(
            action,
            self.config.action_penalty,
            self.config.action,
        ));
        let actor_loss_value = values(actor_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_optimizer.step(self.config.actor_lr, self.actor.clone(), grads);

        // d/d log α of −log α · mean(log π + H̄).
        let mean_log_prob = log_prob_values.iter().map(|&l| f64::from(l)).sum::<f64>() / n as f64;
        self.log_alpha.step(-(mean_log_prob + self.target_entropy), ALPHA_LR, self.config.adam_epsilon);

        self.critics_target = self.critics_target.soft_update(&self.critics, self.config.tau as f32);
        self.updates += 1;
        TrainStats { critic_loss: critic_loss_value, actor_loss: Some(actor_loss_value) }
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn act(&self, obs: &[f32], rows: usize) -> Vec<f32> {
        values(self.actor.valid().mean_action(matrix(obs, rows, self.layout.obs_dim as usize, &self.plain_device)))
    }

    fn export_actor(&self, out: &mut Vec<f32>) {
        let plain = self.actor.valid();
        out.clear();
        for layer in [&plain.l1, &plain.l2, &plain.mean] {
            export(layer, out);
        }
    }

    fn save(&self, dir: &Path) -> Result<(), CheckpointError> {
        save_module(&self.actor, &dir.join("actor.bpk"))?;
        save_module(&self.critics, &dir.join("critics.bpk"))?;
        save_module(&self.critics_target, &dir.join("critics_target.bpk"))?;
        save_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        save_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        let a = self.log_alpha;
        let mut pairs = self.counters().to_vec();
        pairs.extend([
            ("updates", self.updates),
            // log α and its Adam state, as the bits of their f64s.
            ("log_alpha_bits", a.value.to_bits()),
            ("log_alpha_m_bits", a.m.to_bits()),
            ("log_alpha_v_bits", a.v.to_bits()),
            ("log_alpha_steps", a.steps),
        ]);
        // The noise resumes where it was.
        pairs.extend(stream_counters(&self.noise));
        save_counters(&dir.join("algorithm.txt"), &pairs)
    }

    fn load(&mut self, dir: &Path) -> Result<(), CheckpointError> {
        let keys: Vec<&str> = ["updates", "log_alpha_bits", "log_alpha_m_bits", "log_alpha_v_bits", "log_alpha_steps"]
            .into_iter()
            .chain(STREAM_KEYS)
            .collect();
        let restored = load_counters(&dir.join("algorithm.txt"), &self.counters(), &keys)?;
        self.actor = load_module(&self.actor, &dir.join("actor.bpk"))?;
        self.critics = load_module(&self.critics, &dir.join("critics.bpk"))?;
        self.critics_target = load_module(&self.critics_target, &dir.join("critics_target.bpk"))?;
        self.actor_optimizer = load_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        self.critic_optimizer = load_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        self.updates = restored[0];
        self.log_alpha = ScalarAdam {
            value: f64::from_bits(restored[1]),
            m: f64::from_bits(restored[2]),
            v: f64::from_bits(restored[3]),
            steps: restored[4],
        };
        self.noise = stream_from(&restored[5..]);
        Ok(())
    }
}
