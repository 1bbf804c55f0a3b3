//! Helpers for the end-to-end tests: the workspace's binaries, the repository's files, and the
//! whole pipeline run as threads of this process.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Output, Stdio};

use boidspe_orchestrator::conductor::{Conductor, NoWatch, RunFailure};
use boidspe_shared::messages::{
    ACTION, ActionHeader, EpisodeEnd, FRAME, FrameHeader, HealthKind, Member, ProcessSlot, UavState,
};
use boidspe_shared::scenario::Scenario;
use boidspe_shared::stage::{Ended, StageContext, StageError, StageLinks};
use iceoryx2::prelude::local;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the repository").to_path_buf()
}

/// A binary of the workspace, in the target folder this test runs from. `cargo test` builds only
/// the tested package's own binaries, so `./scripts/test.sh` builds the workspace's first.
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>/deps/<test>");
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing: build the binaries first (./scripts/test.sh does: cargo build --workspace --bins)",
        path.display()
    );
    path
}

/// A fresh directory under the system's temp folder.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("boidspe-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Runs the orchestrator with `args`.
pub fn orchestrator(args: &[&str]) -> Output {
    Command::new(binary("orchestrator")).args(args).current_dir(repo()).output().expect("orchestrator runs")
}

/// `orchestrator up` started in the background, its output captured; `extra` goes on its
/// command line.
pub fn spawn_up(scenario: &str, runs: &Path, extra: &[&str]) -> Child {
    Command::new(binary("orchestrator"))
        .args(["up", scenario, "--runs-dir", runs.to_str().unwrap()])
        .args(extra)
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("orchestrator starts")
}

/// [`spawn_up`] read until its output has a line containing `line`: returns it, the reader of
/// the rest of its stdout, and what it printed so far.
pub fn up_until(scenario: &Path, runs: &Path, line: &str) -> (Child, BufReader<ChildStdout>, String) {
    let mut child = spawn_up(scenario.to_str().unwrap(), runs, &[]);
    let (stdout, seen) = read_until(&mut child, line);
    (child, stdout, seen)
}

/// Reads a spawned orchestrator's stdout until a line containing `line`: the reader of the rest,
/// and what it printed so far.
pub fn read_until(child: &mut Child, line: &str) -> (BufReader<ChildStdout>, String) {
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout is piped"));
    let mut seen = String::new();
    while !seen.contains(line) {
        assert!(stdout.read_line(&mut seen).unwrap() > 0, "the run ended before `{line}`:\n{seen}");
    }
    (stdout, seen)
}

/// The directory of the one run under `runs` (a run killed before it printed its `run:` line).
pub fn only_run_dir(runs: &Path) -> PathBuf {
    let dirs: Vec<_> = std::fs::read_dir(runs).unwrap().flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs[0].clone()
}

/// Sends `signal` to process `pid`.
pub fn signal(pid: u32, signal: i32) {
    // SAFETY: kill takes plain integers; the pid is a process the test started or found.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::kill(pid as i32, signal) };
    assert_eq!(rc, 0, "kill({pid}, {signal})");
}

/// The run directory named on the orchestrator's last line of output (`run: <dir>`).
pub fn run_dir(output: &Output) -> PathBuf {
    run_dir_of(&String::from_utf8_lossy(&output.stdout))
}

/// The run directory named on the last line of the orchestrator's `stdout`.
pub fn run_dir_of(stdout: &str) -> PathBuf {
    let last = stdout.lines().last().unwrap_or_default();
    let dir = last.strip_prefix("run: ").unwrap_or_else(|| panic!("last line is not `run: <dir>`: {last:?}\n{stdout}"));
    repo().join(dir)
}

/// Runs the whole pipeline (physics, controller, one policy per agent, the learner) as threads of this process
/// over iceoryx2 `local` services, and returns its episodes.
pub fn run_in_process(scenario: &Scenario, run_dir: &Path) -> Result<Vec<EpisodeEnd>, RunFailure> {
    run_in_process_with(scenario, run_dir, None)
}

/// A stage that comes up like the real policy of `agent` (its ports, a ready report) and then
/// stops responding until `release` fires.
fn hung_policy(ctx: &StageContext, agent: u32, release: std::sync::mpsc::Receiver<()>) -> Result<Ended, StageError> {
    let bus = ctx.join::<local::Service>(ProcessSlot::Policy(agent))?;
    let _frames = bus.slice_inlet::<FrameHeader, UavState>(&FRAME)?;
    let _actions = bus.slice_outlet::<ActionHeader, [f32; 4]>(ACTION.of(agent), ctx.scenario.arena.count as usize)?;
    let links = StageLinks::new(&bus, ProcessSlot::Policy(agent), ctx.scenario.run.poll_spins)?;
    links.report(HealthKind::Ready, 0)?;
    let _ = release.recv();
    Ok(Ended::Stopped)
}

/// [`run_in_process`], with the stage in `hang` (pipeline 0's) replaced by one that stops
/// responding after it came up.
pub fn run_in_process_with(
    scenario: &Scenario,
    run_dir: &Path,
    hang: Option<ProcessSlot>,
) -> Result<Vec<EpisodeEnd>, RunFailure> {
    let text = scenario.to_toml();
    let path = run_dir.join("scenario.toml");
    std::fs::write(&path, &text).expect("write the resolved scenario");
    static RUNS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let run_id = format!("inproc-{}-{}-{n}", scenario.name, std::process::id());
    let ctx = StageContext::from_text(&run_id, &text, &path, run_dir).expect("a valid scenario");
    let conductor = Conductor::<local::Service>::new(&ctx, false)?;
    let (release, released) = std::sync::mpsc::channel();
    let mut released = Some(released);
    let stages: Vec<_> = conductor
        .members()
        .iter()
        .map(|&member| {
            let (slot, ctx) = (member.slot, StageContext { pipeline: member.pipeline, ..ctx.clone() });
            let hung =
                if Some(member) == hang.map(|slot| Member { pipeline: 0, slot }) { released.take() } else { None };
            std::thread::spawn(move || {
                if let (Some(release), ProcessSlot::Policy(agent)) = (hung, slot) {
                    return hung_policy(&ctx, agent, release);
                }
                let bus = ctx.join::<local::Service>(slot)?;
                match slot {
                    ProcessSlot::Physics => boidspe_physics::stage::run(&ctx, &bus, None),
                    ProcessSlot::Controller => boidspe_controller::stage::run(&ctx, &bus),
                    ProcessSlot::Policy(agent) => boidspe_policy::stage::run(&ctx, &bus, agent),
                    ProcessSlot::Learner => boidspe_learner::stage::run(&ctx, &bus),
                    ProcessSlot::Link => unreachable!("a run of threads on one host has no link"),
                }
            })
        })
        .collect();
    let mut episodes = Vec::new();
    let result = conductor.run(&mut NoWatch, &mut |e| {
        episodes.push(*e);
        Ok(std::ops::ControlFlow::Continue(()))
    });
    conductor.stop()?;
    drop(release);
    let joined: Result<Vec<_>, _> = stages.into_iter().map(|s| s.join().expect("a stage thread panicked")).collect();
    drop(conductor);
    boidspe_orchestrator::cleanup::clean_run(&run_id);
    joined.map_err(|e| RunFailure::Io(e.to_string()))?;
    result.map(|()| episodes)
}

/// Processes whose command line mentions `needle` (other than this test's own).
pub fn processes_mentioning(needle: &str) -> Vec<u32> {
    let me = std::process::id();
    std::fs::read_dir("/proc")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()))
        .filter(|&pid| pid != me)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| String::from_utf8_lossy(&c).contains(needle))
        })
        .collect()
}

/// Files of run `run_id`'s iceoryx2 domain in shared memory and iceoryx2's runtime folders.
pub fn shm_leftovers(run_id: &str) -> Vec<String> {
    boidspe_orchestrator::cleanup::leftovers(run_id).iter().map(|p| p.display().to_string()).collect()
}

/// Nothing of run `run_id` (directory `run_dir`) is left in shared memory or alive.
pub fn assert_clean_run(run_id: &str, run_dir: &Path) {
    let leftovers = shm_leftovers(run_id);
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
    let alive = processes_mentioning(&run_dir.to_string_lossy());
    assert!(alive.is_empty(), "processes of the run still alive: {alive:?}");
}

/// A run of `orchestrator up`, whose id is its directory's name.
pub fn assert_clean(run_dir: &Path) {
    assert_clean_run(&run_dir.file_name().unwrap().to_string_lossy(), run_dir);
}

/// Children of `parent` whose executable name is `comm`.
pub fn child_named(parent: u32, comm: &str) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        let (name, rest) = stat.split_once(") ")?;
        let name = name.split_once(" (")?.1;
        let ppid: u32 = rest.split_whitespace().nth(1)?.parse().ok()?;
        (ppid == parent && name == comm).then_some(pid)
    })
}

/// The value of `key=…` on the first line of the stages' `log` that contains `message` (the
/// tracing format: ` key=value` fields).
pub fn logged(log: &str, message: &str, key: &str) -> String {
    let line = log.lines().find(|l| l.contains(message)).unwrap_or_else(|| panic!("no `{message}` in\n{log}"));
    let at = line.find(&format!(" {key}=")).unwrap_or_else(|| panic!("no {key} in {line}")) + key.len() + 2;
    line[at..].split(' ').next().unwrap().to_string()
}

/// `episodes.csv` in `dir` holds `budget` episodes, each arena's numbered from 0 without a gap or
/// a repeat (what a resumed or restarted run must keep).
pub fn assert_every_episode_once(dir: &Path, budget: usize) {
    let table = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + budget, "{table}");
    let mut next = std::collections::HashMap::<u32, u32>::new();
    for row in table.lines().skip(1) {
        let f: Vec<u32> = row.split(',').take(2).map(|v| v.parse().unwrap()).collect();
        let expected = next.entry(f[0]).or_insert(0);
        assert_eq!(f[1], *expected, "{row}");
        *expected += 1;
    }
}
