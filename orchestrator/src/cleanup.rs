//! Removing what a run leaves in shared memory: the resources of its dead nodes (through
//! iceoryx2), then any file of the run's domain that is still in `/dev/shm` or iceoryx2's folder.

use std::path::{Path, PathBuf};

use boidspe_shared::bus::{domain_config, domain_prefix};
use iceoryx2::prelude::*;

/// Where iceoryx2 keeps files besides `/dev/shm`.
const ICEORYX2_ROOT: &str = "/tmp/iceoryx2";

/// Files of run `run_id`'s domain still on disk.
pub fn leftovers(run_id: &str) -> Vec<PathBuf> {
    let prefix = domain_prefix(run_id);
    let mut found = Vec::new();
    for root in [Path::new("/dev/shm"), Path::new(ICEORYX2_ROOT)] {
        collect(root, &prefix, &mut found);
    }
    found
}

fn collect(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        } else if entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect(&path, prefix, found);
        }
    }
}

/// Cleans up after run `run_id` once none of its processes is alive: stale node resources first,
/// then stray files. Returns the paths it had to remove by hand, except the domain's global
/// management segment, which iceoryx2 0.10 creates once per domain and never removes itself.
pub fn clean_run(run_id: &str) -> Vec<PathBuf> {
    let config = domain_config(run_id);
    let _ = Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(dead) = state {
            let _ = dead.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
    let stray = leftovers(run_id);
    for path in &stray {
        let _ = if path.is_dir() { std::fs::remove_dir_all(path) } else { std::fs::remove_file(path) };
    }
    stray.into_iter().filter(|p| !p.to_string_lossy().ends_with(".global_mgmt")).collect()
}
