//! The learner process: owns the replay buffer and the training algorithm, turns the policies'
//! transitions into actor weights. The algorithm sits behind [`algorithm::Algorithm`] (DDPG and
//! TD3 here); the process boundary is documented in `docs/learner-protocol.md`, so that another
//! program can take this process's place.
//!
//! Backend: burn 0.22.1 on Flex (CPU, rayon threads and SIMD). Measured with a prototype on this
//! 2-core machine, the paper's DDPG update at batch 256 ran at ~175–185 updates/s on Flex and
//! half that on NdArray; `benches/run.sh` reports this crate's figure.

pub mod algorithm;
pub mod checkpoint;
pub mod ddpg;
pub mod nets;
pub mod replay;
pub mod stage;
pub mod td3;
