//! The paper's evaluation protocol: T trials of E episodes (default 5 × 20), learning and
//! exploration off, each trial a run of its own with a seed derived from the scenario's; the
//! captures per trial tabulated as in the paper's Tables 3–6.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::rng::derive_seed;
use boidspe_shared::scenario::{Brain, Flight, Herding, Role, Scenario};

use crate::conductor::Hosting;
use crate::conductor::RunFailure;
use crate::run::{Reporting, latest_opponent, run};

/// One trial's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    pub episodes: u32,
    pub captures: u32,
    pub timeouts: u32,
    pub crashes: u32,
    /// The crashes in which the evader touched something (a face, an obstacle, a UAV).
    pub evader_crashes: u32,
    /// Of those, the ones in which the evader touched a face or an obstacle (the rest: it touched
    /// only UAVs, and the crash was another's).
    pub evader_face_crashes: u32,
    pub out_of_bounds: u32,
    /// Mean simulated time to capture over the captured episodes; NaN when none was.
    pub mean_capture_s: f64,
}

impl Trial {
    /// `evaders`: bit i set where the arena's UAV i is an evader ([`evader_bits`]).
    pub fn from_episodes(episodes: &[EpisodeEnd], evaders: u64) -> Self {
        let captured: Vec<f64> =
            episodes.iter().filter(|e| e.outcome == Outcome::Capture as u32).map(|e| f64::from(e.capture_s)).collect();
        let count = |o: Outcome| episodes.iter().filter(|e| e.outcome == o as u32).count() as u32;
        let evader_crashes =
            || episodes.iter().filter(|e| e.outcome == Outcome::Crash as u32 && e.touched & evaders != 0);
        Self {
            episodes: episodes.len() as u32,
            captures: captured.len() as u32,
            timeouts: count(Outcome::Timeout),
            crashes: count(Outcome::Crash),
            evader_crashes: evader_crashes().count() as u32,
            evader_face_crashes: evader_crashes().filter(|e| e.touched_faces & evaders != 0).count() as u32,
            out_of_bounds: count(Outcome::OutOfBounds),
            mean_capture_s: if captured.is_empty() {
                f64::NAN
            } else {
                captured.iter().sum::<f64>() / captured.len() as f64
            },
        }
    }
}

/// The arena's evader as a bit of its UAV index, as `EpisodeEnd::touched` numbers them.
pub fn evader_bits(s: &Scenario) -> u64 {
    1 << s.evader_uav()
}

/// The scenario of trial `trial`: its own seed, `episodes` episodes, learning (and so
/// exploration) off, recorded where the scenario records (every trial, so that the recordings
/// cover the whole evaluation; the plots are of the first).
pub fn trial_scenario(base: &Scenario, trial: u32, episodes: u32) -> Scenario {
    let mut s = base.clone();
    for team in &mut s.teams {
        team.learn = false;
    }
    s.seed = derive_seed(base.seed, u64::from(trial));
    s.run.episodes = episodes;
    // Each pipeline plays a share of the trial's episodes (at least one).
    s.scale.pipelines = s.scale.pipelines.min(episodes.max(1));
    s
}

fn brain_name(b: Brain) -> &'static str {
    match b {
        Brain::Hover => "hover",
        Brain::Linear => "linear",
        Brain::Random => "random",
        Brain::PurePursuit => "pure pursuit",
        Brain::PotentialField => "potential field",
        Brain::Actor => "actor",
        Brain::External => "external",
    }
}

/// "4 × pure pursuit vs 1 × linear"-style description of who plays.
pub fn matchup(s: &Scenario) -> String {
    let side = |role| {
        s.teams
            .iter()
            .filter(|t| t.role == role)
            .map(|t| format!("{} × {} ({} m/s)", t.count, brain_name(t.brain), t.max_speed))
            .collect::<Vec<_>>()
            .join(" + ")
    };
    let c = &s.controller;
    let module = if c.uses_states() {
        let herding = match (c.apollonius_weight > 0.0, c.herding) {
            (false, _) => "",
            (true, Herding::Corner) => "; herding to a ceiling corner",
            (true, Herding::Floor) => "; herding to the floor",
            (true, Herding::Cap) => "; herding to the nearest corner from the far side",
        };
        let brake = if c.face_brake_s > 0.0 { format!("; face brake {} s", c.face_brake_s) } else { String::new() };
        format!(
            ", pursuers through the controller's module (weights: policy {}, Boids {}, Apollonius {}{herding}{brake})",
            c.policy_weight, c.boids_weight, c.apollonius_weight
        )
    } else {
        String::new()
    };
    format!("{} vs {}{module}", side(Role::Pursuer), side(Role::Evader))
}

/// `eval.csv`: one row per trial.
pub fn eval_csv(trials: &[Trial]) -> String {
    let mut out = String::from("trial,episodes,captures,mean_capture_s\n");
    for (i, t) in trials.iter().enumerate() {
        let mean = if t.mean_capture_s.is_nan() { String::new() } else { format!("{:.3}", t.mean_capture_s) };
        let _ = writeln!(out, "{},{},{},{mean}", i + 1, t.episodes, t.captures);
    }
    out
}

/// `eval.md`: the paper's table shape, with the protocol and its deviations.
pub fn eval_markdown(s: &Scenario, trials: &[Trial], command: &str) -> String {
    let captures: Vec<String> = trials.iter().map(|t| t.captures.to_string()).collect();
    let min = trials.iter().map(|t| t.captures).min().unwrap_or(0);
    let max = trials.iter().map(|t| t.captures).max().unwrap_or(0);
    let episodes = trials.first().map_or(0, |t| t.episodes);
    let mut out = String::new();
    let _ = writeln!(out, "# Evaluation: {}\n", s.name);
    let _ = writeln!(out, "{}\n", matchup(s));
    let _ = writeln!(out, "| Number of tests/Test episode | Duration of each test | Number of successful captures |");
    let _ = writeln!(out, "|---|---|---|");
    let _ = writeln!(
        out,
        "| {}/{episodes} | {} s | {} ({min}~{max}) |\n",
        trials.len(),
        s.episode.max_s,
        captures.join(", ")
    );
    let _ = writeln!(
        out,
        "| Trial | Episodes | Captures | Mean capture time (s) | Timeouts | Crashes | Evader crashes | of them into a face | Out of bounds |"
    );
    let _ = writeln!(out, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (i, t) in trials.iter().enumerate() {
        let mean = if t.mean_capture_s.is_nan() { "–".to_string() } else { format!("{:.2}", t.mean_capture_s) };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {mean} | {} | {} | {} | {} | {} |",
            i + 1,
            t.episodes,
            t.captures,
            t.timeouts,
            t.crashes,
            t.evader_crashes,
            t.evader_face_crashes,
            t.out_of_bounds
        );
    }
    let e = &s.episode;
    let _ = writeln!(out, "\n## Protocol\n");
    let _ = writeln!(
        out,
        "- Capture: a pursuer's centre within {} m of the evader's for {} s without a break; timeout {} s.",
        e.capture_radius, e.hold_s, e.max_s
    );
    let _ = writeln!(
        out,
        "- Deviation from the paper (3 cm held 5 s, 20 s): two cf2x airframes touch at 0.12 m centre to centre, so 3 cm \
         cannot be held while they are apart; this scenario's radius and hold are the ones above."
    );
    let classes: Vec<String> = e.end_on_collision.iter().map(|c| format!("{c:?}").to_lowercase()).collect();
    let _ = writeln!(
        out,
        "- Crash (the episode ends, not a capture): a UAV collision with {}; evader crashes: those in which the evader \
         touched something, of them into a face: those in which it touched a face or an obstacle, not only UAVs; \
         leaving the arena ends it: {}.",
        classes.join(", "),
        e.end_on_out_of_bounds
    );
    let p = &s.physics;
    let _ = match p.flight {
        Flight::Quadrotor => writeln!(
            out,
            "- Physics: cf2x on rapier3d, {} Hz physics / {} Hz control, drag {}, ground effect {}, downwash {:?}.",
            p.physics_hz, p.control_hz, p.drag, p.ground_effect, p.downwash
        ),
        Flight::Kinematic => writeln!(
            out,
            "- Physics: kinematic flight (each UAV at its commanded velocity from the tick's start, no rotors or aerodynamics), \
             cf2x collision shapes on rapier3d, {} Hz physics / {} Hz control.",
            p.physics_hz, p.control_hz
        ),
    };
    let _ = writeln!(out, "- Trial k uses seed derive_seed({}, k); learning and exploration off.", s.seed);
    for t in s.teams.iter().filter(|t| t.brain == Brain::Actor) {
        let weights = t
            .weights
            .as_ref()
            .map_or("zero weights (none loaded)".to_string(), |w| format!("weights `{}`", w.display()));
        let _ = writeln!(out, "- The {} actor runs frozen with {weights}.", t.role.name());
    }
    let _ = writeln!(out, "\nRegenerate: `{command}`");
    out
}

/// Runs the protocol and writes `eval.md` and `eval.csv` into `dir`.
pub fn evaluate(
    base: &Scenario,
    dir: &Path,
    run_id: &str,
    trials: u32,
    episodes: u32,
    command: &str,
) -> Result<(PathBuf, Vec<Trial>), RunFailure> {
    let mut results = Vec::new();
    let evaders = evader_bits(base);
    for trial in 0..trials {
        let scenario = trial_scenario(base, trial, episodes);
        let report = run(
            &scenario,
            &dir.join(format!("trial-{}", trial + 1)),
            &format!("{run_id}-t{}", trial + 1),
            Reporting { quiet: true, timing: false },
            None,
            &Hosting::whole(&scenario),
            &latest_opponent,
        )?;
        let t = Trial::from_episodes(&report.episodes, evaders);
        say!("trial {}/{trials}: {} captures of {} episodes", trial + 1, t.captures, t.episodes);
        results.push(t);
    }
    let io = |e: std::io::Error| RunFailure::Io(format!("cannot write the evaluation: {e}"));
    std::fs::write(dir.join("eval.csv"), eval_csv(&results)).map_err(io)?;
    std::fs::write(dir.join("eval.md"), eval_markdown(base, &results, command)).map_err(io)?;
    Ok((dir.to_path_buf(), results))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_crash_is_the_evaders_when_the_evader_touched_something_and_its_contacts_say_into_what() {
        let end = |outcome: Outcome, touched: u64, touched_faces: u64| EpisodeEnd {
            outcome: outcome as u32,
            touched,
            touched_faces,
            ..EpisodeEnd::default()
        };
        let teams = "[[team]]\nrole = \"pursuer\"\ncount = 2\n[[team]]\nrole = \"evader\"\n";
        let evaders = evader_bits(&Scenario::parse(teams, Path::new("t.toml")).unwrap());
        assert_eq!(evaders, 0b100);
        let episodes = [
            // The evader into a face; pursuers into each other; pursuer 0 into the evader, which
            // then fell; pursuer 1 into the evader and into a face; a timeout.
            end(Outcome::Crash, 0b100, 0b100),
            end(Outcome::Crash, 0b011, 0),
            end(Outcome::Crash, 0b101, 0b100),
            end(Outcome::Crash, 0b110, 0b010),
            end(Outcome::Timeout, 0b100, 0b100),
        ];
        let t = Trial::from_episodes(&episodes, evaders);
        assert_eq!((t.crashes, t.evader_crashes, t.evader_face_crashes, t.timeouts), (4, 3, 2, 1));
    }

    #[test]
    fn the_matchup_names_the_module_weights_the_herding_layout_and_the_face_brake() {
        let teams = "[[team]]\nrole = \"pursuer\"\ncount = 4\nbrain = \"hover\"\n[[team]]\nrole = \"evader\"\nbrain = \"potential-field\"\n";
        let parse = |controller: &str| {
            Scenario::parse(&format!("[controller]\n{controller}\n{teams}"), Path::new("m.toml")).unwrap()
        };
        let floor = matchup(&parse("policy_weight = 0.0\napollonius_weight = 1.0\nherding = \"floor\""));
        assert!(floor.ends_with("(weights: policy 0, Boids 0, Apollonius 1; herding to the floor)"), "{floor}");
        let corner = matchup(&parse("apollonius_weight = 1.0"));
        assert!(corner.ends_with("Apollonius 1; herding to a ceiling corner)"), "{corner}");
        let braked = matchup(&parse("apollonius_weight = 1.0\nface_brake_s = 0.6"));
        assert!(braked.ends_with("herding to a ceiling corner; face brake 0.6 s)"), "{braked}");
        let boids_only = matchup(&parse("boids_weight = 1.0\nherding = \"floor\""));
        assert!(boids_only.ends_with("(weights: policy 1, Boids 1, Apollonius 0)"), "{boids_only}");
        assert_eq!(matchup(&parse("")), "4 × hover (0.5 m/s) vs 1 × potential field (0.5 m/s)");
    }
}
