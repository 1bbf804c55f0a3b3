//! `orchestrator up | validate | eval | crossplay | plot | approach | clean`: the command a user types.

use std::path::PathBuf;
use std::process::ExitCode;

use boidspe_orchestrator::approach::approach_of_runs;
use boidspe_orchestrator::cleanup::clean_stale;
use boidspe_orchestrator::conductor::{Endpoints, HostPart, Hosting, RunFailure};
use boidspe_orchestrator::crossplay::{CrossPlayError, Selection, cross_play};
use boidspe_orchestrator::eval::evaluate;
use boidspe_orchestrator::learning::{curve, first_reaching, trained_scenario, write_curve};
use boidspe_orchestrator::opponents;
use boidspe_orchestrator::plot::{PlotError, plot_run};
use boidspe_orchestrator::run::{self, Reporting, new_run_id, read_earlier, run, run_rollout};
use boidspe_orchestrator::say;
use boidspe_orchestrator::selfplay::{PHASES_FILE, PhaseMachine};
use boidspe_orchestrator::supervisor::{LearnerCheckError, check_learner_keys};
use boidspe_shared::messages::Outcome;
use boidspe_shared::scenario::{Flight, Scenario};
use boidspe_shared::stage::{EXIT_BAD_INPUT, EXIT_FAILURE, init_tracing, orphan_guard};
use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(name = "orchestrator", about = "Runs boids-pe pursuit-evasion scenarios as a multi-process pipeline")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario: every stage as its own process, episodes until the scenario's budget.
    Up(UpArgs),
    /// Check a scenario file and exit (0 valid, 2 invalid).
    Validate { scenario: PathBuf },
    /// The paper's protocol: trials × episodes with learning and exploration off.
    Eval {
        scenario: PathBuf,
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
        trials: u32,
        #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        episodes: u32,
        #[arg(long, default_value = "runs")]
        runs_dir: PathBuf,
        /// Fly the scenario this way instead of as its `[physics] flight` says: `kinematic` moves
        /// every UAV at its commanded velocity, which separates a strategy from the airframes.
        #[arg(long, value_enum)]
        flight: Option<Flight>,
    },
    /// Remove the shared memory of runs whose processes are all gone (an orchestrator killed with
    /// SIGKILL leaves it); runs in progress are left alone. `up` does this at its start too.
    Clean {
        /// Leave domains with a file modified more recently than this many seconds.
        #[arg(long, default_value_t = STALE_AFTER_S)]
        min_age_s: u64,
    },
    /// Trajectory plots of a run directory: x, y, z against time and a top view per episode,
    /// written to <RUN_DIR>/plots/ (`up` and `eval` do this at the end of every run).
    Plot {
        run_dir: PathBuf,
        /// Plot at most this many episodes, the first ones.
        #[arg(long, default_value_t = PLOTTED_EPISODES)]
        max_episodes: usize,
    },
    /// The cross-play table of a self-play run's policy pool: every pursuer snapshot against every
    /// evader snapshot (exploration off, the same seeds for every pair), as a CSV, a Markdown
    /// table and a heat map, and a rating per snapshot; written to <RUN_DIR>/crossplay/.
    Crossplay {
        run_dir: PathBuf,
        /// Episodes per pair.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
        episodes: u32,
        /// Only the last this many snapshots of each side.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..), conflicts_with = "spread")]
        last: Option<u64>,
        /// Only this many snapshots of each side, evenly spaced from its first to its last: whether
        /// either side improved over the whole run.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        spread: Option<u64>,
    },
    /// Where the episodes' time goes: for each outcome, when the nearest pursuer first came
    /// within each distance of the evader and how low the evader flew, and for the captures how
    /// long they took from there and where the evader was caught. Reads the recordings of one or
    /// more run directories (of an eval, its trial-N/ directories), pooled; prints a Markdown table.
    Approach {
        #[arg(required = true)]
        run_dirs: Vec<PathBuf>,
        /// Distances (m) of the nearest pursuer from the evader, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = [0.5, 0.3])]
        within: Vec<f64>,
    },
}

/// `orchestrator up`'s arguments.
#[derive(clap::Args)]
struct UpArgs {
    /// The scenario file (left out with --resume).
    #[arg(required_unless_present = "resume")]
    scenario: Option<PathBuf>,
    /// Where run directories go.
    #[arg(long, default_value = "runs")]
    runs_dir: PathBuf,
    /// Go on with the run in RUN_DIR where it stopped (Ctrl-C): its scenario, the learner's
    /// checkpoint and replay buffer, each arena's next episode, the rest of the budget.
    #[arg(long, value_name = "RUN_DIR", conflicts_with = "scenario")]
    resume: Option<PathBuf>,
    /// Time every tick in physics (wall clock) and report the distribution and physics' own
    /// part of it (timing.json), every process's peak resident memory (memory.json) and its
    /// context switches (switches.json).
    #[arg(long)]
    timing: bool,
    /// The part of a run split across hosts that this host plays: `learner` (the learner, and
    /// the conductor of the run) or `rollout` (rollout pipelines); `all` on one host.
    #[arg(long, value_enum, default_value = "all")]
    role: HostPart,
    /// Zenoh endpoint this host's link listens on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint of another host's link to connect to, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// The pipelines a rollout host plays (`[scale] pipelines`), e.g. 0,1; all if left out.
    #[arg(long, value_delimiter = ',')]
    pipelines: Vec<u32>,
    /// The run's id (letters, digits, `-` and `_`), and so its directory under --runs-dir and
    /// its iceoryx2 domain; a fresh one from the scenario's name if left out. The program
    /// that drives an external brain names the run it then joins.
    #[arg(long, value_parser = parse_run_id, conflicts_with = "resume")]
    run_id: Option<String>,
}

/// A run id given on the command line: it names a directory and a shared-memory domain.
fn parse_run_id(id: &str) -> Result<String, String> {
    let fits = !id.is_empty() && id.len() <= 100;
    if fits && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
        Ok(id.into())
    } else {
        Err("1 to 100 letters, digits, `-` and `_`".into())
    }
}

/// Seconds after which a run domain without live nodes counts as stale.
const STALE_AFTER_S: u64 = 60;

/// Cleans stale run domains, saying what it removed.
fn clean_stale_runs(min_age_s: u64) {
    let cleaned = clean_stale(std::time::Duration::from_secs(min_age_s));
    for (prefix, files) in &cleaned {
        eprintln!("cleaned a stale run: {files} files of domain {prefix}");
    }
}

/// Episodes that `up` and `eval` plot at the end of a run.
const PLOTTED_EPISODES: usize = 20;

/// Plots a finished run; a failure is reported, the run's result stands.
fn plot_after_run(dir: &std::path::Path) {
    match plot_run(dir, PLOTTED_EPISODES) {
        Ok(files) => say!("plots: {} ({} files)", dir.join("plots").display(), files.len()),
        Err(e) => eprintln!("warning: no plots: {e}"),
    }
}

/// Prints an evaluation's table and plots its first trial when the scenario records.
fn show_evaluation(dir: &std::path::Path, record: bool) {
    match std::fs::read_to_string(dir.join("eval.md")) {
        Ok(table) => say!(text: table),
        Err(e) => eprintln!("warning: cannot read back eval.md: {e}"),
    }
    if record {
        plot_after_run(&dir.join("trial-1"));
    }
}

/// Exit status for Ctrl-C, as shells report SIGINT; every interruption ends so.
const EXIT_INTERRUPTED: u8 = 130;

/// Why a subcommand did not succeed. [`Failure::exit`] is the one mapping from it to what the
/// user sees and the exit status: 1 a failure, 2 bad input, 130 interrupted.
enum Failure {
    /// A scenario, a flag or a run directory that cannot be used (exit 2).
    BadInput(String),
    /// A run or evaluation that failed or was interrupted, with its run directory.
    Run(RunFailure, PathBuf),
    /// Anything else that failed (exit 1).
    Failed(String),
}

impl Failure {
    fn exit(self) -> ExitCode {
        match self {
            Failure::BadInput(message) => {
                eprintln!("error: {message}");
                ExitCode::from(EXIT_BAD_INPUT)
            }
            Failure::Failed(message) => {
                eprintln!("error: {message}");
                ExitCode::from(EXIT_FAILURE)
            }
            Failure::Run(e, dir) => {
                eprintln!("error: {e}");
                let log = dir.join("stages.log");
                if log.is_file()
                    && matches!(
                        e,
                        RunFailure::ProcessExited { .. } | RunFailure::Hung { .. } | RunFailure::StartTimeout { .. }
                    )
                {
                    eprintln!("the stages' log: {}", log.display());
                }
                if dir.join("checkpoint").is_dir() {
                    say!("to go on with it: orchestrator up --resume {}", dir.display());
                }
                say!("run: {}", dir.display());
                ExitCode::from(if matches!(e, RunFailure::Interrupted) { EXIT_INTERRUPTED } else { EXIT_FAILURE })
            }
        }
    }
}

/// The scenario at `path`, with the built-in learner's own keys checked where it will train.
fn load(path: &std::path::Path) -> Result<Scenario, Failure> {
    let s = Scenario::load(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    if s.learns() && s.learner.command.is_empty() {
        check_learner_keys(path).map_err(|e| match e {
            LearnerCheckError::Refused(message) => Failure::BadInput(message),
            e @ LearnerCheckError::NotAsked(_) => Failure::Failed(e.to_string()),
        })?;
    }
    Ok(s)
}

/// After a learning run: the learning curve, the wall time to a 95% capture rate, and the
/// evaluation of the learned actors (`<run>/eval/`).
fn report_learning(
    s: &Scenario,
    file: &std::path::Path,
    report: &boidspe_orchestrator::run::RunReport,
    run_id: &str,
) -> Result<(), Failure> {
    let points = curve(&report.episodes, &report.wall_s);
    match write_curve(&report.dir, &s.name, &points) {
        Ok(png) => say!("learning curve: {}", png.display()),
        Err(e) => eprintln!("warning: no learning curve: {e}"),
    }
    if s.self_play.is_some() {
        // Across phases the capture rate measures whichever side learns; the phases tell more.
        say!("self-play phases: {}", report.dir.join(PHASES_FILE).display());
    } else {
        match first_reaching(&points, 0.95) {
            Some(p) => say!(
                "95% capture rate over the last {} training episodes: at {:.1} s, {} steps",
                boidspe_orchestrator::learning::WINDOW,
                p.wall_s,
                p.steps
            ),
            None => {
                say!("95% capture rate over {} training episodes: not reached", boidspe_orchestrator::learning::WINDOW)
            }
        }
    }
    let trained = trained_scenario(s, &report.dir);
    let dir = report.dir.join("eval");
    let (trials, episodes) = (s.run.eval_trials, s.run.eval_episodes);
    let command =
        format!("orchestrator up {} (evaluation of the learned actors, {trials} × {episodes})", file.display());
    match evaluate(&trained, &dir, &format!("{run_id}-eval"), trials, episodes, &command) {
        Ok((dir, _)) => {
            show_evaluation(&dir, s.run.record);
            Ok(())
        }
        Err(e) => Err(Failure::Run(e, dir)),
    }
}

fn main() -> ExitCode {
    init_tracing();
    boidspe_orchestrator::supervisor::stop_on_hangup();
    let result = match Cli::parse().command {
        Command::Validate { scenario } => validate(&scenario),
        Command::Clean { min_age_s } => {
            clean_stale_runs(min_age_s);
            Ok(())
        }
        Command::Up(args) => up(args),
        Command::Plot { run_dir, max_episodes } => plot(&run_dir, max_episodes),
        Command::Approach { run_dirs, within } => approach(&run_dirs, &within),
        Command::Crossplay { run_dir, episodes, last, spread } => {
            let selection = match (last, spread) {
                (Some(k), _) => Selection::Last(k as usize),
                (None, Some(k)) => Selection::Spread(k as usize),
                (None, None) => Selection::All,
            };
            crossplay(&run_dir, episodes, selection)
        }
        Command::Eval { scenario, trials, episodes, runs_dir, flight } => {
            eval(&scenario, trials, episodes, &runs_dir, flight)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => failure.exit(),
    }
}

fn validate(scenario: &std::path::Path) -> Result<(), Failure> {
    let s = load(scenario)?;
    let pipelines = match s.scale.pipelines {
        1 => String::new(),
        n => format!(" in each of {n} pipelines"),
    };
    say!(
        "{}: valid ({} arenas × {} UAVs{pipelines}, {} episodes)",
        scenario.display(),
        s.arena.count,
        s.uavs_per_arena(),
        s.run.episodes
    );
    Ok(())
}

fn up(args: UpArgs) -> Result<(), Failure> {
    let UpArgs { scenario, runs_dir, resume, timing, role, listen, connect, pipelines, run_id } = args;
    let endpoints = Endpoints { listen, connect };
    if resume.is_some() && role != HostPart::All {
        return Err(Failure::BadInput(
            "--resume goes on with a run on one host; a run split across hosts does not resume".into(),
        ));
    }
    let (scenario, resume) = match (scenario, resume) {
        (_, Some(dir)) if !dir.join("scenario.toml").is_file() => {
            return Err(Failure::BadInput(format!(
                "cannot resume: {} is not a run directory (it has no scenario.toml)",
                dir.display()
            )));
        }
        (_, Some(dir)) => (dir.join("scenario.toml"), Some(dir)),
        (Some(file), None) => (file, None),
        (None, None) => unreachable!("clap asks for a scenario unless --resume is given"),
    };
    let s = load(&scenario)?;
    let earlier = match &resume {
        Some(dir) => {
            let e = read_earlier(dir, &s).map_err(|e| Failure::BadInput(format!("cannot resume: {e}")))?;
            let phase = s
                .self_play
                .as_ref()
                .map_or(String::new(), |sp| format!("; self-play {}", PhaseMachine::replay(sp, &e.episodes).status()));
            say!(
                "resuming {}: segment {}, {} of {} episodes done{phase}",
                dir.display(),
                e.point.segment,
                e.episodes.len(),
                s.run.episodes
            );
            Some(e)
        }
        None => None,
    };
    let hosting = Hosting::for_role(&s, role, endpoints, pipelines).map_err(|e| Failure::BadInput(e.to_string()))?;
    // (A run split across hosts learns, which no scenario with an external brain does: refused
    // above.) The program that drives the external brain started this run: the run ends with
    // it, however it ends (SIGKILL included), and removes its shared memory.
    if !s.external_agents().is_empty() {
        orphan_guard();
    }
    clean_stale_runs(STALE_AFTER_S);
    let run_id = run_id.unwrap_or_else(|| new_run_id(&s.name));
    let dir = resume.unwrap_or_else(|| runs_dir.join(&run_id));
    if earlier.is_none() && dir.exists() {
        return Err(Failure::BadInput(format!(
            "run directory {} exists already: give another --run-id",
            dir.display()
        )));
    }
    if role == HostPart::Rollout {
        let report = run_rollout(&s, &dir, &run_id, timing, &hosting).map_err(|e| Failure::Run(e, dir.clone()))?;
        say!(
            "{} episodes played in pipelines {:?}; the learner's host holds the run's tables",
            report.episodes,
            hosting.pipelines
        );
        if s.run.record {
            plot_after_run(&report.dir);
        }
        say!("run: {}", report.dir.display());
        return Ok(());
    }
    // A run that an external brain's program plays can go on for millions of episodes: that
    // program sees each, and episodes.csv keeps them.
    let quiet = !s.external_agents().is_empty();
    let report = run(&s, &dir, &run_id, Reporting { quiet, timing }, earlier, &hosting, &opponents::for_run)
        .map_err(|e| Failure::Run(e, dir.clone()))?;
    let captures = report.episodes.iter().filter(|e| e.outcome == Outcome::Capture as u32).count();
    say!("{} episodes, {captures} captures", report.episodes.len());
    if timing {
        for (label, file) in
            [("tick timing", "timing.json"), ("peak RSS (KiB)", run::MEMORY), ("context switches", run::SWITCHES)]
        {
            match std::fs::read_to_string(report.dir.join(file)) {
                Ok(t) => say!(text: format!("{label}: {t}")),
                Err(e) => eprintln!("warning: no {file}: {e}"),
            }
        }
    }
    // A split run's recordings are on its rollout hosts, which plot them.
    if s.run.record && role == HostPart::All {
        plot_after_run(&report.dir);
    }
    if s.learns() {
        report_learning(&s, &scenario, &report, &run_id)?;
    }
    say!("run: {}", report.dir.display());
    Ok(())
}

fn plot(run_dir: &std::path::Path, max_episodes: usize) -> Result<(), Failure> {
    match plot_run(run_dir, max_episodes) {
        Ok(files) => {
            for f in &files {
                say!("{}", f.display());
            }
            Ok(())
        }
        Err(e @ PlotError::Input(_)) => Err(Failure::BadInput(e.to_string())),
        Err(e) => Err(Failure::Failed(e.to_string())),
    }
}

fn approach(run_dirs: &[PathBuf], within: &[f64]) -> Result<(), Failure> {
    if let Some(bad) = within.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(Failure::BadInput(format!("--within: {bad} is not a distance above 0 m")));
    }
    let dirs: Vec<&std::path::Path> = run_dirs.iter().map(PathBuf::as_path).collect();
    let table = approach_of_runs(&dirs, within).map_err(|e| Failure::BadInput(e.to_string()))?;
    say!(text: table);
    Ok(())
}

fn crossplay(dir: &std::path::Path, episodes: u32, selection: Selection) -> Result<(), Failure> {
    let path = dir.join("scenario.toml");
    let s =
        Scenario::load(&path).map_err(|e| Failure::BadInput(format!("{}: not a run directory: {e}", dir.display())))?;
    if s.self_play.is_none() {
        return Err(Failure::BadInput(format!(
            "{}: scenario `{}` has no [self_play]: only a self-play run has a policy pool",
            dir.display(),
            s.name
        )));
    }
    clean_stale_runs(STALE_AFTER_S);
    let command = format!("orchestrator crossplay {} --episodes {episodes}{}", dir.display(), selection.flag());
    let run_id = new_run_id(&format!("{}-crossplay", s.name));
    match cross_play(&s, dir, episodes, selection, &run_id, &command) {
        Ok((table, out)) => {
            say!(text: table);
            say!("cross-play: {}", out.display());
            Ok(())
        }
        Err(CrossPlayError::Run { dir, failure }) => Err(Failure::Run(failure, dir)),
        Err(e @ (CrossPlayError::Pool { .. } | CrossPlayError::Read { .. })) => Err(Failure::BadInput(e.to_string())),
        Err(e) => Err(Failure::Failed(e.to_string())),
    }
}

fn eval(
    scenario: &std::path::Path,
    trials: u32,
    episodes: u32,
    runs_dir: &std::path::Path,
    flight: Option<Flight>,
) -> Result<(), Failure> {
    let s = load(scenario)?;
    if !s.external_agents().is_empty() {
        return Err(Failure::BadInput(format!(
            "{}: an external brain plays where the program that starts the run says (python/: boidspe.make_vec), not in an evaluation",
            scenario.display()
        )));
    }
    let s = match flight {
        None => s,
        Some(f) => {
            s.flown(f).map_err(|message| Failure::BadInput(format!("{}: --flight: {message}", scenario.display())))?
        }
    };
    clean_stale_runs(STALE_AFTER_S);
    let run_id = new_run_id(&format!("{}-eval", s.name));
    let dir = runs_dir.join(&run_id);
    let flown = flight.map_or(String::new(), |f| {
        format!(" --flight {}", f.to_possible_value().expect("no skipped variants").get_name())
    });
    let command = format!("orchestrator eval {} --trials {trials} --episodes {episodes}{flown}", scenario.display());
    let (dir, _) = evaluate(&s, &dir, &run_id, trials, episodes, &command).map_err(|e| Failure::Run(e, dir.clone()))?;
    show_evaluation(&dir, s.run.record);
    say!("run: {}", dir.display());
    Ok(())
}
