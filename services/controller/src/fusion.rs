//! The bio-inspired low-level module: each pursuer's command is the weighted sum of its
//! high-level action (as a velocity), the Boids force among the pursuers and the Apollonius
//! encirclement steering (`[controller]` in the scenario), limited to full speed. The evader's
//! command, and every command when the module is off, passes through.

use crate::boids::{self, Boid, BoidsParams};
use crate::encircle::Encirclement;
use boidspe_shared::action::{action_velocity, velocity_action};
use boidspe_shared::messages::UavState;
use boidspe_shared::scenario::{Role, Scenario};
use glam::DVec3;

/// The module of one run: weights, parameters and scratch space, sized at construction.
#[derive(Clone, Debug)]
pub struct Fusion {
    policy_weight: f64,
    boids_weight: f64,
    apollonius_weight: f64,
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
    /// The module for scenario `s`, or `None` when it is off (pure policy: commands pass through).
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
            boids,
            encirclements: vec![
                Encirclement::new(*c, s.arena.bounds_min, s.arena.bounds_max, pursuers.len())
                    .with_evader_lag_ticks(s.evader_lag_s() * f64::from(s.physics.control_hz));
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
            self.encirclements[arena].steer(
                boid(&states[self.evader]),
                self.evader_speed,
                &self.flock,
                &self.pursuer_speeds,
                &mut self.steering,
            );
        }
        for (m, &uav) in self.pursuers.iter().enumerate() {
            let mut v = self.policy_weight * action_velocity(commands[uav]);
            if self.boids_weight > 0.0 {
                v += self.boids_weight * boids::force(&self.boids[m], &self.flock, m);
            }
            if self.apollonius_weight > 0.0 {
                v += self.apollonius_weight * self.steering[m];
            }
            commands[uav] = velocity_action(v);
        }
    }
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

    #[test]
    fn coincident_uavs_give_finite_commands() {
        let mut f = Fusion::new(&scenario("boids_weight = 1.0\napollonius_weight = 1.0")).unwrap();
        let states = [at(0.0, 0.0, 1.0); 3];
        let mut commands = [[f32::NAN; 4], [0.0; 4], [0.0; 4]];
        f.apply(0, &states, &mut commands);
        assert!(commands.iter().flatten().all(|c| c.is_finite()), "{commands:?}");
    }
}
