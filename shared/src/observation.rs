//! What a learned policy sees: the paper's state of every UAV of its arena (position, orientation
//! quaternion, angular velocity, linear velocity; Sec. 3.5), from the agent's own point of view.
//!
//! Per UAV, 13 numbers; the agent's own UAV first, then the others in UAV order:
//! - position: its own relative to the arena's centre divided by the arena's half extents (in
//!   [−1, 1]); the others' relative to its own — relative positions because what pursuit needs is
//!   where the others are from here — in units of `[learner] relative_unit_m` for the other role's
//!   UAVs and of `teammate_unit_m` for its own role's (both 1 m by default).
//!   A pursuer that learns alone needs a finer unit for the evader (the no-module scenarios set
//!   2 cm): a capture is decided within 0.2 m held for a while, the critic and the actor must tell
//!   holding at 0.15 m from hovering at 0.4 m, and in metres (0.4 m read as 0.4 beside features of
//!   order 1) the learned pursuers stopped short of the evader and seldom captured. Over the Boids
//!   and Apollonius module the metre does better. `docs/results/learning.md` compares them.
//!   Teammates read in that fine unit too (a teammate 3 m away as 150) drowned the evader's few
//!   units: a pursuer learning beside three hovering teammates seldom came within the capture
//!   radius, and as often as one alone once its teammates read in metres (`docs/learning.md`);
//! - quaternion (x, y, z, w), sign chosen so that w ≥ 0 (q and −q are the same attitude);
//! - angular velocity (world frame) / [`ANGVEL_SCALE`];
//! - linear velocity (world frame) / [`VELOCITY_SCALE`].
//!
//! Then the episode's own state, which the capture and the time limit depend on (without it the
//! observation is not Markov: the same positions are worth a capture a few ticks on or nothing):
//! - the capture hold's progress (`UavState::hold`, 0 to 1);
//! - the episode's time over its limit (0 to 1).

use crate::messages::UavState;
use crate::scenario::Scenario;

/// Numbers per UAV.
pub const UAV_FEATURES: usize = 13;
/// rad/s that read as 1.
pub const ANGVEL_SCALE: f32 = 10.0;
/// m/s that read as 1.
pub const VELOCITY_SCALE: f32 = 1.0;

/// Numbers after the UAVs: the hold's progress and the episode's time.
pub const EPISODE_FEATURES: usize = 2;

/// Observation length for an arena of `uavs` UAVs.
pub fn obs_dim(uavs: u32) -> u32 {
    UAV_FEATURES as u32 * uavs + EPISODE_FEATURES as u32
}

/// Builds one agent's observations.
#[derive(Clone, Debug)]
pub struct Observer {
    me: usize,
    centre: [f32; 3],
    half: [f32; 3],
    /// Control ticks of the episode's time limit.
    max_ticks: f32,
    /// Per UAV of the arena, the m of its position relative to the agent's that read as 1.
    units: Vec<f32>,
}

impl Observer {
    /// Agent `me` of an arena with bounds `min`..`max`, in episodes of `max_ticks` ticks; `units_m`
    /// holds, per UAV of the arena, the m of its relative position that read as 1 (`me`'s unused).
    pub fn new(me: usize, min: [f64; 3], max: [f64; 3], max_ticks: u32, units_m: &[f64]) -> Self {
        Self {
            me,
            centre: std::array::from_fn(|a| ((min[a] + max[a]) / 2.0) as f32),
            half: std::array::from_fn(|a| ((max[a] - min[a]) / 2.0) as f32),
            max_ticks: max_ticks.max(1) as f32,
            units: units_m.iter().map(|&u| u as f32).collect(),
        }
    }

    /// Agent `me` (its UAV index in the arena) of scenario `s`: teammates in
    /// `[learner] teammate_unit_m`, the other role's UAVs in `relative_unit_m`.
    pub fn of_agent(s: &Scenario, me: usize) -> Self {
        let teams: Vec<_> = s.uav_teams().collect();
        let own_role = teams[me].role;
        let units: Vec<f64> = teams
            .iter()
            .map(|t| if t.role == own_role { s.learner.teammate_unit_m } else { s.learner.relative_unit_m })
            .collect();
        Self::new(me, s.arena.bounds_min, s.arena.bounds_max, s.episode_max_ticks(), &units)
    }

    /// Writes the observation of `states` (one arena's UAVs) into `out` (length
    /// [`obs_dim`] of `states.len()`).
    pub fn observe(&self, states: &[UavState], out: &mut [f32]) {
        let (uavs, episode) = out.split_at_mut(UAV_FEATURES * states.len());
        let own = &states[self.me];
        episode[0] = own.hold;
        episode[1] = (own.episode_tick as f32 / self.max_ticks).min(1.0);
        let out = uavs;
        let own = states[self.me].position;
        let order = std::iter::once(self.me).chain((0..states.len()).filter(|&i| i != self.me));
        for (slot, i) in out.chunks_exact_mut(UAV_FEATURES).zip(order) {
            let s = &states[i];
            for a in 0..3 {
                slot[a] = if i == self.me {
                    (s.position[a] - self.centre[a]) / self.half[a]
                } else {
                    (s.position[a] - own[a]) / self.units[i]
                };
            }
            let sign = if s.orientation[3] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                slot[3 + k] = sign * s.orientation[k];
            }
            for a in 0..3 {
                slot[7 + a] = s.angvel[a] / ANGVEL_SCALE;
                slot[10 + a] = s.linvel[a] / VELOCITY_SCALE;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_agent_comes_first_and_sees_the_others_relative_to_itself() {
        let uav = |x: f32, w: f32| UavState {
            position: [x, 0.0, 1.5],
            orientation: [0.0, 0.0, 0.0, w],
            linvel: [0.5, 0.0, 0.0],
            ..UavState::default()
        };
        let states = [uav(1.5, 1.0), uav(-1.5, -1.0)];
        let observer = Observer::new(1, [-3.0, -3.0, 0.0], [3.0, 3.0, 3.0], 480, &[0.02, 0.02]);
        let mut out = [0.0; 28];
        let mut states = states;
        states[1].hold = 0.25;
        states[1].episode_tick = 120;
        observer.observe(&states, &mut out);
        assert_eq!(out[26..], [0.25, 0.25], "the hold's progress, a quarter of the time limit");
        assert_eq!(out[0..3], [-0.5, 0.0, 0.0], "own position from the centre");
        assert_eq!(out[6], 1.0, "w made non-negative");
        assert_eq!(out[10], 0.5);
        assert_eq!(out[13..16], [150.0, 0.0, 0.0], "the other is 3 m away along +x, in 2 cm units");
    }

    #[test]
    fn teammates_read_in_their_own_unit_and_the_other_role_in_the_relative_unit() {
        let text = "[learner]\nrelative_unit_m = 0.02\nteammate_unit_m = 1.5\n\
                    [[team]]\nrole = \"pursuer\"\ncount = 2\n[[team]]\nrole = \"evader\"\n";
        let s = Scenario::parse(text, std::path::Path::new("units.toml")).unwrap();
        let at =
            |x: f32| UavState { position: [x, 0.0, 1.0], orientation: [0.0, 0.0, 0.0, 1.0], ..UavState::default() };
        let states = [at(0.0), at(3.0), at(0.1)];
        let mut out = vec![0.0; obs_dim(3) as usize];
        Observer::of_agent(&s, 0).observe(&states, &mut out);
        assert_eq!(out[13], 2.0, "the teammate 3 m away, in units of 1.5 m");
        assert!((out[26] - 5.0).abs() < 1e-5, "the evader 0.1 m away, in 2 cm units: {}", out[26]);
        let mut out = vec![0.0; obs_dim(3) as usize];
        Observer::of_agent(&s, 2).observe(&states, &mut out);
        assert!(
            (out[13] + 5.0).abs() < 1e-5 && (out[26] - 145.0).abs() < 1e-3,
            "the evader sees both pursuers in 2 cm units"
        );
    }
}
