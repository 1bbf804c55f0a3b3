//! Trajectory plots of a run directory, as the paper's Figs. 7–12 draw them: x, y and z against
//! time for every UAV of an episode, the evader in red, and a top view of the paths. Read from
//! the run's `trajectory.csv`, `scenario.toml` and `episodes.csv`; written to `plots/`.

use std::path::{Path, PathBuf};
use std::sync::Once;

use boidspe_shared::scenario::Scenario;
use plotters::coord::CoordTranslate;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::recording::{Episode, InputError, Recording, input};

/// Pixels of each image.
const SIZE: (u32, u32) = (1000, 900);

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("cannot draw {path}: {message}")]
    Draw { path: PathBuf, message: String },
}

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid TrueType; a failure here would show as text-less plots.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

fn draw_err(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw { path: path.into(), message: e.to_string() }
}

/// The colour of UAV `i`: the evader red, pursuers from a palette without red.
fn colour(i: usize, evader: usize) -> RGBColor {
    const PURSUERS: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(140, 86, 75),
    ];
    if i == evader { RGBColor(214, 39, 40) } else { PURSUERS[i % PURSUERS.len()] }
}

fn label(i: usize, evader: usize) -> String {
    if i == evader { format!("evader (UAV {i})") } else { format!("pursuer (UAV {i})") }
}

/// The legend of the labelled series, boxed on white.
fn draw_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
}

/// x, y, z against time, one panel each.
fn draw_axes(path: &Path, title: &str, ep: &Episode, ev: usize, s: &Scenario) -> Result<(), PlotError> {
    let e = draw_err(path);
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(|x| e(&x))?;
    let panels = root.split_evenly((3, 1));
    let t_max = ep.uavs.iter().filter_map(|p| p.last()).map(|(t, _)| *t).fold(0.0, f64::max).max(1e-3);
    for (axis, panel) in panels.iter().enumerate() {
        let (lo, hi) = (s.arena.bounds_min[axis], s.arena.bounds_max[axis]);
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t_max, lo..hi)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(format!("{} (m)", ["x", "y", "z"][axis]))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|x| e(&x))?;
        for (i, uav) in ep.uavs.iter().enumerate() {
            let c = colour(i, ev);
            let series = chart
                .draw_series(LineSeries::new(
                    uav.iter().map(|(t, p)| (*t, p[axis])),
                    c.stroke_width(if i == ev { 3 } else { 2 }),
                ))
                .map_err(|x| e(&x))?;
            if axis == 0 {
                series
                    .label(label(i, ev))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(3)));
            }
        }
        if axis == 0 {
            draw_legend(&mut chart).map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))
}

/// The paths seen from above (x–y), start marked with a circle, end with a cross.
fn draw_top(path: &Path, title: &str, ep: &Episode, ev: usize, s: &Scenario) -> Result<(), PlotError> {
    let e = draw_err(path);
    let root = BitMapBackend::new(path, (SIZE.1, SIZE.1)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let [x0, y0, _] = s.arena.bounds_min;
    let [x1, y1, _] = s.arena.bounds_max;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").label_style(("sans-serif", 15)).draw().map_err(|x| e(&x))?;
    for (i, uav) in ep.uavs.iter().enumerate() {
        let c = colour(i, ev);
        chart
            .draw_series(LineSeries::new(
                uav.iter().map(|(_, p)| (p[0], p[1])),
                c.stroke_width(if i == ev { 3 } else { 2 }),
            ))
            .map_err(|x| e(&x))?
            .label(label(i, ev))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(3)));
        if let (Some((_, a)), Some((_, b))) = (uav.first(), uav.last()) {
            chart.draw_series([Circle::new((a[0], a[1]), 6, c.filled())]).map_err(|x| e(&x))?;
            chart.draw_series([Cross::new((b[0], b[1]), 7, c.stroke_width(3))]).map_err(|x| e(&x))?;
        }
    }
    draw_legend(&mut chart).map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

/// Plots the first `max_episodes` episodes of the run in `run_dir` into `run_dir/plots/`: for
/// each, `arena<A>-episode<E>.png` (x, y, z against time) and `arena<A>-episode<E>-top.png`.
/// Returns the files written.
pub fn plot_run(run_dir: &Path, max_episodes: usize) -> Result<Vec<PathBuf>, PlotError> {
    let Recording { scenario: s, episodes, outcomes } = Recording::read(run_dir, max_episodes)?;
    let evader = s.evader_uav();
    let out = run_dir.join("plots");
    std::fs::create_dir_all(&out).map_err(|e| input(&out, format!("cannot create: {e}")))?;
    register_font();
    let mut written = Vec::new();
    for ep in &episodes {
        let outcome = outcomes.get(&(ep.arena, ep.episode)).map_or(String::new(), |o| format!(" ({o})"));
        let title = format!("{}: arena {}, episode {}{outcome}", s.name, ep.arena, ep.episode);
        let stem = format!("arena{}-episode{}", ep.arena, ep.episode);
        let axes = out.join(format!("{stem}.png"));
        draw_axes(&axes, &title, ep, evader, &s)?;
        let top = out.join(format!("{stem}-top.png"));
        draw_top(&top, &format!("{title}, top view"), ep, evader, &s)?;
        written.extend([axes, top]);
    }
    Ok(written)
}
