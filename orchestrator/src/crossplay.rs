//! The cross-play table of a self-play run's policy pool: every pursuer snapshot against every
//! evader snapshot, a few episodes each on the same seeds, exploration off, as self-play's last
//! phases play the game (capture, or escape into the safe area). It shows whether either side
//! improved from phase to phase: later pursuers should capture more of every evader, later evaders
//! be captured less. Each snapshot gets a rating fitted to the table (Bradley–Terry on the Elo
//! scale).
//!
//! `orchestrator crossplay RUN_DIR` writes `RUN_DIR/crossplay/`: `crossplay.csv` (one row per
//! pair), `ratings.csv`, `crossplay.md` (the table and the ratings) and `crossplay.png` (the
//! heat map); each pair's run lies in `pairs/`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::scenario::{Role, Scenario};
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;

use crate::conductor::{Hosting, RunFailure};
use crate::eval::trial_scenario;
use crate::learning::trained_scenario;
use crate::plot::{PlotError, register_font};
use crate::run::{Reporting, latest_opponent, run};
use crate::selfplay::{POOL_DIR, POOL_TABLE};

/// The folder of the table in a run directory.
pub const CROSSPLAY_DIR: &str = "crossplay";

/// One actor of the pool: what a side had learned at the end of one of its phases.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub role: Role,
    /// The phase it learned in, as `phases.csv` numbers it, and the run's step at its end.
    pub phase_number: u32,
    pub step: u64,
    pub file: PathBuf,
}

impl Snapshot {
    /// "P3" for the pursuer of phase 3, "E4" for the evader of phase 4.
    pub fn label(&self) -> String {
        let side = if self.role == Role::Pursuer { 'P' } else { 'E' };
        format!("{side}{}", self.phase_number)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CrossPlayError {
    #[error("{path}: {message}")]
    Pool { path: PathBuf, message: String },
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("the run of {}: {failure}", dir.display())]
    Run { dir: PathBuf, failure: RunFailure },
    #[error(transparent)]
    Draw(#[from] PlotError),
}

/// Which snapshots of each side a table plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    All,
    /// The last this many.
    Last(usize),
    /// This many, evenly spaced from the first to the last: progress over the whole run.
    Spread(usize),
}

impl Selection {
    /// Whether the `index`th of a side's `count` snapshots (in phase order) is selected.
    fn keeps(self, index: usize, count: usize) -> bool {
        match self {
            Self::All => true,
            Self::Last(k) => index + k >= count,
            Self::Spread(k) if k >= count => true,
            Self::Spread(k) if k <= 1 => index + 1 == count,
            // The j-th of k evenly spaced positions, j = 0..k, rounded to a snapshot.
            Self::Spread(k) => (0..k).any(|j| (j * (count - 1) + (k - 1) / 2) / (k - 1) == index),
        }
    }

    /// Its command-line flag ("" for all).
    pub fn flag(self) -> String {
        match self {
            Self::All => String::new(),
            Self::Last(k) => format!(" --last {k}"),
            Self::Spread(k) => format!(" --spread {k}"),
        }
    }
}

/// The distinct actors of `pool.csv` (`text`, read from `path`): each side's snapshot of every
/// phase in which it learned (the frozen side's copies are the same actor again), in phase order,
/// those of each side that `selection` keeps.
pub fn snapshots(text: &str, path: &Path, selection: Selection) -> Result<Vec<Snapshot>, CrossPlayError> {
    let bad = |line: usize, message: String| CrossPlayError::Pool {
        path: path.into(),
        message: format!("line {line}: {message}"),
    };
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, h)| h).unwrap_or_default();
    let columns: Vec<&str> = header.split(',').collect();
    let column = |name: &str| {
        columns.iter().position(|c| *c == name).ok_or_else(|| bad(1, format!("no `{name}` column in `{header}`")))
    };
    let (number, role, learned, step, file) =
        (column("phase_number")?, column("role")?, column("learned_in_phase")?, column("step")?, column("file")?);
    let mut found = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != columns.len() {
            return Err(bad(i + 1, format!("{} fields, the header has {}", fields.len(), columns.len())));
        }
        if fields[learned] != "true" {
            continue;
        }
        let role = match fields[role] {
            "pursuer" => Role::Pursuer,
            "evader" => Role::Evader,
            other => return Err(bad(i + 1, format!("role `{other}` is neither pursuer nor evader"))),
        };
        let parse =
            |k: usize| fields[k].parse::<u64>().map_err(|_| bad(i + 1, format!("`{}` is not a count", fields[k])));
        let file = path.parent().unwrap_or(Path::new(".")).join(fields[file]);
        found.push(Snapshot { role, phase_number: parse(number)? as u32, step: parse(step)?, file });
    }
    for role in [Role::Pursuer, Role::Evader] {
        let count = found.iter().filter(|s| s.role == role).count();
        let mut index = 0;
        found.retain(|s| {
            if s.role != role {
                return true;
            }
            index += 1;
            selection.keeps(index - 1, count)
        });
    }
    Ok(found)
}

/// One pair's episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pairing {
    pub episodes: u32,
    pub captures: u32,
    /// The evader reached the safe area.
    pub reached: u32,
}

impl Pairing {
    pub fn of(episodes: &[EpisodeEnd]) -> Self {
        let count = |o: Outcome| episodes.iter().filter(|e| e.outcome == o as u32).count() as u32;
        Self { episodes: episodes.len() as u32, captures: count(Outcome::Capture), reached: count(Outcome::Reached) }
    }
}

/// Every pursuer snapshot (rows) against every evader snapshot (columns).
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub pursuers: Vec<Snapshot>,
    pub evaders: Vec<Snapshot>,
    /// `results[i][j]`: pursuer i against evader j.
    pub results: Vec<Vec<Pairing>>,
}

/// Points of rating per natural unit of skill: Elo's 400 points for odds of 10 to 1.
const ELO_PER_UNIT: f64 = 400.0 / std::f64::consts::LN_10;
/// The ratings' mean.
const ELO_MEAN: f64 = 1000.0;
/// A weak prior (a Gaussian of this precision on each skill) keeps the rating of a snapshot that
/// won or lost every episode finite.
const PRIOR_PRECISION: f64 = 0.1;

/// Bradley–Terry skills fitted to the table by Newton's method on the log-likelihood (capture:
/// the pursuer won), with a weak prior: P(pursuer i captures evader j) = σ(s_i − s_j). Returned
/// on the Elo scale with mean 1000, pursuers then evaders.
pub fn ratings(table: &Table) -> (Vec<f64>, Vec<f64>) {
    let (p, e) = (table.pursuers.len(), table.evaders.len());
    let n = p + e;
    let mut s = vec![0.0f64; n];
    for _ in 0..100 {
        // Gradient and Hessian of the log posterior: one pursuer–evader term per pair.
        let mut grad: Vec<f64> = s.iter().map(|v| -PRIOR_PRECISION * v).collect();
        let mut hess = vec![vec![0.0f64; n]; n];
        for (k, row) in hess.iter_mut().enumerate() {
            row[k] = -PRIOR_PRECISION;
        }
        for (i, row) in table.results.iter().enumerate() {
            for (j, r) in row.iter().enumerate() {
                let (a, b) = (i, p + j);
                let q = 1.0 / (1.0 + (s[b] - s[a]).exp());
                let (wins, games) = (f64::from(r.captures), f64::from(r.episodes));
                let g = wins - games * q;
                grad[a] += g;
                grad[b] -= g;
                let h = games * q * (1.0 - q);
                hess[a][a] -= h;
                hess[b][b] -= h;
                hess[a][b] += h;
                hess[b][a] += h;
            }
        }
        let step = solve(hess, grad.iter().map(|g| -g).collect());
        let largest = step.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        for (v, d) in s.iter_mut().zip(&step) {
            *v += d;
        }
        if largest < 1e-10 {
            break;
        }
    }
    let mean = s.iter().sum::<f64>() / n.max(1) as f64;
    let elo: Vec<f64> = s.iter().map(|v| ELO_MEAN + ELO_PER_UNIT * (v - mean)).collect();
    (elo[..p].to_vec(), elo[p..].to_vec())
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting (`a` negative definite here).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs())).expect("a column");
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col].clone();
        for row in col + 1..n {
            let f = a[row][col] / pivot_row[col];
            for (x, p) in a[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let rest: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - rest) / a[row][row];
    }
    x
}

/// `crossplay.csv`: one row per pair.
pub fn table_csv(t: &Table) -> String {
    let mut out = String::from("pursuer,pursuer_phase,evader,evader_phase,episodes,captures,reached\n");
    for (p, row) in t.pursuers.iter().zip(&t.results) {
        for (e, r) in t.evaders.iter().zip(row) {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{}",
                p.label(),
                p.phase_number,
                e.label(),
                e.phase_number,
                r.episodes,
                r.captures,
                r.reached
            );
        }
    }
    out
}

/// `ratings.csv`: one row per snapshot.
pub fn ratings_csv(t: &Table, (pursuers, evaders): &(Vec<f64>, Vec<f64>)) -> String {
    let mut out = String::from("snapshot,role,phase_number,step,elo,file\n");
    for (s, r) in t.pursuers.iter().zip(pursuers).chain(t.evaders.iter().zip(evaders)) {
        let _ =
            writeln!(out, "{},{},{},{},{r:.1},{}", s.label(), s.role.name(), s.phase_number, s.step, s.file.display());
    }
    out
}

/// `crossplay.md`: captures of each pair, each snapshot's rating, and how it was made.
pub fn table_markdown(name: &str, t: &Table, elo: &(Vec<f64>, Vec<f64>), command: &str) -> String {
    let mut out = format!("# Cross-play: {name}\n\n");
    let episodes = t.results.first().and_then(|r| r.first()).map_or(0, |r| r.episodes);
    let _ = writeln!(
        out,
        "Captures of {episodes} episodes per pair: each pursuer snapshot (rows) against each evader snapshot \
         (columns), P<n> / E<n> the actor at the end of phase n, exploration off, the same seeds for every pair. \
         The last column and row are the ratings (Bradley–Terry on the Elo scale, mean {ELO_MEAN}).\n"
    );
    let heads: Vec<String> = t.evaders.iter().map(Snapshot::label).collect();
    let _ = writeln!(out, "| | {} | rating |", heads.join(" | "));
    let _ = writeln!(out, "|---|{}---:|", "---:|".repeat(heads.len()));
    for ((p, row), r) in t.pursuers.iter().zip(&t.results).zip(&elo.0) {
        let cells: Vec<String> = row.iter().map(|c| c.captures.to_string()).collect();
        let _ = writeln!(out, "| {} | {} | {r:.0} |", p.label(), cells.join(" | "));
    }
    let evader_elo: Vec<String> = elo.1.iter().map(|r| format!("{r:.0}")).collect();
    let _ = writeln!(out, "| rating | {} | |", evader_elo.join(" | "));
    let _ = writeln!(out, "\nRegenerate: `{command}`");
    out
}

/// Blue for a pair the pursuer loses, red for one it wins, white halfway.
fn heat(rate: f64) -> RGBColor {
    let (lo, mid, hi) = ((33.0, 102.0, 172.0), (247.0, 247.0, 247.0), (178.0, 24.0, 43.0));
    let mix = |a: (f64, f64, f64), b: (f64, f64, f64), f: f64| {
        RGBColor((a.0 + (b.0 - a.0) * f) as u8, (a.1 + (b.1 - a.1) * f) as u8, (a.2 + (b.2 - a.2) * f) as u8)
    };
    if rate < 0.5 { mix(lo, mid, rate * 2.0) } else { mix(mid, hi, rate * 2.0 - 1.0) }
}

/// `n` cells along an axis: plotters' segments of 0..k are the k + 1 values 0..=k, and the one
/// value of 0..0 has no width, so a single cell takes the first of two.
fn segments(n: u32) -> plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordu32> {
    (0..n.saturating_sub(1).max(1)).into_segmented()
}

/// `crossplay.png`: the capture rate of every pair, the count in each cell.
pub fn draw_table(path: &Path, title: &str, t: &Table) -> Result<(), PlotError> {
    let e = |x: &dyn std::fmt::Display| PlotError::Draw { path: path.into(), message: x.to_string() };
    register_font();
    let (cols, rows) = (t.evaders.len() as u32, t.pursuers.len() as u32);
    let cell = (900 / cols.max(rows).max(1)).clamp(12, 80);
    let size = (cols * cell + 160, rows * cell + 150);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(segments(cols), segments(rows))
        .map_err(|x| e(&x))?;
    let name = |snaps: &[Snapshot], v: &SegmentValue<u32>| match v {
        SegmentValue::CenterOf(k) => snaps.get(*k as usize).map_or(String::new(), Snapshot::label),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("evader snapshot")
        .y_desc("pursuer snapshot")
        .x_labels(cols as usize)
        .y_labels(rows as usize)
        .x_label_formatter(&|v| name(&t.evaders, v))
        .y_label_formatter(&|v| name(&t.pursuers, v))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|x| e(&x))?;
    let cells = t.results.iter().enumerate().flat_map(|(i, row)| row.iter().enumerate().map(move |(j, r)| (i, j, *r)));
    chart
        .draw_series(cells.clone().map(|(i, j, r)| {
            let rate = if r.episodes == 0 { 0.5 } else { f64::from(r.captures) / f64::from(r.episodes) };
            let (x, y) = (j as u32, i as u32);
            Rectangle::new(
                [
                    (SegmentValue::Exact(x), SegmentValue::Exact(y)),
                    (SegmentValue::Exact(x + 1), SegmentValue::Exact(y + 1)),
                ],
                heat(rate).filled(),
            )
        }))
        .map_err(|x| e(&x))?;
    if cell >= 24 {
        let font = ("sans-serif", (cell / 3) as i32).into_font().color(&BLACK);
        chart
            .draw_series(cells.map(|(i, j, r)| {
                Text::new(
                    r.captures.to_string(),
                    (SegmentValue::CenterOf(j as u32), SegmentValue::CenterOf(i as u32)),
                    font.clone().pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    )),
                )
            }))
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))
}

/// The game of self-play's last phases (capture, or escape into the safe area) between frozen
/// actors of the run in `dir` (scenario `base`): `episodes` episodes of evaluation trial `trial`'s
/// seeds, not recorded.
pub fn game_scenario(base: &Scenario, dir: &Path, trial: u32, episodes: u32) -> Scenario {
    let mut game = trial_scenario(&trained_scenario(base, dir), trial, episodes);
    game.run.record = false;
    game
}

/// Plays `game` ([`game_scenario`]) with the actors in `pursuer` and `evader` (`None`: as the game
/// has them) as a run in `run_dir`.
pub fn play(
    game: &Scenario,
    pursuer: Option<&Path>,
    evader: Option<&Path>,
    run_dir: &Path,
    run_id: &str,
) -> Result<Pairing, CrossPlayError> {
    let mut s = game.clone();
    for team in &mut s.teams {
        if let Some(file) = if team.role == Role::Pursuer { pursuer } else { evader } {
            team.weights = Some(file.to_path_buf());
        }
    }
    let report =
        run(&s, run_dir, run_id, Reporting { quiet: true, timing: false }, None, &Hosting::whole(&s), &latest_opponent)
            .map_err(|failure| CrossPlayError::Run { dir: run_dir.to_path_buf(), failure })?;
    Ok(Pairing::of(&report.episodes))
}

/// Plays every pair of the pool of the self-play run in `dir` (its scenario `base`) for
/// `episodes` episodes, the snapshots of each side that `selection` keeps, and writes the table into
/// `dir/crossplay/`; returns `crossplay.md`'s text and that folder. `run_id` names the pairs'
/// runs; `command` is how to regenerate it.
pub fn cross_play(
    base: &Scenario,
    dir: &Path,
    episodes: u32,
    selection: Selection,
    run_id: &str,
    command: &str,
) -> Result<(String, PathBuf), CrossPlayError> {
    let pool_table = dir.join(POOL_DIR).join(POOL_TABLE);
    let text = std::fs::read_to_string(&pool_table)
        .map_err(|source| CrossPlayError::Read { path: pool_table.clone(), source })?;
    let all = snapshots(&text, &pool_table, selection)?;
    let (pursuers, evaders): (Vec<Snapshot>, Vec<Snapshot>) = all.into_iter().partition(|s| s.role == Role::Pursuer);
    if pursuers.is_empty() || evaders.is_empty() {
        return Err(CrossPlayError::Pool {
            path: pool_table,
            message: format!(
                "{} pursuer and {} evader snapshots: the table needs at least one of each (a run past its first pursuer phase)",
                pursuers.len(),
                evaders.len()
            ),
        });
    }
    let out = dir.join(CROSSPLAY_DIR);
    let write = |path: PathBuf, text: &str| {
        std::fs::write(&path, text).map_err(|source| CrossPlayError::Write { path, source })
    };
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).map_err(|source| CrossPlayError::Write { path: out.clone(), source })?;
    let game = game_scenario(base, dir, 0, episodes);
    let total = pursuers.len() * evaders.len();
    let mut results = Vec::with_capacity(pursuers.len());
    for (i, p) in pursuers.iter().enumerate() {
        let mut row = Vec::with_capacity(evaders.len());
        for (j, e) in evaders.iter().enumerate() {
            let pair = format!("{} vs {}", p.label(), e.label());
            let name = format!("{}-{}", p.label(), e.label());
            let pair_dir = out.join("pairs").join(&name);
            let r = play(&game, Some(&p.file), Some(&e.file), &pair_dir, &format!("{run_id}-{name}"))?;
            say!(
                "pair {}/{total}: {pair}: {} captures of {} episodes",
                i * evaders.len() + j + 1,
                r.captures,
                r.episodes
            );
            row.push(r);
        }
        results.push(row);
    }
    let table = Table { pursuers, evaders, results };
    let elo = ratings(&table);
    write(out.join("crossplay.csv"), &table_csv(&table))?;
    write(out.join("ratings.csv"), &ratings_csv(&table, &elo))?;
    let markdown = table_markdown(&base.name, &table, &elo, command);
    write(out.join("crossplay.md"), &markdown)?;
    draw_table(&out.join("crossplay.png"), &format!("{}: captures per pair", base.name), &table)?;
    Ok((markdown, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    const POOL: &str = "phase_number,phase,role,learned_in_phase,step,episodes,success_rate,file
1,evader-to-goal,evader,true,100,5,0.6,1-evader-to-goal-evader.weights
2,pursuer-capture,pursuer,true,300,9,0.3,2-pursuer-capture-pursuer.weights
2,pursuer-capture,evader,false,300,9,0.3,2-pursuer-capture-evader.weights
3,evader-escape,pursuer,false,500,4,0.5,3-evader-escape-pursuer.weights
3,evader-escape,evader,true,500,4,0.5,3-evader-escape-evader.weights
4,pursuer-capture,pursuer,true,900,7,0.4,4-pursuer-capture-pursuer.weights
4,pursuer-capture,evader,false,900,7,0.4,4-pursuer-capture-evader.weights
";

    fn labels(s: &[Snapshot]) -> Vec<String> {
        s.iter().map(Snapshot::label).collect()
    }

    #[test]
    fn the_pool_gives_each_side_the_actor_of_every_phase_it_learned_in() {
        let path = Path::new("runs/x/pool/pool.csv");
        let all = snapshots(POOL, path, Selection::All).unwrap();
        assert_eq!(labels(&all), ["E1", "P2", "E3", "P4"]);
        assert_eq!(all[1].file, Path::new("runs/x/pool/2-pursuer-capture-pursuer.weights"));
        assert_eq!(all[3].step, 900);
        assert_eq!(labels(&snapshots(POOL, path, Selection::Last(1)).unwrap()), ["E3", "P4"], "the last of each side");
        assert_eq!(labels(&snapshots(POOL, path, Selection::Spread(1)).unwrap()), ["E3", "P4"]);
        assert_eq!(labels(&snapshots(POOL, path, Selection::Spread(5)).unwrap()), ["E1", "P2", "E3", "P4"]);
        let broken = POOL.replace("true,500", "true,five hundred");
        let e = snapshots(&broken, path, Selection::All).unwrap_err().to_string();
        assert!(e.contains("pool.csv: line 6: `five hundred` is not a count"), "{e}");
        let e = snapshots("phase,role\n", path, Selection::All).unwrap_err().to_string();
        assert!(e.contains("no `phase_number` column"), "{e}");
    }

    #[test]
    fn a_spread_keeps_the_first_and_the_last_and_spaces_the_rest_evenly() {
        let kept = |k: usize, count: usize| -> Vec<usize> {
            (0..count).filter(|&i| Selection::Spread(k).keeps(i, count)).collect()
        };
        assert_eq!(kept(3, 21), [0, 10, 20]);
        assert_eq!(kept(4, 10), [0, 3, 6, 9]);
        assert_eq!(kept(6, 21), [0, 4, 8, 12, 16, 20]);
        assert_eq!(kept(5, 3), [0, 1, 2], "fewer snapshots than asked: all of them");
        assert_eq!((0..7).filter(|&i| Selection::Last(2).keeps(i, 7)).collect::<Vec<_>>(), [5, 6]);
    }

    fn snapshot(role: Role, phase_number: u32) -> Snapshot {
        Snapshot { role, phase_number, step: 0, file: PathBuf::new() }
    }

    fn table(captures: &[&[u32]], episodes: u32) -> Table {
        Table {
            pursuers: (0..captures.len()).map(|i| snapshot(Role::Pursuer, 2 * i as u32 + 2)).collect(),
            evaders: (0..captures[0].len()).map(|j| snapshot(Role::Evader, 2 * j as u32 + 1)).collect(),
            results: captures
                .iter()
                .map(|row| row.iter().map(|&c| Pairing { episodes, captures: c, reached: episodes - c }).collect())
                .collect(),
        }
    }

    #[test]
    fn the_ratings_order_the_snapshots_by_how_they_fare_and_agree_with_the_odds() {
        // Later pursuers capture more of every evader; later evaders are captured less.
        let t = table(&[&[6, 3, 1], &[9, 6, 3], &[10, 9, 6]], 10);
        let (p, e) = ratings(&t);
        assert!(p[0] < p[1] && p[1] < p[2], "{p:?}");
        assert!(e[0] < e[1] && e[1] < e[2], "{e:?}");
        let mean = (p.iter().sum::<f64>() + e.iter().sum::<f64>()) / 6.0;
        assert!((mean - ELO_MEAN).abs() < 1e-9, "{mean}");
        // One pair at even odds rates both sides alike; 3 of 4 is a difference of log10(3)·400
        // points without the prior, a little less with it.
        let even = ratings(&table(&[&[5]], 10));
        assert!((even.0[0] - even.1[0]).abs() < 1e-9, "{even:?}");
        let (p, e) = ratings(&table(&[&[300]], 400));
        let gap = p[0] - e[0];
        assert!(gap < 400.0 * 3f64.log10() && gap > 0.97 * 400.0 * 3f64.log10(), "{gap}");
        // A snapshot that wins every episode stays finite.
        let (p, _) = ratings(&table(&[&[10, 10]], 10));
        assert!(p[0].is_finite());
    }

    #[test]
    fn the_tables_name_every_pair_and_every_snapshot() {
        let t = table(&[&[6, 3], &[9, 6]], 10);
        let elo = ratings(&t);
        let csv = table_csv(&t);
        assert_eq!(csv.lines().count(), 1 + 4);
        assert!(csv.contains("\nP4,4,E3,3,10,6,4\n"), "{csv}");
        assert_eq!(ratings_csv(&t, &elo).lines().count(), 1 + 4);
        let md = table_markdown("sp", &t, &elo, "orchestrator crossplay runs/sp");
        assert!(md.contains("| | E1 | E3 | rating |"), "{md}");
        assert!(md.contains("| P4 | 9 | 6 |"), "{md}");
        for (name, t) in [("2x2", t), ("1x1", table(&[&[3]], 10))] {
            let png = std::env::temp_dir().join(format!("boidspe-crossplay-{name}-{}.png", std::process::id()));
            draw_table(&png, "sp", &t).unwrap();
            assert!(std::fs::metadata(&png).unwrap().len() > 1000);
            std::fs::remove_file(&png).unwrap();
        }
    }
}
