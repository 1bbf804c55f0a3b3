//! DDPG (Lillicrap et al. 2016), as the Boids-PE paper's Sec. 3.3 uses it: a deterministic actor
//! and a Q critic, each with a target copy moved by θ' ← τθ + (1 − τ)θ', trained with Adam.
//!
//! critic: minimise (Q(o, a) − y)², y = r + γ (1 − done) Q'(o', μ'(o'));
//! actor: maximise Q(o, μ(o)).

use std::path::Path;

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::rng::{self, LearnerDraw, Stream};
use boidspe_shared::scenario::Learner;
use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::Device;

use crate::algorithm::{Algorithm, CheckpointError, TrainStats};
use crate::checkpoint::{load_counters, load_module, load_optimizer, save_counters, save_module, save_optimizer};
use crate::config::AlgorithmKind;
use crate::nets::{Actor, Critic, values};
use crate::replay::Batch;
use crate::training::{BatchTensors, action_penalty, adam, devices, flown, mse};

pub struct Ddpg {
    config: Learner,
    layout: ActorLayout,
    train_device: Device,
    plain_device: Device,
    actor: Actor,
    critic: Critic,
    actor_target: Actor,
    critic_target: Critic,
    actor_optimizer: ModuleOptimizer,
    critic_optimizer: ModuleOptimizer,
    updates: u64,
}

impl Ddpg {
    pub fn new(config: &Learner, layout: ActorLayout, seed: u64) -> Self {
        let (train_device, plain_device) = devices();
        let mut init = rng::stream(seed, Stream::Learner, LearnerDraw::Init as u64, 0);
        let actor = Actor::new(&layout, &mut init, &train_device);
        let critic = Critic::new(&layout, &mut init, &train_device);
        Self {
            actor_target: actor.valid(),
            critic_target: critic.valid(),
            actor,
            critic,
            actor_optimizer: adam(config),
            critic_optimizer: adam(config),
            config: config.clone(),
            layout,
            train_device,
            plain_device,
            updates: 0,
        }
    }

    fn counters(&self) -> [(&'static str, u64); 2] {
        [("algorithm_ddpg", 1), ("layout", self.layout.hash())]
    }
}

impl Algorithm for Ddpg {
    fn kind(&self) -> AlgorithmKind {
        AlgorithmKind::Ddpg
    }

    fn layout(&self) -> ActorLayout {
        self.layout
    }

    fn train(&mut self, batch: &Batch) -> TrainStats {
        let t = BatchTensors::new(batch, &self.layout, &self.train_device, &self.plain_device);
        let next_q = self
            .critic_target
            .forward(t.next_obs.clone(), flown(self.actor_target.forward(t.next_obs.clone()), self.config.action));
        let y = t.target(next_q, self.config.gamma as f32, &self.train_device);

        let critic_loss = mse(self.critic.forward(t.obs.clone(), t.actions.clone()), y);
        let critic_loss_value = values(critic_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        self.critic = self.critic_optimizer.step(self.config.critic_lr, self.critic.clone(), grads);

        let action = self.actor.forward(t.obs.clone());
        let actor_loss = self
            .critic
            .forward(t.obs, flown(action.clone(), self.config.action))
            .mean()
            .neg()
            .add(action_penalty(action, self.config.action_penalty, self.config.action));
        let actor_loss_value = values(actor_loss.clone().inner())[0];
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_optimizer.step(self.config.actor_lr, self.actor.clone(), grads);

        let tau = self.config.tau as f32;
        self.actor_target = self.actor_target.soft_update(&self.actor, tau);
        self.critic_target = self.critic_target.soft_update(&self.critic, tau);
        self.updates += 1;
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
        save_module(&self.critic, &dir.join("critic.bpk"))?;
        save_module(&self.actor_target, &dir.join("actor_target.bpk"))?;
        save_module(&self.critic_target, &dir.join("critic_target.bpk"))?;
        save_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        save_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        let mut pairs = self.counters().to_vec();
        pairs.push(("updates", self.updates));
        save_counters(&dir.join("algorithm.txt"), &pairs)
    }

    fn load(&mut self, dir: &Path) -> Result<(), CheckpointError> {
        let updates = load_counters(&dir.join("algorithm.txt"), &self.counters(), &["updates"])?[0];
        self.actor = load_module(&self.actor, &dir.join("actor.bpk"))?;
        self.critic = load_module(&self.critic, &dir.join("critic.bpk"))?;
        self.actor_target = load_module(&self.actor_target, &dir.join("actor_target.bpk"))?;
        self.critic_target = load_module(&self.critic_target, &dir.join("critic_target.bpk"))?;
        self.actor_optimizer = load_optimizer(&self.actor_optimizer, &dir.join("actor_adam.bpk"))?;
        self.critic_optimizer = load_optimizer(&self.critic_optimizer, &dir.join("critic_adam.bpk"))?;
        self.updates = updates;
        Ok(())
    }
}
