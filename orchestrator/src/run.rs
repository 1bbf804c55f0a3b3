//! One run of the pipeline as real processes: the run directory, the stages, the episodes, and
//! the clean-up afterwards.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::scenario::Scenario;
use boidspe_shared::stage::StageContext;
use iceoryx2::prelude::ipc;
use indicatif::{ProgressBar, ProgressStyle};

use crate::cleanup::clean_run;
use crate::conductor::{Conductor, RunFailure};
use crate::supervisor::{Launch, Stages, stage_binaries};

/// The episode table's header.
pub const EPISODES_HEADER: &str =
    "arena,episode,outcome,duration_s,capture_s,min_distance_m,uav_uav,uav_floor,uav_wall,uav_obstacle,pursuer_return,evader_return";

/// A fresh run id: the scenario name, the wall-clock second and the process id.
pub fn new_run_id(name: &str) -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("{safe}-{secs}-{}", std::process::id())
}

/// One row of `episodes.csv`.
pub fn episode_row(e: &EpisodeEnd, control_hz: u32) -> String {
    let outcome = Outcome::from_u32(e.outcome).map_or("unknown", Outcome::as_str);
    let duration = f64::from(e.ticks) / f64::from(control_hz);
    let capture = if e.capture_s.is_nan() { String::new() } else { format!("{:.4}", e.capture_s) };
    let [uu, uf, uw, uo] = e.collisions;
    format!(
        "{},{},{outcome},{duration:.4},{capture},{:.4},{uu},{uf},{uw},{uo},{:.4},{:.4}",
        e.arena, e.episode, e.min_distance, e.pursuer_return, e.evader_return
    )
}

/// The line printed for a finished episode.
pub fn episode_line(number: usize, total: u32, e: &EpisodeEnd) -> String {
    let outcome = Outcome::from_u32(e.outcome).map_or("unknown", Outcome::as_str);
    let when = if e.capture_s.is_nan() { String::new() } else { format!(" at {:.2} s", e.capture_s) };
    let [uu, uf, uw, uo] = e.collisions;
    format!(
        "episode {number}/{total} (arena {}, #{}): {outcome}{when}, min distance {:.3} m, collisions uav {uu} floor {uf} wall {uw} obstacle {uo}",
        e.arena, e.episode, e.min_distance
    )
}

/// What a finished run produced.
#[derive(Debug)]
pub struct RunReport {
    pub dir: PathBuf,
    pub episodes: Vec<EpisodeEnd>,
    /// Wall-clock seconds from the start of the tick to each episode's arrival.
    pub wall_s: Vec<f64>,
}

/// Runs `scenario` in `dir` (created) as run `run_id`: writes the resolved scenario, starts the
/// stages, prints and tabulates the episodes, stops and reaps the stages, and removes the run's
/// shared memory. `quiet` hides the per-episode lines (evaluation prints its own); `timing` has
/// physics time every tick into `timing.json`.
pub fn run(scenario: &Scenario, dir: &Path, run_id: &str, quiet: bool, timing: bool) -> Result<RunReport, RunFailure> {
    let io = |what: &str, e: std::io::Error| RunFailure::Io(format!("{what}: {e}"));
    std::fs::create_dir_all(dir).map_err(|e| io(&format!("cannot create {}", dir.display()), e))?;
    let text = scenario.to_toml();
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(&scenario_path, &text).map_err(|e| io("cannot write the resolved scenario", e))?;
    let ctx = StageContext::from_text(run_id, &text, &scenario_path, dir).map_err(|e| RunFailure::Io(e.to_string()))?;
    let bin_dir = stage_binaries()?;

    let conductor = Conductor::<ipc::Service>::new(&ctx)?;
    let launch = Launch { bin_dir: &bin_dir, run_id, scenario: &scenario_path, run_dir: dir, timing, learner_command: &scenario.learner.command };
    let mut stages = Stages::spawn(&launch, conductor.slots(), &dir.join("stages.log"))?;

    let mut table = BufWriter::new(File::create(dir.join("episodes.csv")).map_err(|e| io("cannot create episodes.csv", e))?);
    writeln!(table, "{EPISODES_HEADER}").map_err(|e| io("cannot write episodes.csv", e))?;
    let total = scenario.run.episodes;
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(u64::from(total)) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} episodes {msg}")
            .expect("a valid progress template"),
    );
    let mut episodes = Vec::new();
    let mut wall_s = Vec::new();
    let began = std::time::Instant::now();
    let result = conductor.run(&mut stages, &mut |e| {
        episodes.push(*e);
        wall_s.push(began.elapsed().as_secs_f64());
        writeln!(table, "{}", episode_row(e, scenario.physics.control_hz)).map_err(|err| io("cannot write episodes.csv", err))?;
        if !quiet {
            bar.suspend(|| println!("{}", episode_line(episodes.len(), total, e)));
        }
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    if timing {
        // Read while the stages still run: the kernel forgets a process's peak once it is reaped.
        let mut own = String::new();
        if let Ok(status) = std::fs::read_to_string("/proc/self/status")
            && let Some(line) = status.lines().find(|l| l.starts_with("VmHWM:"))
        {
            own = line.split_whitespace().nth(1).unwrap_or("0").to_string();
        }
        let mut fields: Vec<String> = stages.peak_rss_kib().iter().map(|(slot, kib)| format!("\"{slot}\": {kib}")).collect();
        fields.push(format!("\"orchestrator\": {}", if own.is_empty() { "0" } else { &own }));
        if let Err(e) = std::fs::write(dir.join("memory.json"), format!("{{{}}}\n", fields.join(", "))) {
            tracing::warn!("cannot write memory.json: {e}");
        }
    }
    let _ = conductor.stop();
    stages.stop();
    let stage_failures = stages.failures();
    drop(stages);
    drop(conductor);
    let stray = clean_run(run_id);
    if !stray.is_empty() {
        let paths: Vec<String> = stray.iter().map(|p| p.display().to_string()).collect();
        tracing::warn!("removed files the run left behind: {}", paths.join(", "));
    }
    table.flush().map_err(|e| io("cannot write episodes.csv", e))?;
    result?;
    if !stage_failures.is_empty() {
        return Err(RunFailure::Io(format!("stages failed while stopping: {}", stage_failures.join(", "))));
    }
    Ok(RunReport { dir: dir.to_path_buf(), episodes, wall_s })
}
