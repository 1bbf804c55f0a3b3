//! `[arena]`: the box, its obstacles and axes, and how many arenas run together.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use super::error::{ErrorKind, ScenarioError};
use super::physics::Boundary;
use super::source::{S, Source, below, finite3, in_range, opt, positive};
use crate::limits::MAX_ARENAS;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "kebab-case")]
pub enum Obstacle {
    Box { center: [f64; 3], half_extents: [f64; 3] },
    Cylinder { center: [f64; 3], radius: f64, half_height: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arena {
    /// Independent arenas stepped together by one physics process.
    pub count: u32,
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
    pub boundary: Boundary,
    pub obstacles: Vec<Obstacle>,
    /// The world axes along which UAVs move; the others are locked (the paper's one-dimensional
    /// pursuit-evasion: `["x"]`).
    pub axes: Vec<Axis>,
}

/// A world axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// `dir` with each component that points into a face of the box `[min, max]` nearer than
/// `margin` to `at` turned back: how the scripted brains turn at the faces, and how a UAV spawned
/// by a wall heads away from it.
pub fn turned_from_faces(at: [f64; 3], mut dir: [f64; 3], min: [f64; 3], max: [f64; 3], margin: f64) -> [f64; 3] {
    for axis in 0..3 {
        let into_min = at[axis] - min[axis] < margin && dir[axis] < 0.0;
        let into_max = max[axis] - at[axis] < margin && dir[axis] > 0.0;
        if into_min || into_max {
            dir[axis] = -dir[axis];
        }
    }
    dir
}

impl Arena {
    /// Whether UAVs move along x, y, z.
    pub fn free_axes(&self) -> [bool; 3] {
        [Axis::X, Axis::Y, Axis::Z].map(|a| self.axes.contains(&a))
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawArena {
    pub(super) count: Option<S<u32>>,
    pub(super) bounds_min: Option<S<[f64; 3]>>,
    pub(super) bounds_max: Option<S<[f64; 3]>>,
    pub(super) boundary: Option<S<Boundary>>,
    pub(super) obstacles: Option<Vec<S<RawObstacle>>>,
    pub(super) axes: Option<S<Vec<Axis>>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum Shape {
    Box,
    Cylinder,
}

/// One table for both shapes (serde's tagged enums would lose the spans); validation checks
/// that each shape has exactly its own keys.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObstacle {
    pub(super) shape: S<Shape>,
    pub(super) center: S<[f64; 3]>,
    pub(super) half_extents: Option<S<[f64; 3]>>,
    pub(super) radius: Option<S<f64>>,
    pub(super) half_height: Option<S<f64>>,
}

pub(super) fn validate_arena(source: &Source, raw: RawArena) -> Result<Arena, ScenarioError> {
    let count = raw.count.as_ref().map_or(Ok(1), |v| in_range(source, "arena.count", v, 1..=MAX_ARENAS))?;
    let bounds_min =
        raw.bounds_min.as_ref().map_or(Ok(DEFAULT_BOUNDS_MIN), |v| finite3(source, "arena.bounds_min", v))?;
    let bounds_max = match &raw.bounds_max {
        Some(v) => {
            let max = finite3(source, "arena.bounds_max", v)?;
            below(source, "arena.bounds_max", &bounds_min, v)?;
            max
        }
        None if bounds_min.iter().zip(DEFAULT_BOUNDS_MAX).all(|(a, b)| *a < b) => DEFAULT_BOUNDS_MAX,
        None => {
            return Err(source.error(
                raw.bounds_min.as_ref().map(|s| s.span()),
                "arena.bounds_min",
                ErrorKind::Inconsistent,
                format!(
                    "{bounds_min:?} must be below the default maximum {DEFAULT_BOUNDS_MAX:?}; set arena.bounds_max"
                ),
            ));
        }
    };
    let mut obstacles = Vec::new();
    for (i, o) in raw.obstacles.unwrap_or_default().into_iter().enumerate() {
        let key = |k: &str| format!("arena.obstacles[{i}].{k}");
        let span = o.span();
        let o = o.into_inner();
        let center = finite3(source, &key("center"), &o.center)?;
        let missing = |k: &str| {
            source.error(
                Some(span.clone()),
                &key(k),
                ErrorKind::MissingKey,
                format!("a {k} is required for this shape"),
            )
        };
        let extra = |k: &str, sp: Range<usize>| {
            source.error(Some(sp), &key(k), ErrorKind::UnknownKey, format!("`{k}` does not apply to this shape"))
        };
        obstacles.push(match *o.shape.get_ref() {
            Shape::Box => {
                if let Some(r) = &o.radius {
                    return Err(extra("radius", r.span()));
                }
                if let Some(h) = &o.half_height {
                    return Err(extra("half_height", h.span()));
                }
                let half_extents = o.half_extents.as_ref().ok_or_else(|| missing("half_extents"))?;
                let he = *half_extents.get_ref();
                if !he.iter().all(|c| c.is_finite() && *c > 0.0) {
                    return Err(source.error(
                        Some(half_extents.span()),
                        &key("half_extents"),
                        ErrorKind::OutOfRange,
                        format!("{he:?}: every half extent must be positive"),
                    ));
                }
                Obstacle::Box { center, half_extents: he }
            }
            Shape::Cylinder => {
                if let Some(h) = &o.half_extents {
                    return Err(extra("half_extents", h.span()));
                }
                Obstacle::Cylinder {
                    center,
                    radius: positive(source, &key("radius"), o.radius.as_ref().ok_or_else(|| missing("radius"))?)?,
                    half_height: positive(
                        source,
                        &key("half_height"),
                        o.half_height.as_ref().ok_or_else(|| missing("half_height"))?,
                    )?,
                }
            }
        });
    }
    let axes = match &raw.axes {
        Some(a) => {
            let mut axes = a.get_ref().clone();
            axes.sort();
            axes.dedup();
            if axes.is_empty() || axes.len() != a.get_ref().len() {
                let message = format!("{:?}: one to three different axes of \"x\", \"y\", \"z\"", a.get_ref());
                return Err(source.error(Some(a.span()), "arena.axes", ErrorKind::OutOfRange, message));
            }
            axes
        }
        None => vec![Axis::X, Axis::Y, Axis::Z],
    };
    Ok(Arena { count, bounds_min, bounds_max, boundary: opt(&raw.boundary, Boundary::Colliders), obstacles, axes })
}

/// Default bounds: the paper's Table 2.
pub const DEFAULT_BOUNDS_MIN: [f64; 3] = [-3.0, -3.0, 0.0];
pub const DEFAULT_BOUNDS_MAX: [f64; 3] = [3.0, 3.0, 3.0];
/// Default spawn box: the bounds, inset so that no airframe starts inside the floor or a wall.
pub const SPAWN_INSET: f64 = 0.1;
