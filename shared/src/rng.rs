//! Seeded random streams. Every random draw of a run comes from a stream named by the scenario
//! seed, a [`Stream`] and an index (an arena, an agent, an episode), so that streams never share
//! state and adding one never shifts another.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a random stream is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Initial states of an arena's episodes.
    InitialStates = 1,
    /// A scripted brain's draws (index: agent and arena, see `brain_index`).
    Brain = 2,
    /// The learner's draws (index: see `LearnerDraw`).
    Learner = 3,
    /// A learning actor's exploration noise (index: agent and arena, see `brain_index`).
    Exploration = 4,
    /// Self-play's draw of the frozen side's opponent from the pool (index: the phase number).
    Opponent = 5,
}

/// What a learner stream draws, as its index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum LearnerDraw {
    /// Initial network weights.
    Init = 0,
    /// Replay sampling.
    Replay = 1,
    /// TD3's target smoothing noise.
    TargetNoise = 2,
}

/// The stream index of agent `agent`'s brain in arena `arena`.
pub fn brain_index(agent: u32, arena: u32) -> u64 {
    (u64::from(agent) << 32) | u64::from(arena)
}

/// The generator for (`seed`, `stream`, `index`, `episode`).
pub fn stream(seed: u64, stream: Stream, index: u64, episode: u64) -> ChaCha8Rng {
    let mut state = splitmix(seed ^ splitmix(stream as u64 ^ splitmix(index ^ splitmix(episode))));
    let mut key = [0u8; 32];
    for chunk in key.chunks_exact_mut(8) {
        state = splitmix(state);
        chunk.copy_from_slice(&state.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

/// A child seed: trial `index` of a scenario seeded `seed` (evaluation trials use it).
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    splitmix(seed ^ splitmix(index.wrapping_add(0x5EED)))
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let draw = |s: u64, i: u64, e: u64| stream(s, Stream::InitialStates, i, e).random::<u64>();
        assert_eq!(draw(7, 0, 0), draw(7, 0, 0));
        let all = [draw(7, 0, 0), draw(8, 0, 0), draw(7, 1, 0), draw(7, 0, 1)];
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
