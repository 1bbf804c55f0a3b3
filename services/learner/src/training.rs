//! The pieces every algorithm's update is made of: the devices, Adam, a batch as tensors and its
//! Bellman target, the residual penalty, the critics' loss and the twin critics of TD3 and SAC.

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::scenario::{ActionSpace, Learner};
use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::nets::{Critic, matrix, values};
use crate::replay::Batch;

/// The devices: training on autodiff over Flex, targets and exports on plain Flex.
pub fn devices() -> (Device, Device) {
    (Device::flex().autodiff(), Device::flex())
}

/// Adam with the scenario's ε (burn's default is 1e-5, PyTorch's 1e-8).
pub fn adam(config: &Learner) -> ModuleOptimizer {
    AdamConfig::new().with_epsilon(config.adam_epsilon as f32).init()
}

/// A batch's columns as tensors: (o, a) on the training device, (r, o', terminated) on the
/// plain one.
pub struct BatchTensors {
    pub obs: Tensor<2>,
    pub actions: Tensor<2>,
    pub rewards: Tensor<2>,
    pub next_obs: Tensor<2>,
    pub terminated: Tensor<2>,
}

impl BatchTensors {
    pub fn new(batch: &Batch, layout: &ActorLayout, train: &Device, plain: &Device) -> Self {
        let (n, od, ad) = (batch.size, layout.obs_dim as usize, layout.action_dim as usize);
        Self {
            obs: matrix(&batch.obs, n, od, train),
            actions: matrix(&batch.actions, n, ad, train),
            rewards: matrix(&batch.rewards, n, 1, plain),
            next_obs: matrix(&batch.next_obs, n, od, plain),
            terminated: matrix(&batch.terminated, n, 1, plain),
        }
    }

    /// y = r + γ (1 − terminated) q', moved onto the training device as a constant: a transition
    /// cut off by the time limit is bootstrapped from its o', the state its episode ended in.
    pub fn target(&self, next_q: Tensor<2>, gamma: f32, train: &Device) -> Tensor<2> {
        let n = next_q.dims()[0];
        let live = self.terminated.clone().neg().add_scalar(1.0);
        let y = self.rewards.clone().add(live.mul(next_q).mul_scalar(gamma));
        matrix(&values(y), n, 1, train)
    }
}

/// The actions as the critics see them: what they fly. The velocity action's length is capped at
/// full speed (`boidspe_shared::action::flown_action`): beyond the cap every output of a
/// direction flies the same velocity, so the critics see a / max(1, ‖a‖), and the actor's
/// gradient through the cap has no part that would push its outputs outward into tanh's
/// saturation. The paper's action goes as it is.
pub fn flown(action: Tensor<2>, space: ActionSpace) -> Tensor<2> {
    match space {
        ActionSpace::Velocity => {
            let [n, d] = action.dims();
            let length = action.clone().powi_scalar(2).sum_dim(1).sqrt().clamp_min(1.0);
            action.div(length.expand([n, d]))
        }
        ActionSpace::Paper => action,
    }
}

/// λ · mean ‖v‖², v the velocity the action flies in units of the maximum speed: keeps the
/// actor's residual small unless the critic says it pays, as residual policy learning does when
/// the action adds to another controller's command. The velocity action flies a capped at unit
/// length ([`flown`]); the paper's flies |v_m| whatever the direction's length.
pub fn action_penalty(action: Tensor<2>, lambda: f64, space: ActionSpace) -> Tensor<1> {
    let flown = match space {
        ActionSpace::Velocity => flown(action, space),
        ActionSpace::Paper => {
            let n = action.dims()[0];
            action.slice([0..n, 3..4])
        }
    };
    flown.powi_scalar(2).sum_dim(1).mean().mul_scalar(lambda as f32)
}

/// Mean squared error of `q` against the constant `y`.
pub fn mse(q: Tensor<2>, y: Tensor<2>) -> Tensor<1> {
    q.sub(y).powi_scalar(2).mean()
}

/// Both critics as one module, so that one optimiser steps them together.
#[derive(Module, Debug)]
pub struct TwinCritic {
    pub q1: Critic,
    pub q2: Critic,
}

impl TwinCritic {
    /// Two critics for `layout`, drawn one after the other from `rng`.
    pub fn new(layout: &ActorLayout, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let q1 = Critic::new(layout, rng, device);
        Self { q1, q2: Critic::new(layout, rng, device) }
    }

    pub fn soft_update(&self, online: &TwinCritic, tau: f32) -> Self {
        Self { q1: self.q1.soft_update(&online.q1, tau), q2: self.q2.soft_update(&online.q2, tau) }
    }
}
