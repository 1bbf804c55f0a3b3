//! Where an episode's time goes, from recorded runs (`orchestrator approach`): for each outcome,
//! when the nearest pursuer first came within each of some distances of the evader and how low
//! the evader flew, and for the captures, how long the capture took from the closest of those
//! approaches and where the evader was caught (its height over the floor and its distances from
//! the two nearest walls).
//! Written for the controller issue's question of what a capture waits for; any recorded run
//! reads.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use boidspe_shared::messages::Outcome;

use crate::recording::{Episode, InputError, Recording};

/// What an episode that `episodes.csv` does not list (the recording's last, cut short) counts as.
const UNFINISHED: &str = "unfinished";

/// What one episode shows.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeApproach {
    pub outcome: String,
    /// Seconds into the episode at which the nearest pursuer first came within each distance.
    pub first_within: Vec<Option<f64>>,
    /// The episode's last recorded second.
    pub end_s: f64,
    /// The evader's least height over the floor in the episode.
    pub evader_lowest: f64,
    /// Where the evader was at the episode's last recorded state: height over the floor, then
    /// its distances from the nearest and the second-nearest of the side walls.
    pub evader_at_end: [f64; 3],
}

/// The approach of one recorded episode: `evader` is its UAV index, `within` the distances (m),
/// `bounds` the arena's box. `None` for an episode without states.
pub fn episode_approach(
    ep: &Episode,
    outcome: &str,
    evader: usize,
    within: &[f64],
    bounds: ([f64; 3], [f64; 3]),
) -> Option<EpisodeApproach> {
    let path = ep.uavs.get(evader)?;
    let &(end_s, at) = path.last()?;
    let (lo, hi) = bounds;
    let mut first_within = vec![None; within.len()];
    let mut evader_lowest = f64::INFINITY;
    for (k, &(t, e)) in path.iter().enumerate() {
        evader_lowest = evader_lowest.min(e[2] - lo[2]);
        // Every UAV has a state at every recorded tick, in the same order.
        let nearest = (0..ep.uavs.len())
            .filter(|&i| i != evader)
            .filter_map(|i| ep.uavs[i].get(k))
            .map(|(_, p)| ((p[0] - e[0]).powi(2) + (p[1] - e[1]).powi(2) + (p[2] - e[2]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        for (first, &d) in first_within.iter_mut().zip(within) {
            if first.is_none() && nearest < d {
                *first = Some(t);
            }
        }
    }
    let mut walls = [at[0] - lo[0], hi[0] - at[0], at[1] - lo[1], hi[1] - at[1]];
    walls.sort_by(f64::total_cmp);
    Some(EpisodeApproach {
        outcome: outcome.to_string(),
        first_within,
        end_s,
        evader_lowest,
        evader_at_end: [at[2] - lo[2], walls[0], walls[1]],
    })
}

/// Decimals of the table's seconds and metres (the recording's tick is 1/48 s; an airframe's
/// radius is a few centimetres).
const SECONDS: usize = 1;
const METRES: usize = 2;

/// The `q` quantile of `values` (linear between the nearest ranks); `None` when empty.
fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let last = v.len().checked_sub(1)?;
    let at = q * last as f64;
    let (i, frac) = (at.floor() as usize, at.fract());
    Some(v[i] + (v[(i + 1).min(last)] - v[i]) * frac)
}

/// "median (lower–upper quartile)" of `values` to `digits` decimals, or a dash.
fn spread(values: &[f64], digits: usize) -> String {
    match (quantile(values, 0.25), quantile(values, 0.5), quantile(values, 0.75)) {
        (Some(q1), Some(m), Some(q3)) => format!("{m:.digits$} ({q1:.digits$}–{q3:.digits$})"),
        _ => "–".to_string(),
    }
}

/// The approach table of `episodes` (each from [`episode_approach`] with the same `within`).
pub fn approach_table(title: &str, episodes: &[EpisodeApproach], within: &[f64]) -> String {
    let mut out = format!("# Approach: {title}\n\n");
    let _ = writeln!(
        out,
        "{} recorded episodes. Seconds from each episode's start, as median (lower–upper quartile), over the\n\
         episodes in which the nearest pursuer came that close to the evader; \"never\" counts the others.\n",
        episodes.len()
    );
    out.push_str("| outcome | episodes |");
    for d in within {
        let _ = write!(out, " first within {d} m | never |");
    }
    out.push_str(" evader's lowest (m) |\n|---|---:|");
    out.push_str(&"---|---:|".repeat(within.len()));
    out.push_str("---|");
    out.push('\n');
    // The outcomes in `Outcome::ALL`'s order, then the unfinished.
    let mut by_outcome: BTreeMap<(usize, &str), Vec<&EpisodeApproach>> = BTreeMap::new();
    for e in episodes {
        let rank = Outcome::ALL.iter().position(|o| o.as_str() == e.outcome).unwrap_or(Outcome::ALL.len());
        by_outcome.entry((rank, e.outcome.as_str())).or_default().push(e);
    }
    for ((_, name), eps) in &by_outcome {
        let _ = write!(out, "| {name} | {} |", eps.len());
        for k in 0..within.len() {
            let times: Vec<f64> = eps.iter().filter_map(|e| e.first_within[k]).collect();
            let _ = write!(out, " {} | {} |", spread(&times, SECONDS), eps.len() - times.len());
        }
        let lowest: Vec<f64> = eps.iter().map(|e| e.evader_lowest).collect();
        let _ = writeln!(out, " {} |", spread(&lowest, METRES));
    }
    let capture =
        (Outcome::ALL.iter().position(|o| matches!(o, Outcome::Capture)).expect("listed"), Outcome::Capture.as_str());
    let captures = by_outcome.get(&capture).map_or(&[][..], Vec::as_slice);
    if let (Some((k, &closest)), false) =
        (within.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)), captures.is_empty())
    {
        let after: Vec<f64> = captures.iter().filter_map(|e| e.first_within[k].map(|t| e.end_s - t)).collect();
        let column = |c: usize| captures.iter().map(|e| e.evader_at_end[c]).collect::<Vec<_>>();
        let _ = write!(
            out,
            "\nCaptures: {} s after the first approach within {closest} m.\n\
             The evader, where it was caught: {} m over the floor, {} m from the nearest wall and {} m from the second-nearest.\n",
            spread(&after, SECONDS),
            spread(&column(0), METRES),
            spread(&column(1), METRES),
            spread(&column(2), METRES),
        );
    }
    out
}

/// The phase table of the recorded episodes of every run in `run_dirs`, pooled.
pub fn approach_of_runs(run_dirs: &[&Path], within: &[f64]) -> Result<String, InputError> {
    let mut episodes = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for dir in run_dirs {
        let Recording { scenario, episodes: recorded, outcomes } = Recording::read(dir, usize::MAX)?;
        let evader = scenario.evader_uav();
        let bounds = (scenario.arena.bounds_min, scenario.arena.bounds_max);
        for ep in &recorded {
            let outcome = outcomes.get(&(ep.arena, ep.episode)).map_or(UNFINISHED, String::as_str);
            episodes.extend(episode_approach(ep, outcome, evader, within, bounds));
        }
        if !names.contains(&scenario.name) {
            names.push(scenario.name.clone());
        }
    }
    let title = format!("{} ({} run{})", names.join(", "), run_dirs.len(), if run_dirs.len() == 1 { "" } else { "s" });
    Ok(approach_table(&title, &episodes, within))
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOUNDS: ([f64; 3], [f64; 3]) = ([-3.0, -3.0, 0.0], [3.0, 3.0, 3.0]);

    /// An evader held at `at` and one pursuer flying straight at it from 2 m away at 0.625 m/s
    /// (1/16 m a tick: exact in binary), recorded at 10 Hz for `seconds`.
    fn approach(at: [f64; 3], seconds: f64) -> Episode {
        let ticks = (seconds * 10.0).round() as usize;
        let evader = (0..=ticks).map(|k| (k as f64 / 10.0, at)).collect();
        let pursuer = (0..=ticks).map(|k| (k as f64 / 10.0, [at[0] + 2.0 - k as f64 / 16.0, at[1], at[2]])).collect();
        Episode { arena: 0, episode: 0, uavs: vec![pursuer, evader] }
    }

    #[test]
    fn the_first_approach_within_each_distance_and_where_the_evader_ends() {
        let p = episode_approach(&approach([2.5, -1.0, 0.2], 3.8), "capture", 1, &[1.0, 0.25], BOUNDS).unwrap();
        // 1 m away at tick 16, so strictly within at 1.7 s; 0.25 m at tick 28, within at 2.9 s.
        assert_eq!(p.first_within.len(), 2);
        assert!((p.first_within[0].unwrap() - 1.7).abs() < 1e-9, "{p:?}");
        assert!((p.first_within[1].unwrap() - 2.9).abs() < 1e-9, "{p:?}");
        assert_eq!(p.end_s, 3.8);
        assert!((p.evader_lowest - 0.2).abs() < 1e-9, "{p:?}");
        // 0.2 m up, 0.5 m from the wall at x = 3, 2 m from the one at y = -3.
        for (got, want) in p.evader_at_end.iter().zip([0.2, 0.5, 2.0]) {
            assert!((got - want).abs() < 1e-9, "{p:?}");
        }
    }

    #[test]
    fn a_pursuer_that_never_comes_close_leaves_the_approach_empty() {
        let p = episode_approach(&approach([0.0, 0.0, 1.0], 1.0), "timeout", 1, &[0.5], BOUNDS).unwrap();
        assert_eq!(p.first_within, vec![None]);
        let empty = Episode { arena: 0, episode: 1, uavs: vec![Vec::new(), Vec::new()] };
        assert_eq!(episode_approach(&empty, "timeout", 1, &[0.5], BOUNDS), None);
    }

    #[test]
    fn quantiles_interpolate_between_ranks() {
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[4.0], 0.25), Some(4.0));
        assert_eq!(quantile(&[3.0, 1.0, 2.0, 4.0], 0.5), Some(2.5));
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.25), Some(2.0));
    }

    #[test]
    fn the_table_lists_each_outcome_once_in_order_and_times_the_captures() {
        let within = [1.0, 0.25];
        let capture = |s: f64| episode_approach(&approach([2.5, -1.0, 0.2], s), "capture", 1, &within, BOUNDS).unwrap();
        let timeout = episode_approach(&approach([0.0, 0.0, 1.0], 1.0), "timeout", 1, &within, BOUNDS).unwrap();
        let table = approach_table("test", &[timeout, capture(3.9), capture(4.1), capture(4.3)], &within);
        let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| outcome")).collect();
        assert_eq!(
            rows,
            [
                "| capture | 3 | 1.7 (1.7–1.7) | 0 | 2.9 (2.9–2.9) | 0 | 0.20 (0.20–0.20) |",
                "| timeout | 1 | – | 1 | – | 1 | 1.00 (1.00–1.00) |"
            ],
            "{table}"
        );
        // Caught 1.0, 1.2 and 1.4 s after coming within 0.25 m, 0.2 m up, 0.5 and 2 m from the walls.
        assert!(table.contains("Captures: 1.2 (1.1–1.3) s after the first approach within 0.25 m"), "{table}");
        assert!(
            table.contains(
                "0.20 (0.20–0.20) m over the floor, 0.50 (0.50–0.50) m from the nearest wall and 2.00 (2.00–2.00) m"
            ),
            "{table}"
        );
    }
}
