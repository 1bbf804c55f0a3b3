//! TD3 (Fujimoto et al. 2018), the second implementation behind the seam: twin critics and the
//! smaller of their targets, target policy smoothing (clipped Gaussian noise on μ'(o')), and
//! actor and target updates delayed to every `policy_delay` critic updates.

use std::path::Path;

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::rng::{self, LearnerDraw, Stream};
use boidspe_shared::scenario::Learner;
use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::algorithm::{Algorithm, CheckpointError, TrainStats};
use crate::checkpoint::{
    STREAM_KEYS, load_counters, load_module, load_optimizer, save_counters, save_module, save_optimizer,
    stream_counters, stream_from,
};
use crate::config::{AlgorithmKind, Td3Keys};
use crate::nets::{Actor, matrix, values};
use crate::replay::Batch;
use crate::training::{BatchTensors, TwinCritic, action_penalty, adam, devices, flown, mse};

pub struct Td3 {
    config: Learner,
    keys: Td3Keys,
    layout: ActorLayout,
    train_device: Device,
    plain_device: Device,
    actor: Actor,
    critics: TwinCritic,
    actor_target: Actor,
    critics_target: TwinCritic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    noise: ChaCha8Rng,
    /// Reused buffer of smoothing noise.
    noise_values: Vec<f32>,
    updates: u64,
}

impl Td3 {
    pub fn new(config: &Learner, keys: Td3Keys, layout: ActorLayout, seed: u64) -> Self {
        let (train_device, plain_device) = devices();
        let mut init = rng::stream(seed, Stream::Learner, LearnerDraw::Init as u64, 0);
        let actor = Actor::new(&layout, &mut init, &train_device);
        let critics = TwinCritic::new(&layout, &mut init, &train_device);
        Self {
            actor_target: actor.valid(),
            critics_target: critics.valid(),
            actor,
            critics,
            actor_optimizer: adam(config),
            critic_optimizer: adam(config),
            noise: rng::stream(seed, Stream::Learner, LearnerDraw::TargetNoise as u64, 0),
            noise_values: Vec::new(),
            config: config.clone(),
            keys,
            layout,
            train_device,
            plain_device,
            updates: 0,
        }
    }

    fn counters(&self) -> [(&'static str, u64); 2] {
        [("algorithm_td3", 1), ("layout", self.layout.hash())]
    }

    /// μ'(o') plus clipped smoothing noise, clipped to [−1, 1], as flown.
    fn smoothed_target_action(&mut self, next_obs: Tensor<2>) -> Tensor<2> {
        let action = self.actor_target.forward(next_obs);
        let [n, d] = action.dims();
        let clip = self.keys.target_noise_clip as f32;
        let normal = Normal::new(0.0, self.keys.target_noise as f32).expect("a validated σ");
        self.noise_values.clear();
        self.noise_values.extend((0..n * d).map(|_| normal.sample(&mut self.noise).clamp(-clip, clip)));
        flown(action.add(matrix(&self.noise_values, n, d, &self.plain_device)).clamp(-1.0, 1.0), self.config.action)
    }
}

impl Algorithm for Td3 {
    fn kind(&self) -> AlgorithmKind {
        AlgorithmKind::Td3
    }

    fn layout(&self) -> ActorLayout {
        self.layout
    }

    fn train(&mut self, batch: &Batch) -> TrainStats {
        let t = BatchTensors::new(batch, &self.layout, &self.train_device, &self.plain_device);
        let next_action = self.smoothed_target_action(t.next_obs.clone());
        let q1 = self.critics_target.q1.forward(t.next_obs.clone(), next_action.clone());
        let q2 = self.critics_target.q2.forward(t.next_obs.clone(), next_action);
        let y = t.target(q1.min_pair(q2), self.config.gamma as f32, &self.train_device);

        let critic_loss = mse(self.critics.q1.forward(t.obs.clone(), t.actions.clone()), y.clone())
            .add(mse(self.critics.q2.forward(t.obs.clone(), t.actions.clone()), y));
        let critic_loss_value = values(critic_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critics);
        self.critics = self.critic_optimizer.step(self.config.critic_lr, self.critics.clone(), grads);
        self.updates += 1;

        if !self.updates.is_multiple_of(u64::from(self.keys.policy_delay)) {
            return TrainStats { critic_loss: critic_loss_value, actor_loss: None };
        }
        let action = self.actor.forward(t.obs.clone());
        let actor_loss =
            self.critics.q1.forward(t.obs, flown(action.clone(), self.config.action)).mean().neg().add(action_penalty(
                action,
                self.config.action_penalty,
                self.config.action,
            ));
        let actor_loss_value = values(actor_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_optimizer.step(self.config.actor_lr, self.actor.clone(), grads);
        let tau = self.config.tau as f32;
        self.actor_target = self.actor_target.soft_update(&self.actor, tau);
        self.critics_target = self.critics_target.soft_update(&self.critics, tau);
        TrainStats { critic_loss: critic_loss_value, actor_loss: Some(actor_loss_value) }
    }

    fn updates(&self) -> u64 {
        self.updates
    }

    fn act(&self, obs: &[f32], rows: usize) -> Vec<f32> {
        self.actor.act(obs, rows, self.layout.obs_dim as usize, &self.plain_device)
    }

    fn export_actor(&self, out: &mut Vec<f32>) {
        self.actor.export(out);
    }

    fn save(&self, dir: &Path) -> Result<(), CheckpointError> {
        save_module(&self.actor, &dir.join("actor.bpk"))?;
        save_module(&self.critics, &dir.join("critics.bpk"))?;
        save_module(&self.actor_target, &dir.join("actor_target.bpk"))?;
        save_module(&self.critics_target, &dir.join("critics_target.bpk"))?;
        save_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        save_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        let mut pairs = self.counters().to_vec();
        pairs.push(("updates", self.updates));
        // The smoothing noise resumes where it was.
        pairs.extend(stream_counters(&self.noise));
        save_counters(&dir.join("algorithm.txt"), &pairs)
    }

    fn load(&mut self, dir: &Path) -> Result<(), CheckpointError> {
        let keys: Vec<&str> = std::iter::once("updates").chain(STREAM_KEYS).collect();
        let restored = load_counters(&dir.join("algorithm.txt"), &self.counters(), &keys)?;
        self.actor = load_module(&self.actor, &dir.join("actor.bpk"))?;
        self.critics = load_module(&self.critics, &dir.join("critics.bpk"))?;
        self.actor_target = load_module(&self.actor_target, &dir.join("actor_target.bpk"))?;
        self.critics_target = load_module(&self.critics_target, &dir.join("critics_target.bpk"))?;
        self.actor_optimizer = load_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        self.critic_optimizer = load_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        self.updates = restored[0];
        self.noise = stream_from(&restored[1..]);
        Ok(())
    }
}
