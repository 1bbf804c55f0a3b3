//! Removing what runs leave in shared memory: the resources of their dead nodes (through
//! iceoryx2), then any file of their domain still in `/dev/shm` or iceoryx2's folder. After a run
//! its own domain is cleaned; `orchestrator clean` (and the start of `up` and `eval`) cleans the domains of
//! runs whose processes are all gone, e.g. after an orchestrator was killed with SIGKILL. And
//! keeping a domain's files to their owner.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use boidspe_shared::bus::{DOMAIN_MARK, domain_files, domain_prefix, prefix_config, prefix_of, remove_domain};
use iceoryx2::prelude::*;

/// Files of run `run_id`'s domain still on disk.
pub fn leftovers(run_id: &str) -> Vec<PathBuf> {
    domain_files(&domain_prefix(run_id))
}

/// Takes every permission of group and others away from the files of run `run_id`'s domain in
/// `/dev/shm`. iceoryx2 0.10 creates the domain's global management segment readable and
/// writable by everyone (0666) and the rest for its owner alone; the orchestrator calls this once
/// its node and the run's services exist, before any stage starts, so that only the run's user
/// can open any of it.
pub fn restrict_to_owner(run_id: &str) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    for path in domain_files(&domain_prefix(run_id)).into_iter().filter(|p| p.starts_with("/dev/shm")) {
        let mode = std::fs::metadata(&path)?.permissions().mode();
        if mode & 0o077 != 0 {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode & 0o700))?;
        }
    }
    Ok(())
}

/// Cleans up after run `run_id` once none of its processes is alive: stale node resources first,
/// then stray files. Returns the paths it had to remove by hand, except the domain's global
/// management segment, which iceoryx2 0.10 creates once per domain and never removes itself.
pub fn clean_run(run_id: &str) -> Vec<PathBuf> {
    remove_domain(&domain_prefix(run_id))
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with(".global_mgmt"))
        .collect()
}

/// Whether some node of the domain may still be running (alive, or not ours to judge).
fn domain_in_use(prefix: &str) -> bool {
    let mut in_use = false;
    let listed = Node::<ipc::Service>::list(&prefix_config(prefix), |state| {
        in_use |= !matches!(state, NodeState::Dead(_));
        CallbackProgression::Continue
    });
    in_use || listed.is_err()
}

/// What [`clean_stale`] removed: per domain prefix, the number of files.
pub type Cleaned = BTreeMap<String, usize>;

/// Cleans every run domain on this machine whose nodes are all dead and whose files are all older
/// than `min_age` (so that a run that is just starting, its nodes not yet registered, is left
/// alone).
pub fn clean_stale(min_age: Duration) -> Cleaned {
    let mut newest: BTreeMap<String, SystemTime> = BTreeMap::new();
    for path in &domain_files(DOMAIN_MARK) {
        let Some(prefix) = path.file_name().and_then(|n| n.to_str()).and_then(prefix_of) else { continue };
        let modified = std::fs::symlink_metadata(path).and_then(|m| m.modified()).unwrap_or_else(|_| SystemTime::now());
        let entry = newest.entry(prefix.to_string()).or_insert(modified);
        *entry = (*entry).max(modified);
    }
    let now = SystemTime::now();
    newest
        .into_iter()
        .filter(|(_, modified)| now.duration_since(*modified).is_ok_and(|age| age >= min_age))
        .filter(|(prefix, _)| !domain_in_use(prefix))
        .map(|(prefix, _)| {
            let removed = remove_domain(&prefix).len();
            (prefix, removed)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use boidspe_shared::bus::{domain_prefix, prefix_of};

    #[test]
    fn only_run_domain_files_have_a_prefix() {
        let p = domain_prefix("some-run");
        assert_eq!(prefix_of(&format!("{p}9204dd_node.global_mgmt")), Some(p.as_str()));
        assert_eq!(prefix_of("bpe_not-hex-at-all_x"), None);
        assert_eq!(prefix_of("iox2_0123456789abcdef_x"), None);
        assert_eq!(prefix_of("bpe_0123"), None);
    }
}
