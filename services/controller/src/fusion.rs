//! The bio-inspired low-level module: each pursuer's command is the weighted sum of its
//! high-level action (as a velocity), the Boids force among the pursuers and the Apollonius
//! encirclement steering (`[controller]` in the scenario), limited to full speed and, with the
//! face brake on, in its speed toward each face. The evader's command, and every command when
//! the module and the brake are off, passes through.

use crate::boids::{self, Boid, BoidsParams};
use crate::encircle::{Encirclement, EvaderSeen, TARGET_INSET};
use boidspe_shared::action::{action_velocity, velocity_action};
use boidspe_shared::messages::UavState;
use boidspe_shared::scenario::{Role, Scenario};
use glam::{DQuat, DVec3};

/// The module of one run: weights, parameters and scratch space, sized at construction.
#[derive(Clone, Debug)]
pub struct Fusion {
    policy_weight: f64,
    boids_weight: f64,
    apollonius_weight: f64,
    /// s: `[controller] face_brake_s` (0: off), and the arena's faces it keeps the pursuers off.
    face_brake_s: f64,
    /// m: `[controller] policy_handover_m` (0: off) and the capture radius the weight falls to 0 at.
    policy_handover_m: f64,
    capture_radius: f64,
    bounds_min: DVec3,
    bounds_max: DVec3,
    /// One per pursuer (their maximum speeds differ by team).
    boids: Vec<BoidsParams>,
    /// One per arena: each keeps its herding corner through an episode.
    encirclements: Vec<Encirclement>,
    /// The episode each arena's planner belongs to.
    episodes: Vec<u32>,
    /// UAV index within an arena of each pursuer, and of the evader.
    pursuers: Vec<usize>,
    evader: usize,
    pursuer_speeds: Vec<f64>,
    evader_speed: f64,
    flock: Vec<Boid>,
    steering: Vec<DVec3>,
}

fn boid(state: &UavState) -> Boid {
    Boid {
        position: DVec3::from_array(state.position.map(f64::from)),
        velocity: DVec3::from_array(state.linvel.map(f64::from)),
    }
}

impl Fusion {
    /// The module for scenario `s`, or `None` when it and the face brake are off (pure policy:
    /// commands pass through).
    pub fn new(s: &Scenario) -> Option<Self> {
        let c = &s.controller;
        if !c.uses_states() {
            return None;
        }
        let teams: Vec<_> = s.uav_teams().collect();
        let pursuers: Vec<usize> = (0..teams.len()).filter(|&i| teams[i].role == Role::Pursuer).collect();
        let evader = s.evader_uav();
        let pursuer_speeds: Vec<f64> = pursuers.iter().map(|&i| teams[i].max_speed).collect();
        let boids = pursuer_speeds
            .iter()
            .map(|&max_speed| BoidsParams {
                k_separation: c.k1_separation,
                k_cohesion: c.k2_cohesion,
                k_alignment: c.k3_alignment,
                separation_radius: c.separation_radius,
                neighbour_radius: c.neighbour_radius,
                max_speed,
            })
            .collect();
        Some(Self {
            policy_weight: c.policy_weight,
            boids_weight: c.boids_weight,
            apollonius_weight: c.apollonius_weight,
            face_brake_s: c.face_brake_s,
            policy_handover_m: c.policy_handover_m,
            capture_radius: s.episode.capture_radius,
            bounds_min: DVec3::from_array(s.arena.bounds_min),
            bounds_max: DVec3::from_array(s.arena.bounds_max),
            boids,
            encirclements: vec![
                Encirclement::new(*c, s.arena.bounds_min, s.arena.bounds_max, pursuers.len())
                    .with_evader_lag_s(s.evader_lag_s());
                s.arena.count as usize
            ],
            episodes: vec![u32::MAX; s.arena.count as usize],
            flock: vec![Boid::default(); pursuers.len()],
            steering: vec![DVec3::ZERO; pursuers.len()],
            pursuers,
            evader,
            pursuer_speeds,
            evader_speed: teams[evader].max_speed,
        })
    }

    /// Fuses arena `arena`'s commands in place: `states` is the arena's frame, `commands` the
    /// arena's commands in UAV order, as the policies sent them.
    pub fn apply(&mut self, arena: usize, states: &[UavState], commands: &mut [[f32; 4]]) {
        let evader = &states[self.evader];
        if evader.episode != self.episodes[arena] {
            self.episodes[arena] = evader.episode;
            self.encirclements[arena].reset();
        }
        for (member, &uav) in self.flock.iter_mut().zip(&self.pursuers) {
            *member = boid(&states[uav]);
        }
        if self.apollonius_weight > 0.0 {
            let [x, y, z, w] = evader.orientation.map(f64::from);
            let seen = EvaderSeen {
                boid: boid(evader),
                thrust_axis: DQuat::from_xyzw(x, y, z, w) * DVec3::Z,
                angvel: DVec3::from_array(evader.angvel.map(f64::from)),
            };
            self.encirclements[arena].steer(
                seen,
                self.evader_speed,
                &self.flock,
                &self.pursuer_speeds,
                &mut self.steering,
            );
        }
        for (m, &uav) in self.pursuers.iter().enumerate() {
            let mut v = self.policy_weight * self.handover(&self.flock[m], evader) * action_velocity(commands[uav]);
            if self.boids_weight > 0.0 {
                v += self.boids_weight * boids::force(&self.boids[m], &self.flock, m);
            }
            if self.apollonius_weight > 0.0 {
                v += self.apollonius_weight * self.steering[m];
            }
            if self.face_brake_s > 0.0 {
                let speed = self.pursuer_speeds[m];
                v = brake_toward_faces(
                    speed * v,
                    self.flock[m].position,
                    self.bounds_min,
                    self.bounds_max,
                    self.face_brake_s,
                ) / speed;
            }
            commands[uav] = velocity_action(v);
        }
    }

    /// The share of its policy's weight a pursuer keeps at its distance from the evader: 1 beyond
    /// `policy_handover_m` (or with the handover off), falling linearly to 0 at the capture radius.
    fn handover(&self, pursuer: &Boid, evader: &UavState) -> f64 {
        if self.policy_handover_m == 0.0 {
            return 1.0;
        }
        let d = pursuer.position.distance(DVec3::from_array(evader.position.map(f64::from)));
        ((d - self.capture_radius) / (self.policy_handover_m - self.capture_radius)).clamp(0.0, 1.0)
    }
}

/// Velocity `v` (m/s) of a UAV at `at` with each component toward a face cut to the UAV's
/// distance from it, beyond [`TARGET_INSET`], over `brake_s`. Under the cap the distance decays
/// exponentially with time constant `brake_s`; lagged by the airframe's velocity loop (τ, 0.135 s
/// flown), that approach does not overshoot while `brake_s` ≥ 4τ. The evader turns back at a
/// margin from a face, and a pursuer that holds it from the front, or that steers to a point
/// just inside a face, would otherwise fly on into the face a lag later.
fn brake_toward_faces(v: DVec3, at: DVec3, min: DVec3, max: DVec3, brake_s: f64) -> DVec3 {
    DVec3::from_array(std::array::from_fn(|a| {
        let toward_min = ((at[a] - min[a] - TARGET_INSET) / brake_s).max(0.0);
        let toward_max = ((max[a] - at[a] - TARGET_INSET) / brake_s).max(0.0);
        v[a].clamp(-toward_min, toward_max)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(controller: &str) -> Scenario {
        let text = format!(
            "[controller]\n{controller}\n[[team]]\nrole = \"pursuer\"\ncount = 2\nbrain = \"pure-pursuit\"\n[[team]]\nrole = \"evader\"\nmax_speed = 0.65\n"
        );
        Scenario::parse(&text, Path::new("t.toml")).unwrap()
    }

    fn at(x: f32, y: f32, z: f32) -> UavState {
        UavState { position: [x, y, z], orientation: [0.0, 0.0, 0.0, 1.0], ..UavState::default() }
    }

    #[test]
    fn pure_policy_needs_no_module() {
        assert!(Fusion::new(&scenario("policy_weight = 1.0")).is_none());
    }

    #[test]
    fn the_face_brake_alone_brakes_the_policys_command() {
        let mut f = Fusion::new(&scenario("face_brake_s = 0.6")).unwrap();
        let states = [at(0.0, 2.9, 1.0), at(0.0, 0.0, 1.0), at(2.0, 0.0, 1.0)];
        let mut commands = [[0.0, 1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
        f.apply(0, &states, &mut commands);
        // The pursuer 0.1 m from the +y wall stops; the one in the middle and the evader fly on.
        assert_eq!(action_velocity(commands[0]), DVec3::ZERO);
        assert_eq!(commands[1..], [[0.0, 1.0, 0.0, 1.0]; 2]);
    }

    #[test]
    fn boids_separation_bends_the_policys_course_and_the_evader_passes_through() {
        let mut f = Fusion::new(&scenario("boids_weight = 1.0\nk2_cohesion = 0.0\nk3_alignment = 0.0")).unwrap();
        let states = [at(0.0, 0.0, 1.0), at(0.0, 0.1, 1.0), at(2.0, 0.0, 1.0)];
        let mut commands = [[1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.3]];
        f.apply(0, &states, &mut commands);
        // Both still head +x at full speed, each pushed away from the other along y.
        assert!(commands[0][0] > 0.5 && commands[0][1] < -0.3 && commands[0][3] == 1.0, "{:?}", commands[0]);
        assert!(commands[1][1] > 0.3, "{:?}", commands[1]);
        assert_eq!(commands[2], [0.0, 0.0, 1.0, 0.3]);
    }

    #[test]
    fn pure_encirclement_ignores_the_policy() {
        let mut f = Fusion::new(&scenario("policy_weight = 0.0\napollonius_weight = 1.0")).unwrap();
        let states = [at(-1.0, 0.0, 1.5), at(1.0, 0.0, 1.5), at(0.0, 0.0, 1.5)];
        let mut a = [[1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0], [0.0; 4]];
        let mut b = [[0.0, 1.0, 0.0, 0.2], [0.0, 0.0, -1.0, 1.0], [0.0; 4]];
        f.apply(0, &states, &mut a);
        f.apply(0, &states, &mut b);
        assert_eq!(a, b);
        assert!(a.iter().flatten().all(|c| c.is_finite()));
    }

    /// The bug: a residual learned over the module kept steering within the capture radius, where
    /// the striker holds the evader, and broke holds: the 1v1 self-play pursuer timed out within
    /// the radius against the random evader far more often than the module alone
    /// (`docs/controller.md`, "Where the policy gives way").
    #[test]
    fn the_policy_gives_way_to_the_striker_inside_the_capture_radius() {
        const OFF: &str = "policy_handover_m = 0.0";
        let fusion = |weight: f64, h: &str| {
            Fusion::new(&scenario(&format!("policy_weight = {weight}\napollonius_weight = 1.0\n{h}"))).unwrap()
        };
        // The pursuer `gap` m from a hovering evader; the command its policy's action changes.
        let command = |f: &mut Fusion, gap: f32, action: [f32; 4]| {
            let states = [at(gap, 0.0, 1.5), at(-1.0, 1.0, 1.5), at(0.0, 0.0, 1.5)];
            let mut commands = [action, [0.0; 4], [0.0; 4]];
            f.apply(0, &states, &mut commands);
            action_velocity(commands[0])
        };
        let residual = |weight: f64, h: &str, gap: f32| {
            let (mut with, mut without) = (fusion(weight, h), fusion(weight, h));
            command(&mut with, gap, [0.0, 1.0, 0.0, 1.0]) - command(&mut without, gap, [0.0; 4])
        };
        for gap in [0.15, 0.2] {
            assert_eq!(
                residual(0.3, "policy_handover_m = 0.6", gap),
                DVec3::ZERO,
                "at {gap} m the striker holds alone"
            );
            assert!(residual(0.3, OFF, gap).length() > 1e-3, "without the handover the policy steers on");
        }
        // Halfway from the radius to the handover distance, half the weight; beyond it, all of it.
        assert_eq!(residual(0.3, "policy_handover_m = 0.6", 0.4), residual(0.15, OFF, 0.4));
        assert_eq!(residual(0.3, "policy_handover_m = 0.6", 1.0), residual(0.3, OFF, 1.0));
        assert!(residual(0.3, OFF, 0.4) != residual(0.15, OFF, 0.4), "the weight shows in the command");
    }

    #[test]
    fn coincident_uavs_give_finite_commands() {
        let mut f = Fusion::new(&scenario("boids_weight = 1.0\napollonius_weight = 1.0")).unwrap();
        let states = [at(0.0, 0.0, 1.0); 3];
        let mut commands = [[f32::NAN; 4], [0.0; 4], [0.0; 4]];
        f.apply(0, &states, &mut commands);
        assert!(commands.iter().flatten().all(|c| c.is_finite()), "{commands:?}");
    }

    #[test]
    fn the_face_brake_cuts_only_the_velocity_toward_a_near_face() {
        let (min, max) = (DVec3::splat(-3.0), DVec3::splat(3.0));
        // 0.45 m from the +y wall: 0.3 m beyond the clearance, at most 0.5 m/s toward it.
        let at = DVec3::new(0.0, 2.55, 1.5);
        let v = brake_toward_faces(DVec3::new(0.4, 0.8, -0.2), at, min, max, 0.6);
        assert!((v - DVec3::new(0.4, 0.5, -0.2)).length() < 1e-12, "{v}");
        // Away from the face, and anywhere far from every face, nothing changes.
        assert_eq!(brake_toward_faces(DVec3::new(0.0, -0.8, 0.0), at, min, max, 0.6), DVec3::new(0.0, -0.8, 0.0));
        // Inside the clearance it may not close in at all.
        let v = brake_toward_faces(DVec3::new(0.0, 0.8, 0.0), DVec3::new(0.0, 2.9, 1.5), min, max, 0.6);
        assert_eq!(v, DVec3::ZERO);
    }

    /// The bug: a linear evader turns back 0.3 m from a wall while the pursuer that holds it from
    /// the front, 0.14 m nearer the wall, copies its velocity and flies into the wall a lag later
    /// (the module alone crashed this way in 47 of 500 episodes of `train-1v1-linear`).
    #[test]
    fn a_pursuer_holding_the_evader_from_the_front_is_not_steered_into_the_wall() {
        let linear_1v1 = |brake: &str| {
            let text = format!(
                "[controller]\npolicy_weight = 0.0\napollonius_weight = 1.0\n{brake}\n[[team]]\nrole = \"pursuer\"\nbrain = \"hover\"\n[[team]]\nrole = \"evader\"\nbrain = \"linear\"\n"
            );
            Scenario::parse(&text, Path::new("t.toml")).unwrap()
        };
        let moving = |y: f32, vy: f32| UavState { linvel: [0.0, vy, 0.0], ..at(0.1, y, 2.6) };
        let wallward = |brake: &str| {
            let mut f = Fusion::new(&linear_1v1(brake)).unwrap();
            let mut commands = [[0.0; 4]; 2];
            // Two ticks, the second after the evader started to turn: its velocity fell.
            f.apply(0, &[moving(2.84, 0.46), moving(2.70, 0.43)], &mut commands);
            f.apply(0, &[moving(2.88, 0.46), moving(2.74, 0.42)], &mut commands);
            0.5 * action_velocity(commands[0]).y
        };
        assert!(wallward("") > 0.3, "without the brake the pursuer heads on for the wall: {}", wallward(""));
        // 3 m − 2.88 m leaves none beyond the clearance: it may not fly any nearer.
        assert!(wallward("face_brake_s = 0.6") <= 1e-6, "{}", wallward("face_brake_s = 0.6"));
    }
}
