//! `[controller]`: the fusion of actions with the Boids and Apollonius module.

use serde::{Deserialize, Serialize};

use super::arena::Arena;
use super::episode::Episode;
use super::error::{ErrorKind, ScenarioError};
use super::source::{S, Source, in_range, opt, positive};

/// Where the encirclement drives the evader (`[controller] herding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Herding {
    /// Into the nearest ceiling corner: gates on its edges and diagonal, the striker beside the
    /// evader.
    Corner,
    /// Down to the floor: a ring of gates around the evader and above it, the striker straight
    /// above it, pinning it against the floor.
    Floor,
    /// Into the nearest of the eight corners from the far side: the gates form a cap around the
    /// evader on the side away from the corner, and the nearest strikes once the evader is in it.
    Cap,
}

/// The evader's speed along its present course at which the striker's interception point is
/// computed (`[controller] course_speed`); the gates and the coverage always take its top speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CourseSpeed {
    /// Its top speed: the point where it could be met, whatever it does.
    Top,
    /// Its command as the striker estimates it: a linear evader drifting at a tenth of its top
    /// speed is met where it drifts, not metres along its course.
    Commanded,
}

impl Herding {
    /// The axes on which the layout keeps `corner_inset` off the faces: all three for a corner
    /// (the gates of the ceiling corner, the herding corner of the cap), only the walls' for the
    /// floor, so that the ring can come down.
    pub fn inset_axes(self) -> std::ops::Range<usize> {
        match self {
            Herding::Corner | Herding::Cap => 0..3,
            Herding::Floor => 0..2,
        }
    }

    /// The axes on which the gates keep `corner_inset` off the faces: the corner's and the floor's
    /// as [`Herding::inset_axes`]; none for the cap, whose gates stand off the corner already.
    pub fn gate_inset_axes(self) -> std::ops::Range<usize> {
        match self {
            Herding::Corner | Herding::Floor => self.inset_axes(),
            Herding::Cap => 0..0,
        }
    }
}

/// How the controller fuses each pursuer's high-level action with the bio-inspired module into
/// its velocity command: v = policy_weight·a + boids_weight·F_boids + apollonius_weight·S, where
/// a is the action as a velocity (fraction of full speed), F_boids = K1 f_sep + K2 f_coh + K3 f_align
/// among the pursuers, and S the encirclement steering; then limited to full speed. The
/// evader's command passes through.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Controller {
    pub policy_weight: f64,
    pub boids_weight: f64,
    pub apollonius_weight: f64,
    pub k1_separation: f64,
    pub k2_cohesion: f64,
    pub k3_alignment: f64,
    /// m: pursuers closer than this repel.
    pub separation_radius: f64,
    /// m: pursuers within this count for cohesion and alignment.
    pub neighbour_radius: f64,
    /// Where the evader is driven: a ceiling corner, the floor, or the nearest corner (cap).
    pub herding: Herding,
    /// m: corner herding: how much farther from the herding corner than the evader the gates
    /// stand…; floor herding: the ring's horizontal radius around the evader; cap herding: the
    /// cap's distance from the evader.
    pub ring_radius: f64,
    /// m: …and while a pursuer strikes (corner herding).
    pub strike_ring_radius: f64,
    /// m: floor herding: how far above the evader the ring flies.
    pub ring_height: f64,
    /// m: corner and cap herding: the herding corner's distance from each face; corner and floor
    /// herding: the gates' least distance from the faces on `Herding::gate_inset_axes`.
    pub corner_inset: f64,
    /// m: cap herding: the nearest pursuer strikes once the evader is this close to the herding
    /// corner.
    pub strike_corner_distance: f64,
    /// m: an escape direction is open if the evader can run this far along it unmet.
    pub escape_distance: f64,
    /// m: inside this distance of its target a pursuer slows in proportion.
    pub approach_radius: f64,
    /// Fraction of escape directions blocked at which the nearest pursuer strikes.
    pub strike_coverage: f64,
    /// m: how close the striker flies to the evader (beside it when herding to a corner, above it
    /// when herding to the floor, on its own side of it in the cap); the default is 4/5 of the
    /// capture radius: at the 0.2 m radius the scenarios use, 0.16 m, the middle of the band between
    /// where two cf2x airframes touch (0.12 m centre to centre) and the radius. At 3/4 (0.15 m)
    /// the striker held 3 cm from contact, and the bumps of its lag broke holds.
    pub strike_distance: f64,
    /// m: corner and floor herding: farther than this from the evader the striker heads for its
    /// interception point, nearer for its place at `strike_distance`; the default is twice that.
    pub intercept_distance: f64,
    /// Corner and floor herding: the evader's speed along its course at which the striker's
    /// interception point is computed.
    pub course_speed: CourseSpeed,
    /// s: how far the evader's horizontal velocity lags its command, for the striker to fly the
    /// command it estimates; absent, the flight's ([`Scenario::evader_lag_s`](super::Scenario::evader_lag_s)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader_lag_s: Option<f64>,
    /// s: a pursuer flies toward a face no faster than its distance to it (beyond an airframe's
    /// clearance) over this time, so that it stops short of the face whatever it is steered to,
    /// by the module or by its policy alone; 0: no limit.
    pub face_brake_s: f64,
    /// m: nearer the evader than this, a pursuer's policy hands the command over to the module:
    /// its weight falls linearly from `policy_weight` here to zero at the capture radius, so that
    /// the striker holds the capture alone; 0: the policy's weight is the same everywhere (the
    /// paper's plain weighted sum). Default: 2.5 capture radii with the module on.
    pub policy_handover_m: f64,
}

/// `policy_handover_m`'s default with the Apollonius module on: this many capture radii.
const HANDOVER_RADII: f64 = 2.5;

impl Controller {
    /// Whether the controller needs the frame (the bio-inspired module or the face brake is on).
    pub fn uses_states(&self) -> bool {
        self.boids_weight > 0.0 || self.apollonius_weight > 0.0 || self.face_brake_s > 0.0
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawController {
    pub(super) policy_weight: Option<S<f64>>,
    pub(super) boids_weight: Option<S<f64>>,
    pub(super) apollonius_weight: Option<S<f64>>,
    k1_separation: Option<S<f64>>,
    k2_cohesion: Option<S<f64>>,
    k3_alignment: Option<S<f64>>,
    pub(super) separation_radius: Option<S<f64>>,
    pub(super) neighbour_radius: Option<S<f64>>,
    pub(super) herding: Option<S<Herding>>,
    pub(super) ring_radius: Option<S<f64>>,
    pub(super) strike_ring_radius: Option<S<f64>>,
    pub(super) ring_height: Option<S<f64>>,
    pub(super) corner_inset: Option<S<f64>>,
    pub(super) strike_corner_distance: Option<S<f64>>,
    pub(super) escape_distance: Option<S<f64>>,
    pub(super) approach_radius: Option<S<f64>>,
    pub(super) strike_coverage: Option<S<f64>>,
    pub(super) strike_distance: Option<S<f64>>,
    pub(super) intercept_distance: Option<S<f64>>,
    course_speed: Option<S<CourseSpeed>>,
    pub(super) evader_lag_s: Option<S<f64>>,
    face_brake_s: Option<S<f64>>,
    policy_handover_m: Option<S<f64>>,
}

pub(super) fn validate_controller(
    source: &Source,
    raw: RawController,
    episode: &Episode,
    arena: &Arena,
) -> Result<Controller, ScenarioError> {
    let key = |k: &str| format!("controller.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64, range: std::ops::RangeInclusive<f64>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let length = |value: &Option<S<f64>>, k: &str, default: f64| {
        value.as_ref().map_or(Ok(default), |v| positive(source, &key(k), v))
    };
    let weight = |value: &Option<S<f64>>, k: &str, default: f64| number(value, k, default, 0.0..=100.0);
    let strike_distance = length(&raw.strike_distance, "strike_distance", 0.8 * episode.capture_radius)?;
    let mut c = Controller {
        policy_weight: weight(&raw.policy_weight, "policy_weight", 1.0)?,
        boids_weight: weight(&raw.boids_weight, "boids_weight", 0.0)?,
        apollonius_weight: weight(&raw.apollonius_weight, "apollonius_weight", 0.0)?,
        k1_separation: weight(&raw.k1_separation, "k1_separation", 0.5)?,
        k2_cohesion: weight(&raw.k2_cohesion, "k2_cohesion", 0.1)?,
        k3_alignment: weight(&raw.k3_alignment, "k3_alignment", 0.1)?,
        separation_radius: length(&raw.separation_radius, "separation_radius", 0.3)?,
        neighbour_radius: length(&raw.neighbour_radius, "neighbour_radius", 1.5)?,
        herding: opt(&raw.herding, Herding::Corner),
        ring_radius: length(&raw.ring_radius, "ring_radius", 0.7)?,
        strike_ring_radius: length(&raw.strike_ring_radius, "strike_ring_radius", 0.3)?,
        ring_height: number(&raw.ring_height, "ring_height", 0.25, 0.0..=100.0)?,
        corner_inset: number(&raw.corner_inset, "corner_inset", 0.5, 0.0..=100.0)?,
        strike_corner_distance: length(&raw.strike_corner_distance, "strike_corner_distance", 0.7)?,
        escape_distance: length(&raw.escape_distance, "escape_distance", 2.0)?,
        approach_radius: length(&raw.approach_radius, "approach_radius", 0.3)?,
        strike_coverage: number(&raw.strike_coverage, "strike_coverage", 0.85, 0.0..=1.0)?,
        strike_distance,
        intercept_distance: length(&raw.intercept_distance, "intercept_distance", 2.0 * strike_distance)?,
        course_speed: opt(&raw.course_speed, CourseSpeed::Top),
        evader_lag_s: raw
            .evader_lag_s
            .as_ref()
            .map(|v| in_range(source, &key("evader_lag_s"), v, 0.0..=10.0))
            .transpose()?,
        face_brake_s: number(&raw.face_brake_s, "face_brake_s", 0.0, 0.0..=10.0)?,
        // Set below: its default depends on the module's weight.
        policy_handover_m: 0.0,
    };
    // The striker holds better alone: a residual learned over the module broke its holds.
    let handover_default = if c.apollonius_weight > 0.0 { HANDOVER_RADII * episode.capture_radius } else { 0.0 };
    c.policy_handover_m = number(&raw.policy_handover_m, "policy_handover_m", handover_default, 0.0..=100.0)?;
    if c.policy_weight + c.boids_weight + c.apollonius_weight == 0.0 {
        let span = raw.policy_weight.as_ref().map(|v| v.span());
        return Err(source.error(
            span,
            "controller.policy_weight",
            ErrorKind::Inconsistent,
            "the three weights are all zero: no command would move a pursuer".into(),
        ));
    }
    if c.policy_handover_m > 0.0 && (c.apollonius_weight == 0.0 || c.policy_handover_m <= episode.capture_radius) {
        return Err(source.error(
            raw.policy_handover_m.as_ref().map(|v| v.span()),
            "controller.policy_handover_m",
            ErrorKind::Inconsistent,
            format!(
                "the policy hands over to the module's striker between {} m and the capture radius ({} m): it needs apollonius_weight > 0 and a distance beyond the radius",
                c.policy_handover_m, episode.capture_radius
            ),
        ));
    }
    // The gates keep corner_inset off the faces of the layout's axes: from half the arena's extent
    // on, there is no room left between the faces for them.
    let room = c.herding.inset_axes().map(|a| arena.bounds_max[a] - arena.bounds_min[a]).fold(f64::INFINITY, f64::min);
    if c.apollonius_weight > 0.0 && 2.0 * c.corner_inset >= room {
        let span = raw.corner_inset.as_ref().map(|v| v.span());
        return Err(source.error(
            span,
            "controller.corner_inset",
            ErrorKind::Inconsistent,
            format!("{} m leaves no room for the gates: it must be less than half the arena's narrowest extent the layout uses ({room} m)", c.corner_inset),
        ));
    }
    Ok(c)
}
