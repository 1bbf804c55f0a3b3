//! Where a resumed run picks up (`orchestrator up --resume runs/<id>`): the orchestrator writes
//! [`RESUME_FILE`] into the run directory before the stages start, and each stage reads it.
//!
//! A run goes on in segments. Every segment's tick counts from 0 (the learner's meetings and
//! weights versions with it); each arena starts the episode after the last one it finished (an
//! episode cut by the stop is played again from its initial state); exploration streams are
//! drawn afresh for the segment; the learner restores its checkpoint and replay buffer.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::Role;

/// The file in the run directory that holds the resume point of the current segment.
pub const RESUME_FILE: &str = "resume.toml";

/// Where the learner keeps learning role `role`'s checkpoint of its algorithm:
/// `checkpoint/<role>/` in the run directory.
pub fn checkpoint_dir(run_dir: &Path, role: Role) -> PathBuf {
    run_dir.join("checkpoint").join(role.name())
}

/// Where the learner writes role `role`'s final actor at the end of each segment in which the
/// role learned: `<role>.weights` in the run directory (what evaluation and self-play load).
pub fn weights_path(run_dir: &Path, role: Role) -> PathBuf {
    run_dir.join(format!("{}.weights", role.name()))
}

/// Pipeline `pipeline`'s file `name` (physics's `trajectory.csv`, `timing.json`) in the run
/// directory: `name` itself for pipeline 0, `trajectory.p1.csv` for pipeline 1. A recording's
/// arena column holds global arena indices, so that the pipelines' files merge.
pub fn pipeline_file(name: &str, pipeline: u32) -> String {
    match (pipeline, name.rsplit_once('.')) {
        (0, _) | (_, None) => name.to_string(),
        (p, Some((stem, ext))) => format!("{stem}.p{p}.{ext}"),
    }
}

/// The file that holds role `role`'s replay buffer for the whole run: `checkpoint/<role>.replay`.
pub fn replay_path(run_dir: &Path, role: Role) -> PathBuf {
    run_dir.join("checkpoint").join(format!("{}.replay", role.name()))
}

#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResumePoint {
    /// 0 for a fresh run, then 1, 2, … for each resume.
    pub segment: u32,
    /// Episodes each arena finished in the earlier segments (its next episode's index).
    pub arena_episodes: Vec<u64>,
    /// Environment steps (ticks × arenas) of those episodes: what counts toward the learner's
    /// warm-up.
    #[serde(default)]
    pub steps_done: u64,
}

impl ResumePoint {
    /// The start of a fresh run of `arenas` arenas.
    pub fn fresh(arenas: usize) -> Self {
        Self { segment: 0, arena_episodes: vec![0; arenas], steps_done: 0 }
    }

    pub fn is_fresh(&self) -> bool {
        self.segment == 0
    }

    /// Episodes finished in the earlier segments, all arenas together.
    pub fn finished_episodes(&self) -> u64 {
        self.arena_episodes.iter().sum()
    }

    /// The next episode of each of pipeline `pipeline`'s arenas (`arena_episodes` indexes every
    /// pipeline's arenas together).
    pub fn pipeline_episodes(&self, s: &crate::scenario::Scenario, pipeline: u32) -> &[u64] {
        let (first, count) = (s.first_arena(pipeline) as usize, s.arena.count as usize);
        &self.arena_episodes[first..first + count]
    }

    /// Whether pipeline `pipeline` played its share of the budget in the earlier segments: it
    /// sits this segment out.
    pub fn pipeline_spent(&self, s: &crate::scenario::Scenario, pipeline: u32) -> bool {
        self.pipeline_episodes(s, pipeline).iter().sum::<u64>() >= s.pipeline_budget(pipeline)
    }

    /// The point after `episodes` (all finished so far, in order), as segment `segment`.
    pub fn after(segment: u32, arenas: usize, episodes: &[crate::messages::EpisodeEnd]) -> Self {
        let mut next = vec![0u64; arenas];
        for e in episodes {
            next[e.arena as usize] = u64::from(e.episode) + 1;
        }
        Self { segment, arena_episodes: next, steps_done: episodes.iter().map(|e| u64::from(e.ticks)).sum() }
    }

    /// The resume point in `run_dir`, or a fresh start where there is none; `arenas` is the
    /// scenario's arena count, which the file must match.
    pub fn read(run_dir: &Path, arenas: usize) -> Result<Self, ResumeError> {
        let path = run_dir.join(RESUME_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Self::fresh(arenas)),
            Err(source) => return Err(ResumeError::Read { path, source }),
        };
        let point: Self = match toml::from_str(&text) {
            Ok(point) => point,
            Err(source) => return Err(ResumeError::Parse { path, source }),
        };
        if point.arena_episodes.len() != arenas {
            return Err(ResumeError::Arenas { path, found: point.arena_episodes.len(), expected: arenas });
        }
        Ok(point)
    }

    /// Opens one of the run's tables at `path`: empty in a fresh run, to append to in a resumed
    /// one (cut back to its last whole line: a killed writer may have left half of one). Returns
    /// whether it is new (and wants its header).
    pub fn open_table(&self, path: &Path) -> std::io::Result<(std::fs::File, bool)> {
        let fresh = self.is_fresh();
        if !fresh && let Ok(text) = std::fs::read(path) {
            let whole = text.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
            if whole < text.len() {
                std::fs::OpenOptions::new().write(true).open(path)?.set_len(whole as u64)?;
            }
        }
        let file = std::fs::OpenOptions::new().create(true).write(true).append(!fresh).truncate(fresh).open(path)?;
        Ok((file, fresh))
    }

    pub fn write(&self, run_dir: &Path) -> Result<(), ResumeError> {
        let path = run_dir.join(RESUME_FILE);
        let text = toml::to_string(self)?;
        std::fs::write(&path, text).map_err(|source| ResumeError::Write { path, source })
    }
}

/// Why a run's resume point cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    #[error("cannot read {}: {source}", .path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}: {source}", .path.display())]
    Parse { path: PathBuf, source: toml::de::Error },
    #[error("{}: arena_episodes holds {found} arenas, the scenario has {expected}", .path.display())]
    Arenas { path: PathBuf, found: usize, expected: usize },
    #[error("cannot encode the resume point: {0}")]
    Encode(#[from] toml::ser::Error),
    #[error("cannot write {}: {source}", .path.display())]
    Write { path: PathBuf, source: std::io::Error },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_directory_without_the_file_starts_fresh_and_a_written_point_reads_back() {
        let dir = std::env::temp_dir().join(format!("boidspe-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let _ = std::fs::remove_file(dir.join(RESUME_FILE));
        assert_eq!(ResumePoint::read(&dir, 3).unwrap(), ResumePoint::fresh(3));
        let point = ResumePoint { segment: 2, arena_episodes: vec![4, 5, 3], steps_done: 1200 };
        point.write(&dir).unwrap();
        assert_eq!(ResumePoint::read(&dir, 3).unwrap(), point);
        assert_eq!(point.finished_episodes(), 12);
        let wrong = ResumePoint::read(&dir, 2).unwrap_err().to_string();
        assert!(wrong.contains("holds 3 arenas, the scenario has 2"), "{wrong}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
