//! The learner process: owns the replay buffer and the training algorithm, turns the policies'
//! transitions into actor weights. The algorithm sits behind [`algorithm::Algorithm`] (DDPG and
//! TD3 and SAC here); the process boundary is documented in `docs/learner-protocol.md`, so that another
//! program can take this process's place.
//!
//! Backend: burn 0.22.1 on Flex (CPU, rayon threads and SIMD), which ran a DDPG update about twice
//! as fast as NdArray in a prototype; `benches/run.sh` reports this crate's updates/s.

pub mod algorithm;
pub mod checkpoint;
pub mod config;
pub mod ddpg;
pub mod nets;
pub mod replay;
pub mod sac;
pub mod stage;
pub mod td3;
pub mod training;

use boidspe_shared::actor::ActorLayout;
use boidspe_shared::scenario::Learner;

use crate::algorithm::Algorithm;
use crate::config::AlgorithmConfig;

/// `algorithm` with the shared hyper-parameters of `config`, for actors of `layout`, its random
/// streams seeded by `seed`.
pub fn build(config: &Learner, algorithm: AlgorithmConfig, layout: ActorLayout, seed: u64) -> Box<dyn Algorithm> {
    match algorithm {
        AlgorithmConfig::Ddpg => Box::new(ddpg::Ddpg::new(config, layout, seed)),
        AlgorithmConfig::Td3(keys) => Box::new(td3::Td3::new(config, keys, layout, seed)),
        AlgorithmConfig::Sac => Box::new(sac::Sac::new(config, layout, seed)),
    }
}
