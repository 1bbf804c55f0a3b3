//! The scenario file: TOML parsed into a raw form that remembers where every value stood, then
//! validated into typed values. Every failure is one [`ScenarioError`] naming the file, the line
//! and the key.
//!
//! The sections and their defaults are documented in `scenarios/README.md`.

mod algorithm_keys;
mod arena;
mod controller;
pub mod documented;
mod episode;
mod error;
mod learner;
mod physics;
mod restart;
mod reward;
mod run;
mod scale;
mod self_play;
mod source;
mod team;

pub use algorithm_keys::AlgorithmKeys;
pub use arena::{Arena, Axis, DEFAULT_BOUNDS_MAX, DEFAULT_BOUNDS_MIN, Obstacle, SPAWN_INSET, turned_from_faces};
pub use controller::{Controller, CourseSpeed, Herding};
pub use episode::{CollisionClass, Episode, Target};
pub use error::{ErrorKind, ScenarioError};
pub use learner::{ActionSpace, Exploration, LearnMode, Learner};
pub use physics::{AttitudeRate, Boundary, Downwash, Flight, GRAVITY, Physics, QUADROTOR_VELOCITY_LAG_S};
pub use restart::{Restart, RestartPolicy};
pub use reward::{PursuersReward, Reward};
pub use run::{DEFAULT_POLL_SPINS, Run};
pub use scale::Scale;
pub use self_play::{GateForm, Opponent, SelfPlay};
pub use team::{Brain, CommandKind, Role, Team};

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use self::algorithm_keys::take_algorithm_tables;

use self::arena::{RawArena, validate_arena};
use self::controller::{RawController, validate_controller};
use self::episode::{RawEpisode, check_target, validate_episode};
use self::learner::{RawLearner, validate_learner};
use self::physics::{RawPhysics, validate_physics};
use self::restart::{RawRestart, validate_restart};
use self::reward::{RawReward, check_capture_pays, validate_reward};
use self::run::{RawRun, validate_run};
use self::scale::{RawScale, validate_scale};
use self::self_play::{RawSelfPlay, validate_self_play};
use self::source::{S, Source, opt};
use self::team::{RawTeam, validate_team};
use crate::limits::MAX_UAVS_PER_ARENA;

/// A validated scenario. Serialised, it is the resolved copy saved in every run directory: every
/// default filled in, and it parses back to the same value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    pub seed: u64,
    pub physics: Physics,
    pub arena: Arena,
    pub episode: Episode,
    pub run: Run,
    pub controller: Controller,
    pub learner: Learner,
    pub reward: Reward,
    pub restart: Restart,
    pub scale: Scale,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_play: Option<SelfPlay>,
    #[serde(rename = "team")]
    pub teams: Vec<Team>,
}

impl Scenario {
    /// Arenas of all the pipelines together (what the episode table and the resume point index).
    pub fn total_arenas(&self) -> u32 {
        self.scale.pipelines * self.arena.count
    }

    /// The global index of pipeline `pipeline`'s first arena.
    pub fn first_arena(&self, pipeline: u32) -> u32 {
        pipeline * self.arena.count
    }

    /// Pipeline `pipeline`'s share of `[run] episodes`: an even split, the first ones one more.
    pub fn pipeline_budget(&self, pipeline: u32) -> u64 {
        let (episodes, pipelines) = (u64::from(self.run.episodes), u64::from(self.scale.pipelines));
        episodes / pipelines + u64::from(u64::from(pipeline) < episodes % pipelines)
    }

    /// The learner of `team`'s role: `[learner]` with the team's own action penalty, if it has one.
    pub fn learner_of(&self, team: &Team) -> Learner {
        Learner { action_penalty: team.action_penalty.unwrap_or(self.learner.action_penalty), ..self.learner.clone() }
    }

    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&read_text(path)?, path)
    }

    /// Parses `text` as the contents of `file` (the name only labels errors).
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let source = Source { text, file };
        if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
            return Err(source.error(None, "", ErrorKind::Empty, "the file has no settings".into()));
        }
        let mut document = toml::de::DeTable::parse(text).map_err(|e| source.toml_error(&e))?;
        let algorithm_tables = take_algorithm_tables(&source, document.get_mut())?;
        let raw =
            RawScenario::deserialize(toml::de::Deserializer::from(document)).map_err(|e| source.toml_error(&e))?;
        raw.validate(&source, algorithm_tables)
    }

    /// UAVs per arena, all teams together.
    pub fn uavs_per_arena(&self) -> u32 {
        self.teams.iter().map(|t| t.count).sum()
    }

    /// The team of each UAV of an arena, in UAV order.
    pub fn uav_teams(&self) -> impl Iterator<Item = &Team> {
        self.teams.iter().flat_map(|t| std::iter::repeat_n(t, t.count as usize))
    }

    /// The arena's UAV index of its evader (a validated scenario has exactly one).
    pub fn evader_uav(&self) -> usize {
        self.uav_teams().position(|t| t.role == Role::Evader).expect("a validated scenario has one evader")
    }

    /// Control ticks of an episode's time limit (`[episode] max_s`, at least one).
    pub fn episode_max_ticks(&self) -> u32 {
        ((self.episode.max_s * f64::from(self.physics.control_hz)).round() as u32).max(1)
    }

    /// Whether any team learns (the run then has a learner process).
    pub fn learns(&self) -> bool {
        self.teams.iter().any(|t| t.learn)
    }

    /// The arena's UAV indices that an external brain drives (`brain = "external"`).
    pub fn external_agents(&self) -> Vec<u32> {
        self.uav_teams().enumerate().filter(|(_, t)| t.brain == Brain::External).map(|(i, _)| i as u32).collect()
    }

    /// This scenario flown as `flight` instead of its own `[physics] flight`; an error says why it
    /// cannot be.
    pub fn flown(mut self, flight: Flight) -> Result<Self, FlightConflict> {
        match flight_conflict(flight, &self.teams) {
            Some(conflict) => Err(conflict),
            None => {
                self.physics.flight = flight;
                Ok(self)
            }
        }
    }

    /// s: the lag of the evader's horizontal velocity behind its command that the controller's
    /// striker assumes (`[controller] evader_lag_s`). By default the flight's:
    /// [`QUADROTOR_VELOCITY_LAG_S`] for a quadrotor flown on velocity commands; none flown
    /// kinematically, where the velocity is the command, or on rotor speeds, where there is no
    /// velocity command.
    pub fn evader_lag_s(&self) -> f64 {
        self.controller.evader_lag_s.unwrap_or_else(|| {
            let on_velocity =
                self.teams.iter().filter(|t| t.role == Role::Evader).all(|t| t.control == CommandKind::Velocity);
            if self.physics.flight == Flight::Quadrotor && on_velocity { QUADROTOR_VELOCITY_LAG_S } else { 0.0 }
        })
    }

    /// The resolved scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated scenario serialises")
    }
}

/// The text of the scenario file at `path`.
pub fn read_text(path: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: path.into(),
        line: 0,
        key: String::new(),
        kind: ErrorKind::Io,
        message: format!("cannot read the file: {e}"),
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<S<String>>,
    seed: Option<S<u64>>,
    physics: Option<S<RawPhysics>>,
    arena: Option<S<RawArena>>,
    episode: Option<S<RawEpisode>>,
    run: Option<S<RawRun>>,
    controller: Option<S<RawController>>,
    learner: Option<S<RawLearner>>,
    reward: Option<S<RawReward>>,
    restart: Option<S<RawRestart>>,
    scale: Option<S<RawScale>>,
    self_play: Option<S<RawSelfPlay>>,
    team: Option<Vec<S<RawTeam>>>,
}

/// Why `teams` cannot be flown as `flight`, if they cannot.
/// Why a flight cannot fly a scenario's teams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FlightConflict {
    #[error("kinematic flight moves each UAV at its commanded velocity; a team has control = \"rotor-speed\"")]
    KinematicRotorSpeed,
}

fn flight_conflict(flight: Flight, teams: &[Team]) -> Option<FlightConflict> {
    (flight == Flight::Kinematic && teams.iter().any(|t| t.control == CommandKind::RotorSpeed))
        .then_some(FlightConflict::KinematicRotorSpeed)
}

/// A scenario with an external brain ([`Brain::External`]) is driven by the program that started
/// it: one pipeline's arenas, and no built-in learner beside it.
fn check_external(
    source: &Source,
    teams: &[Team],
    scale: &Scale,
    teams_span: Option<std::ops::Range<usize>>,
) -> Result<(), ScenarioError> {
    let Some(external) = teams.iter().position(|t| t.brain == Brain::External) else { return Ok(()) };
    if scale.pipelines > 1 {
        return Err(source.error(
            None,
            "scale.pipelines",
            ErrorKind::Inconsistent,
            format!("team[{external}] has an external brain, which drives the arenas of one pipeline"),
        ));
    }
    if let Some(learning) = teams.iter().position(|t| t.learn) {
        return Err(source.error(
            teams_span,
            &format!("team[{learning}].learn"),
            ErrorKind::Inconsistent,
            format!("team[{external}] has an external brain: the program that started the run learns, not the built-in learner"),
        ));
    }
    Ok(())
}

impl RawScenario {
    fn validate(
        self,
        source: &Source,
        algorithm_tables: BTreeMap<String, toml::Table>,
    ) -> Result<Scenario, ScenarioError> {
        let name = self.name.map(|n| n.into_inner()).unwrap_or_else(|| {
            source.file.file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        let seed = opt(&self.seed, 0);
        let raw_physics = self.physics.map(|p| p.into_inner()).unwrap_or_default();
        let flight_span = raw_physics.flight.as_ref().map(|f| f.span());
        let physics = validate_physics(source, raw_physics)?;
        let arena = validate_arena(source, self.arena.map(|a| a.into_inner()).unwrap_or_default())?;
        let Some(raw_teams) = self.team else {
            return Err(source.error(None, "team", ErrorKind::MissingKey, "at least one [[team]] is required".into()));
        };
        let teams_span = raw_teams.first().map(|t| t.span());
        let mut teams = Vec::new();
        for (i, t) in raw_teams.into_iter().enumerate() {
            teams.push(validate_team(source, i, &arena, t.into_inner())?);
        }
        let total: u32 = teams.iter().map(|t| t.count).sum();
        if teams.is_empty() || total > MAX_UAVS_PER_ARENA {
            return Err(source.error(
                teams_span.clone(),
                "team",
                ErrorKind::Inconsistent,
                format!("the teams hold {total} UAVs per arena; 1 to {MAX_UAVS_PER_ARENA} are supported"),
            ));
        }
        if let Some(conflict) = flight_conflict(physics.flight, &teams) {
            return Err(source.error(flight_span, "physics.flight", ErrorKind::Inconsistent, conflict.to_string()));
        }
        let count = |role| teams.iter().filter(|t| t.role == role).map(|t| t.count).sum::<u32>();
        if count(Role::Evader) != 1 || count(Role::Pursuer) == 0 {
            return Err(source.error(
                teams_span.clone(),
                "team",
                ErrorKind::Inconsistent,
                format!(
                    "an arena needs one evader and at least one pursuer; the teams give {} evaders and {} pursuers",
                    count(Role::Evader),
                    count(Role::Pursuer)
                ),
            ));
        }
        let raw_episode = self.episode.map(|e| e.into_inner()).unwrap_or_default();
        let raw_target_span = raw_episode.evader_target.as_ref().map(|t| t.span());
        let episode = validate_episode(source, raw_episode, &physics)?;
        let run = validate_run(source, self.run.map(|r| r.into_inner()).unwrap_or_default())?;
        let controller_span = self.controller.as_ref().map(|c| c.span());
        let controller =
            validate_controller(source, self.controller.map(|c| c.into_inner()).unwrap_or_default(), &episode, &arena)?;
        if controller.uses_states()
            && teams.iter().any(|t| t.role == Role::Pursuer && t.control == CommandKind::RotorSpeed)
        {
            return Err(source.error(
                controller_span,
                "controller",
                ErrorKind::Inconsistent,
                "the Boids and Apollonius terms and the face brake steer velocity commands; a pursuer team has control = \"rotor-speed\""
                    .into(),
            ));
        }
        let learner =
            validate_learner(source, self.learner.map(|l| l.into_inner()).unwrap_or_default(), algorithm_tables)?;
        // One learner per role: its teams cannot ask for two penalties.
        for (i, team) in teams.iter().enumerate() {
            if let Some(other) = teams[..i]
                .iter()
                .find(|o| o.role == team.role && o.learn && team.learn && o.action_penalty != team.action_penalty)
            {
                return Err(source.error(
                    teams_span.clone(),
                    &format!("team[{i}].action_penalty"),
                    ErrorKind::Inconsistent,
                    format!(
                        "{:?} differs from {:?} of another learning {} team: one learner trains a role",
                        team.action_penalty,
                        other.action_penalty,
                        team.role.name()
                    ),
                ));
            }
        }
        // The near reward's line where the file sets it, else its table's.
        let reward_span =
            self.reward.as_ref().map(|r| r.get_ref().near_reward.as_ref().map_or_else(|| r.span(), |n| n.span()));
        let reward = validate_reward(source, self.reward.map(|r| r.into_inner()).unwrap_or_default(), &episode)?;
        // Not in self-play yet, nor where the evader flies to a target (self-play's phases): there
        // the near stream is also what keeps a pursuer chasing an evader that flies away from
        // crashing to end a losing episode (the tiny self-play fixture's pursuers crash without
        // it), and those rewards have to be reworked as a whole.
        let pursuer_learns = teams.iter().any(|t| t.learn && t.role == Role::Pursuer);
        let chase_only = self.self_play.is_none() && episode.evader_target.is_none();
        if pursuer_learns && chase_only && learner.command.is_empty() {
            check_capture_pays(source, reward_span, &reward, &learner)?;
        }
        let raw_restart = self.restart.map(|r| r.into_inner()).unwrap_or_default();
        let self_play = match self.self_play {
            Some(raw) => Some(validate_self_play(source, raw, &arena, &teams, &learner)?),
            None => None,
        };
        let restart = validate_restart(source, raw_restart)?;
        if let Some(t) = &episode.evader_target {
            check_target(source, "episode.evader_target", raw_target_span.clone(), t, &arena)?;
        }
        let scale = validate_scale(
            source,
            self.scale.map(|s| s.into_inner()).unwrap_or_default(),
            &run,
            &learner,
            self_play.is_some(),
        )?;
        check_external(source, &teams, &scale, teams_span)?;
        Ok(Scenario {
            name,
            seed,
            physics,
            arena,
            episode,
            run,
            controller,
            learner,
            reward,
            restart,
            scale,
            self_play,
            teams,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, Path::new("s.toml"))
    }

    const MINIMAL: &str = "seed = 3\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n";

    #[test]
    fn every_ready_scenario_is_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        assert!(files.len() > 10, "{files:?}");
        for file in files {
            if let Err(e) = Scenario::load(&file) {
                panic!("{e}");
            }
        }
    }

    #[test]
    fn a_minimal_file_gets_the_documented_defaults() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.name, "s");
        assert_eq!((s.physics.physics_hz, s.physics.control_hz, s.physics.solver_iterations), (240, 48, 1));
        assert_eq!(s.arena.bounds_min, DEFAULT_BOUNDS_MIN);
        assert_eq!(s.teams[1].spawn_min, [-2.9, -2.9, 0.1]);
        assert_eq!(s.uavs_per_arena(), 2);
        assert_eq!((s.teams[0].brain, s.teams[1].brain), (Brain::PurePursuit, Brain::Linear));
    }

    #[test]
    fn the_resolved_copy_parses_back_to_the_same_scenario() {
        let text = format!(
            "{MINIMAL}[[arena.obstacles]]\nshape = \"box\"\ncenter = [0.0, 0.0, 1.0]\nhalf_extents = [0.1, 0.1, 0.1]\n"
        );
        let s = parse(&text).unwrap();
        let resolved = s.to_toml();
        assert_eq!(parse(&resolved).unwrap(), s, "{resolved}");
    }

    fn fails(text: &str, line: usize, key: &str, kind: ErrorKind) {
        let e = parse(text).unwrap_err();
        assert_eq!((e.line, e.key.as_str(), e.kind), (line, key, kind), "{e}");
        assert!(e.to_string().starts_with("s.toml"), "{e}");
    }

    #[test]
    fn an_external_brain_drives_one_pipeline_without_the_built_in_learner() {
        let external =
            "seed = 3\n[[team]]\nrole = \"pursuer\"\ncount = 2\nbrain = \"external\"\n[[team]]\nrole = \"evader\"\n";
        let s = parse(external).unwrap();
        assert_eq!(s.external_agents(), [0, 1]);
        assert!(!s.learns(), "an external team does not learn by itself");
        assert!(s.teams[0].brain.acts_as_actor());
        let two = format!("{external}[run]\nepisodes = 4\n[scale]\npipelines = 2\n");
        fails(&two, 0, "scale.pipelines", ErrorKind::Inconsistent);
        let beside_a_learner = external.replace("role = \"evader\"\n", "role = \"evader\"\nbrain = \"actor\"\n");
        fails(&beside_a_learner, 2, "team[1].learn", ErrorKind::Inconsistent);
        fails(&format!("{external}learn = true\n"), 8, "team[1].learn", ErrorKind::Inconsistent);
        let learning = external.replace("brain = \"external\"\n", "brain = \"external\"\nlearn = true\n");
        fails(&learning, 6, "team[0].learn", ErrorKind::Inconsistent);
        let replaced = external.replace("brain = \"external\"\n", "brain = \"external\"\ncommand = [\"x\"]\n");
        fails(&replaced, 6, "team[0].command", ErrorKind::Inconsistent);
        let rotors = external.replace("brain = \"external\"\n", "brain = \"external\"\ncontrol = \"rotor-speed\"\n");
        fails(&rotors, 6, "team[0].control", ErrorKind::Inconsistent);
    }

    #[test]
    fn each_kind_of_broken_file_names_its_line_and_key() {
        fails("", 0, "", ErrorKind::Empty);
        fails("# only a comment\n", 0, "", ErrorKind::Empty);
        fails("seed = \n", 1, "seed", ErrorKind::Syntax);
        fails(&format!("{MINIMAL}[physics]\nphysic_hz = 3\n"), 7, "physics.physic_hz", ErrorKind::UnknownKey);
        fails(&format!("{MINIMAL}[physics]\ncontrol_hz = \"fast\"\n"), 7, "physics.control_hz", ErrorKind::WrongType);
        fails(
            &format!("{MINIMAL}[physics]\nsolver_iterations = 0\n"),
            7,
            "physics.solver_iterations",
            ErrorKind::OutOfRange,
        );
        fails(
            &format!("{MINIMAL}[physics]\nphysics_hz = 240\ncontrol_hz = 50\n"),
            8,
            "physics.control_hz",
            ErrorKind::Inconsistent,
        );
        fails(&format!("{MINIMAL}[physics]\nflight = \"ballistic\"\n"), 7, "physics.flight", ErrorKind::OutOfRange);
        fails(
            &format!("{MINIMAL}control = \"rotor-speed\"\n[physics]\nflight = \"kinematic\"\n"),
            8,
            "physics.flight",
            ErrorKind::Inconsistent,
        );
        let rotor_speed = parse(&format!("{MINIMAL}control = \"rotor-speed\"\n")).unwrap();
        assert!(rotor_speed.flown(Flight::Kinematic).unwrap_err().to_string().contains("rotor-speed"));
        fails("seed = 1\n", 0, "team", ErrorKind::MissingKey);
        fails(&format!("{MINIMAL}max_speed = -1.0\n"), 6, "team[1].max_speed", ErrorKind::OutOfRange);
        fails(
            &format!("{MINIMAL}spawn_min = [0.0, 0.0, 5.0]\nspawn_max = [1.0, 1.0, 6.0]\n"),
            6,
            "team[1].spawn_min",
            ErrorKind::Inconsistent,
        );
        fails(
            &format!("{MINIMAL}[arena]\nbounds_max = [1.0, 1.0, -1.0]\n"),
            7,
            "arena.bounds_max",
            ErrorKind::Inconsistent,
        );
        fails(&format!("{MINIMAL}[arena]\nboundary = \"rubber\"\n"), 7, "arena.boundary", ErrorKind::OutOfRange);
        fails(
            &format!("{MINIMAL}[controller]\nherding = \"ceiling\"\n"),
            7,
            "controller.herding",
            ErrorKind::OutOfRange,
        );
        // The default arena is 3 m high: an inset of 1.5 m leaves the corner layout no room, but
        // the floor layout keeps it off the 6 m wide walls only.
        fails(
            &format!("{MINIMAL}[controller]\napollonius_weight = 1.0\ncorner_inset = 1.5\n"),
            8,
            "controller.corner_inset",
            ErrorKind::Inconsistent,
        );
        assert!(
            parse(&format!(
                "{MINIMAL}[controller]\napollonius_weight = 1.0\nherding = \"floor\"\ncorner_inset = 1.5\n"
            ))
            .is_ok()
        );
        fails(
            &format!("{MINIMAL}[[arena.obstacles]]\nshape = \"cone\"\n"),
            7,
            "arena.obstacles[0].shape",
            ErrorKind::OutOfRange,
        );
        fails(
            &format!("{MINIMAL}[[arena.obstacles]]\nshape = \"box\"\ncenter = [0.0, 0.0, 1.0]\nradius = 1.0\n"),
            9,
            "arena.obstacles[0].radius",
            ErrorKind::UnknownKey,
        );
        fails(&format!("{MINIMAL}count = 70\n"), 6, "team[1].count", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}count = 2\n"), 2, "team", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[episode]\nmax_s = 0.001\n"), 7, "episode.max_s", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}brain = \"telepathy\"\n"), 6, "team[1].brain", ErrorKind::OutOfRange);
    }

    #[test]
    fn the_evaders_velocity_lag_is_the_flights_unless_the_controller_names_one() {
        let flown = parse(MINIMAL).unwrap();
        assert_eq!(flown.evader_lag_s(), QUADROTOR_VELOCITY_LAG_S);
        assert_eq!(flown.clone().flown(Flight::Kinematic).unwrap().evader_lag_s(), 0.0);
        assert_eq!(parse(&format!("{MINIMAL}control = \"rotor-speed\"\n")).unwrap().evader_lag_s(), 0.0);
        let named = parse(&format!("{MINIMAL}[controller]\nevader_lag_s = 0.3\n")).unwrap();
        assert_eq!((named.evader_lag_s(), named.clone().flown(Flight::Kinematic).unwrap().evader_lag_s()), (0.3, 0.3));
        assert_eq!(parse(&named.to_toml()).unwrap(), named);
        fails(
            &format!("{MINIMAL}[controller]\nevader_lag_s = -0.1\n"),
            7,
            "controller.evader_lag_s",
            ErrorKind::OutOfRange,
        );
    }

    #[test]
    fn the_strike_distances_default_to_the_capture_radius_unless_named() {
        let c = parse(&format!("{MINIMAL}[episode]\ncapture_radius = 0.4\n")).unwrap().controller;
        assert_eq!((c.strike_distance, c.intercept_distance), (0.8 * 0.4, 2.0 * 0.8 * 0.4));
        let c = parse(&format!("{MINIMAL}[controller]\nstrike_distance = 0.05\n")).unwrap().controller;
        assert_eq!((c.strike_distance, c.intercept_distance), (0.05, 0.1));
        let named =
            parse(&format!("{MINIMAL}[controller]\nstrike_distance = 0.05\nintercept_distance = 0.5\n")).unwrap();
        assert_eq!((named.controller.strike_distance, named.controller.intercept_distance), (0.05, 0.5));
        assert_eq!(parse(&named.to_toml()).unwrap(), named);
        fails(
            &format!("{MINIMAL}[controller]\nintercept_distance = 0.0\n"),
            7,
            "controller.intercept_distance",
            ErrorKind::OutOfRange,
        );
    }

    #[test]
    fn the_policy_hands_over_to_the_striker_beyond_the_capture_radius_when_the_module_steers() {
        let module = format!("{MINIMAL}[controller]\napollonius_weight = 1.0\n");
        assert_eq!(parse(&module).unwrap().controller.policy_handover_m, 2.5 * 0.2, "2.5 capture radii");
        assert_eq!(parse(&format!("{module}policy_handover_m = 0.0\n")).unwrap().controller.policy_handover_m, 0.0);
        assert_eq!(parse(MINIMAL).unwrap().controller.policy_handover_m, 0.0, "no module, no handover");
        let named = parse(&format!("{module}policy_handover_m = 0.5\n")).unwrap();
        assert_eq!(named.controller.policy_handover_m, 0.5);
        assert_eq!(parse(&named.to_toml()).unwrap(), named);
        // At the capture radius (0.2 m by default) there is no distance left to hand over across.
        fails(
            &format!("{module}policy_handover_m = 0.2\n"),
            8,
            "controller.policy_handover_m",
            ErrorKind::Inconsistent,
        );
        // Without the module nothing would fly the pursuer once its policy gave way.
        fails(
            &format!("{MINIMAL}[controller]\npolicy_handover_m = 0.5\n"),
            7,
            "controller.policy_handover_m",
            ErrorKind::Inconsistent,
        );
    }

    #[test]
    fn a_learning_pursuer_paid_more_for_hovering_near_than_for_capturing_is_refused() {
        let learning = "[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\n";
        // 1.0 · 4 / (1 − 0.95) = 80 per near stream against a capture's 10.
        let hovering = format!("[reward]\nnear_reward = 1.0\n{learning}");
        fails(&hovering, 2, "reward.near_reward", ErrorKind::Inconsistent);
        assert!(parse(&hovering.replace("1.0\n", "1.0\nhold_gain = 70.0\n")).is_ok());
        // A scripted pursuer learns nothing from it, and a replacement learner has its own horizon.
        assert!(parse(&hovering.replace("brain = \"actor\"", "brain = \"pure-pursuit\"")).is_ok());
        assert!(parse(&format!("{hovering}[learner]\ncommand = [\"my-learner\"]\n")).is_ok());
        // Nor is a phase of self-play (its evader flies to a target).
        let phase = format!("[episode]\nevader_target = {{ center = [2.0, 0.0, 1.0], radius = 0.3 }}\n{hovering}");
        assert!(parse(&phase).is_ok());
    }

    #[test]
    fn a_team_action_penalty_replaces_the_learners_for_its_role_only() {
        let actors = "[learner]\naction_penalty = 0.5\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\naction_penalty = 2.0\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n";
        let s = parse(actors).unwrap();
        assert_eq!((s.learner_of(&s.teams[0]).action_penalty, s.learner_of(&s.teams[1]).action_penalty), (2.0, 0.5));
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        fails(&format!("{MINIMAL}action_penalty = 1.0\n"), 6, "team[1].action_penalty", ErrorKind::Inconsistent);
        fails(&actors.replace("2.0", "-1.0"), 6, "team[0].action_penalty", ErrorKind::OutOfRange);
        let two = format!("{actors}[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n");
        fails(&two, 3, "team[2].action_penalty", ErrorKind::Inconsistent);
    }

    #[test]
    fn an_arena_locks_the_axes_it_does_not_name() {
        assert_eq!(parse(MINIMAL).unwrap().arena.free_axes(), [true; 3]);
        let s = parse(&format!("{MINIMAL}[arena]\naxes = [\"x\"]\n")).unwrap();
        assert_eq!(s.arena.free_axes(), [true, false, false]);
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        fails(&format!("{MINIMAL}[arena]\naxes = []\n"), 7, "arena.axes", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[arena]\naxes = [\"x\", \"x\"]\n"), 7, "arena.axes", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[arena]\naxes = [\"w\"]\n"), 7, "arena.axes", ErrorKind::OutOfRange);
    }

    #[test]
    fn pipelines_split_the_episode_budget_and_refuse_what_they_cannot_run() {
        let s = parse(&format!("{MINIMAL}[arena]\ncount = 3\n[run]\nepisodes = 7\n[scale]\npipelines = 3\n")).unwrap();
        assert_eq!(s.total_arenas(), 9);
        assert_eq!((0..3).map(|p| s.pipeline_budget(p)).collect::<Vec<_>>(), [3, 2, 2]);
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        assert_eq!(parse(MINIMAL).unwrap().pipeline_budget(0), u64::from(parse(MINIMAL).unwrap().run.episodes));
        fails(&format!("{MINIMAL}[scale]\npipelines = 0\n"), 7, "scale.pipelines", ErrorKind::OutOfRange);
        fails(
            &format!("{MINIMAL}[run]\nepisodes = 2\n[scale]\npipelines = 3\n"),
            9,
            "scale.pipelines",
            ErrorKind::Inconsistent,
        );
        fails(
            &format!("{MINIMAL}[learner]\ncommand = [\"python3\"]\n[scale]\npipelines = 2\n"),
            9,
            "scale.pipelines",
            ErrorKind::Inconsistent,
        );
    }

    const SELF_PLAY: &str = "[self_play]\nsteps = 1000\nsuccesses = 2\ngoal = { center = [2.0, 0.0, 1.5], radius = 0.3, dwell_s = 1.5 }\nsafe_area = { center = [-2.0, -2.0, 1.5], radius = 0.5 }\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n";

    #[test]
    fn a_self_play_section_resolves_its_gate_and_parses_back() {
        let s = parse(SELF_PLAY).unwrap();
        let sp = s.self_play.unwrap();
        assert_eq!(
            (sp.steps, sp.gate, sp.successes, sp.window),
            (1000, GateForm::Window, 2, 4),
            "the window defaults to twice the successes"
        );
        assert_eq!(sp.safe_area, Target { center: [-2.0, -2.0, 1.5], radius: 0.5, dwell_s: 0.0 }, "entering suffices");
        assert_eq!(sp.goal.dwell_s, 1.5);
        assert_eq!((sp.opponent, sp.opponent_window), (Opponent::Latest, 5), "the paper's latest opponent");
        let pooled = parse(
            &SELF_PLAY.replace("successes = 2", "successes = 2\nopponent = \"prioritized\"\nopponent_window = 3"),
        )
        .unwrap();
        assert_eq!(parse(&pooled.to_toml()).unwrap(), pooled);
        assert_eq!(pooled.self_play.unwrap().opponent, Opponent::Prioritized);
        assert_eq!(parse(&s.to_toml()).unwrap(), s, "{}", s.to_toml());
        let consecutive = parse(&SELF_PLAY.replace("successes = 2", "successes = 2\ngate = \"consecutive\"")).unwrap();
        assert_eq!(consecutive.self_play.unwrap().window, 2);
        let mut targeted = s.clone();
        targeted.episode.evader_target = Some(sp.goal);
        targeted.run.await_episodes = true;
        assert_eq!(parse(&targeted.to_toml()).unwrap(), targeted);
    }

    #[test]
    fn deterministic_self_play_refuses_several_pipelines() {
        let two = format!("[scale]\npipelines = 2\n[run]\nepisodes = 10\n{SELF_PLAY}");
        fails(&two, 2, "scale.pipelines", ErrorKind::Inconsistent);
        let throughput = two.replace("[run]", "[learner]\nmode = \"throughput\"\n[run]");
        assert_eq!(parse(&throughput).unwrap().scale.pipelines, 2, "throughput mode promises no one result");
    }

    #[test]
    fn a_broken_self_play_section_names_its_key() {
        fails(
            &SELF_PLAY.replace("successes = 2", "successes = 2\ngate = \"consecutive\"\nwindow = 3"),
            5,
            "self_play.window",
            ErrorKind::Inconsistent,
        );
        fails(
            &SELF_PLAY.replace("successes = 2", "successes = 4\nwindow = 3"),
            4,
            "self_play.window",
            ErrorKind::Inconsistent,
        );
        fails(&SELF_PLAY.replace("[2.0, 0.0, 1.5]", "[2.0, 0.0, 9.0]"), 4, "self_play.goal", ErrorKind::Inconsistent);
        fails(&SELF_PLAY.replace("radius = 0.5", "radius = 0.0"), 5, "self_play.safe_area", ErrorKind::OutOfRange);
        let window = SELF_PLAY.replace("successes = 2", "successes = 2\nopponent_window = 0");
        fails(&window, 4, "self_play.opponent_window", ErrorKind::OutOfRange);
        let unknown = SELF_PLAY.replace("successes = 2", "successes = 2\nopponent = \"best\"");
        fails(&unknown, 4, "self_play.opponent", ErrorKind::OutOfRange);
        fails(
            &SELF_PLAY.replacen("brain = \"actor\"\n", "brain = \"pure-pursuit\"\n", 1),
            1,
            "team[0].brain",
            ErrorKind::Inconsistent,
        );
        fails(&SELF_PLAY.replace("steps = 1000\n", ""), 1, "self_play", ErrorKind::MissingKey);
        fails(
            &format!("{MINIMAL}[episode]\nevader_target = {{ center = [0.0, 0.0, -1.0], radius = 0.2 }}\n"),
            7,
            "episode.evader_target",
            ErrorKind::Inconsistent,
        );
        fails(&SELF_PLAY.replace("dwell_s = 1.5", "dwell_s = -1.0"), 4, "self_play.goal", ErrorKind::OutOfRange);
    }
}
