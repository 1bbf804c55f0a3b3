//! One arena: a rapier3d world with its quadrotors, floor, walls and obstacles, stepped one control
//! tick at a time.
//!
//! A tick runs each drone's controller once, then `substeps` physics steps with the RPMs held (the
//! attitude loop re-runs every sub-step when the scenario asks for [`AttitudeRate::Physics`]).
//! [`Arena::step`] neither allocates nor fails; errors belong to [`Arena::new`].

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use rapier3d::prelude::*;

use crate::control::{AttitudeRate, AttitudeTarget, DslPid, velocity_target};
use crate::forces::{AeroEffects, RigidState, Wrench, downwash_magnitude, own_wrench};
use crate::math::{DMat3, DQuat, DVec3, quat_to_f32, quat_to_f64, to_f32, to_f64};
use crate::vehicle::{GRAVITY, Vehicle};

/// Most UAVs one arena holds (collision flags are one bit per UAV).
pub const MAX_UAVS_PER_ARENA: usize = 64;

/// How a UAV's command is read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlMode {
    /// The paper's action [v_x, v_y, v_z, v_m] through the DSLPID cascade.
    Velocity { max_speed: f64, attitude_rate: AttitudeRate },
    /// Four rotor speeds in RPM, clipped to [0, max RPM].
    RotorSpeed,
    /// The velocity action flown kinematically: the UAV holds its target velocity from the tick's
    /// start, level, without gravity, rotors or aerodynamics; contacts still stop it (and count).
    /// An RPM setpoint holds it still.
    Kinematic { max_speed: f64 },
}

impl ControlMode {
    fn attitude_rate(&self) -> AttitudeRate {
        match self {
            ControlMode::Velocity { attitude_rate, .. } => *attitude_rate,
            ControlMode::RotorSpeed | ControlMode::Kinematic { .. } => AttitudeRate::Control,
        }
    }
}

/// A UAV's command for one tick, in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setpoint {
    /// Target velocity, world frame, m/s.
    Velocity(DVec3),
    Rpm([f64; 4]),
}

/// What happens at the arena's bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Floor, four walls and a ceiling are colliders; touching one is a collision.
    Colliders,
    /// No colliders (not even a floor): leaving the box is reported as out of bounds.
    Terminate,
    /// An infinite floor and nothing else, as the reference platform's `plane.urdf`.
    FloorOnly,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obstacle {
    Box {
        center: DVec3,
        half_extents: DVec3,
    },
    /// A vertical cylinder.
    Cylinder {
        center: DVec3,
        radius: f64,
        half_height: f64,
    },
}

/// Everything that fixes an arena's dynamics; validated before it gets here.
#[derive(Clone, Debug, PartialEq)]
pub struct ArenaSpec {
    pub vehicle: Vehicle,
    pub aero: AeroEffects,
    pub physics_hz: u32,
    pub control_hz: u32,
    /// rapier's `num_solver_iterations` (its internal sub-steps). 1 integrates like Bullet's
    /// single semi-implicit Euler step; more stiffens contacts but moves free flight away from the
    /// reference (1–4e-4 m/s per tick at rapier's default of 4).
    pub solver_iterations: usize,
    pub bounds_min: DVec3,
    pub bounds_max: DVec3,
    pub boundary: Boundary,
    pub obstacles: Vec<Obstacle>,
    /// Whether UAVs move along x, y, z: rapier locks the others, and a velocity action's
    /// components along them are dropped before it becomes a target.
    pub free_axes: [bool; 3],
    pub uavs: Vec<ControlMode>,
}

impl ArenaSpec {
    /// The paper's arena (its Table 2): the cf2x in a walled [−3, 3]×[−3, 3]×[0, 3] m box,
    /// 240 Hz physics, 48 Hz control, no obstacles; one UAV per entry of `uavs`.
    pub fn paper(aero: AeroEffects, uavs: Vec<ControlMode>) -> Self {
        Self {
            vehicle: Vehicle::cf2x(),
            aero,
            physics_hz: 240,
            control_hz: 48,
            solver_iterations: 1,
            bounds_min: DVec3::new(-3.0, -3.0, 0.0),
            bounds_max: DVec3::new(3.0, 3.0, 3.0),
            boundary: Boundary::Colliders,
            obstacles: Vec::new(),
            free_axes: [true; 3],
            uavs,
        }
    }

    pub fn substeps(&self) -> u32 {
        self.physics_hz / self.control_hz
    }
    pub fn physics_dt(&self) -> f64 {
        1.0 / self.physics_hz as f64
    }
    pub fn control_dt(&self) -> f64 {
        1.0 / self.control_hz as f64
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ArenaError {
    #[error("physics_hz {physics_hz} is not a positive multiple of control_hz {control_hz}")]
    Rates { physics_hz: u32, control_hz: u32 },
    #[error("an arena holds 1 to {MAX_UAVS_PER_ARENA} UAVs, the scenario asks for {0}")]
    UavCount(usize),
    #[error("bounds_min {min:?} is not below bounds_max {max:?} on every axis")]
    Bounds { min: [f64; 3], max: [f64; 3] },
    #[error("solver_iterations must be at least 1")]
    SolverIterations,
    #[error("obstacle {index} has a non-positive or non-finite size")]
    Obstacle { index: usize },
    #[error("{expected} initial states expected, {got} given")]
    InitialStates { expected: usize, got: usize },
}

/// Kind of contact, as counted per episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollisionCounts {
    pub uav_uav: u32,
    pub uav_floor: u32,
    pub uav_wall: u32,
    pub uav_obstacle: u32,
}

/// Which UAVs touched something since the episode started: bit i is UAV i.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Touched {
    /// A face, an obstacle or another UAV.
    pub any: u64,
    /// A face or an obstacle.
    pub faces: u64,
}

/// Contact between two UAVs' airframes over one tick, as rapier's contact manifold reports it
/// (its points within the prediction distance; `min_dist` < 0 is penetration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactProbe {
    /// Points after the first physics sub-step of the tick.
    pub after_first: u32,
    /// Most points after any sub-step of the tick.
    pub most: u32,
    /// Smallest point distance over the tick, m; NaN when there was no point.
    pub min_dist: f64,
}

impl Default for ContactProbe {
    fn default() -> Self {
        Self { after_first: 0, most: 0, min_dist: f64::NAN }
    }
}

/// Where a UAV starts an episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    pub position: DVec3,
    pub rotation: DQuat,
    pub linvel: DVec3,
    pub angvel: DVec3,
}

/// A UAV's state as the paper defines it, plus the RPMs last applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavState {
    pub body: RigidState,
    pub rpm: [f64; 4],
}

// Collider user data: the low byte is the kind, the UAV index sits above it.
const KIND_UAV: u128 = 0;
const KIND_FLOOR: u128 = 1;
const KIND_WALL: u128 = 2;
const KIND_OBSTACLE: u128 = 3;

/// Counts collision starts without allocating (rapier calls it from inside `step`).
#[derive(Default)]
struct CollisionLog {
    counts: [AtomicU32; 4],
    /// Bit i: UAV i touched something this episode ([`Touched::any`]); a face or an obstacle
    /// ([`Touched::faces`]).
    touched: AtomicU64,
    touched_faces: AtomicU64,
}

impl CollisionLog {
    fn read(&self) -> (CollisionCounts, Touched) {
        let c = |k: usize| self.counts[k].load(Ordering::Relaxed);
        (
            CollisionCounts { uav_uav: c(0), uav_floor: c(1), uav_wall: c(2), uav_obstacle: c(3) },
            Touched { any: self.touched.load(Ordering::Relaxed), faces: self.touched_faces.load(Ordering::Relaxed) },
        )
    }
    fn write(&self, counts: CollisionCounts, touched: Touched) {
        for (slot, value) in
            self.counts.iter().zip([counts.uav_uav, counts.uav_floor, counts.uav_wall, counts.uav_obstacle])
        {
            slot.store(value, Ordering::Relaxed);
        }
        self.touched.store(touched.any, Ordering::Relaxed);
        self.touched_faces.store(touched.faces, Ordering::Relaxed);
    }
}

impl EventHandler for CollisionLog {
    fn handle_collision_event(
        &self,
        _: &RigidBodySet,
        colliders: &ColliderSet,
        event: CollisionEvent,
        _: Option<&ContactPair>,
    ) {
        let CollisionEvent::Started(a, b, _) = event else { return };
        let (Some(a), Some(b)) = (colliders.get(a), colliders.get(b)) else { return };
        let (a, b) = (a.user_data, b.user_data);
        let (kind_a, kind_b) = (a & 0xff, b & 0xff);
        let uav_bit = |data: u128| if data & 0xff == KIND_UAV { 1u64 << (data >> 8) } else { 0 };
        let class = match (kind_a, kind_b) {
            // The class is the kind of what the UAV touched: `counts` is in kind order.
            (KIND_UAV, other) | (other, KIND_UAV) => other as usize,
            _ => return,
        };
        let uavs = uav_bit(a) | uav_bit(b);
        self.counts[class].fetch_add(1, Ordering::Relaxed);
        self.touched.fetch_or(uavs, Ordering::Relaxed);
        if class != KIND_UAV as usize {
            self.touched_faces.fetch_or(uavs, Ordering::Relaxed);
        }
    }

    fn handle_contact_force_event(&self, _: Real, _: &RigidBodySet, _: &ColliderSet, _: &ContactPair, _: Real) {}

    fn handle_soft_body_tear_event(&self, _: &SoftBodySet, _: &SoftBodyTearEvent) {}
}

/// The rapier state of an arena: everything a snapshot must copy for a bit-identical continuation.
#[derive(Clone)]
struct World {
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

/// Controller and force history of one UAV.
#[derive(Clone, Copy, Debug)]
struct Uav {
    body: RigidBodyHandle,
    mode: ControlMode,
    pid: DslPid,
    target: AttitudeTarget,
    /// This tick's RPMs come from the attitude loop run at every sub-step.
    attitude_each_substep: bool,
    /// RPMs being applied.
    rpm: [f64; 4],
    /// RPMs of the previous physics sub-step (the drag uses them, as the reference does).
    last_rpm: [f64; 4],
    /// Body rotation at the start of the previous sub-step (see `forces`: link-frame lag).
    lagged: DQuat,
    /// Kinematic flight: the velocity it holds this tick.
    velocity: DVec3,
}

/// A copy of an arena's full state; [`Arena::restore`] continues from it bit for bit.
#[derive(Clone)]
pub struct ArenaSnapshot {
    world: World,
    uavs: Vec<Uav>,
    collisions: (CollisionCounts, Touched),
    tick: u64,
}

pub struct Arena {
    spec: Arc<ArenaSpec>,
    world: World,
    /// The world as built, before any episode: resets start from it so that an episode does not
    /// depend on what happened before it.
    pristine: World,
    pipeline: PhysicsPipeline,
    uavs: Vec<Uav>,
    collisions: CollisionLog,
    /// Per-sub-step scratch: every UAV's state, read before any force is applied, and the
    /// wrenches computed from them.
    states: Vec<RigidState>,
    wrenches: Vec<Wrench>,
    tick: u64,
    /// UAV pair whose contacts each tick records (`physics fly` of two-drone references).
    probe: Option<(usize, usize, ContactProbe)>,
}

impl Arena {
    pub fn new(spec: Arc<ArenaSpec>) -> Result<Self, ArenaError> {
        validate(&spec)?;
        let params = IntegrationParameters {
            dt: spec.physics_dt() as Real,
            num_solver_iterations: spec.solver_iterations,
            ..IntegrationParameters::default()
        };
        let mut world = World {
            params,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        };
        add_static_geometry(&mut world.colliders, &spec);
        let v = &spec.vehicle;
        let mut uavs = Vec::with_capacity(spec.uavs.len());
        for (index, mode) in spec.uavs.iter().enumerate() {
            let [x, y, z] = spec.free_axes;
            let kinematic = matches!(mode, ControlMode::Kinematic { .. });
            let body = RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .gravity_scale(if kinematic { 0.0 } else { 1.0 })
                .enabled_translations(x, y, z)
                .additional_mass_properties(MassProperties::new(Vector::ZERO, v.mass as Real, to_f32(v.inertia)))
                .build();
            let handle = world.bodies.insert(body);
            let collider = ColliderBuilder::cylinder((v.collision_height / 2.0) as Real, v.collision_radius as Real)
                .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                .density(0.0)
                .friction(0.5)
                .restitution(0.0)
                .active_events(ActiveEvents::COLLISION_EVENTS)
                .user_data(KIND_UAV | ((index as u128) << 8));
            world.colliders.insert_with_parent(collider, handle, &mut world.bodies);
            uavs.push(Uav {
                body: handle,
                mode: *mode,
                pid: DslPid::new(),
                target: AttitudeTarget { thrust_pwm: 0.0, rotation: DMat3::IDENTITY },
                attitude_each_substep: false,
                rpm: [0.0; 4],
                last_rpm: [0.0; 4],
                lagged: DQuat::IDENTITY,
                velocity: DVec3::ZERO,
            });
        }
        let (states, wrenches) = (Vec::with_capacity(uavs.len()), Vec::with_capacity(uavs.len()));
        Ok(Self {
            spec,
            pristine: world.clone(),
            world,
            pipeline: PhysicsPipeline::new(),
            uavs,
            collisions: CollisionLog::default(),
            states,
            wrenches,
            tick: 0,
            probe: None,
        })
    }

    pub fn spec(&self) -> &ArenaSpec {
        &self.spec
    }

    /// Control ticks since the last reset.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn uav_count(&self) -> usize {
        self.uavs.len()
    }

    /// Starts a new episode: the world as built, each UAV at its initial state, controllers fresh,
    /// counters zero. Allocates (it copies the pristine world); the tick does not.
    pub fn reset(&mut self, initial: &[InitialState]) -> Result<(), ArenaError> {
        if initial.len() != self.uavs.len() {
            return Err(ArenaError::InitialStates { expected: self.uavs.len(), got: initial.len() });
        }
        self.world.clone_from(&self.pristine);
        for (uav, init) in self.uavs.iter_mut().zip(initial) {
            let body = &mut self.world.bodies[uav.body];
            body.set_position(Pose::from_parts(to_f32(init.position), quat_to_f32(init.rotation)), true);
            body.set_linvel(to_f32(init.linvel), true);
            body.set_angvel(to_f32(init.angvel), true);
            uav.pid = DslPid::new();
            uav.rpm = [0.0; 4];
            uav.last_rpm = [0.0; 4];
            uav.velocity = DVec3::ZERO;
            // Like PyBullet after a reset, the cached link frame is the initial pose.
            uav.lagged = quat_to_f64(*body.rotation());
        }
        self.collisions.write(CollisionCounts::default(), Touched::default());
        self.tick = 0;
        Ok(())
    }

    /// One control tick. `commands[i]` is UAV i's command in its [`ControlMode`]: a velocity
    /// action in [−1, 1]⁴ or four RPMs. Non-finite and out-of-range components are clipped, so the
    /// world only ever integrates finite forces.
    pub fn step(&mut self, commands: &[[f32; 4]]) {
        debug_assert_eq!(commands.len(), self.uavs.len());
        let (modes, free) = (&self.uavs, self.spec.free_axes);
        let along_free_axes = |a: [f32; 4]| [0, 1, 2, 3].map(|i| if i == 3 || free[i] { a[i] } else { 0.0 });
        let setpoints = |index: usize| match modes[index].mode {
            ControlMode::Velocity { max_speed, .. } | ControlMode::Kinematic { max_speed } => {
                Setpoint::Velocity(velocity_target(along_free_axes(commands[index]), max_speed))
            }
            ControlMode::RotorSpeed => {
                Setpoint::Rpm(commands[index].map(|r| if r.is_finite() { r as f64 } else { 0.0 }))
            }
        };
        let setpoints: [Setpoint; MAX_UAVS_PER_ARENA] =
            std::array::from_fn(|i| if i < modes.len() { setpoints(i) } else { Setpoint::Rpm([0.0; 4]) });
        self.step_setpoints(&setpoints[..self.uavs.len()]);
    }

    /// One control tick from setpoints in physical units: a target velocity in m/s (through the
    /// DSLPID cascade at the UAV's attitude rate) or four RPMs. Each is clipped to what the
    /// vehicle can do.
    pub fn step_setpoints(&mut self, setpoints: &[Setpoint]) {
        debug_assert_eq!(setpoints.len(), self.uavs.len());
        let control_dt = self.spec.control_dt();
        let vehicle = &self.spec.vehicle;
        for (uav, setpoint) in self.uavs.iter_mut().zip(setpoints) {
            let state = body_state(&self.world.bodies[uav.body]);
            if let ControlMode::Kinematic { .. } = uav.mode {
                uav.velocity = match *setpoint {
                    Setpoint::Velocity(target_vel) => target_vel,
                    Setpoint::Rpm(_) => DVec3::ZERO,
                };
                uav.rpm = [vehicle.hover_rpm(); 4];
                uav.attitude_each_substep = false;
                continue;
            }
            match *setpoint {
                Setpoint::Velocity(target_vel) => {
                    let yaw = crate::math::euler_from_quat(state.rotation).z;
                    uav.target = uav.pid.position_loop(vehicle, control_dt, &state, state.position, yaw, target_vel);
                    uav.attitude_each_substep = uav.mode.attitude_rate() == AttitudeRate::Physics;
                    if !uav.attitude_each_substep {
                        uav.rpm = uav.pid.attitude_loop(control_dt, state.rotation, &uav.target);
                    }
                }
                Setpoint::Rpm(rpm) => {
                    uav.rpm = rpm;
                    uav.attitude_each_substep = false;
                }
            }
            uav.rpm = uav.rpm.map(|r| if r.is_finite() { r.clamp(0.0, vehicle.max_rpm()) } else { 0.0 });
        }
        if let Some((_, _, p)) = &mut self.probe {
            *p = ContactProbe::default();
        }
        for s in 0..self.spec.substeps() {
            self.substep();
            self.observe_probe(s == 0);
        }
        self.tick += 1;
    }

    fn substep(&mut self) {
        let Self { spec, world, uavs, states, wrenches, .. } = self;
        let (vehicle, physics_dt) = (&spec.vehicle, spec.physics_dt());
        states.clear();
        states.extend(uavs.iter().map(|u| body_state(&world.bodies[u.body])));
        for (uav, state) in uavs.iter_mut().zip(states.iter()) {
            if uav.attitude_each_substep {
                uav.rpm = uav
                    .pid
                    .attitude_loop(physics_dt, state.rotation, &uav.target)
                    .map(|r| r.clamp(0.0, vehicle.max_rpm()));
            }
        }
        // All wrenches from the states at the start of the sub-step, before any is applied.
        wrenches.clear();
        for (index, (uav, state)) in uavs.iter().zip(states.iter()).enumerate() {
            if let ControlMode::Kinematic { .. } = uav.mode {
                // Flown by velocity below; no force acts on it.
                wrenches.push(Wrench::default());
                continue;
            }
            let mut wrench = own_wrench(vehicle, &spec.aero, state, uav.lagged, &uav.rpm, &uav.last_rpm);
            let downwash: f64 = (0..uavs.len())
                .filter(|&other| other != index)
                .map(|other| {
                    downwash_magnitude(
                        vehicle,
                        spec.aero.downwash,
                        state.position,
                        states[other].position,
                        &uavs[other].rpm,
                    )
                })
                .sum();
            wrench.force += (uav.lagged * -DVec3::Z) * downwash;
            wrenches.push(wrench);
        }
        for ((uav, state), wrench) in uavs.iter_mut().zip(states.iter()).zip(wrenches.iter()) {
            let body = &mut world.bodies[uav.body];
            if let ControlMode::Kinematic { .. } = uav.mode {
                // Level and at the commanded velocity again, whatever a contact did.
                body.set_rotation(Rotation::IDENTITY, false);
                body.set_angvel(Vector::ZERO, false);
                body.set_linvel(to_f32(uav.velocity), false);
                continue;
            }
            apply(body, wrench);
            uav.lagged = state.rotation;
            uav.last_rpm = uav.rpm;
        }
        self.step_pipeline();
    }

    /// One rapier step of `params.dt` with the forces already applied.
    fn step_pipeline(&mut self) {
        let Self { world, pipeline, collisions, .. } = self;
        pipeline.step(
            Vector::new(0.0, 0.0, -GRAVITY as Real),
            &world.params,
            &mut world.islands,
            &mut world.broad_phase,
            &mut world.narrow_phase,
            &mut world.bodies,
            &mut world.colliders,
            &mut world.impulse_joints,
            &mut world.multibody_joints,
            &mut world.soft_bodies,
            &mut world.ccd,
            &(),
            &*collisions,
        );
    }

    /// Records the contacts between UAVs `a` and `b` every tick from now on ([`Self::probed`]).
    pub fn probe_contacts(&mut self, a: usize, b: usize) {
        self.probe = Some((a, b, ContactProbe::default()));
    }

    /// The probed pair's contacts during the last tick.
    pub fn probed(&self) -> Option<ContactProbe> {
        self.probe.map(|(_, _, p)| p)
    }

    /// Runs collision detection at the current poses without moving anything (a zero-length
    /// step) and returns the probed pair's contacts there.
    pub fn probe_at_rest(&mut self) -> Option<ContactProbe> {
        let dt = self.world.params.dt;
        self.world.params.dt = 0.0;
        self.step_pipeline();
        self.world.params.dt = dt;
        if let Some((_, _, p)) = &mut self.probe {
            *p = ContactProbe::default();
        }
        self.observe_probe(true);
        self.probed()
    }

    fn observe_probe(&mut self, first: bool) {
        let Some((a, b, mut p)) = self.probe else { return };
        let collider = |uav: usize| self.world.bodies[self.uavs[uav].body].colliders()[0];
        let (mut count, mut min_dist) = (0u32, f64::NAN);
        if let Some(pair) = self.world.narrow_phase.contact_pair(collider(a), collider(b)) {
            for point in pair.manifolds().iter().flat_map(|m| m.points.iter()) {
                count += 1;
                min_dist = min_dist.min(f64::from(point.dist));
            }
        }
        if first {
            p.after_first = count;
        }
        p.most = p.most.max(count);
        p.min_dist = p.min_dist.min(min_dist);
        self.probe = Some((a, b, p));
    }

    /// Every UAV's current state.
    pub fn uav_states(&self) -> impl ExactSizeIterator<Item = UavState> + '_ {
        self.uavs.iter().map(|u| UavState { body: body_state(&self.world.bodies[u.body]), rpm: u.rpm })
    }

    pub fn uav_state(&self, index: usize) -> UavState {
        let u = &self.uavs[index];
        UavState { body: body_state(&self.world.bodies[u.body]), rpm: u.rpm }
    }

    /// Collisions counted since the last reset, and which UAVs were involved.
    pub fn collisions(&self) -> (CollisionCounts, Touched) {
        self.collisions.read()
    }

    /// Bit mask of the UAVs whose centre is outside the arena's bounds.
    pub fn out_of_bounds(&self) -> u64 {
        let (min, max) = (self.spec.bounds_min, self.spec.bounds_max);
        self.uavs.iter().enumerate().fold(0, |mask, (i, u)| {
            let p = to_f64(self.world.bodies[u.body].translation());
            let inside = p.cmpge(min).all() && p.cmple(max).all();
            if inside { mask } else { mask | 1 << i }
        })
    }

    pub fn snapshot(&self) -> ArenaSnapshot {
        ArenaSnapshot {
            world: self.world.clone(),
            uavs: self.uavs.clone(),
            collisions: self.collisions.read(),
            tick: self.tick,
        }
    }

    pub fn restore(&mut self, snapshot: &ArenaSnapshot) {
        self.world.clone_from(&snapshot.world);
        self.uavs.clone_from(&snapshot.uavs);
        self.collisions.write(snapshot.collisions.0, snapshot.collisions.1);
        self.tick = snapshot.tick;
    }

    /// Overwrites one UAV's body state and force history, for the one-tick fidelity replay:
    /// `lagged` is the rotation of the previous sub-step, `last_rpm` the RPMs the first
    /// sub-step's drag uses.
    pub fn set_uav(&mut self, index: usize, state: &RigidState, lagged: DQuat, last_rpm: [f64; 4]) {
        let uav = &mut self.uavs[index];
        let body = &mut self.world.bodies[uav.body];
        body.set_position(Pose::from_parts(to_f32(state.position), quat_to_f32(state.rotation)), true);
        body.set_linvel(to_f32(state.linvel), true);
        body.set_angvel(to_f32(state.angvel), true);
        uav.lagged = lagged;
        uav.last_rpm = last_rpm;
    }
}

fn validate(spec: &ArenaSpec) -> Result<(), ArenaError> {
    if spec.control_hz == 0 || spec.physics_hz == 0 || !spec.physics_hz.is_multiple_of(spec.control_hz) {
        return Err(ArenaError::Rates { physics_hz: spec.physics_hz, control_hz: spec.control_hz });
    }
    if spec.uavs.is_empty() || spec.uavs.len() > MAX_UAVS_PER_ARENA {
        return Err(ArenaError::UavCount(spec.uavs.len()));
    }
    if !(spec.bounds_min.cmplt(spec.bounds_max).all()) {
        return Err(ArenaError::Bounds { min: spec.bounds_min.to_array(), max: spec.bounds_max.to_array() });
    }
    if spec.solver_iterations == 0 {
        return Err(ArenaError::SolverIterations);
    }
    for (index, o) in spec.obstacles.iter().enumerate() {
        let ok = match *o {
            Obstacle::Box { center, half_extents } => {
                center.is_finite() && half_extents.is_finite() && half_extents.cmpgt(DVec3::ZERO).all()
            }
            Obstacle::Cylinder { center, radius, half_height } => {
                center.is_finite() && radius.is_finite() && half_height.is_finite() && radius > 0.0 && half_height > 0.0
            }
        };
        if !ok {
            return Err(ArenaError::Obstacle { index });
        }
    }
    Ok(())
}

/// Floor, walls, ceiling and obstacles as fixed colliders without a body.
fn add_static_geometry(colliders: &mut ColliderSet, spec: &ArenaSpec) {
    const THICKNESS: f64 = 0.5;
    let (min, max) = (spec.bounds_min, spec.bounds_max);
    let centre = (min + max) / 2.0;
    let half = (max - min) / 2.0;
    let slab = |centre: DVec3, half: DVec3, kind: u128| {
        ColliderBuilder::cuboid(half.x as Real, half.y as Real, half.z as Real)
            .translation(to_f32(centre))
            .friction(0.5)
            .restitution(0.0)
            .user_data(kind)
            .build()
    };
    match spec.boundary {
        Boundary::Terminate => {}
        Boundary::FloorOnly => {
            colliders.insert(slab(DVec3::new(0.0, 0.0, -THICKNESS), DVec3::new(1e3, 1e3, THICKNESS), KIND_FLOOR));
        }
        Boundary::Colliders => {
            let t = THICKNESS;
            // Slabs overlap at the edges so that no gap opens at a corner.
            let wide = half + DVec3::splat(t);
            colliders.insert(slab(
                DVec3::new(centre.x, centre.y, min.z - t),
                DVec3::new(wide.x, wide.y, t),
                KIND_FLOOR,
            ));
            colliders.insert(slab(DVec3::new(centre.x, centre.y, max.z + t), DVec3::new(wide.x, wide.y, t), KIND_WALL));
            colliders.insert(slab(DVec3::new(min.x - t, centre.y, centre.z), DVec3::new(t, wide.y, wide.z), KIND_WALL));
            colliders.insert(slab(DVec3::new(max.x + t, centre.y, centre.z), DVec3::new(t, wide.y, wide.z), KIND_WALL));
            colliders.insert(slab(DVec3::new(centre.x, min.y - t, centre.z), DVec3::new(wide.x, t, wide.z), KIND_WALL));
            colliders.insert(slab(DVec3::new(centre.x, max.y + t, centre.z), DVec3::new(wide.x, t, wide.z), KIND_WALL));
        }
    }
    for o in &spec.obstacles {
        let collider = match *o {
            Obstacle::Box { center, half_extents } => slab(center, half_extents, KIND_OBSTACLE),
            Obstacle::Cylinder { center, radius, half_height } => {
                ColliderBuilder::cylinder(half_height as Real, radius as Real)
                    .translation(to_f32(center))
                    .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                    .friction(0.5)
                    .restitution(0.0)
                    .user_data(KIND_OBSTACLE)
                    .build()
            }
        };
        colliders.insert(collider);
    }
}

fn body_state(body: &RigidBody) -> RigidState {
    RigidState {
        position: to_f64(body.translation()),
        rotation: quat_to_f64(*body.rotation()),
        linvel: to_f64(body.linvel()),
        angvel: to_f64(body.angvel()),
    }
}

fn apply(body: &mut RigidBody, wrench: &Wrench) {
    body.reset_forces(false);
    body.reset_torques(false);
    body.add_force(to_f32(wrench.force), false);
    body.add_torque(to_f32(wrench.torque), false);
}
