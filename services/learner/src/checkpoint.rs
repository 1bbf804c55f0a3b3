//! Saving and loading an algorithm's parts: burn modules and Adam states in burn's burnpack
//! format, counters in a small text file.

use std::path::Path;

use burn::module::Module;
use burn::optim::ModuleOptimizer;

use crate::algorithm::CheckpointError;

fn io(what: &'static str, path: &Path, detail: impl std::fmt::Display) -> CheckpointError {
    CheckpointError::Io { what, path: path.display().to_string(), detail: detail.to_string() }
}

pub fn save_module<M: Module + Clone>(module: &M, path: &Path) -> Result<(), CheckpointError> {
    module.clone().save_file(path).map_err(|e| io("write", path, format!("{e:?}")))
}

pub fn load_module<M: Module + Clone>(module: &M, path: &Path) -> Result<M, CheckpointError> {
    module.clone().try_load_file(path).map_err(|e| CheckpointError::Mismatch { path: path.display().to_string(), detail: format!("{e:?}") })
}

pub fn save_optimizer(optimizer: &ModuleOptimizer, path: &Path) -> Result<(), CheckpointError> {
    optimizer.save(path).map_err(|e| io("write", path, format!("{e:?}")))
}

pub fn load_optimizer(optimizer: &ModuleOptimizer, path: &Path) -> Result<ModuleOptimizer, CheckpointError> {
    optimizer.clone().load(path).map_err(|e| CheckpointError::Mismatch { path: path.display().to_string(), detail: format!("{e:?}") })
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
        text.lines().filter_map(|l| l.split_once('=')).find(|(k, _)| k.trim() == key).and_then(|(_, v)| v.trim().parse().ok())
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
