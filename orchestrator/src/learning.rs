//! What a learning run reports: its learning curve (`curve.csv` and `learning-curve.png`: the
//! episode return and the capture rate over the last [`WINDOW`] episodes against environment
//! steps), the wall time until that rate first reached a target, and the scenario that
//! evaluates what it learned.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::resume::weights_path;
use boidspe_shared::scenario::Scenario;
use plotters::prelude::*;

use crate::plot::{PlotError, register_font};
use crate::selfplay::{Phase, phase_scenario};

/// Episodes the rolling capture rate looks back over.
pub const WINDOW: usize = 20;

/// One point of the curve: after `steps` environment steps (transitions of every arena), at
/// `wall_s` into the run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub steps: u64,
    pub wall_s: f64,
    pub pursuer_return: f32,
    pub captured: bool,
    /// Captures over the last [`WINDOW`] episodes (fewer at the start), as a fraction.
    pub capture_rate: f64,
}

/// The curve of a run's episodes, in the order they finished; `wall_s[i]` is when episode i did.
pub fn curve(episodes: &[EpisodeEnd], wall_s: &[f64]) -> Vec<Point> {
    let mut steps = 0u64;
    let mut recent = std::collections::VecDeque::with_capacity(WINDOW);
    episodes
        .iter()
        .zip(wall_s)
        .map(|(e, &wall_s)| {
            steps += u64::from(e.ticks);
            let captured = e.outcome == Outcome::Capture as u32;
            if recent.len() == WINDOW {
                recent.pop_front();
            }
            recent.push_back(captured);
            let rate = recent.iter().filter(|c| **c).count() as f64 / recent.len() as f64;
            Point { steps, wall_s, pursuer_return: e.pursuer_return, captured, capture_rate: rate }
        })
        .collect()
}

/// The first point where the capture rate over a full window reached `rate`.
pub fn first_reaching(points: &[Point], rate: f64) -> Option<&Point> {
    points.iter().enumerate().find(|(i, p)| *i + 1 >= WINDOW && p.capture_rate >= rate).map(|(_, p)| p)
}

pub fn curve_csv(points: &[Point]) -> String {
    let mut out = String::from("episode,steps,wall_s,pursuer_return,captured,capture_rate\n");
    for (i, p) in points.iter().enumerate() {
        let _ = writeln!(
            out,
            "{},{},{:.3},{:.4},{},{:.3}",
            i + 1,
            p.steps,
            p.wall_s,
            p.pursuer_return,
            u8::from(p.captured),
            p.capture_rate
        );
    }
    out
}

/// `learning-curve.png`: return (top) and capture rate (bottom) against steps.
pub fn draw_curve(path: &Path, title: &str, points: &[Point]) -> Result<(), PlotError> {
    let e = |x: &dyn std::fmt::Display| PlotError::Draw { path: path.into(), message: x.to_string() };
    register_font();
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(|x| e(&x))?;
    let panels = root.split_evenly((2, 1));
    let max_steps = points.last().map_or(1, |p| p.steps.max(1)) as f64;
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(f64::from(p.pursuer_return)), hi.max(f64::from(p.pursuer_return)))
    });
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
    let mut top = ChartBuilder::on(&panels[0])
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..max_steps, lo..hi)
        .map_err(|x| e(&x))?;
    top.configure_mesh()
        .x_desc("environment steps")
        .y_desc("pursuer return")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|x| e(&x))?;
    top.draw_series(
        points.iter().map(|p| Circle::new((p.steps as f64, f64::from(p.pursuer_return)), 3, BLUE.filled())),
    )
    .map_err(|x| e(&x))?;
    let mut bottom = ChartBuilder::on(&panels[1])
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..max_steps, 0.0..1.0)
        .map_err(|x| e(&x))?;
    bottom
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(format!("capture rate, last {WINDOW} episodes"))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|x| e(&x))?;
    bottom
        .draw_series(LineSeries::new(
            points.iter().map(|p| (p.steps as f64, p.capture_rate)),
            RGBColor(214, 39, 40).stroke_width(2),
        ))
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

/// Writes `curve.csv` and `learning-curve.png` into `dir`; returns the image's path.
pub fn write_curve(dir: &Path, name: &str, points: &[Point]) -> Result<PathBuf, PlotError> {
    let csv = dir.join("curve.csv");
    std::fs::write(&csv, curve_csv(points))
        .map_err(|x| PlotError::Draw { path: csv.clone(), message: x.to_string() })?;
    let png = dir.join("learning-curve.png");
    draw_curve(&png, &format!("{name}: learning curve"), points)?;
    Ok(png)
}

/// The scenario that evaluates what a run in `dir` learned: every learning team frozen with the
/// final weights its learner wrote (`<dir>/<role>.weights`). A self-play run is evaluated as the
/// game of its last phases (capture, or escape into the safe area), each side with its latest
/// actor (zero weights for a side that never learned).
pub fn trained_scenario(s: &Scenario, dir: &Path) -> Scenario {
    if s.self_play.is_some() {
        let mut trained = phase_scenario(s, Phase::EvaderEscape, dir);
        for team in &mut trained.teams {
            team.learn = false;
        }
        // Nothing switches in an evaluation: the tick need not wait for the orchestrator.
        trained.run.await_episodes = false;
        return trained;
    }
    let mut trained = s.clone();
    for team in trained.teams.iter_mut().filter(|t| t.learn) {
        team.learn = false;
        team.weights = Some(weights_path(dir, team.role));
    }
    trained
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(outcome: Outcome, ticks: u32) -> EpisodeEnd {
        EpisodeEnd { outcome: outcome as u32, ticks, pursuer_return: 1.0, ..EpisodeEnd::default() }
    }

    #[test]
    fn the_rate_looks_back_one_window_and_counts_only_full_windows() {
        let mut episodes = vec![episode(Outcome::Timeout, 10); WINDOW];
        episodes.extend(vec![episode(Outcome::Capture, 5); WINDOW]);
        let wall: Vec<f64> = (0..episodes.len()).map(|i| i as f64).collect();
        let points = curve(&episodes, &wall);
        assert_eq!(points[WINDOW - 1].capture_rate, 0.0);
        assert_eq!(points.last().unwrap().capture_rate, 1.0);
        assert_eq!(points.last().unwrap().steps, (10 * WINDOW + 5 * WINDOW) as u64);
        let reached = first_reaching(&points, 0.95).unwrap();
        // 19 of the last 20 captured: the 19th capture, episode 39 (index 38).
        assert_eq!(reached.wall_s, 38.0);
        assert!(
            first_reaching(&points[..WINDOW], 0.0).is_some() && first_reaching(&points[..WINDOW - 1], 0.0).is_none()
        );
    }
}
