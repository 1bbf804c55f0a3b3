//! The networks of the paper's Sec. 3.3 on burn: the actor obs → 256 → 256 → action (ReLU, ReLU,
//! tanh) and the critic (obs, action) → 256 → 256 → 1. Weights are drawn from the learner's
//! seeded stream, not burn's generator, so one seed gives one network on any machine.

use boidspe_shared::actor::ActorLayout;
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::{relu, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Range of the output layer's initial weights (DDPG, Lillicrap et al. 2016, Sec. 7): near-zero
/// actions and values at the start.
pub(crate) const FINAL_INIT: f32 = 3e-3;

/// A dense layer of `fan_in → fan_out`, weights and biases uniform in ±`bound`
/// (±1/√fan_in, PyTorch's default, unless given).
pub(crate) fn dense(
    rng: &mut ChaCha8Rng,
    fan_in: usize,
    fan_out: usize,
    bound: Option<f32>,
    device: &Device,
) -> Linear {
    let bound = bound.unwrap_or(1.0 / (fan_in as f32).sqrt());
    let mut draw = |n: usize| (0..n).map(|_| rng.random_range(-bound..=bound)).collect::<Vec<f32>>();
    let weight = draw(fan_in * fan_out);
    let bias = draw(fan_out);
    Linear {
        weight: Param::from_data(TensorData::new(weight, [fan_in, fan_out]), device),
        bias: Some(Param::from_data(TensorData::new(bias, [fan_out]), device)),
    }
}

/// θ' ← τθ + (1 − τ)θ' for one layer; `online` must be off the autodiff device (see
/// [`Actor::soft_update`]).
pub(crate) fn polyak(target: &Linear, online: &Linear, tau: f32) -> Linear {
    let mix = |t: Tensor<2>, o: Tensor<2>| t.mul_scalar(1.0 - tau).add(o.mul_scalar(tau));
    let mix1 = |t: Tensor<1>, o: Tensor<1>| t.mul_scalar(1.0 - tau).add(o.mul_scalar(tau));
    let bias = match (&target.bias, &online.bias) {
        (Some(t), Some(o)) => Some(Param::from_tensor(mix1(t.val(), o.val()))),
        _ => None,
    };
    Linear { weight: Param::from_tensor(mix(target.weight.val(), online.weight.val())), bias }
}

/// A layer's weights in the flat format: `[in][out]` row-major (burn's own), then the biases.
pub(crate) fn export(layer: &Linear, out: &mut Vec<f32>) {
    out.extend(values(layer.weight.val()));
    out.extend(values(layer.bias.as_ref().expect("layers have biases").val()));
}

#[derive(Module, Debug)]
pub struct Actor {
    l1: Linear,
    l2: Linear,
    l3: Linear,
}

impl Actor {
    pub fn new(layout: &ActorLayout, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let [(i1, o1), (i2, o2), (i3, o3)] = layout.layers();
        Self {
            l1: dense(rng, i1, o1, None, device),
            l2: dense(rng, i2, o2, None, device),
            l3: dense(rng, i3, o3, Some(FINAL_INIT), device),
        }
    }

    /// Actions in [−1, 1] for a batch of observations `[batch, obs_dim]`.
    pub fn forward(&self, obs: Tensor<2>) -> Tensor<2> {
        tanh(self.l3.forward(relu(self.l2.forward(relu(self.l1.forward(obs))))))
    }

    /// Moves this target toward `online`. `online` is read through [`Module::valid`]: read on the
    /// autodiff device, every target would hang on to the last training graph and updates slow
    /// down without bound (seen in burn 0.22: each update slower than the one before).
    pub fn soft_update(&self, online: &Actor, tau: f32) -> Self {
        let online = online.valid();
        Self {
            l1: polyak(&self.l1, &online.l1, tau),
            l2: polyak(&self.l2, &online.l2, tau),
            l3: polyak(&self.l3, &online.l3, tau),
        }
    }

    /// The weights in the flat format of `boidspe_shared::actor` (read off the autodiff device).
    pub fn export(&self, out: &mut Vec<f32>) {
        let plain = self.valid();
        out.clear();
        for layer in [&plain.l1, &plain.l2, &plain.l3] {
            export(layer, out);
        }
    }

    /// Actions for `rows` observations of `obs_dim`, computed on `device` without autodiff.
    pub fn act(&self, obs: &[f32], rows: usize, obs_dim: usize, device: &Device) -> Vec<f32> {
        values(self.valid().forward(matrix(obs, rows, obs_dim, device)))
    }
}

#[derive(Module, Debug)]
pub struct Critic {
    l1: Linear,
    l2: Linear,
    l3: Linear,
}

impl Critic {
    pub fn new(layout: &ActorLayout, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let [h1, h2] = layout.hidden.map(|h| h as usize);
        let input = (layout.obs_dim + layout.action_dim) as usize;
        Self {
            l1: dense(rng, input, h1, None, device),
            l2: dense(rng, h1, h2, None, device),
            l3: dense(rng, h2, 1, Some(FINAL_INIT), device),
        }
    }

    /// Q(o, a) as `[batch, 1]`.
    pub fn forward(&self, obs: Tensor<2>, action: Tensor<2>) -> Tensor<2> {
        let x = Tensor::cat(vec![obs, action], 1);
        self.l3.forward(relu(self.l2.forward(relu(self.l1.forward(x)))))
    }

    /// As [`Actor::soft_update`].
    pub fn soft_update(&self, online: &Critic, tau: f32) -> Self {
        let online = online.valid();
        Self {
            l1: polyak(&self.l1, &online.l1, tau),
            l2: polyak(&self.l2, &online.l2, tau),
            l3: polyak(&self.l3, &online.l3, tau),
        }
    }
}

/// `rows × cols` floats as a tensor on `device`.
pub fn matrix(values: &[f32], rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values.to_vec(), [rows, cols]), device)
}

/// A tensor's values (any device).
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 tensor")
}
