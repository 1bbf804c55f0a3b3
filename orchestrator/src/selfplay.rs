//! Self-play (`[self_play]`; the paper's Sec. 3.4 and Fig. 6): a pure phase machine (episodes
//! in, commands out, no I/O), the scenario each phase runs, and the tables it leaves.
//!
//! EvaderToGoal (the evader learns to reach the goal) → PursuerCapture (the pursuers learn to
//! capture the frozen evader) ⇄ EvaderEscape (the evader learns to reach the safe area against
//! the frozen pursuers) → Done once the step budget is spent. Each phase passes its gate after
//! `successes` successes, consecutive or of the last `window` episodes; a phase that has not
//! passed goes on training (the paper: "if not, the chasing UAV is retrained").
//!
//! Each phase runs as a segment of the run (as `--resume` does): at a switch the stages stop,
//! the learner checkpoints, and the next segment starts with the other side learning. The machine
//! is a function of the episodes in their order, so `--resume` rebuilds it by replaying
//! `episodes.csv` ([`PhaseMachine::replay`]).

use std::collections::VecDeque;
use std::path::Path;

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::resume::weights_path;
use boidspe_shared::scenario::{GateForm, LearnMode, Role, Scenario, SelfPlay};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    EvaderToGoal,
    PursuerCapture,
    EvaderEscape,
    Done,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Self::EvaderToGoal => "evader-to-goal",
            Self::PursuerCapture => "pursuer-capture",
            Self::EvaderEscape => "evader-escape",
            Self::Done => "done",
        }
    }

    /// The side that learns in this phase; the other is frozen.
    pub fn learner(self) -> Option<Role> {
        match self {
            Self::EvaderToGoal | Self::EvaderEscape => Some(Role::Evader),
            Self::PursuerCapture => Some(Role::Pursuer),
            Self::Done => None,
        }
    }

    /// Whether an episode that ended with `outcome` counts toward this phase's gate.
    pub fn success(self, outcome: Outcome) -> bool {
        match self {
            Self::EvaderToGoal | Self::EvaderEscape => outcome == Outcome::Reached,
            Self::PursuerCapture => outcome == Outcome::Capture,
            Self::Done => false,
        }
    }

    /// The phase after this one passed its gate.
    fn next(self) -> Self {
        match self {
            Self::EvaderToGoal | Self::EvaderEscape => Self::PursuerCapture,
            Self::PursuerCapture => Self::EvaderEscape,
            Self::Done => Self::Done,
        }
    }
}

/// "N successes", consecutive or of the last M episodes.
#[derive(Clone, Debug, PartialEq)]
struct Gate {
    form: GateForm,
    successes: u32,
    window: u32,
    /// The last `window` results (window form) or the current run of successes (consecutive).
    recent: VecDeque<bool>,
    streak: u32,
}

impl Gate {
    fn new(sp: &SelfPlay) -> Self {
        Self {
            form: sp.gate,
            successes: sp.successes,
            window: sp.window,
            recent: VecDeque::with_capacity(sp.window as usize),
            streak: 0,
        }
    }

    /// Records one episode; whether the gate is now passed.
    fn record(&mut self, success: bool) -> bool {
        self.streak = if success { self.streak + 1 } else { 0 };
        if self.recent.len() == self.window as usize {
            self.recent.pop_front();
        }
        self.recent.push_back(success);
        self.counted() >= self.successes
    }

    /// The successes that count now.
    fn counted(&self) -> u32 {
        match self.form {
            GateForm::Consecutive => self.streak,
            GateForm::Window => self.recent.iter().filter(|s| **s).count() as u32,
        }
    }

    fn reset(&mut self) {
        self.recent.clear();
        self.streak = 0;
    }
}

/// One phase of the run, as `phases.csv` lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseRecord {
    /// 1 for the first phase, then 2, 3, …
    pub number: u32,
    pub phase: Phase,
    /// Index (in the run's episode order, from 0) of its first episode.
    pub first_episode: u64,
    pub start_step: u64,
    pub episodes: u64,
    pub steps: u64,
    pub successes: u64,
    /// How it ended: `Some(true)` its gate passed, `Some(false)` the budget ran out, `None` it
    /// goes on.
    pub passed: Option<bool>,
}

pub const PHASES_FILE: &str = "phases.csv";
pub const PHASES_HEADER: &str = "phase_number,phase,learns,first_episode,start_step,episodes,steps,successes,ended";

impl PhaseRecord {
    fn starting(number: u32, phase: Phase, first_episode: u64, start_step: u64) -> Self {
        Self { number, phase, first_episode, start_step, episodes: 0, steps: 0, successes: 0, passed: None }
    }

    pub fn row(&self) -> String {
        let learns = self.phase.learner().map_or("", Role::name);
        let ended = match self.passed {
            Some(true) => "gate",
            Some(false) => "budget",
            None => "",
        };
        format!(
            "{},{},{learns},{},{},{},{},{},{ended}",
            self.number,
            self.phase.name(),
            self.first_episode,
            self.start_step,
            self.episodes,
            self.steps,
            self.successes
        )
    }
}

/// What the orchestrator does after an episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    Continue,
    /// The phase passed its gate: stop the segment, start `to`.
    Switch {
        to: Phase,
    },
    /// The step budget is spent: the run is over.
    Finish,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PhaseMachine {
    budget: u64,
    gate: Gate,
    steps: u64,
    episodes: u64,
    /// Every phase entered so far; the last one is the current.
    history: Vec<PhaseRecord>,
    /// Steps each side learned, pursuer and evader: what counts toward its learner's warm-up.
    learned: [u64; 2],
}

impl PhaseMachine {
    pub fn new(sp: &SelfPlay) -> Self {
        let first = PhaseRecord::starting(1, Phase::EvaderToGoal, 0, 0);
        Self { budget: sp.steps, gate: Gate::new(sp), steps: 0, episodes: 0, history: vec![first], learned: [0; 2] }
    }

    /// The machine after `episodes`, in the order they were fed to it: how `--resume` finds
    /// where it was.
    pub fn replay(sp: &SelfPlay, episodes: &[EpisodeEnd]) -> Self {
        let mut m = Self::new(sp);
        for e in episodes {
            m.on_episode(Outcome::from_u32(e.outcome).unwrap_or(Outcome::Timeout), u64::from(e.ticks));
        }
        m
    }

    pub fn phase(&self) -> Phase {
        self.current().phase
    }

    fn current(&self) -> &PhaseRecord {
        self.history.last().expect("the machine starts in a phase")
    }

    pub fn history(&self) -> &[PhaseRecord] {
        &self.history
    }

    /// Steps spent so far, and the budget.
    pub fn steps(&self) -> (u64, u64) {
        (self.steps, self.budget)
    }

    /// The gate's progress: successes counted now, and how many it needs.
    pub fn gate_progress(&self) -> (u32, u32) {
        (self.gate.counted(), self.gate.successes)
    }

    /// Steps in which `role` learned.
    pub fn learned_steps(&self, role: Role) -> u64 {
        self.learned[usize::from(role == Role::Evader)]
    }

    /// Takes one finished episode of `steps` environment steps.
    pub fn on_episode(&mut self, outcome: Outcome, steps: u64) -> Command {
        let phase = self.phase();
        if phase == Phase::Done {
            return Command::Finish;
        }
        let success = phase.success(outcome);
        self.steps += steps;
        self.episodes += 1;
        if let Some(role) = phase.learner() {
            self.learned[usize::from(role == Role::Evader)] += steps;
        }
        let passed = self.gate.record(success);
        let (total_steps, total_episodes) = (self.steps, self.episodes);
        let current = self.history.last_mut().expect("the machine starts in a phase");
        current.episodes += 1;
        current.steps += steps;
        current.successes += u64::from(success);
        let number = current.number + 1;
        if total_steps >= self.budget {
            current.passed = Some(passed);
            self.history.push(PhaseRecord::starting(number, Phase::Done, total_episodes, total_steps));
            return Command::Finish;
        }
        if !passed {
            return Command::Continue;
        }
        current.passed = Some(true);
        let to = phase.next();
        self.history.push(PhaseRecord::starting(number, to, total_episodes, total_steps));
        self.gate.reset();
        Command::Switch { to }
    }

    /// `phases.csv`: every phase entered, the current one last.
    pub fn table(&self) -> String {
        let mut out = format!("{PHASES_HEADER}\n");
        for r in &self.history {
            out.push_str(&r.row());
            out.push('\n');
        }
        out
    }

    /// The progress display's line: phase, gate and budget.
    pub fn status(&self) -> String {
        let (counted, needed) = self.gate_progress();
        let c = self.current();
        format!(
            "phase {} {} · gate {counted}/{needed} · {}/{} steps",
            c.number,
            c.phase.name(),
            self.steps,
            self.budget
        )
    }
}

/// The policy pool's folder in a run directory: `pool.csv`, one `<phase number>-<phase>-<role>.weights`
/// per side and phase switch, and `<role>.weights`, each side's latest snapshot (what an
/// evaluation of "the self-play-trained evader" loads).
pub const POOL_DIR: &str = "pool";
/// The pool's table in [`POOL_DIR`]: one row per side per snapshot.
pub const POOL_TABLE: &str = "pool.csv";
pub(crate) const POOL_HEADER: &str = "phase_number,phase,role,learned_in_phase,step,episodes,success_rate,file";

/// At the end of phase `ended` (its learner has written its actor): copies both sides' latest
/// actors into the pool, with the phase, the step and the phase's success rate.
pub fn snapshot_pool(dir: &Path, ended: &PhaseRecord) -> std::io::Result<()> {
    use std::io::Write as _;
    let pool = dir.join(POOL_DIR);
    std::fs::create_dir_all(&pool)?;
    let table = pool.join(POOL_TABLE);
    let new = !table.is_file();
    let mut out = std::fs::OpenOptions::new().create(true).append(true).open(&table)?;
    if new {
        writeln!(out, "{POOL_HEADER}")?;
    }
    let rate = if ended.episodes == 0 { 0.0 } else { ended.successes as f64 / ended.episodes as f64 };
    for role in [Role::Pursuer, Role::Evader] {
        let latest = weights_path(dir, role);
        // A side that never learned yet plays with zero weights: nothing to keep.
        if !latest.is_file() {
            continue;
        }
        let name = format!("{}-{}-{}.weights", ended.number, ended.phase.name(), role.name());
        std::fs::copy(&latest, pool.join(&name))?;
        std::fs::copy(&latest, pool.join(format!("{}.weights", role.name())))?;
        let learned = ended.phase.learner() == Some(role);
        writeln!(
            out,
            "{},{},{},{learned},{},{},{rate:.4},{name}",
            ended.number,
            ended.phase.name(),
            role.name(),
            ended.start_step + ended.steps,
            ended.episodes
        )?;
    }
    Ok(())
}

/// The scenario that phase `phase` of self-play scenario `base` (in run directory `dir`) runs:
/// only the phase's side learns (and explores); each side starts from its latest actor where
/// one was written, else from the team's own `weights`; the evader's target is the goal or the
/// safe area. In the first phase the pursuers hold still: the paper trains the evader there to
/// reach a fixed position and keep it (Sec. 3.4), and the module would otherwise fly the pursuers
/// (no actor yet) at an evader that must stay in its goal for the goal's `dwell_s`.
pub fn phase_scenario(base: &Scenario, phase: Phase, dir: &Path) -> Scenario {
    let sp = base.self_play.expect("a self-play scenario");
    let mut s = base.clone();
    s.self_play = None;
    s.episode.evader_target = Some(if phase == Phase::EvaderToGoal { sp.goal } else { sp.safe_area });
    if phase == Phase::EvaderToGoal {
        s.controller.apollonius_weight = 0.0;
        s.controller.boids_weight = 0.0;
        // Nothing is left to hand the command over to.
        s.controller.policy_handover_m = 0.0;
    }
    // The switch then takes effect at the tick the gating episode ends, so that a seed gives one
    // run, phase by phase.
    s.run.await_episodes = s.learner.mode == LearnMode::Deterministic;
    for team in &mut s.teams {
        team.learn = phase.learner() == Some(team.role);
        let latest = weights_path(dir, team.role);
        if latest.is_file() {
            team.weights = Some(latest);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use boidspe_shared::scenario::Target;

    fn config(gate: GateForm, successes: u32, window: u32, steps: u64) -> SelfPlay {
        let t = Target { center: [0.0, 0.0, 1.0], radius: 0.3, dwell_s: 0.0 };
        SelfPlay {
            steps,
            gate,
            successes,
            window,
            goal: t,
            safe_area: t,
            opponent: boidspe_shared::scenario::Opponent::Latest,
            opponent_window: 5,
        }
    }

    /// Feeds outcomes of 10 steps each; the commands that came back.
    fn feed(m: &mut PhaseMachine, outcomes: &[Outcome]) -> Vec<Command> {
        outcomes.iter().map(|o| m.on_episode(*o, 10)).collect()
    }

    use Outcome::{Capture as C, Reached as R, Timeout as T};

    #[test]
    fn the_phases_go_goal_then_capture_and_escape_in_turn() {
        let mut m = PhaseMachine::new(&config(GateForm::Consecutive, 2, 2, 1_000_000));
        assert_eq!(m.phase(), Phase::EvaderToGoal);
        assert_eq!(m.phase().learner(), Some(Role::Evader));
        // A capture is no success for the evader; two reaches in a row are.
        assert_eq!(feed(&mut m, &[R, C, R]), vec![Command::Continue; 3]);
        assert_eq!(m.on_episode(R, 10), Command::Switch { to: Phase::PursuerCapture });
        assert_eq!(m.phase().learner(), Some(Role::Pursuer));
        // The gate starts afresh in the new phase, and now counts captures.
        assert_eq!(m.gate_progress(), (0, 2));
        assert_eq!(feed(&mut m, &[R, R, C]), vec![Command::Continue; 3]);
        assert_eq!(m.on_episode(C, 10), Command::Switch { to: Phase::EvaderEscape });
        assert_eq!(feed(&mut m, &[R]), vec![Command::Continue]);
        assert_eq!(m.on_episode(R, 10), Command::Switch { to: Phase::PursuerCapture });
        assert_eq!(feed(&mut m, &[C, C]), vec![Command::Continue, Command::Switch { to: Phase::EvaderEscape }]);
        let phases: Vec<Phase> = m.history().iter().map(|r| r.phase).collect();
        use Phase::*;
        assert_eq!(phases, vec![EvaderToGoal, PursuerCapture, EvaderEscape, PursuerCapture, EvaderEscape]);
        assert_eq!(m.learned_steps(Role::Pursuer), 60);
        assert_eq!(m.learned_steps(Role::Evader), 60);
    }

    #[test]
    fn a_failing_phase_goes_on_training_its_side() {
        let mut m = PhaseMachine::new(&config(GateForm::Consecutive, 3, 3, 1_000_000));
        feed(&mut m, &[R, R, R]);
        assert_eq!(m.phase(), Phase::PursuerCapture);
        assert!(feed(&mut m, &[T; 50]).iter().all(|c| *c == Command::Continue));
        assert_eq!(m.phase(), Phase::PursuerCapture, "no capture: the pursuers train on");
        assert_eq!(m.history()[1].episodes, 50);
    }

    #[test]
    fn a_consecutive_gate_restarts_its_count_on_a_failure() {
        let mut m = PhaseMachine::new(&config(GateForm::Consecutive, 3, 3, 1_000_000));
        assert!(feed(&mut m, &[R, R, T, R, R]).iter().all(|c| *c == Command::Continue));
        assert_eq!(m.gate_progress(), (2, 3));
        assert_eq!(m.on_episode(R, 10), Command::Switch { to: Phase::PursuerCapture });
    }

    #[test]
    fn a_window_gate_counts_successes_among_the_last_m_episodes() {
        let mut m = PhaseMachine::new(&config(GateForm::Window, 3, 5, 1_000_000));
        // Successes 1 and 2, then three failures push the first out of the window of 5.
        assert!(feed(&mut m, &[R, T, R, T, T, T]).iter().all(|c| *c == Command::Continue));
        assert_eq!(m.gate_progress(), (1, 3), "the window holds T R T T T");
        assert_eq!(feed(&mut m, &[R]), vec![Command::Continue], "R T T T R: 2");
        assert_eq!(m.on_episode(R, 10), Command::Continue, "T T T R R: 2");
        assert_eq!(m.on_episode(R, 10), Command::Switch { to: Phase::PursuerCapture }, "T T R R R: 3");
    }

    #[test]
    fn the_budget_ends_the_run_in_any_phase_even_on_a_passing_episode() {
        let mut m = PhaseMachine::new(&config(GateForm::Consecutive, 1, 1, 25));
        assert_eq!(m.on_episode(R, 10), Command::Switch { to: Phase::PursuerCapture });
        assert_eq!(m.on_episode(T, 10), Command::Continue);
        // 30 ≥ 25 steps: the budget wins over the gate that this capture passes.
        assert_eq!(m.on_episode(C, 10), Command::Finish);
        assert_eq!(m.phase(), Phase::Done);
        assert_eq!(m.history()[1].passed, Some(true));
        assert_eq!(m.on_episode(C, 10), Command::Finish, "done stays done");
        assert_eq!(m.steps(), (30, 25));
        let mut failing = PhaseMachine::new(&config(GateForm::Consecutive, 1, 1, 10));
        assert_eq!(failing.on_episode(T, 10), Command::Finish);
        assert_eq!(failing.history()[0].passed, Some(false), "ended by the budget, gate not passed");
    }

    #[test]
    fn replaying_the_episodes_resumes_the_machine_where_it_was() {
        let sp = config(GateForm::Window, 2, 3, 400);
        let outcomes = [R, T, R, C, T, C, T, R, R, C, T, T, C, C, R, R, T, C];
        for cut in 0..outcomes.len() {
            let mut live = PhaseMachine::new(&sp);
            let mut episodes = Vec::new();
            for o in &outcomes[..cut] {
                live.on_episode(*o, 10);
                episodes.push(EpisodeEnd { outcome: *o as u32, ticks: 10, ..EpisodeEnd::default() });
            }
            let mut resumed = PhaseMachine::replay(&sp, &episodes);
            assert_eq!(resumed, live, "after {cut} episodes");
            for o in &outcomes[cut..] {
                assert_eq!(resumed.on_episode(*o, 10), live.on_episode(*o, 10), "after a cut at {cut}");
            }
        }
    }

    #[test]
    fn the_phase_table_lists_every_phase_with_how_it_ended() {
        let mut m = PhaseMachine::new(&config(GateForm::Consecutive, 1, 1, 1_000));
        feed(&mut m, &[T, R, C]);
        let table = m.table();
        let rows: Vec<&str> = table.lines().collect();
        assert_eq!(rows[0], PHASES_HEADER);
        assert_eq!(rows[1], "1,evader-to-goal,evader,0,0,2,20,1,gate");
        assert_eq!(rows[2], "2,pursuer-capture,pursuer,2,20,1,10,1,gate");
        assert_eq!(rows[3], "3,evader-escape,evader,3,30,0,0,0,");
        assert!(m.status().starts_with("phase 3 evader-escape · gate 0/1 · 30/1000 steps"), "{}", m.status());
    }

    #[test]
    fn a_phase_scenario_lets_only_its_side_learn_against_the_other_sides_latest_actor() {
        let text = "[controller]\npolicy_weight = 0.3\napollonius_weight = 1.0\npolicy_handover_m = 0.5\n[self_play]\nsteps = 100\ngoal = { center = [2.0, 0.0, 1.5], radius = 0.3 }\nsafe_area = { center = [-2.0, -2.0, 1.5], radius = 0.5 }\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n";
        let base = Scenario::parse(text, Path::new("sp.toml")).unwrap();
        let dir = std::env::temp_dir().join(format!("boidspe-phase-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let goal = phase_scenario(&base, Phase::EvaderToGoal, &dir);
        assert_eq!((goal.teams[0].learn, goal.teams[1].learn), (false, true));
        assert_eq!(goal.episode.evader_target.unwrap().center, [2.0, 0.0, 1.5]);
        assert_eq!(goal.teams[0].weights, None, "no pursuer actor yet: zero weights");
        assert_eq!(
            (goal.controller.apollonius_weight, goal.controller.boids_weight),
            (0.0, 0.0),
            "the pursuers hold still while the evader learns its goal"
        );
        assert_eq!(
            Scenario::parse(&goal.to_toml(), Path::new("p.toml")).unwrap(),
            goal,
            "with no module to hand over to, the policy keeps its weight near the evader"
        );
        assert!(goal.self_play.is_none());
        std::fs::write(weights_path(&dir, Role::Pursuer), b"w").unwrap();
        let escape = phase_scenario(&base, Phase::EvaderEscape, &dir);
        assert_eq!((escape.teams[0].learn, escape.teams[1].learn), (false, true));
        assert_eq!(escape.teams[0].weights.as_deref(), Some(weights_path(&dir, Role::Pursuer).as_path()));
        assert_eq!(escape.episode.evader_target.unwrap().center, [-2.0, -2.0, 1.5]);
        let capture = phase_scenario(&base, Phase::PursuerCapture, &dir);
        assert_eq!((capture.teams[0].learn, capture.teams[1].learn), (true, false));
        assert_eq!(capture.controller, base.controller, "the module flies the pursuers from phase 2 on");
        assert!(capture.run.await_episodes, "deterministic mode: the switch falls on the gating tick");
        let mut throughput = base.clone();
        throughput.learner.mode = LearnMode::Throughput;
        assert!(!phase_scenario(&throughput, Phase::PursuerCapture, &dir).run.await_episodes);
        assert_eq!(
            Scenario::parse(&capture.to_toml(), Path::new("p.toml")).unwrap(),
            capture,
            "the stages read it back"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
