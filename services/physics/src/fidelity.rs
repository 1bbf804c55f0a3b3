//! Flying gym-pybullet-drones reference trajectories (format: `data/pybullet/README.md`) through
//! our physics, closed loop or one tick at a time, and comparing the result with the reference.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::arena::{Arena, ArenaError, ArenaSpec, Boundary, ControlMode, InitialState, Setpoint};
use crate::control::AttitudeRate;
use crate::forces::{AeroEffects, RigidState};
use crate::math::{DQuat, DVec3};
use crate::vehicle::Vehicle;

/// The columns of a reference file, in order.
pub const COLUMNS: [&str; 23] = [
    "tick", "t", "drone", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz", "rpm0", "rpm1",
    "rpm2", "rpm3", "tvx", "tvy", "tvz",
];

/// The contact columns of two-drone contact cases, after [`COLUMNS`].
pub const CONTACT_COLUMNS: [&str; 3] = ["contact_count", "contact_count_max", "contact_min_dist"];

/// The reference platform's physics modes; both keep PyBullet's base damping.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceMode {
    /// Thrust and torques only.
    Pyb,
    /// Plus ground effect, drag and downwash.
    PybGndDragDw,
}

impl ReferenceMode {
    pub fn aero(self) -> AeroEffects {
        match self {
            ReferenceMode::Pyb => AeroEffects::PYB,
            ReferenceMode::PybGndDragDw => AeroEffects::PYB_GND_DRAG_DW,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FidelityError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}: the header must be `{}` (optionally followed by `,{}`), found `{found}`", COLUMNS.join(","), CONTACT_COLUMNS.join(","))]
    Header { path: PathBuf, found: String },
    #[error("{path}: contact columns describe drones 0 and 1; this file has {drones} drones")]
    ContactDrones { path: PathBuf, drones: usize },
    #[error("{path}:{line}: column `{column}`: `{value}` is not a number")]
    Number { path: PathBuf, line: usize, column: &'static str, value: String },
    #[error("{path}:{line}: expected {expected} fields, found {found}")]
    Fields { path: PathBuf, line: usize, expected: usize, found: usize },
    #[error("{path}:{line}: rows must be ordered by tick, then drone 0..n (expected tick {tick}, drone {drone})")]
    Order { path: PathBuf, line: usize, tick: u64, drone: usize },
    #[error("{path}: no data rows")]
    Empty { path: PathBuf },
    #[error(transparent)]
    Arena(#[from] ArenaError),
}

/// One row: a drone's state at a control tick, the RPMs computed from it and the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    pub tick: u64,
    pub t: f64,
    pub drone: usize,
    pub state: RigidState,
    pub rpm: [f64; 4],
    pub target_vel: DVec3,
    /// `contact_count`, `contact_count_max`, `contact_min_dist` when the file has them.
    pub contact: [f64; 3],
}

/// A reference trajectory: `ticks[tick][drone]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub ticks: Vec<Vec<Row>>,
    /// The file has the contact columns.
    pub contacts: bool,
}

impl Trajectory {
    pub fn drones(&self) -> usize {
        self.ticks[0].len()
    }

    pub fn read(path: &Path) -> Result<Self, FidelityError> {
        let text = std::fs::read_to_string(path).map_err(|source| FidelityError::Read { path: path.into(), source })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, FidelityError> {
        let mut lines = text.lines().enumerate();
        let header = lines.next().map(|(_, l)| l.trim()).unwrap_or_default();
        let base = COLUMNS.join(",");
        let contacts = header == format!("{base},{}", CONTACT_COLUMNS.join(","));
        if header != base && !contacts {
            return Err(FidelityError::Header { path: path.into(), found: header.into() });
        }
        let names: Vec<&'static str> =
            COLUMNS.iter().chain(if contacts { &CONTACT_COLUMNS[..] } else { &[] }).copied().collect();
        let mut rows = Vec::new();
        for (index, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
            let line_no = index + 1;
            let fields: Vec<&str> = line.trim().split(',').collect();
            if fields.len() != names.len() {
                return Err(FidelityError::Fields {
                    path: path.into(),
                    line: line_no,
                    expected: names.len(),
                    found: fields.len(),
                });
            }
            let mut v = [f64::NAN; 26];
            for (slot, (field, column)) in v.iter_mut().zip(fields.iter().zip(names.iter().copied())) {
                *slot = field.parse().map_err(|_| FidelityError::Number {
                    path: path.into(),
                    line: line_no,
                    column,
                    value: (*field).into(),
                })?;
            }
            let vec3 = |i: usize| DVec3::new(v[i], v[i + 1], v[i + 2]);
            rows.push((
                line_no,
                Row {
                    tick: v[0] as u64,
                    t: v[1],
                    drone: v[2] as usize,
                    state: RigidState {
                        position: vec3(3),
                        rotation: DQuat::from_xyzw(v[6], v[7], v[8], v[9]).normalize(),
                        linvel: vec3(10),
                        angvel: vec3(13),
                    },
                    rpm: [v[16], v[17], v[18], v[19]],
                    target_vel: vec3(20),
                    contact: [v[23], v[24], v[25]],
                },
            ));
        }
        if rows.is_empty() {
            return Err(FidelityError::Empty { path: path.into() });
        }
        let drones = rows.iter().take_while(|(_, r)| r.tick == rows[0].1.tick).count();
        let mut ticks: Vec<Vec<Row>> = Vec::new();
        for (i, (line, row)) in rows.into_iter().enumerate() {
            let (tick, drone) = ((i / drones) as u64, i % drones);
            if row.tick != tick || row.drone != drone {
                return Err(FidelityError::Order { path: path.into(), line, tick, drone });
            }
            if drone == 0 {
                ticks.push(Vec::with_capacity(drones));
            }
            ticks.last_mut().expect("pushed above").push(row);
        }
        if ticks.last().is_some_and(|t| t.len() != drones) {
            let line = ticks.iter().map(Vec::len).sum::<usize>() + 2;
            return Err(FidelityError::Order {
                path: path.into(),
                line,
                tick: ticks.len() as u64 - 1,
                drone: ticks.last().map_or(0, Vec::len),
            });
        }
        if contacts && drones != 2 {
            return Err(FidelityError::ContactDrones { path: path.into(), drones });
        }
        Ok(Self { ticks, contacts })
    }

    /// The file's text, floats printed as C's `%.9g`, like the reference.
    pub fn to_csv(&self) -> String {
        let mut out = COLUMNS.join(",");
        if self.contacts {
            out.push(',');
            out.push_str(&CONTACT_COLUMNS.join(","));
        }
        out.push('\n');
        for row in self.ticks.iter().flatten() {
            let s = &row.state;
            let q = s.rotation;
            let fields = [
                row.t,
                s.position.x,
                s.position.y,
                s.position.z,
                q.x,
                q.y,
                q.z,
                q.w,
                s.linvel.x,
                s.linvel.y,
                s.linvel.z,
                s.angvel.x,
                s.angvel.y,
                s.angvel.z,
                row.rpm[0],
                row.rpm[1],
                row.rpm[2],
                row.rpm[3],
                row.target_vel.x,
                row.target_vel.y,
                row.target_vel.z,
            ];
            let _ = write!(out, "{},", row.tick);
            let _ = write!(out, "{}", format_g9(fields[0]));
            let _ = write!(out, ",{}", row.drone);
            for f in &fields[1..] {
                let _ = write!(out, ",{}", format_g9(*f));
            }
            if self.contacts {
                for f in row.contact {
                    let _ = write!(out, ",{}", format_g9(f));
                }
            }
            out.push('\n');
        }
        out
    }

    pub fn write(&self, path: &Path) -> Result<(), FidelityError> {
        std::fs::write(path, self.to_csv()).map_err(|source| FidelityError::Write { path: path.into(), source })
    }
}

/// How to fly a reference file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyOptions {
    pub mode: ReferenceMode,
    /// Each row from the reference's previous row instead of closed loop.
    pub one_tick: bool,
    pub attitude_rate: AttitudeRate,
    pub solver_iterations: usize,
}

impl FlyOptions {
    pub fn new(mode: ReferenceMode, one_tick: bool) -> Self {
        Self { mode, one_tick, attitude_rate: AttitudeRate::Control, solver_iterations: 1 }
    }
}

/// The arena of the reference platform: an infinite floor, 240 Hz physics, 48 Hz control.
pub fn reference_arena(drones: usize, options: &FlyOptions) -> Result<Arena, ArenaError> {
    let spec = ArenaSpec {
        vehicle: Vehicle::cf2x(),
        aero: options.mode.aero(),
        physics_hz: 240,
        control_hz: 48,
        solver_iterations: options.solver_iterations,
        bounds_min: DVec3::splat(-1e3),
        bounds_max: DVec3::splat(1e3),
        boundary: Boundary::FloorOnly,
        obstacles: Vec::new(),
        free_axes: [true; 3],
        // The speed limit never binds: fly commands are velocities in m/s.
        uavs: vec![ControlMode::Velocity { max_speed: f64::INFINITY, attitude_rate: options.attitude_rate }; drones],
    };
    Arena::new(Arc::new(spec))
}

/// Flies `reference` through our physics and returns a trajectory with the same rows.
///
/// Closed loop: row 0 is the reference's initial state, every later row our own state, and the
/// RPM columns our controller's output for that row. One tick: row k ≥ 1 is our prediction from
/// the reference's row k−1 (its state and RPMs, with the drag of row k−2's RPMs on the first
/// sub-step), and row 0 and the RPM and command columns are the reference's.
///
/// Contact columns, when the reference has them, are ours in both modes: rapier's manifold points
/// between drones 0 and 1 after the first and over all 5 sub-steps that follow the row, and their
/// smallest distance (NaN without a point); the last row's come from collision detection at its
/// poses.
pub fn fly(reference: &Trajectory, options: &FlyOptions) -> Result<Trajectory, FidelityError> {
    let drones = reference.drones();
    let mut arena = reference_arena(drones, options)?;
    let initial: Vec<InitialState> = reference.ticks[0]
        .iter()
        .map(|r| InitialState {
            position: r.state.position,
            rotation: r.state.rotation,
            linvel: r.state.linvel,
            angvel: r.state.angvel,
        })
        .collect();
    arena.reset(&initial)?;
    if reference.contacts {
        arena.probe_contacts(0, 1);
    }
    let dt = arena.spec().physics_dt();
    let mut out = reference.clone();
    let record_contacts = |rows: &mut Vec<Row>, probe: Option<crate::arena::ContactProbe>| {
        if let Some(p) = probe {
            for row in rows {
                row.contact = [f64::from(p.after_first), f64::from(p.most), p.min_dist];
            }
        }
    };
    if options.one_tick {
        for k in 1..reference.ticks.len() {
            let previous = &reference.ticks[k - 1];
            for (drone, row) in previous.iter().enumerate() {
                // The cached link frame of the sub-step before row k−1, from its angular velocity.
                let lagged = DQuat::from_scaled_axis(-row.state.angvel * dt) * row.state.rotation;
                let drag_rpm = if k >= 2 { reference.ticks[k - 2][drone].rpm } else { [0.0; 4] };
                arena.set_uav(drone, &row.state, lagged, drag_rpm);
            }
            let setpoints: Vec<Setpoint> = previous.iter().map(|r| Setpoint::Rpm(r.rpm)).collect();
            arena.step_setpoints(&setpoints);
            record_contacts(&mut out.ticks[k - 1], arena.probed());
            for (slot, state) in out.ticks[k].iter_mut().zip(arena.uav_states()) {
                slot.state = state.body;
            }
        }
    } else {
        let mut setpoints = vec![Setpoint::Rpm([0.0; 4]); drones];
        for k in 0..reference.ticks.len() {
            for (slot, state) in out.ticks[k].iter_mut().zip(arena.uav_states()) {
                slot.state = state.body;
            }
            for (setpoint, row) in setpoints.iter_mut().zip(&reference.ticks[k]) {
                *setpoint = Setpoint::Velocity(row.target_vel);
            }
            arena.step_setpoints(&setpoints);
            record_contacts(&mut out.ticks[k], arena.probed());
            for (slot, state) in out.ticks[k].iter_mut().zip(arena.uav_states()) {
                slot.rpm = state.rpm;
            }
        }
    }
    if reference.contacts {
        // The last row's state is not stepped from: detect contacts at its poses.
        let last = out.ticks.len() - 1;
        for (drone, row) in out.ticks[last].clone().iter().enumerate() {
            arena.set_uav(drone, &row.state, row.state.rotation, row.rpm);
        }
        record_contacts(&mut out.ticks[last], arena.probe_at_rest());
    }
    Ok(out)
}

/// Largest differences between two trajectories with the same rows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Deviation {
    pub position: f64,
    pub velocity: f64,
    /// Angle between the two attitudes, rad.
    pub attitude: f64,
    pub angvel: f64,
}

impl Deviation {
    pub fn between(a: &Trajectory, b: &Trajectory) -> Self {
        let mut d = Deviation::default();
        for (ra, rb) in a.ticks.iter().flatten().zip(b.ticks.iter().flatten()) {
            let (sa, sb) = (&ra.state, &rb.state);
            d.position = d.position.max((sa.position - sb.position).length());
            d.velocity = d.velocity.max((sa.linvel - sb.linvel).length());
            d.attitude = d.attitude.max(sa.rotation.angle_between(sb.rotation));
            d.angvel = d.angvel.max((sa.angvel - sb.angvel).length());
        }
        d
    }
}

/// C's `%.9g`: 9 significant digits, exponent form below 1e-4 and from 1e9, trailing zeros cut.
pub fn format_g9(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x == 0.0 {
        return if x.is_sign_negative() { "-0".into() } else { "0".into() };
    }
    let sci = format!("{x:.8e}");
    let (mantissa, exponent) = sci.split_once('e').expect("`{:e}` always has an exponent");
    let exponent: i32 = exponent.parse().expect("`{:e}` exponent is an integer");
    if !(-4..9).contains(&exponent) {
        let mantissa = trim_zeros(mantissa);
        let sign = if exponent < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exponent.abs())
    } else {
        let decimals = (8 - exponent) as usize;
        trim_zeros(&format!("{x:.decimals$}")).to_string()
    }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_g9_prints_like_c() {
        for (x, s) in [
            (0.0208333333333, "0.0208333333"),
            (1.0, "1"),
            (-2.14163392e-17, "-2.14163392e-17"),
            (14468.429184, "14468.4292"),
            (0.000124666956, "0.000124666956"),
            (0.0000124666956, "1.24666956e-05"),
            (-0.0, "-0"),
            (123456789.4, "123456789"),
            (1234567890.0, "1.23456789e+09"),
            (0.99999999999, "1"),
        ] {
            assert_eq!(format_g9(x), s, "{x}");
        }
    }

    #[test]
    fn a_misordered_file_is_refused_with_its_line() {
        let header = COLUMNS.join(",");
        let row = |tick: u32, drone: u32| format!("{tick},0,{drone},0,0,1,0,0,0,1,0,0,0,0,0,0,1,1,1,1,0,0,0");
        let text = format!("{header}\n{}\n{}\n{}\n", row(0, 0), row(0, 1), row(1, 1));
        let err = Trajectory::parse(&text, Path::new("r.csv")).unwrap_err();
        assert!(matches!(err, FidelityError::Order { line: 4, tick: 1, drone: 0, .. }), "{err}");
        let err = Trajectory::parse("tick,t\n", Path::new("r.csv")).unwrap_err();
        assert!(matches!(err, FidelityError::Header { .. }), "{err}");
        let text = format!("{header}\n0,0,0,zero,0,1,0,0,0,1,0,0,0,0,0,0,1,1,1,1,0,0,0\n");
        let err = Trajectory::parse(&text, Path::new("r.csv")).unwrap_err();
        assert!(matches!(err, FidelityError::Number { line: 2, column: "x", .. }), "{err}");
    }
}
