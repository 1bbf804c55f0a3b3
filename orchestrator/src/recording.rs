//! A run directory's recording as the plots and the phase table read it: its scenario, every
//! pipeline's `trajectory.csv` and the outcome of each episode from `episodes.csv`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use boidspe_shared::resume::pipeline_file;
use boidspe_shared::scenario::Scenario;

/// A run directory's file that is missing or not as written; the message names it.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct InputError {
    pub path: PathBuf,
    pub message: String,
}

/// One UAV's path through an episode: (seconds, position).
pub type Path3 = Vec<(f64, [f64; 3])>;

/// One recorded episode: the path of every UAV, in UAV order.
pub struct Episode {
    pub arena: u32,
    pub episode: u32,
    pub uavs: Vec<Path3>,
}

pub(crate) fn input(path: &Path, message: impl Into<String>) -> InputError {
    InputError { path: path.into(), message: format!("{}: {}", path.display(), message.into()) }
}

/// Reads the recording's episodes (at most `max_episodes`, in order of arena then episode).
fn read_episodes(path: &Path, control_hz: f64, uavs: usize, max_episodes: usize) -> Result<Vec<Episode>, InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| input(path, format!("cannot read the recording: {e}")))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or_else(|| input(path, "the recording is empty"))?.split(',').collect();
    let column =
        |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| input(path, format!("no `{name}` column")));
    let [arena_c, episode_c, tick_c, uav_c, x_c, y_c, z_c] =
        ["arena", "episode", "episode_tick", "uav", "x", "y", "z"].map(column);
    let (arena_c, episode_c, tick_c, uav_c, x_c, y_c, z_c) = (arena_c?, episode_c?, tick_c?, uav_c?, x_c?, y_c?, z_c?);
    let mut episodes: BTreeMap<(u32, u32), Vec<Path3>> = BTreeMap::new();
    for (n, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let bad = |what: &str| input(path, format!("line {}: bad {what}", n + 2));
        let int = |c: usize, what: &str| fields.get(c).and_then(|f| f.parse::<u64>().ok()).ok_or_else(|| bad(what));
        let real = |c: usize, what: &str| fields.get(c).and_then(|f| f.parse::<f64>().ok()).ok_or_else(|| bad(what));
        let key = (int(arena_c, "arena")? as u32, int(episode_c, "episode")? as u32);
        if !episodes.contains_key(&key) && episodes.len() == max_episodes {
            continue;
        }
        let uav = int(uav_c, "uav")? as usize;
        if uav >= uavs {
            return Err(bad("uav index"));
        }
        let t = int(tick_c, "episode_tick")? as f64 / control_hz;
        let p = [real(x_c, "x")?, real(y_c, "y")?, real(z_c, "z")?];
        episodes.entry(key).or_insert_with(|| vec![Vec::new(); uavs])[uav].push((t, p));
    }
    Ok(episodes.into_iter().map(|((arena, episode), uavs)| Episode { arena, episode, uavs }).collect())
}

/// The outcome of each (arena, episode) in `episodes.csv`, when the file is there.
fn read_outcomes(path: &Path) -> BTreeMap<(u32, u32), String> {
    let Ok(text) = std::fs::read_to_string(path) else { return BTreeMap::new() };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(((f.first()?.parse().ok()?, f.get(1)?.parse().ok()?), f.get(2)?.to_string()))
        })
        .collect()
}

/// What a run directory recorded.
pub struct Recording {
    pub scenario: Scenario,
    /// At most the number asked for, pipeline 0's first, each in order of arena then episode.
    pub episodes: Vec<Episode>,
    /// The outcome of each (arena, episode), where `episodes.csv` says it.
    pub outcomes: BTreeMap<(u32, u32), String>,
}

impl Recording {
    /// Reads the first `max_episodes` recorded episodes of the run in `run_dir`.
    pub fn read(run_dir: &Path, max_episodes: usize) -> Result<Self, InputError> {
        let scenario_path = run_dir.join("scenario.toml");
        // The scenario's own error names the file (and the line).
        let scenario = Scenario::load(&scenario_path)
            .map_err(|e| InputError { path: scenario_path.clone(), message: e.to_string() })?;
        let recording = run_dir.join("trajectory.csv");
        if !recording.is_file() {
            return Err(input(&recording, "no recording (the scenario has run.record = false)"));
        }
        let mut episodes = Vec::new();
        for pipeline in 0..scenario.scale.pipelines {
            let file = run_dir.join(pipeline_file("trajectory.csv", pipeline));
            if episodes.len() < max_episodes && file.is_file() {
                let (hz, uavs) = (f64::from(scenario.physics.control_hz), scenario.uavs_per_arena() as usize);
                episodes.extend(read_episodes(&file, hz, uavs, max_episodes - episodes.len())?);
            }
        }
        let outcomes = read_outcomes(&run_dir.join("episodes.csv"));
        Ok(Self { scenario, episodes, outcomes })
    }
}
