//! The stage processes of a run: spawned in one process group of their own (so that a Ctrl-C at
//! the terminal reaches only the orchestrator, which then stops them in order), watched, stopped
//! with a ladder (stop message → SIGTERM → SIGKILL) and reaped.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use boidspe_shared::messages::{Member, ProcessSlot};
use boidspe_shared::scenario::Scenario;

use crate::conductor::{Endpoints, Exits, RunFailure, Watch};

/// The sum of numeric fields `keys` of `/proc/<pid>/status` (`pid` "self": this process); `None`
/// when the process is gone or a field is missing.
pub fn proc_status(pid: &str, keys: &[&str]) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    keys.iter()
        .map(|key| {
            let line = status.lines().find(|l| l.strip_prefix(key).is_some_and(|rest| rest.starts_with(':')))?;
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        })
        .sum()
}

/// How long each rung of the stop ladder waits for the processes to exit.
pub const LADDER_STEP: Duration = Duration::from_secs(2);

/// How long the stop message's rung waits for a learner still finishing once every other stage
/// has exited: at a stop a learner trains what the last meeting owes (768 updates in 4v1
/// self-play, over 2 s on a loaded 2-core machine) and writes its weights and a checkpoint of
/// its replay buffer, and a SIGTERM in the middle of that would leave the run to a SIGKILL.
pub const LEARNER_FINISH: Duration = Duration::from_secs(30);

/// Where a run's stage binaries are: beside the orchestrator's own executable, where cargo builds
/// every binary of the workspace. `link`: the run is split across hosts and needs the link too.
pub fn stage_binaries(link: bool) -> Result<PathBuf, RunFailure> {
    let exe =
        std::env::current_exe().map_err(|e| RunFailure::Io(format!("cannot locate the orchestrator binary: {e}")))?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    for name in ["physics", "policy", "controller", "learner"] {
        if !dir.join(name).is_file() {
            return Err(RunFailure::Io(format!(
                "the `{name}` binary is not beside the orchestrator in {}; build the workspace (cargo build --release --workspace)",
                dir.display()
            )));
        }
    }
    if link && !dir.join("link").is_file() {
        return Err(RunFailure::Io(format!(
            "a run split across hosts needs the `link` binary beside the orchestrator in {}; build it (Zenoh: ~7 minutes on 2 cores): \
             cargo build --release -p boidspe-link --features zenoh",
            dir.display()
        )));
    }
    Ok(dir)
}

/// Why a scenario's learner keys were not accepted.
#[derive(Debug, thiserror::Error)]
pub enum LearnerCheckError {
    /// The learner refused them: its message, naming the file, the line and the key.
    #[error("{0}")]
    Refused(String),
    /// The learner could not be asked.
    #[error("cannot check the scenario's [learner] keys: {0}")]
    NotAsked(String),
}

/// Asks the built-in learner (`learner --check`) whether it trains with `file`'s
/// `[learner] algorithm` and `[learner.<algorithm>]` keys, which only it reads, so that a wrong
/// one stops a run before anything starts.
pub fn check_learner_keys(file: &Path) -> Result<(), LearnerCheckError> {
    let learner = stage_binaries(false).map_err(|e| LearnerCheckError::NotAsked(e.to_string()))?.join("learner");
    let out = Command::new(&learner)
        .arg("--check")
        .arg(file)
        .output()
        .map_err(|e| LearnerCheckError::NotAsked(format!("cannot run {}: {e}", learner.display())))?;
    let said = String::from_utf8_lossy(&out.stderr);
    let said = said.trim().strip_prefix("error: ").unwrap_or(said.trim()).to_string();
    match out.status.code() {
        Some(0) => Ok(()),
        Some(2) => Err(LearnerCheckError::Refused(said)),
        _ => Err(LearnerCheckError::NotAsked(format!("{} --check ended {}: {said}", learner.display(), out.status))),
    }
}

/// What every stage is told about its run.
pub struct Launch<'a> {
    pub bin_dir: &'a Path,
    pub run_id: &'a str,
    pub scenario: &'a Path,
    pub run_dir: &'a Path,
    /// Ask physics to time every tick (`timing.json`).
    pub timing: bool,
    /// The resolved scenario: which programs replace the built-in stages (`[learner] command`,
    /// `[[team]] command`).
    pub resolved: &'a Scenario,
    /// Where the link of a run split across hosts listens and connects.
    pub link: Option<&'a Endpoints>,
}

struct Stage {
    slot: Member,
    child: Child,
    status: Option<ExitStatus>,
}

/// The running stage processes of one run.
pub struct Stages {
    stages: Vec<Stage>,
    group: i32,
}

impl Stages {
    /// Starts `members` (each pipeline's physics, controller and policies, then the learner if the
    /// run learns), in that order, in one new process group. Their stdout and stderr go to `log`
    /// in the run directory.
    pub fn spawn(launch: &Launch, members: &[Member], log: &Path) -> Result<Self, RunFailure> {
        let mut stages = Self { stages: Vec::new(), group: 0 };
        for &member in members {
            let bin = |name: &str| launch.bin_dir.join(name);
            let (program, mut extra): (PathBuf, Vec<String>) = match member.slot {
                ProcessSlot::Physics if launch.timing => (bin("physics"), vec!["run".into(), "--timing".into()]),
                ProcessSlot::Physics => (bin("physics"), vec!["run".into()]),
                ProcessSlot::Controller => (bin("controller"), vec![]),
                ProcessSlot::Policy(agent) => {
                    let team =
                        launch.resolved.uav_teams().nth(agent as usize).expect("a policy per agent of the arena");
                    let (program, mut args) = replacement(&team.command).unwrap_or_else(|| (bin("policy"), vec![]));
                    args.extend(["--agent".into(), agent.to_string()]);
                    (program, args)
                }
                ProcessSlot::Learner => {
                    replacement(&launch.resolved.learner.command).unwrap_or_else(|| (bin("learner"), vec![]))
                }
                ProcessSlot::Link => {
                    let endpoints = launch.link.cloned().unwrap_or_default();
                    let listen = endpoints.listen.into_iter().flat_map(|e| ["--listen".into(), e]);
                    (
                        bin("link"),
                        listen.chain(endpoints.connect.into_iter().flat_map(|e| ["--connect".into(), e])).collect(),
                    )
                }
            };
            // The learner and the link serve every pipeline.
            if !matches!(member.slot, ProcessSlot::Learner | ProcessSlot::Link) {
                extra.extend(["--pipeline".into(), member.pipeline.to_string()]);
            }
            let stderr = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(log)
                .map_err(|e| RunFailure::Io(format!("cannot open {}: {e}", log.display())))?;
            let mut command = Command::new(&program);
            command
                .args(&extra)
                .arg("--run-id")
                .arg(launch.run_id)
                .arg("--scenario")
                .arg(launch.scenario)
                .arg("--run-dir")
                .arg(launch.run_dir)
                .stdin(Stdio::null())
                // A replacement stage (a Python learner, say) may print: its stdout goes to the
                // log with its stderr, in one file opened for appending.
                .stdout(stderr.try_clone().map_err(|e| RunFailure::Io(format!("cannot share {}: {e}", log.display())))?)
                .stderr(stderr)
                .process_group(stages.group);
            let child = match command.spawn() {
                Ok(child) => child,
                Err(e) => {
                    stages.kill_all();
                    return Err(RunFailure::Io(format!("cannot start `{member}`: {e}")));
                }
            };
            if stages.group == 0 {
                stages.group = child.id() as i32;
            }
            stages.stages.push(Stage { slot: member, child, status: None });
        }
        Ok(stages)
    }

    /// The sum of numeric fields `keys` of `/proc/<pid>/status` (e.g. `VmHWM`, KiB) of every
    /// stage still running.
    pub fn status_fields(&self, keys: &[&str]) -> Vec<(Member, u64)> {
        self.stages.iter().filter_map(|s| Some((s.slot, proc_status(&s.child.id().to_string(), keys)?))).collect()
    }

    fn poll(&mut self) {
        for s in self.stages.iter_mut().filter(|s| s.status.is_none()) {
            if let Ok(Some(status)) = s.child.try_wait() {
                s.status = Some(status);
            }
        }
    }

    fn all_exited(&mut self) -> bool {
        self.poll();
        self.stages.iter().all(|s| s.status.is_some())
    }

    fn wait_all(&mut self, within: Duration) -> bool {
        let deadline = Instant::now() + within;
        while Instant::now() < deadline {
            if self.all_exited() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.all_exited()
    }

    /// Whether every stage still running is a learner.
    fn only_learners_run(&mut self) -> bool {
        self.poll();
        self.stages.iter().filter(|s| s.status.is_none()).all(|s| s.slot.slot == ProcessSlot::Learner)
    }

    fn signal_group(&self, signal: i32) {
        if self.group > 0 {
            // SAFETY: killpg takes plain integers; the group is the one these children were spawned in.
            #[allow(unsafe_code)]
            unsafe {
                libc::killpg(self.group, signal);
            }
        }
    }

    fn kill_all(&mut self) {
        self.signal_group(libc::SIGKILL);
        for s in &mut self.stages {
            let _ = s.child.kill();
            if s.status.is_none() {
                s.status = s.child.wait().ok();
            }
        }
    }

    /// The stop ladder: `stop` (the stop message) has been sent by the caller; wait (up to
    /// [`LEARNER_FINISH`] where only a learner is left), then SIGTERM the group, wait, then
    /// SIGKILL it; reap every child. Returns the rung that ended it and the stages still running
    /// when that rung came.
    pub fn stop(&mut self) -> (Rung, Vec<Member>) {
        if self.wait_all(LADDER_STEP) || (self.only_learners_run() && self.wait_all(LEARNER_FINISH - LADDER_STEP)) {
            return (Rung::Message, Vec::new());
        }
        let running =
            |stages: &Self| stages.stages.iter().filter(|s| s.status.is_none()).map(|s| s.slot).collect::<Vec<_>>();
        let ignored_stop = running(self);
        self.signal_group(libc::SIGTERM);
        if self.wait_all(LADDER_STEP) {
            return (Rung::Terminate, ignored_stop);
        }
        let ignored_term = running(self);
        self.kill_all();
        (Rung::Kill, ignored_term)
    }

    /// Stages that ended with a failure status (after the ladder), named.
    pub fn failures(&self) -> Vec<String> {
        self.stages
            .iter()
            .filter_map(|s| s.status.filter(|st| !st.success()).map(|st| format!("`{}` {}", s.slot, describe(st))))
            .collect()
    }
}

/// Which rung of the stop ladder stopped the stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rung {
    Message,
    Terminate,
    Kill,
}

/// The program and arguments of a scenario's `command` that replaces a built-in stage, if any.
fn replacement(command: &[String]) -> Option<(PathBuf, Vec<String>)> {
    command.split_first().map(|(program, args)| (PathBuf::from(program), args.to_vec()))
}

fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with status {code}"),
        (None, Some(signal)) => format!("was killed by signal {signal} ({})", signal_name(signal)),
        _ => "ended".into(),
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        _ => "signal",
    }
}

impl Watch for Stages {
    fn check(&mut self) -> Result<(), RunFailure> {
        self.poll();
        match self.stages.iter().find(|s| s.status.is_some()) {
            Some(s) => {
                let how = describe(s.status.expect("found with a status"));
                Err(RunFailure::ProcessExited { name: s.slot.to_string(), how, slot: s.slot })
            }
            None => Ok(()),
        }
    }
}

impl Exits for Stages {
    fn exited(&mut self) -> Result<bool, RunFailure> {
        self.poll();
        if let Some(s) = self.stages.iter().find(|s| s.status.is_some_and(|st| !st.success())) {
            let how = describe(s.status.expect("found with a status"));
            return Err(RunFailure::ProcessExited { name: s.slot.to_string(), how, slot: s.slot });
        }
        Ok(self.stages.iter().all(|s| s.status.is_some()))
    }
}

impl Drop for Stages {
    fn drop(&mut self) {
        if !self.all_exited() {
            self.kill_all();
        }
    }
}

/// Makes SIGHUP and SIGPIPE stop the orchestrator as SIGTERM does. A closed terminal or a dropped
/// ssh session sends SIGHUP, whose default action would kill the orchestrator before it stops its
/// stages and removes the run's shared memory; a reader of its stdout that closed its end (`|
/// head`) sends SIGPIPE at the next line written. Re-raised as SIGTERM, either reaches iceoryx2's
/// termination handler, and the run stops as after Ctrl-C (exit 130).
pub fn stop_on_hangup() {
    extern "C" fn hang_up(_: libc::c_int) {
        // SAFETY: raise is async-signal-safe and takes a plain integer.
        #[allow(unsafe_code)]
        unsafe {
            libc::raise(libc::SIGTERM);
        }
    }
    // SAFETY: installs a handler that only calls an async-signal-safe function.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGHUP, hang_up as *const () as libc::sighandler_t);
        libc::signal(libc::SIGPIPE, hang_up as *const () as libc::sighandler_t);
    }
}

#[cfg(test)]
mod tests {
    use std::os::unix::process::CommandExt;
    use std::process::Command;

    use super::*;

    /// `sh -c script` in process group `group` (0: a new one, led by it).
    fn child(script: &str, group: i32) -> Child {
        Command::new("sh").args(["-c", script]).process_group(group).spawn().unwrap()
    }

    fn stages(slots: &[(ProcessSlot, &str)]) -> Stages {
        let mut stages = Stages { stages: Vec::new(), group: 0 };
        for &(slot, script) in slots {
            let c = child(script, stages.group);
            if stages.group == 0 {
                stages.group = c.id() as i32;
            }
            stages.stages.push(Stage { slot: Member { pipeline: 0, slot }, child: c, status: None });
        }
        stages
    }

    #[test]
    fn a_learner_still_finishing_after_the_others_exited_is_not_sent_sigterm() {
        // Physics leads the group and exits at once; the learner needs 3 s, past LADDER_STEP.
        let mut s = stages(&[(ProcessSlot::Physics, "exit 0"), (ProcessSlot::Learner, "sleep 3")]);
        assert_eq!(s.stop(), (Rung::Message, Vec::new()));
        assert!(s.failures().is_empty(), "{:?}", s.failures());
    }

    #[test]
    fn a_stage_other_than_the_learner_still_running_gets_sigterm_at_the_first_rung() {
        let mut s = stages(&[(ProcessSlot::Learner, "sleep 3"), (ProcessSlot::Controller, "sleep 30")]);
        let (rung, stragglers) = s.stop();
        assert_eq!(rung, Rung::Terminate);
        assert_eq!(stragglers.len(), 2, "both were running when the first rung ended");
    }
}
