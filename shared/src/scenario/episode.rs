//! `[episode]`: capture, timeout, collisions and the evader's target.

use serde::{Deserialize, Serialize};

use super::arena::Arena;
use super::error::{ErrorKind, ScenarioError};
use super::physics::Physics;
use super::source::{S, Source, in_range, opt};

/// Kinds of collision, as counted per episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CollisionClass {
    Uav,
    Floor,
    Wall,
    Obstacle,
}

/// When an episode ends.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Episode {
    /// Capture: a pursuer's centre within this distance of the evader's (m)…
    pub capture_radius: f64,
    /// …for this long without a break (s).
    pub hold_s: f64,
    /// Timeout (s).
    pub max_s: f64,
    /// Collisions that end the episode as a crash.
    pub end_on_collision: Vec<CollisionClass>,
    /// Leaving the arena's box ends the episode.
    pub end_on_out_of_bounds: bool,
    /// The evader reaching this ball (and staying in it for its `dwell_s`) ends the episode
    /// (outcome `reached`): the goal or the safe area of self-play, which sets it in each phase's
    /// scenario.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader_target: Option<Target>,
}

/// A ball in the arena: self-play's goal and safe area.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    pub center: [f64; 3],
    /// m.
    pub radius: f64,
    /// s the evader must stay inside without a break for the ball to count as reached; 0: on
    /// entering. The paper's first phase trains an evader to "achieve and maintain" its goal
    /// (Sec. 3.4): one that only enters it flies on through, and the next phase's pursuers meet an
    /// evader that crashes into the wall beyond.
    #[serde(default)]
    pub dwell_s: f64,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEpisode {
    pub(super) capture_radius: Option<S<f64>>,
    pub(super) hold_s: Option<S<f64>>,
    pub(super) max_s: Option<S<f64>>,
    pub(super) end_on_collision: Option<S<Vec<CollisionClass>>>,
    pub(super) end_on_out_of_bounds: Option<S<bool>>,
    pub(super) evader_target: Option<S<Target>>,
}

pub(super) fn validate_episode(source: &Source, raw: RawEpisode, physics: &Physics) -> Result<Episode, ScenarioError> {
    let capture_radius =
        raw.capture_radius.as_ref().map_or(Ok(0.2), |v| in_range(source, "episode.capture_radius", v, 0.0..=10.0))?;
    let hold_s = raw.hold_s.as_ref().map_or(Ok(0.5), |v| in_range(source, "episode.hold_s", v, 0.0..=3600.0))?;
    let max_s = raw.max_s.as_ref().map_or(Ok(20.0), |v| in_range(source, "episode.max_s", v, 0.0..=86_400.0))?;
    let tick = 1.0 / f64::from(physics.control_hz);
    if max_s < tick {
        return Err(source.error(
            raw.max_s.as_ref().map(|s| s.span()),
            "episode.max_s",
            ErrorKind::OutOfRange,
            format!("{max_s} s is shorter than one control tick ({tick} s)"),
        ));
    }
    Ok(Episode {
        capture_radius,
        hold_s,
        max_s,
        end_on_collision: raw
            .end_on_collision
            .map(|v| v.into_inner())
            .unwrap_or_else(|| vec![CollisionClass::Floor, CollisionClass::Wall, CollisionClass::Obstacle]),
        end_on_out_of_bounds: opt(&raw.end_on_out_of_bounds, true),
        evader_target: raw.evader_target.map(|t| t.into_inner()),
    })
}

/// A target ball lies inside the arena, with a positive radius and a dwell of 0 to an hour.
pub(super) fn check_target(
    source: &Source,
    key: &str,
    span: Option<std::ops::Range<usize>>,
    t: &Target,
    arena: &Arena,
) -> Result<(), ScenarioError> {
    let inside = t
        .center
        .iter()
        .enumerate()
        .all(|(a, c)| c.is_finite() && (arena.bounds_min[a]..=arena.bounds_max[a]).contains(c));
    if !inside {
        return Err(source.error(
            span,
            key,
            ErrorKind::Inconsistent,
            format!(
                "its center {:?} lies outside the arena bounds {:?}..{:?}",
                t.center, arena.bounds_min, arena.bounds_max
            ),
        ));
    }
    if !(t.radius.is_finite() && t.radius > 0.0) {
        return Err(source.error(
            span,
            key,
            ErrorKind::OutOfRange,
            format!("its radius {} must be a positive finite number", t.radius),
        ));
    }
    if !(0.0..=3600.0).contains(&t.dwell_s) {
        return Err(source.error(
            span,
            key,
            ErrorKind::OutOfRange,
            format!("its dwell_s {} must lie in 0..=3600 s", t.dwell_s),
        ));
    }
    Ok(())
}
