//! One run of the pipeline as real processes: the run directory, the stages, the episodes, and
//! the clean-up afterwards.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use boidspe_shared::messages::{EpisodeEnd, Member, Outcome, ProcessSlot};
use boidspe_shared::resume::{ResumePoint, replay_path};
use boidspe_shared::scenario::{RestartPolicy, Scenario};
use boidspe_shared::stage::StageContext;
use iceoryx2::prelude::ipc;
use indicatif::{ProgressBar, ProgressStyle};

use crate::cleanup::{clean_run, restrict_to_owner};
use crate::conductor::{Conductor, Followed, Follower, Hosting, RunFailure};
use crate::selfplay::{Command, PHASES_FILE, Phase, PhaseMachine, phase_scenario, snapshot_pool};
use crate::supervisor::{Launch, Rung, Stages, proc_status, stage_binaries};

/// The episode table's header.
pub const EPISODES_HEADER: &str = "arena,episode,outcome,duration_s,capture_s,min_distance_m,uav_uav,uav_floor,uav_wall,uav_obstacle,pursuer_return,evader_return,touched_uavs,touched_faces";

/// A fresh run id: the scenario name, the wall-clock second and the process id.
pub fn new_run_id(name: &str) -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let safe: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    format!("{safe}-{secs}-{}", std::process::id())
}

/// One row of `episodes.csv`.
pub fn episode_row(e: &EpisodeEnd, control_hz: u32) -> String {
    let outcome = Outcome::from_u32(e.outcome).map_or("unknown", Outcome::as_str);
    let duration = f64::from(e.ticks) / f64::from(control_hz);
    let capture = if e.capture_s.is_nan() { String::new() } else { format!("{:.4}", e.capture_s) };
    let [uu, uf, uw, uo] = e.collisions;
    // The UAVs that touched something, and a face or an obstacle, by their index in the arena,
    // `;` between them.
    let uavs =
        |bits: u64| (0..u64::BITS).filter(|i| bits >> i & 1 == 1).map(|i| i.to_string()).collect::<Vec<_>>().join(";");
    format!(
        "{},{},{outcome},{duration:.4},{capture},{:.4},{uu},{uf},{uw},{uo},{:.4},{:.4},{},{}",
        e.arena,
        e.episode,
        e.min_distance,
        e.pursuer_return,
        e.evader_return,
        uavs(e.touched),
        uavs(e.touched_faces)
    )
}

/// The episode a row of `episodes.csv` ([`episode_row`]) describes; `None` for a malformed row.
/// Its `end_tick` is not in the table (0), its `ticks` come back from the duration.
pub fn parse_episode_row(line: &str, control_hz: u32) -> Option<EpisodeEnd> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != EPISODES_HEADER.split(',').count() {
        return None;
    }
    let real = |i: usize| f[i].parse::<f32>().ok();
    let count = |i: usize| f[i].parse::<u32>().ok();
    let outcome = Outcome::ALL.into_iter().find(|o| o.as_str() == f[2])?;
    let uavs = |column: usize| {
        f[column].split(';').filter(|uav| !uav.is_empty()).try_fold(0u64, |bits, uav| {
            uav.parse::<u32>().ok().filter(|&uav| uav < u64::BITS).map(|uav| bits | 1 << uav)
        })
    };
    let duration: f64 = f[3].parse().ok()?;
    Some(EpisodeEnd {
        arena: count(0)?,
        episode: count(1)?,
        outcome: outcome as u32,
        end_tick: 0,
        ticks: (duration * f64::from(control_hz)).round() as u32,
        capture_s: if f[4].is_empty() { f32::NAN } else { real(4)? },
        min_distance: real(5)?,
        collisions: [count(6)?, count(7)?, count(8)?, count(9)?],
        last: 0,
        pursuer_return: real(10)?,
        evader_return: real(11)?,
        touched: uavs(12)?,
        touched_faces: uavs(13)?,
    })
}

/// When each episode finished: `wall.csv`, one row per episode of `episodes.csv`, in seconds of
/// running since the run first started (the segments of a resumed run add up).
pub const WALL_FILE: &str = "wall.csv";
const WALL_HEADER: &str = "episode,wall_s";

/// What the earlier segments of a run left, for `up --resume`.
#[derive(Debug)]
pub struct Earlier {
    pub point: ResumePoint,
    pub episodes: Vec<EpisodeEnd>,
    pub wall_s: Vec<f64>,
}

/// Why a run directory cannot be resumed.
#[derive(Debug, thiserror::Error)]
pub enum EarlierError {
    #[error(transparent)]
    ResumePoint(#[from] boidspe_shared::resume::ResumeError),
    #[error("cannot read {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}: not an episode table of this version (its first line differs)", .0.display())]
    NotAnEpisodeTable(PathBuf),
    #[error("{at}: a malformed row")]
    MalformedRow { at: String },
    #[error("{at}: arena {arena} of {arenas}")]
    NoSuchArena { at: String, arena: u32, arenas: usize },
    #[error("{at}: arena {arena} episode {episode}, expected episode {expected}")]
    OutOfOrder { at: String, arena: u32, episode: u32, expected: u64 },
    #[error("{} is complete: {episodes} of {budget} episodes; nothing to resume", dir.display())]
    Complete { dir: PathBuf, episodes: usize, budget: usize },
    #[error("{} holds {episodes} episodes, {} {walls}", table.display(), wall.display())]
    WallTimes { table: PathBuf, episodes: usize, wall: PathBuf, walls: usize },
    #[error("{}: its learner is `[learner] command` ({command}); only the built-in learner resumes from its checkpoint", dir.display())]
    ReplacementLearner { dir: PathBuf, command: String },
    #[error("{} is complete: self-play spent {steps} of {budget} steps; nothing to resume", dir.display())]
    SelfPlayComplete { dir: PathBuf, steps: u64, budget: u64 },
    #[error("{}: no checkpoint of the {role} learner ({} is missing)", dir.display(), replay.display())]
    NoCheckpoint { dir: PathBuf, role: &'static str, replay: PathBuf },
}

/// Reads the state of run directory `dir` (whose resolved scenario is `scenario`) into the
/// resume point of its next segment. Refuses a run with nothing to resume or that cannot be
/// resumed, saying why.
pub fn read_earlier(dir: &Path, scenario: &Scenario) -> Result<Earlier, EarlierError> {
    let arenas = scenario.total_arenas() as usize;
    let last = ResumePoint::read(dir, arenas)?;
    let read = |path: PathBuf| std::fs::read_to_string(&path).map_err(|source| EarlierError::Read { path, source });
    let table = dir.join("episodes.csv");
    let text = read(table.clone())?;
    let mut lines = text.lines();
    if lines.next() != Some(EPISODES_HEADER) {
        return Err(EarlierError::NotAnEpisodeTable(table));
    }
    let mut episodes = Vec::new();
    // Each arena's next episode: the table must hold them in order.
    let mut expected = vec![0u64; arenas];
    for (i, line) in lines.enumerate() {
        let at = format!("{}:{}", table.display(), i + 2);
        let Some(e) = parse_episode_row(line, scenario.physics.control_hz) else {
            return Err(EarlierError::MalformedRow { at });
        };
        let Some(next) = expected.get_mut(e.arena as usize) else {
            return Err(EarlierError::NoSuchArena { at, arena: e.arena, arenas });
        };
        if u64::from(e.episode) != *next {
            return Err(EarlierError::OutOfOrder { at, arena: e.arena, episode: e.episode, expected: *next });
        }
        *next += 1;
        episodes.push(e);
    }
    let budget = scenario.run.episodes as usize;
    if episodes.len() >= budget {
        return Err(EarlierError::Complete { dir: dir.into(), episodes: episodes.len(), budget });
    }
    let wall = dir.join(WALL_FILE);
    let wall_text = read(wall.clone())?;
    let wall_s: Vec<f64> = wall_text.lines().skip(1).filter_map(|l| l.split_once(',')?.1.parse().ok()).collect();
    if wall_s.len() != episodes.len() {
        return Err(EarlierError::WallTimes { table, episodes: episodes.len(), wall, walls: wall_s.len() });
    }
    if scenario.learns() {
        if !scenario.learner.command.is_empty() {
            return Err(EarlierError::ReplacementLearner {
                dir: dir.into(),
                command: scenario.learner.command.join(" "),
            });
        }
        let mut roles: Vec<_> = match &scenario.self_play {
            Some(sp) => {
                let m = PhaseMachine::replay(sp, &episodes);
                if m.phase() == Phase::Done {
                    let (steps, budget) = m.steps();
                    return Err(EarlierError::SelfPlayComplete { dir: dir.into(), steps, budget });
                }
                // The sides that learned so far; one that has yet to learn starts afresh.
                m.history().iter().filter(|r| r.episodes > 0).filter_map(|r| r.phase.learner()).collect()
            }
            None => scenario.uav_teams().filter(|t| t.learn).map(|t| t.role).collect(),
        };
        roles.sort_by_key(|r| r.index());
        roles.dedup();
        for role in roles {
            let replay = replay_path(dir, role);
            if !replay.is_file() {
                return Err(EarlierError::NoCheckpoint { dir: dir.into(), role: role.name(), replay });
            }
        }
    }
    Ok(Earlier { point: ResumePoint::after(last.segment + 1, arenas, &episodes), episodes, wall_s })
}

/// What the frozen side of self-play phase `number` (`Phase`) of scenario `base`, run directory
/// `dir`, run `run_id`, plays: a snapshot file and how it was drawn, or `None` for its latest
/// actor. `orchestrator up` passes `opponents::for_run`; a run without self-play
/// [`latest_opponent`].
pub type DrawOpponent = dyn Fn(&Scenario, Phase, u32, &Path, &str) -> Result<Option<(PathBuf, String)>, RunFailure>;

/// Every phase's frozen side plays its latest actor.
pub fn latest_opponent(
    _: &Scenario,
    _: Phase,
    _: u32,
    _: &Path,
    _: &str,
) -> Result<Option<(PathBuf, String)>, RunFailure> {
    Ok(None)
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
    /// Times the pipeline restarted after a failure (`restarts.csv`).
    pub restarts: u32,
}

/// With `--timing`: every process's peak resident memory (VmHWM, KiB), read just before the stop.
pub const MEMORY: &str = "memory.json";
/// With `--timing`: every process's context switches (voluntary and not) over the run, read just
/// before the stop.
pub const SWITCHES: &str = "switches.json";

/// What [`run`] shows and measures besides the episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reporting {
    /// Hide the per-episode lines (an evaluation prints its own).
    pub quiet: bool,
    /// Physics times every tick into `timing.json`; the run writes [`MEMORY`] and [`SWITCHES`].
    pub timing: bool,
}

/// Writes the run's resolved scenario whole or not at all: an external brain polls for this file
/// and must never read it empty or cut short (a plain write truncates first).
fn write_resolved_scenario(path: &Path, text: &str) -> std::io::Result<()> {
    let part = path.with_extension("toml.part");
    std::fs::write(&part, text)?;
    std::fs::rename(&part, path)
}

/// Runs `scenario` in `dir` (created) as run `run_id`: writes the resolved scenario, starts the
/// stages, prints and tabulates the episodes, stops and reaps the stages, and removes the run's
/// shared memory, reporting as `reporting` says. With
/// `earlier` ([`read_earlier`]) it is the next
/// segment of the run in `dir`: the scenario there stays, the tables grow, and the report holds
/// every segment's episodes. A process that fails under an `on-failure` restart policy (within
/// `restart.limit`) restarts the pipeline as the next segment, from the episodes done so far.
/// `hosting` says which stages run here: all of them, or on the learner's host of a run split
/// across hosts the learner and the link (the rollout hosts run [`run_rollout`]). `draw` gives
/// each self-play phase's frozen side its actor.
pub fn run(
    scenario: &Scenario,
    dir: &Path,
    run_id: &str,
    reporting: Reporting,
    earlier: Option<Earlier>,
    hosting: &Hosting,
    draw: &DrawOpponent,
) -> Result<RunReport, RunFailure> {
    let Reporting { quiet, timing } = reporting;
    let io = |what: &str, e: std::io::Error| RunFailure::Io(format!("{what}: {e}"));
    std::fs::create_dir_all(dir).map_err(|e| io(&format!("cannot create {}", dir.display()), e))?;
    let scenario_path = dir.join("scenario.toml");
    let text = match &earlier {
        // The stages check the text's hash: the first segment's resolved scenario, as it is.
        Some(_) => std::fs::read_to_string(&scenario_path).map_err(|e| io("cannot read the run's scenario", e))?,
        None => {
            let text = scenario.to_toml();
            write_resolved_scenario(&scenario_path, &text).map_err(|e| io("cannot write the resolved scenario", e))?;
            text
        }
    };
    let bin_dir = stage_binaries(hosting.link.is_some())?;

    let arenas = scenario.total_arenas() as usize;
    let mut point = earlier.as_ref().map_or_else(|| ResumePoint::fresh(arenas), |e| e.point.clone());
    let table_file = |name: &str, header: &str| -> Result<BufWriter<File>, RunFailure> {
        let (file, new) = point.open_table(&dir.join(name)).map_err(|e| io(&format!("cannot open {name}"), e))?;
        let mut out = BufWriter::new(file);
        if new {
            writeln!(out, "{header}").map_err(|e| io(&format!("cannot write {name}"), e))?;
        }
        Ok(out)
    };
    let mut table = table_file("episodes.csv", EPISODES_HEADER)?;
    let mut wall = table_file(WALL_FILE, WALL_HEADER)?;
    let total = scenario.run.episodes;
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(u64::from(total)) };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} episodes {msg}")
            .expect("a valid progress template"),
    );
    let (mut episodes, mut wall_s) = earlier.map_or_else(Default::default, |e| (e.episodes, e.wall_s));
    bar.set_position(episodes.len() as u64);
    // Self-play's phase machine, where it was after the earlier segments' episodes.
    let mut machine = scenario.self_play.as_ref().map(|sp| PhaseMachine::replay(sp, &episodes));
    if let Some(m) = &machine {
        bar.set_message(m.status());
    }
    let offset_s = wall_s.last().copied().unwrap_or(0.0);
    let began = std::time::Instant::now();
    let mut restarts = Vec::new();
    let outcome = loop {
        // The segment plays the run's own scenario, or in self-play the current phase's.
        let phase_scenario_of_segment;
        let (segment_scenario, segment_text, segment_path) = match &machine {
            None => (scenario, text.clone(), scenario_path.clone()),
            Some(m) => {
                let mut s = phase_scenario(scenario, m.phase(), dir);
                let number = m.history().last().expect("the machine starts in a phase").number;
                if let Some((file, how)) = draw(scenario, m.phase(), number, dir, run_id)? {
                    let mut role = "";
                    for team in s.teams.iter_mut().filter(|t| !t.learn) {
                        team.weights = Some(file.clone());
                        role = team.role.name();
                    }
                    bar.suspend(|| say!("phase {number} {}: the frozen {role} plays {how}", m.phase().name()));
                }
                let path = dir.join(PHASE_SCENARIO_FILE);
                let t = s.to_toml();
                std::fs::write(&path, &t).map_err(|e| io(&format!("cannot write {}", path.display()), e))?;
                // The warm-up counts the steps in which this phase's side learned before.
                point.steps_done = m.phase().learner().map_or(0, |role| m.learned_steps(role));
                phase_scenario_of_segment = s;
                (&phase_scenario_of_segment, t, path)
            }
        };
        let ctx = StageContext::from_text(run_id, &segment_text, &segment_path, dir)
            .map_err(|e| RunFailure::Io(e.to_string()))?;
        let launch = Launch {
            bin_dir: &bin_dir,
            run_id,
            scenario: &segment_path,
            run_dir: dir,
            timing,
            resolved: segment_scenario,
            link: hosting.link.as_ref(),
        };
        if !point.is_fresh() {
            point.write(dir).map_err(|e| RunFailure::Io(e.to_string()))?;
        }
        let phases_before = machine.as_ref().map_or(0, |m| m.history().len());
        let (result, stage_failures) = run_segment(&ctx, &launch, dir, timing, hosting, &mut |e| {
            episodes.push(*e);
            let t = offset_s + began.elapsed().as_secs_f64();
            wall_s.push(t);
            writeln!(table, "{}", episode_row(e, scenario.physics.control_hz))
                .map_err(|err| io("cannot write episodes.csv", err))?;
            writeln!(wall, "{},{t:.3}", episodes.len()).map_err(|err| io("cannot write wall.csv", err))?;
            // Both rows on disk together, episode by episode: a killed orchestrator leaves tables
            // that `--resume` can go on from.
            table
                .flush()
                .and_then(|()| wall.flush())
                .map_err(|err| io("cannot write episodes.csv and wall.csv", err))?;
            if !quiet {
                bar.suspend(|| say!("{}", episode_line(episodes.len(), total, e)));
            }
            bar.inc(1);
            let Some(m) = machine.as_mut() else { return Ok(ControlFlow::Continue(())) };
            let before = m.history().last().cloned().expect("the machine starts in a phase");
            let command = m.on_episode(Outcome::from_u32(e.outcome).unwrap_or(Outcome::Timeout), u64::from(e.ticks));
            bar.set_message(m.status());
            let ended = |how: &str| {
                let (steps, budget) = m.steps();
                format!(
                    "phase {} {} {how} after {} episodes ({steps} of {budget} steps)",
                    before.number,
                    before.phase.name(),
                    before.episodes + 1
                )
            };
            Ok(match command {
                Command::Continue => ControlFlow::Continue(()),
                Command::Switch { to } => {
                    let line = ended("passed its gate");
                    bar.suspend(|| {
                        say!(
                            "{line}: phase {} {} next, {} learns",
                            m.history().len(),
                            to.name(),
                            to.learner().map_or("", |r| r.name())
                        )
                    });
                    ControlFlow::Break(())
                }
                Command::Finish => {
                    let line = ended("ends the run: the step budget is spent");
                    bar.suspend(|| say!("{line}"));
                    ControlFlow::Break(())
                }
            })
        })?;
        match result {
            Err(failure) if restartable(&failure, scenario, restarts.len()) => {
                point = ResumePoint::after(point.segment + 1, arenas, &episodes);
                let line = format!(
                    "restart {} of {}: {failure}; the pipeline starts again from episode {} of {total} (segment {})",
                    restarts.len() + 1,
                    scenario.restart.limit,
                    episodes.len() + 1,
                    point.segment
                );
                bar.suspend(|| eprintln!("{line}"));
                restarts.push((point.segment, episodes.len(), failure.to_string()));
            }
            Err(failure) => break Err(failure),
            Ok(()) if !stage_failures.is_empty() => {
                break Err(RunFailure::Io(format!("stages failed while stopping: {}", stage_failures.join(", "))));
            }
            Ok(()) => match &machine {
                Some(m) if m.history().len() > phases_before => {
                    // A phase ended: its learner checkpointed on stop; snapshot both sides.
                    let ended = &m.history()[phases_before - 1];
                    snapshot_pool(dir, ended).map_err(|e| io("cannot snapshot the policy pool", e))?;
                    write_phases(dir, m)?;
                    if m.phase() == Phase::Done {
                        break Ok(());
                    }
                    point = ResumePoint::after(point.segment + 1, arenas, &episodes);
                }
                _ => break Ok(()),
            },
        }
    };
    if let Some(m) = &machine {
        write_phases(dir, m)?;
    }
    bar.finish_and_clear();
    table.flush().map_err(|e| io("cannot write episodes.csv", e))?;
    wall.flush().map_err(|e| io("cannot write wall.csv", e))?;
    if !restarts.is_empty() {
        let rows: String = restarts
            .iter()
            .map(|(segment, done, why)| format!("{segment},{done},\"{}\"\n", why.replace('"', "'")))
            .collect();
        // Appended to across `--resume`s: the run's restarts in all.
        let mut out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(RESTARTS_FILE))
            .map_err(|e| io("cannot open restarts.csv", e))?;
        let empty = out.metadata().map_or(true, |m| m.len() == 0);
        let header = if empty { "segment,episodes_done,failure\n" } else { "" };
        write!(out, "{header}{rows}").map_err(|e| io("cannot write restarts.csv", e))?;
    }
    outcome?;
    Ok(RunReport { dir: dir.to_path_buf(), episodes, wall_s, restarts: restarts.len() as u32 })
}

/// The link of a split run, started before the stages so that it bridges their first reports.
fn link_member(hosting: &Hosting) -> Option<Member> {
    hosting.link.as_ref().map(|_| Member { pipeline: 0, slot: ProcessSlot::Link })
}

/// What a rollout host played of a run split across hosts.
#[derive(Debug)]
pub struct RolloutReport {
    pub dir: PathBuf,
    /// Episodes its pipelines played (the learner's host tabulates them).
    pub episodes: usize,
}

/// A rollout host's part of a run split across hosts: writes the resolved scenario to `dir`,
/// creates the topics of `hosting.pipelines`, starts the link and the stages, prints the episodes
/// they play, and ends when the conducting host's stop message ends them (or, if it does not
/// come, [`FOLLOW_GRACE`](crate::conductor::FOLLOW_GRACE) after their last episode, with the
/// stop ladder). Recordings and physics' timing stay in `dir`; the learner's host writes the
/// episode table and the learner's files.
pub fn run_rollout(
    scenario: &Scenario,
    dir: &Path,
    run_id: &str,
    timing: bool,
    hosting: &Hosting,
) -> Result<RolloutReport, RunFailure> {
    let io = |what: &str, e: std::io::Error| RunFailure::Io(format!("{what}: {e}"));
    std::fs::create_dir_all(dir).map_err(|e| io(&format!("cannot create {}", dir.display()), e))?;
    let scenario_path = dir.join("scenario.toml");
    let text = scenario.to_toml();
    write_resolved_scenario(&scenario_path, &text).map_err(|e| io("cannot write the resolved scenario", e))?;
    let bin_dir = stage_binaries(true)?;
    let ctx = StageContext::from_text(run_id, &text, &scenario_path, dir).map_err(|e| RunFailure::Io(e.to_string()))?;
    let follower = Follower::<ipc::Service>::new(&ctx, &hosting.pipelines)?;
    restrict_to_owner(run_id)
        .map_err(|e| RunFailure::Io(format!("cannot restrict the run's shared memory to its user: {e}")))?;
    let launch = Launch {
        bin_dir: &bin_dir,
        run_id,
        scenario: &scenario_path,
        run_dir: dir,
        timing,
        resolved: scenario,
        link: hosting.link.as_ref(),
    };
    let here: Vec<Member> = link_member(hosting).into_iter().chain(follower.members().iter().copied()).collect();
    let mut stages = Stages::spawn(&launch, &here, &dir.join("stages.log"))?;
    let total: u64 = hosting.pipelines.iter().map(|&p| scenario.pipeline_budget(p)).sum();
    let mut played = 0usize;
    let followed = follower.follow(&mut stages, &mut |e| {
        played += 1;
        say!("{}", episode_line(played, total as u32, e));
    });
    if followed.as_ref().is_ok_and(|f| *f == Followed::NoStop) {
        eprintln!("warning: no stop message came from the learner's host; stopping this host's stages");
    }
    let (rung, stragglers) = stages.stop();
    if rung != Rung::Message {
        let names: Vec<String> = stragglers.iter().map(|s| format!("`{s}`")).collect();
        eprintln!(
            "warning: {} still ran: stopped with {}",
            names.join(", "),
            if rung == Rung::Terminate { "SIGTERM" } else { "SIGKILL" }
        );
    }
    let failures = stages.failures();
    drop(stages);
    drop(follower);
    clean_domain(run_id);
    followed?;
    if !failures.is_empty() {
        return Err(RunFailure::Io(format!("stages failed while stopping: {}", failures.join(", "))));
    }
    Ok(RolloutReport { dir: dir.to_path_buf(), episodes: played })
}

/// The scenario of the current self-play phase, as the stages of its segment read it.
pub const PHASE_SCENARIO_FILE: &str = "phase.toml";

fn write_phases(dir: &Path, m: &PhaseMachine) -> Result<(), RunFailure> {
    std::fs::write(dir.join(PHASES_FILE), m.table())
        .map_err(|e| RunFailure::Io(format!("cannot write {PHASES_FILE}: {e}")))
}

/// `restarts.csv`: one row per restart of the pipeline, `segment,episodes_done,failure`.
pub const RESTARTS_FILE: &str = "restarts.csv";

/// Whether `failure` restarts the pipeline: every process it names has the `on-failure` policy
/// and the run has restarts left.
fn restartable(failure: &RunFailure, scenario: &Scenario, done: usize) -> bool {
    let slots = failure.failed_slots();
    done < scenario.restart.limit as usize
        && !slots.is_empty()
        && slots.iter().all(|m| m.slot.restart_policy(&scenario.restart) == RestartPolicy::OnFailure)
}

/// One segment of a run: starts every stage of this host, runs the tick until the budget is spent
/// or a failure, stops and reaps the stages and removes the segment's shared memory. Returns how
/// the segment ended and the stages that ended badly while stopping.
fn run_segment(
    ctx: &StageContext,
    launch: &Launch,
    dir: &Path,
    timing: bool,
    hosting: &Hosting,
    on_episode: &mut dyn FnMut(&EpisodeEnd) -> Result<ControlFlow<()>, RunFailure>,
) -> Result<(Result<(), RunFailure>, Vec<String>), RunFailure> {
    let conductor = Conductor::<ipc::Service>::new(ctx, hosting.link.is_some())?;
    restrict_to_owner(&ctx.run_id)
        .map_err(|e| RunFailure::Io(format!("cannot restrict the run's shared memory to its user: {e}")))?;
    let here = link_member(hosting)
        .into_iter()
        .chain(conductor.members().iter().copied().filter(|m| hosting.runs(m) && !conductor.external().contains(m)))
        .collect::<Vec<_>>();
    let mut stages = Stages::spawn(launch, &here, &dir.join("stages.log"))?;
    let result = conductor.run(&mut stages, on_episode);
    if timing {
        // Read while the stages still run: the kernel forgets a process once it is reaped.
        for (file, keys) in
            [(MEMORY, &["VmHWM"][..]), (SWITCHES, &["voluntary_ctxt_switches", "nonvoluntary_ctxt_switches"][..])]
        {
            let mut fields: Vec<String> =
                stages.status_fields(keys).iter().map(|(slot, n)| format!("\"{slot}\": {n}")).collect();
            fields.push(format!("\"orchestrator\": {}", proc_status("self", keys).unwrap_or(0)));
            if let Err(e) = std::fs::write(dir.join(file), format!("{{{}}}\n", fields.join(", "))) {
                tracing::warn!("cannot write {file}: {e}");
            }
        }
    }
    let _ = conductor.stop();
    let (rung, stragglers) = stages.stop();
    if rung != Rung::Message {
        let names: Vec<String> = stragglers.iter().map(|s| format!("`{s}`")).collect();
        let how =
            if rung == Rung::Terminate { "stopped with SIGTERM" } else { "ignored SIGTERM too: killed with SIGKILL" };
        eprintln!("warning: {} did not stop when told: {how}", names.join(", "));
    }
    let stage_failures = stages.failures();
    drop(stages);
    drop(conductor);
    clean_domain(&ctx.run_id);
    Ok((result, stage_failures))
}

/// Removes what run `run_id` left of its domain once its processes are gone, saying what.
fn clean_domain(run_id: &str) {
    let stray = clean_run(run_id);
    if !stray.is_empty() {
        let paths: Vec<String> = stray.iter().map(|p| p.display().to_string()).collect();
        tracing::warn!("removed files the run left behind: {}", paths.join(", "));
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::*;

    /// Regression: an external brain read the run's scenario file between `std::fs::write`'s
    /// truncation and its write, and refused it as empty (python/tests/test_vector.py in CI).
    #[test]
    fn a_reader_never_sees_the_resolved_scenario_empty_or_cut_short() {
        let dir = std::env::temp_dir().join(format!("boidspe-resolved-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scenario.toml");
        let text = "name = \"rewritten\"\n".repeat(20_000);
        write_resolved_scenario(&path, &text).unwrap();
        let written = AtomicBool::new(false);
        let reads = std::thread::scope(|s| {
            let reader = s.spawn(|| {
                let mut reads = 0;
                while !written.load(Ordering::Relaxed) {
                    let read = std::fs::read_to_string(&path).expect("the file stays in place");
                    assert_eq!(read.len(), text.len(), "a read of the scenario file mid-write");
                    reads += 1;
                }
                reads
            });
            for _ in 0..200 {
                write_resolved_scenario(&path, &text).unwrap();
            }
            written.store(true, Ordering::Relaxed);
            reader.join().unwrap()
        });
        assert!(reads > 0);
        assert!(!dir.join("scenario.toml.part").exists(), "no part file left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_episode_row_reads_back_to_the_same_row() {
        let golden = include_str!("../../tests/golden/smoke-episodes.csv");
        let mut lines = golden.lines();
        assert_eq!(lines.next(), Some(EPISODES_HEADER));
        for line in lines {
            let e = parse_episode_row(line, 48).unwrap_or_else(|| panic!("{line}"));
            assert_eq!(episode_row(&e, 48), line);
        }
        assert_eq!(parse_episode_row("0,1,caught,1.0,,0.1,0,0,0,0,1.0,-1.0,,", 48), None, "an unknown outcome");
        let crashed = "0,1,crash,1.0000,,0.1000,1,0,1,0,1.0000,-1.0000,0;1;4,1";
        let e = parse_episode_row(crashed, 48).unwrap();
        assert_eq!(
            (e.touched, e.touched_faces, episode_row(&e, 48).as_str()),
            (0b10011, 0b10, crashed),
            "the UAVs that touched something, a face"
        );
        assert_eq!(parse_episode_row("0,1,crash,1.0,,0.1,1,0,1,0,1.0,-1.0,64,", 48), None, "a UAV index past 63");
        assert_eq!(
            parse_episode_row("0,1,crash,1.0,,0.1,1,0,1,0,1.0,-1.0,1,x", 48),
            None,
            "a face column that is not a list"
        );
        assert_eq!(parse_episode_row("0,1,timeout,1.0", 48), None, "a short row");
    }
}
