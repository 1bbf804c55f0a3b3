//! Saving and loading an algorithm's parts: burn modules and Adam states in burn's burnpack
//! format, counters in a small text file.

use std::path::Path;

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::algorithm::CheckpointError;

fn io(what: &'static str, path: &Path, detail: impl std::fmt::Display) -> CheckpointError {
    CheckpointError::Io { what, path: path.display().to_string(), detail: detail.to_string() }
}

pub fn save_module<M: Module + Clone>(module: &M, path: &Path) -> Result<(), CheckpointError> {
    module.clone().save_file(path).map_err(|e| io("write", path, format!("{e:?}")))
}

pub fn load_module<M: Module + Clone>(module: &M, path: &Path) -> Result<M, CheckpointError> {
    module
        .clone()
        .try_load_file(path)
        .map_err(|e| CheckpointError::Mismatch { path: path.display().to_string(), detail: format!("{e:?}") })
}

pub fn save_optimizer(optimizer: &ModuleOptimizer, path: &Path) -> Result<(), CheckpointError> {
    optimizer.save(path).map_err(|e| io("write", path, format!("{e:?}")))
}

pub fn load_optimizer(optimizer: &ModuleOptimizer, path: &Path) -> Result<ModuleOptimizer, CheckpointError> {
    optimizer
        .clone()
        .load(path)
        .map_err(|e| CheckpointError::Mismatch { path: path.display().to_string(), detail: format!("{e:?}") })
}

/// `key = value` lines: the algorithm's name, its layout hash and its counters.
pub fn save_counters(path: &Path, pairs: &[(&str, u64)]) -> Result<(), CheckpointError> {
    let text: String = pairs.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
    std::fs::write(path, text).map_err(|e| io("write", path, e))
}

/// The values of `keys` in a file [`save_counters`] wrote; `expect` pairs must match exactly.
pub fn load_counters(path: &Path, expect: &[(&str, u64)], keys: &[&str]) -> Result<Vec<u64>, CheckpointError> {
    let text = std::fs::read_to_string(path).map_err(|e| io("read", path, e))?;
    let value = |key: &str| -> Option<u64> {
        text.lines()
            .filter_map(|l| l.split_once('='))
            .find(|(k, _)| k.trim() == key)
            .and_then(|(_, v)| v.trim().parse().ok())
    };
    let mismatch = |detail: String| CheckpointError::Mismatch { path: path.display().to_string(), detail };
    for (key, wanted) in expect {
        match value(key) {
            Some(v) if v == *wanted => {}
            found => return Err(mismatch(format!("{key} is {found:?}, expected {wanted}"))),
        }
    }
    keys.iter().map(|k| value(k).ok_or_else(|| mismatch(format!("{k} is missing")))).collect()
}

/// The counter keys of a random stream's state ([`stream_counters`]).
pub const STREAM_KEYS: [&str; 7] =
    ["noise_key0", "noise_key1", "noise_key2", "noise_key3", "noise_stream", "noise_pos_low", "noise_pos_high"];

/// A random stream's whole state as counters (its key, stream and word position), so that a
/// checkpoint resumes the stream wherever it was, whatever seed the loading side was built with.
pub fn stream_counters(rng: &ChaCha8Rng) -> [(&'static str, u64); 7] {
    let key = rng.get_seed();
    let word = |i: usize| u64::from_le_bytes(key[8 * i..8 * i + 8].try_into().expect("8 bytes"));
    let position = rng.get_word_pos();
    let values = [word(0), word(1), word(2), word(3), rng.get_stream(), position as u64, (position >> 64) as u64];
    std::array::from_fn(|i| (STREAM_KEYS[i], values[i]))
}

/// The stream [`stream_counters`] described, from the values of [`STREAM_KEYS`] in order.
pub fn stream_from(values: &[u64]) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    for (chunk, word) in key.chunks_exact_mut(8).zip(values) {
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    let mut rng = ChaCha8Rng::from_seed(key);
    rng.set_stream(values[4]);
    rng.set_word_pos(u128::from(values[5]) | u128::from(values[6]) << 64);
    rng
}
