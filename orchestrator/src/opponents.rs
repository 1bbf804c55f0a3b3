//! Self-play's opponents from the policy pool (`[self_play] opponent`): which snapshot the frozen
//! side plays in a phase, drawn once when the phase begins and recorded in `pool/opponents.csv`.
//! `orchestrator up` hands [`for_run`] (that is, [`opponent_of_phase`]) to the run loop
//! ([`crate::run::run`]); a `prioritized` draw plays games, runs of their own, to weigh the candidates.

use std::path::{Path, PathBuf};

use boidspe_shared::rng::{Stream, stream};
use boidspe_shared::scenario::{Opponent, Role, Scenario};
use rand::Rng as _;

use crate::conductor::RunFailure;
use crate::crossplay::{CrossPlayError, Selection, Snapshot, game_scenario, play, snapshots};
use crate::selfplay::{POOL_DIR, POOL_TABLE, Phase};

/// The frozen side's actor of one phase, drawn from the pool (`[self_play] opponent`).
#[derive(Clone, Debug, PartialEq)]
pub struct Drawn {
    pub snapshot: Snapshot,
    /// The snapshots it was drawn from, with (`prioritized`) the learning side's win rate against
    /// each.
    pub candidates: Vec<(Snapshot, Option<f64>)>,
}

impl Drawn {
    /// "E3 (of E1 0.25, E3 0.00)": the choice and what it was drawn from.
    pub fn describe(&self) -> String {
        format!("{} (of {})", self.snapshot.label(), self.drawn_from())
    }

    /// "E1 0.25, E3 0.00": the candidates, with their rates where there are any.
    fn drawn_from(&self) -> String {
        let of: Vec<String> = self
            .candidates
            .iter()
            .map(|(s, rate)| rate.map_or(s.label(), |r| format!("{} {r:.2}", s.label())))
            .collect();
        of.join(", ")
    }
}

/// What the frozen side plays in phase `number` (`phase`) of self-play scenario `base`, run `dir`
/// (`run_id`): `None` where it plays its latest actor (`opponent = "latest"`, or no snapshot of
/// it yet), else a snapshot of its last `opponent_window`, drawn from the phase's own seeded
/// stream: uniformly, or (`prioritized`) with weight (1 − x)², x the learning side's win rate
/// against it over one episode per arena (uniformly where it beats them all).
pub fn draw_opponent(
    base: &Scenario,
    phase: Phase,
    number: u32,
    dir: &Path,
    run_id: &str,
) -> Result<Option<Drawn>, CrossPlayError> {
    let sp = base.self_play.expect("a self-play scenario");
    let Some(learns) = phase.learner() else { return Ok(None) };
    let table = dir.join(POOL_DIR).join(POOL_TABLE);
    if sp.opponent == Opponent::Latest || !table.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&table).map_err(|source| CrossPlayError::Read { path: table.clone(), source })?;
    let mut candidates: Vec<Snapshot> =
        snapshots(&text, &table, Selection::All)?.into_iter().filter(|s| s.role != learns).collect();
    candidates.drain(..candidates.len().saturating_sub(sp.opponent_window as usize));
    if candidates.is_empty() {
        return Ok(None);
    }
    let rates: Vec<Option<f64>> = match sp.opponent {
        Opponent::Prioritized => {
            let episodes = base.arena.count;
            let game = game_scenario(base, dir, number, episodes);
            let mut rates = Vec::with_capacity(candidates.len());
            for c in &candidates {
                let name = format!("{number}-{}", c.label());
                let games = dir.join(POOL_DIR).join("draws").join(&name);
                let (pursuer, evader) = if learns == Role::Pursuer {
                    (None, Some(c.file.as_path()))
                } else {
                    (Some(c.file.as_path()), None)
                };
                let r = play(&game, pursuer, evader, &games, &format!("{run_id}-draw-{name}"))?;
                let won = if learns == Role::Pursuer { r.captures } else { r.reached };
                rates.push(Some(f64::from(won) / f64::from(r.episodes.max(1))));
                // The games are a means to the draw: the rates are kept in `opponents.csv`.
                let _ = std::fs::remove_dir_all(&games);
            }
            let _ = std::fs::remove_dir(dir.join(POOL_DIR).join("draws"));
            rates
        }
        _ => vec![None; candidates.len()],
    };
    let pick = pick_opponent(&rates, stream(base.seed, Stream::Opponent, u64::from(number), 0).random::<f64>());
    Ok(Some(Drawn { snapshot: candidates[pick].clone(), candidates: candidates.into_iter().zip(rates).collect() }))
}

/// The candidate a uniform draw `u` ∈ [0, 1) picks, each weighted (1 − x)² by the learning side's
/// win rate x against it, or 1 where there is none; all alike where every weight is 0.
fn pick_opponent(rates: &[Option<f64>], u: f64) -> usize {
    let weights: Vec<f64> = rates.iter().map(|r| r.map_or(1.0, |x| (1.0 - x).powi(2))).collect();
    let weights = if weights.iter().all(|w| *w == 0.0) { vec![1.0; weights.len()] } else { weights };
    let mut at = u * weights.iter().sum::<f64>();
    let pick = weights.iter().position(|w| {
        at -= w;
        at < 0.0
    });
    // Rounding can leave the point past the last weight: the last non-zero one.
    pick.unwrap_or_else(|| weights.iter().rposition(|w| *w > 0.0).expect("a weight above 0"))
}

/// `pool/opponents.csv`: the opponent each phase drew, so that a resumed or restarted phase plays
/// the same one.
pub const OPPONENTS_FILE: &str = "opponents.csv";
const OPPONENTS_HEADER: &str = "phase_number,role,snapshot,file,drawn_from";

/// The actor the frozen side plays in phase `number`, and how it was drawn: as recorded when the
/// phase began, else drawn now ([`draw_opponent`]) and recorded. `None`: its latest actor.
pub fn opponent_of_phase(
    base: &Scenario,
    phase: Phase,
    number: u32,
    dir: &Path,
    run_id: &str,
) -> Result<Option<(PathBuf, String)>, CrossPlayError> {
    let path = dir.join(POOL_DIR).join(OPPONENTS_FILE);
    let recorded = std::fs::read_to_string(&path).unwrap_or_default();
    let prefix = format!("{number},");
    if let Some(row) = recorded.lines().skip(1).find(|l| l.starts_with(&prefix)) {
        let fields: Vec<&str> = row.splitn(5, ',').collect();
        let bad = || CrossPlayError::Pool {
            path: path.clone(),
            message: format!("`{row}` is not a row of {OPPONENTS_HEADER}"),
        };
        let (file, from) = (fields.get(3).ok_or_else(bad)?, fields.get(4).ok_or_else(bad)?);
        return Ok(Some((dir.join(POOL_DIR).join(file), format!("{} (of {})", fields[2], from.trim_matches('"')))));
    }
    let Some(drawn) = draw_opponent(base, phase, number, dir, run_id)? else { return Ok(None) };
    let file = drawn.snapshot.file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let from = drawn.drawn_from();
    let header = if recorded.is_empty() { format!("{OPPONENTS_HEADER}\n") } else { String::new() };
    let row = format!("{header}{number},{},{},{file},\"{from}\"\n", drawn.snapshot.role.name(), drawn.snapshot.label());
    let write = |source| CrossPlayError::Write { path: path.clone(), source };
    use std::io::Write as _;
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut f| f.write_all(row.as_bytes()))
        .map_err(write)?;
    let description = drawn.describe();
    Ok(Some((drawn.snapshot.file, description)))
}

/// [`opponent_of_phase`] as the run loop takes it ([`crate::run::DrawOpponent`]): a game's failed
/// run is the run's failure (an interrupt stays an interrupt).
pub fn for_run(
    base: &Scenario,
    phase: Phase,
    number: u32,
    dir: &Path,
    run_id: &str,
) -> Result<Option<(PathBuf, String)>, RunFailure> {
    opponent_of_phase(base, phase, number, dir, run_id).map_err(|e| match e {
        CrossPlayError::Run { failure, .. } => failure,
        e => RunFailure::Io(format!("cannot draw the phase's opponent: {e}")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::selfplay::POOL_HEADER;

    #[test]
    fn a_prioritized_draw_weighs_each_opponent_by_the_square_of_the_learners_loss_rate() {
        let draws = |rates: &[Option<f64>]| {
            let mut counts = vec![0; rates.len()];
            for k in 0..1000 {
                counts[pick_opponent(rates, (f64::from(k) + 0.5) / 1000.0)] += 1;
            }
            counts
        };
        assert_eq!(draws(&[None, None, None, None]), [250; 4], "uniform");
        // Weights 1, 0.25 and 0: the opponent the learner always beats is never drawn.
        assert_eq!(draws(&[Some(0.0), Some(0.5), Some(1.0)]), [800, 200, 0]);
        assert_eq!(draws(&[Some(1.0), Some(1.0)]), [500, 500], "beaten all: uniform");
        assert_eq!(pick_opponent(&[Some(0.0), Some(1.0)], 1.0 - f64::EPSILON), 0, "the last weight above 0");
    }

    /// A run directory with a pool of three evader snapshots and one pursuer snapshot.
    fn pool_dir(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("boidspe-opponents-{name}-{}", std::process::id()));
        let pool = dir.join(POOL_DIR);
        std::fs::create_dir_all(&pool).unwrap();
        let mut table = format!("{POOL_HEADER}\n");
        for (number, phase, role) in [
            (1, "evader-to-goal", "evader"),
            (2, "pursuer-capture", "pursuer"),
            (3, "evader-escape", "evader"),
            (5, "evader-escape", "evader"),
        ] {
            let file = format!("{number}-{phase}-{role}.weights");
            std::fs::write(pool.join(&file), number.to_string()).unwrap();
            table.push_str(&format!("{number},{phase},{role},true,{number}00,5,0.5,{file}\n"));
        }
        std::fs::write(pool.join(POOL_TABLE), table).unwrap();
        dir
    }

    fn with_opponent(opponent: &str) -> Scenario {
        let text = format!(
            "[self_play]\nsteps = 100\nopponent = \"{opponent}\"\nopponent_window = 2\ngoal = {{ center = [2.0, 0.0, 1.5], radius = 0.3 }}\nsafe_area = {{ center = [-2.0, -2.0, 1.5], radius = 0.5 }}\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n"
        );
        Scenario::parse(&text, Path::new("sp.toml")).unwrap()
    }

    #[test]
    fn a_uniform_draw_takes_the_last_snapshots_of_the_frozen_side_and_a_phase_keeps_its_draw() {
        let dir = pool_dir("uniform");
        let latest = with_opponent("latest");
        assert_eq!(draw_opponent(&latest, Phase::PursuerCapture, 6, &dir, "r").unwrap(), None, "its latest");
        let uniform = with_opponent("uniform");
        let mut seen = std::collections::BTreeMap::new();
        for number in 0..200 {
            let d = draw_opponent(&uniform, Phase::PursuerCapture, number, &dir, "r").unwrap().unwrap();
            assert_eq!(d, draw_opponent(&uniform, Phase::PursuerCapture, number, &dir, "r").unwrap().unwrap());
            *seen.entry(d.snapshot.label()).or_insert(0) += 1;
        }
        assert_eq!(seen.keys().collect::<Vec<_>>(), ["E3", "E5"], "the last two evaders only: {seen:?}");
        assert!(seen.values().all(|n| *n > 70), "{seen:?}");
        let escape = draw_opponent(&uniform, Phase::EvaderEscape, 7, &dir, "r").unwrap().unwrap();
        assert_eq!((escape.snapshot.label(), escape.describe()), ("P2".to_string(), "P2 (of P2)".to_string()));
        // What a phase drew stays its opponent when it is resumed, whatever the pool holds then.
        let (file, how) = opponent_of_phase(&uniform, Phase::PursuerCapture, 6, &dir, "r").unwrap().unwrap();
        std::fs::remove_file(dir.join(POOL_DIR).join(POOL_TABLE)).unwrap();
        assert_eq!(
            opponent_of_phase(&uniform, Phase::PursuerCapture, 6, &dir, "r").unwrap(),
            Some((file.clone(), how))
        );
        assert!(file.starts_with(dir.join(POOL_DIR)) && file.is_file(), "{file:?}");
        let recorded = std::fs::read_to_string(dir.join(POOL_DIR).join(OPPONENTS_FILE)).unwrap();
        assert_eq!(recorded.lines().count(), 2, "{recorded}");
        assert!(recorded.starts_with(&format!("{OPPONENTS_HEADER}\n6,evader,E")), "{recorded}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
