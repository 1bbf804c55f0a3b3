//! How a learning actor explores, one arena at a time: a warm-up of random actions, each held for
//! a while, then noise on the actor's outputs (`[learner]` `warmup_*`, `exploration*`). The policy
//! process runs it; the learner's chase test runs the same, so that what it learns from is what
//! the pipeline gives.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::scenario::{Exploration, Learner};

/// Most outputs an actor has (the paper's action).
pub const MAX_ACTION_DIM: usize = 4;

/// One arena's exploration state.
#[derive(Clone, Copy, Debug)]
pub struct Explorer {
    kind: Exploration,
    sigma: f32,
    theta: f32,
    /// Decisions a warm-up action is held: the shortest and longest.
    hold_ticks: [u32; 2],
    ou: [f32; MAX_ACTION_DIM],
    held: [f32; MAX_ACTION_DIM],
    held_left: u32,
}

impl Explorer {
    /// For `learner`'s settings at `decisions_per_s` decisions a second (a step of the noise and
    /// of the warm-up's hold each).
    pub fn new(learner: &Learner, decisions_per_s: f64) -> Self {
        let hz = decisions_per_s;
        Self {
            kind: learner.exploration,
            sigma: learner.exploration_sigma as f32,
            theta: learner.ou_theta as f32,
            hold_ticks: learner.warmup_hold_s.map(|t| ((t * hz).round() as u32).max(1)),
            ou: [0.0; MAX_ACTION_DIM],
            held: [0.0; MAX_ACTION_DIM],
            held_left: 0,
        }
    }

    /// At an episode's start: the OU noise starts from zero again.
    pub fn reset(&mut self) {
        self.ou = [0.0; MAX_ACTION_DIM];
    }

    /// A warm-up action into `out`: uniform in [−1, 1] per output, held for a time drawn from the
    /// hold range, so that the airframe flies it (a new one every tick would average out behind
    /// its velocity lag).
    pub fn warm_up(&mut self, rng: &mut ChaCha8Rng, out: &mut [f32]) {
        if self.held_left == 0 {
            self.held = std::array::from_fn(|_| rng.random_range(-1.0..=1.0));
            let [shortest, longest] = self.hold_ticks;
            self.held_left = rng.random_range(shortest..=longest);
        }
        self.held_left -= 1;
        out.copy_from_slice(&self.held[..out.len()]);
    }

    /// Adds this tick's noise to the actor's outputs `out`, clipped to [−1, 1].
    pub fn perturb(&mut self, rng: &mut ChaCha8Rng, out: &mut [f32]) {
        for (k, a) in out.iter_mut().enumerate() {
            let n: f32 = StandardNormal.sample(rng);
            let noise = match self.kind {
                Exploration::Gaussian => self.sigma * n,
                Exploration::Ou => {
                    self.ou[k] += -self.theta * self.ou[k] + self.sigma * n;
                    self.ou[k]
                }
            };
            *a = (*a + noise).clamp(-1.0, 1.0);
        }
    }
}
