//! `[physics]`: rates, the flight model and its aerodynamic effects.

use serde::{Deserialize, Serialize};

use super::error::{ErrorKind, ScenarioError};
use super::source::{S, Source, in_range, opt};

/// How physics flies the UAVs (`[physics] flight`, or `orchestrator eval --flight`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Flight {
    /// Rotors, aerodynamics and the DSLPID cascade: the cf2x as the paper flies it.
    Quadrotor,
    /// Each UAV moves at its commanded velocity at once, level, with no rotors or aerodynamics;
    /// collisions and the episode's rules are unchanged. It separates what a strategy does from
    /// what the airframes let it do (the controller issue's kinematic model).
    Kinematic,
}

/// m/s²: gravity, the reference platform's (it uses 9.8, not 9.81).
pub const GRAVITY: f64 = 9.8;

/// s: how far a flown cf2x's horizontal velocity lags a velocity command through the DSLPID
/// cascade, as a first-order lag: the velocity loop's time constant m / D, 0.027 kg over the
/// loop's gain D = 0.2 N·s/m along x and y (`docs/flight-model.md`). The attitude loop and its dead
/// time add a little: the flown step response's first moment ∫(1 − v/v_final) dt is 0.15–0.17 s
/// (`services/physics/tests/flight.rs`). `scripts/controller-sweep.sh` sets the striker's lag to
/// none and to 0.3 s for comparison.
pub const QUADROTOR_VELOCITY_LAG_S: f64 = 0.135;

/// Where the DSLPID attitude loop runs (`[physics] attitude_rate`, `physics fly --attitude-rate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum AttitudeRate {
    /// At the control rate, as the reference platform (limit-cycles under perturbation).
    Control,
    /// At every physics sub-step (settles).
    Physics,
}

/// Downwash model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Downwash {
    Off,
    /// The published formula with its 1/dz² singularity.
    Reference,
    /// The published formula capped at the upper drone's thrust.
    Capped,
    /// Capped, and only where the lower drone is under the upper one's wake column.
    Wake,
}

/// What the arena's bounds are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// Floor, walls and ceiling are colliders.
    Colliders,
    /// No colliders; leaving the box is out of bounds.
    Terminate,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Physics {
    pub flight: Flight,
    pub physics_hz: u32,
    pub control_hz: u32,
    pub solver_iterations: u32,
    pub attitude_rate: AttitudeRate,
    pub drag: bool,
    pub ground_effect: bool,
    pub downwash: Downwash,
    pub base_damping: bool,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPhysics {
    pub(super) flight: Option<S<Flight>>,
    pub(super) physics_hz: Option<S<u32>>,
    pub(super) control_hz: Option<S<u32>>,
    pub(super) solver_iterations: Option<S<u32>>,
    pub(super) attitude_rate: Option<S<AttitudeRate>>,
    pub(super) drag: Option<S<bool>>,
    pub(super) ground_effect: Option<S<bool>>,
    pub(super) downwash: Option<S<Downwash>>,
    pub(super) base_damping: Option<S<bool>>,
}

pub(super) fn validate_physics(source: &Source, raw: RawPhysics) -> Result<Physics, ScenarioError> {
    let physics_hz =
        raw.physics_hz.as_ref().map_or(Ok(240), |v| in_range(source, "physics.physics_hz", v, 1..=100_000))?;
    let control_hz =
        raw.control_hz.as_ref().map_or(Ok(48), |v| in_range(source, "physics.control_hz", v, 1..=100_000))?;
    if physics_hz % control_hz != 0 {
        let span = raw.control_hz.as_ref().or(raw.physics_hz.as_ref()).map(|s| s.span());
        return Err(source.error(
            span,
            "physics.control_hz",
            ErrorKind::Inconsistent,
            format!("physics_hz {physics_hz} must be a whole multiple of control_hz {control_hz}"),
        ));
    }
    let solver_iterations =
        raw.solver_iterations.as_ref().map_or(Ok(1), |v| in_range(source, "physics.solver_iterations", v, 1..=64))?;
    Ok(Physics {
        flight: opt(&raw.flight, Flight::Quadrotor),
        physics_hz,
        control_hz,
        solver_iterations,
        attitude_rate: opt(&raw.attitude_rate, AttitudeRate::Control),
        drag: opt(&raw.drag, true),
        ground_effect: opt(&raw.ground_effect, true),
        downwash: opt(&raw.downwash, Downwash::Wake),
        base_damping: opt(&raw.base_damping, false),
    })
}
