//! Rewards, computed where the ground truth is (`[reward]` in the scenario; the paper's Sec. 3.6).
//!
//! One pursuer (Eq. 3): `r = k (d_{t−1} − d_t) − R·[d_t > D_f] + R_f·[d_t < D_n]` (a bracket is 1
//! where its condition holds), the evader −r.
//! Several (Eqs. 4–7, `[reward] pursuers = "team"`): pursuer i gets r_i + r_g with
//! r_i = Σ_{j≠i} k_1 r_1(d_ij) + k_2 r_2(d_ie), r_1(d) = −R_r if d ≤ x_1 else −a·d,
//! r_2(d) = β / (d + α), r_g = ρ / (d_ce + γ) (d_ce: the pursuers' centroid to the evader); the
//! evader gets minus the pursuers' mean (the paper names no evader reward for this case).
//! With `pursuers = "each"`, pursuer i gets Eq. 3 for its own distance d_ie, the evader minus
//! their mean.
//! Where the episode sets an evader target (self-play), the evader also gets
//! target_gain·(d^T_{t−1} − d^T_t) for closing on it, and +target_reward on reaching it (−it to
//! every pursuer).
//! On top, for both cases: hold_gain·(h_t − h_{t−1}) to every pursuer, h the capture hold's
//! progress (0 to 1; 0 at an episode's end by anything but a capture), −it to the evader; and
//! +capture_reward to every pursuer on a capture (−it to the evader), and
//! −crash_penalty to each UAV that touched something in the episode when a collision ends it (a
//! pursuer is not charged for the evader's crash into a wall, nor the other way round).

use boidspe_shared::messages::Outcome;
use boidspe_shared::scenario::{PursuersReward, Reward, Role, Scenario};

use crate::arena::Arena;
use crate::math::DVec3;

#[derive(Clone, Debug)]
pub struct Rewards {
    params: Reward,
    pursuers: Vec<usize>,
    evader: usize,
    /// Eq. 3's d_{t−1} of each pursuer, arena by arena (`pursuers.len()` per arena).
    last_distance: Vec<f64>,
    /// The evader's target centre, and the evader's last distance to it in each arena.
    target: Option<DVec3>,
    last_target_distance: Vec<f64>,
    /// The capture hold's progress after each arena's last tick.
    last_hold: Vec<f64>,
    /// Per arena: the episode's return so far, pursuers' mean and evader's.
    returns: Vec<[f64; 2]>,
    positions: Vec<DVec3>,
}

impl Rewards {
    pub fn new(s: &Scenario) -> Self {
        let roles: Vec<Role> = s.uav_teams().map(|t| t.role).collect();
        let arenas = s.arena.count as usize;
        let pursuers: Vec<usize> = (0..roles.len()).filter(|&i| roles[i] == Role::Pursuer).collect();
        Self {
            params: s.reward,
            last_distance: vec![0.0; arenas * pursuers.len()],
            pursuers,
            evader: roles.iter().position(|r| *r == Role::Evader).expect("a validated scenario has one evader"),
            target: s.episode.evader_target.map(|t| DVec3::from_array(t.center)),
            last_target_distance: vec![0.0; arenas],
            last_hold: vec![0.0; arenas],
            returns: vec![[0.0; 2]; arenas],
            positions: vec![DVec3::ZERO; roles.len()],
        }
    }

    fn load(&mut self, arena: &Arena) {
        for (i, p) in self.positions.iter_mut().enumerate() {
            *p = arena.uav_state(i).body.position;
        }
    }

    /// At an episode's first state.
    pub fn start(&mut self, index: usize, arena: &Arena) {
        self.load(arena);
        self.start_at(index);
    }

    fn start_at(&mut self, index: usize) {
        let n = self.pursuers.len();
        for (k, &i) in self.pursuers.iter().enumerate() {
            self.last_distance[index * n + k] = self.positions[i].distance(self.positions[self.evader]);
        }
        if let Some(target) = self.target {
            self.last_target_distance[index] = self.positions[self.evader].distance(target);
        }
        self.last_hold[index] = 0.0;
        self.returns[index] = [0.0; 2];
    }

    /// The episode's return so far: (pursuers' mean, evader).
    pub fn returns(&self, index: usize) -> [f32; 2] {
        self.returns[index].map(|r| r as f32)
    }

    /// Each UAV's reward for the tick just stepped into `out` (one per UAV of the arena), given
    /// how the episode ended with it, if it did, and the capture hold's progress after it.
    pub fn step(&mut self, index: usize, arena: &Arena, outcome: Option<Outcome>, hold: f32, out: &mut [f32]) {
        self.load(arena);
        self.step_at(index, outcome, hold, arena.collisions().1.any, out);
    }

    /// `touched`: bit i set when UAV i touched something in the episode.
    fn step_at(&mut self, index: usize, outcome: Option<Outcome>, hold: f32, touched: u64, out: &mut [f32]) {
        let p = &self.params;
        let evader = self.positions[self.evader];
        let n = self.pursuers.len();
        // Eq. 3 for pursuer k, at distance d.
        let mut alone = |k: usize, d: f64| {
            let last = std::mem::replace(&mut self.last_distance[index * n + k], d);
            p.distance_gain * (last - d) - if d > p.far_distance { p.far_penalty } else { 0.0 }
                + if d < p.near_distance { p.near_reward } else { 0.0 }
        };
        let spacing = |i: usize| -> f64 {
            let me = self.positions[i];
            self.pursuers
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| {
                    let d = me.distance(self.positions[j]);
                    if d <= p.repulsion_distance { -p.repulsion_penalty } else { -p.spread_gain * d }
                })
                .sum()
        };
        let team = n > 1 && p.pursuers == PursuersReward::Team;
        // Eq. 7's r_g, the same for every pursuer of a team.
        let global = if team {
            let centroid = self.pursuers.iter().map(|&j| self.positions[j]).sum::<DVec3>() / n as f64;
            p.global_rho / (centroid.distance(evader) + p.global_gamma)
        } else {
            0.0
        };
        let mut pursuer_sum = 0.0;
        for (k, &i) in self.pursuers.iter().enumerate() {
            let d = self.positions[i].distance(evader);
            let r = if team {
                p.local_k1 * spacing(i) + p.local_k2 * p.approach_beta / (d + p.approach_alpha) + global
            } else {
                alone(k, d)
            };
            out[i] = r as f32;
            pursuer_sum += r;
        }
        let pursuer_mean = pursuer_sum / self.pursuers.len() as f64;
        let mut evader_own = 0.0;
        if let Some(target) = self.target {
            let d = evader.distance(target);
            evader_own = p.target_gain * (self.last_target_distance[index] - d);
            self.last_target_distance[index] = d;
        }
        out[self.evader] = (evader_own - pursuer_mean) as f32;
        // The hold's potential is 0 once the episode ends without a capture (an end, not a
        // truncation, but for the timeout, whose last state the learner bootstraps from).
        let hold = match outcome {
            None | Some(Outcome::Capture) | Some(Outcome::Timeout) => f64::from(hold),
            Some(_) => 0.0,
        };
        let hold_shaping = p.hold_gain * (hold - self.last_hold[index]);
        self.last_hold[index] = hold;
        let pursuer_bonus = hold_shaping
            + match outcome {
                Some(Outcome::Capture) => p.capture_reward,
                Some(Outcome::Reached) => -p.target_reward,
                _ => 0.0,
            };
        let crash =
            |i: usize| if outcome == Some(Outcome::Crash) && touched & (1 << i) != 0 { -p.crash_penalty } else { 0.0 };
        let mut pursuer_crashes = 0.0;
        for &i in &self.pursuers {
            out[i] += (pursuer_bonus + crash(i)) as f32;
            pursuer_crashes += crash(i);
        }
        out[self.evader] += (crash(self.evader) - pursuer_bonus) as f32;
        let returns = &mut self.returns[index];
        returns[0] += pursuer_mean + pursuer_bonus + pursuer_crashes / self.pursuers.len() as f64;
        returns[1] += f64::from(out[self.evader]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn rewards(pursuers: u32) -> Rewards {
        let text = format!(
            "[reward]\ndistance_gain = 10.0\n[[team]]\nrole = \"pursuer\"\ncount = {pursuers}\n[[team]]\nrole = \"evader\"\n"
        );
        Rewards::new(&Scenario::parse(&text, Path::new("r.toml")).unwrap())
    }

    #[test]
    fn closing_in_pays_the_pursuer_and_costs_the_evader_as_eq_3_says() {
        let mut r = rewards(1);
        r.positions = vec![DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0)];
        r.start_at(0);
        r.positions[0] = DVec3::new(0.1, 0.0, 0.0);
        let mut out = [0.0; 2];
        r.step_at(0, None, 0.0, 0, &mut out);
        // k·(2.0 − 1.9) = 1.0; 1.9 m is neither beyond D_f (3 m) nor within D_n (0.2 m).
        assert!((out[0] - 1.0).abs() < 1e-5 && out[1] == -out[0], "{out:?}");
        r.positions[0] = DVec3::new(1.85, 0.0, 0.0);
        r.step_at(0, Some(Outcome::Capture), 1.0, 0, &mut out);
        // 10·(1.9 − 0.15) + R_f 0.1 + capture 10.
        assert!((out[0] - (17.5 + 0.1 + 10.0)).abs() < 1e-4, "{out:?}");
        assert!((r.returns(0)[0] - (1.0 + 27.6)).abs() < 1e-4);
    }

    #[test]
    fn a_hold_that_breaks_pays_nothing_and_a_completed_hold_keeps_its_gain() {
        let text = "[reward]\nhold_gain = 50.0\ndistance_gain = 0.0\nnear_reward = 0.0\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n";
        let mut r = Rewards::new(&Scenario::parse(text, Path::new("r.toml")).unwrap());
        r.positions = vec![DVec3::ZERO, DVec3::new(0.1, 0.0, 0.0)];
        r.start_at(0);
        let mut out = [0.0; 2];
        let mut paid = 0.0;
        for hold in [0.25, 0.5, 0.75, 0.0] {
            r.step_at(0, None, hold, 0, &mut out);
            paid += out[0];
            assert_eq!(out[1], -out[0]);
        }
        assert!(paid.abs() < 1e-5, "a broken hold charges back what it paid: {paid}");
        for hold in [0.5, 0.75] {
            r.step_at(0, None, hold, 0, &mut out);
        }
        // A crash during a hold ends its potential too.
        r.step_at(0, Some(Outcome::Crash), 0.75, 0, &mut out);
        assert!((out[0] + 37.5).abs() < 1e-4, "{out:?}");
        r.start_at(0);
        paid = 0.0;
        for (hold, outcome) in [(0.5, None), (1.0, Some(Outcome::Capture))] {
            r.step_at(0, outcome, hold, 0, &mut out);
            paid += out[0];
        }
        assert!((paid - (50.0 + 10.0)).abs() < 1e-4, "the hold's gain and the capture reward: {paid}");
    }

    #[test]
    fn many_pursuers_are_paid_for_spacing_approach_and_the_centroid() {
        let mut r = rewards(2);
        // Pursuers 1 m apart, each 1 m from the evader; centroid 0.866 m from it.
        r.positions = vec![DVec3::new(-0.5, 0.0, 0.0), DVec3::new(0.5, 0.0, 0.0), DVec3::new(0.0, 0.75f64.sqrt(), 0.0)];
        r.start_at(0);
        let mut out = [0.0; 3];
        r.step_at(0, None, 0.0, 0, &mut out);
        let expected = -0.01 * 1.0 + 0.1 / (1.0 + 0.1) + 0.1 / (0.75f64.sqrt() + 0.1);
        assert!((f64::from(out[0]) - expected).abs() < 1e-5 && out[0] == out[1], "{out:?} vs {expected}");
        assert_eq!(out[2], -out[0]);
        // Closer than x_1: the repulsion penalty instead.
        r.positions[1] = DVec3::new(-0.4, 0.0, 0.0);
        r.step_at(0, Some(Outcome::Crash), 0.0, 0b011, &mut out);
        assert!(out[0] < -10.5 && out[1] < -10.5, "the crash costs the pursuers that touched: {out:?}");
        assert!(out[2] > -1.0, "and not the evader, which touched nothing: {out:?}");
        r.step_at(0, Some(Outcome::Crash), 0.0, 0b100, &mut out);
        assert!(out[0] > -1.0 && out[1] > -1.0 && out[2] < -9.0, "the evader's crash is its own: {out:?}");
    }

    #[test]
    fn each_pursuer_is_paid_eq_3_for_its_own_distance_as_if_alone() {
        let text =
            "[reward]\npursuers = \"each\"\n[[team]]\nrole = \"pursuer\"\ncount = 2\n[[team]]\nrole = \"evader\"\n";
        let mut r = Rewards::new(&Scenario::parse(text, Path::new("r.toml")).unwrap());
        // Pursuers 2 m and 1 m from the evader.
        r.positions = vec![DVec3::new(-2.0, 0.0, 0.0), DVec3::new(-1.0, 0.0, 0.0), DVec3::ZERO];
        r.start_at(0);
        // The first closes 0.1 m, the second loses 0.05 m.
        r.positions[0].x = -1.9;
        r.positions[1].x = -1.05;
        let mut out = [0.0; 3];
        r.step_at(0, None, 0.0, 0, &mut out);
        let (first, second) = (10.0 * 0.1, -10.0 * 0.05);
        assert!((f64::from(out[0]) - first).abs() < 1e-5, "{out:?} vs {first}");
        assert!((f64::from(out[1]) - second).abs() < 1e-5, "{out:?} vs {second}");
        assert!((f64::from(out[2]) + (first + second) / 2.0).abs() < 1e-5, "{out:?}");
        // Within D_n of the evader and staying put: R_f alone, no level for being near (Eqs. 5
        // and 7 would pay about 0.9 a tick here), and nothing for the pursuers' spacing.
        r.positions[1].x = -0.1;
        r.step_at(0, None, 0.0, 0, &mut out);
        r.step_at(0, None, 0.0, 0, &mut out);
        assert!((out[1] - 0.1).abs() < 1e-6 && out[0] == 0.0, "{out:?}");
    }

    #[test]
    fn an_evader_target_pays_the_evader_for_closing_on_it_and_for_reaching_it() {
        let text = "[episode]\nevader_target = { center = [2.0, 0.0, 1.0], radius = 0.3 }\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n";
        let mut r = Rewards::new(&Scenario::parse(text, Path::new("r.toml")).unwrap());
        r.positions = vec![DVec3::new(-1.0, 0.0, 1.0), DVec3::new(0.0, 0.0, 1.0)];
        r.start_at(0);
        r.positions[1] = DVec3::new(0.1, 0.0, 1.0);
        let mut out = [0.0; 2];
        r.step_at(0, None, 0.0, 0, &mut out);
        // The pursuer lost 0.1 m (−1.0 at k = 10); the evader gets that plus 10·0.1 for the target.
        assert!((out[0] + 1.0).abs() < 1e-5 && (out[1] - 2.0).abs() < 1e-5, "{out:?}");
        r.positions[1] = DVec3::new(1.8, 0.0, 1.0);
        r.step_at(0, Some(Outcome::Reached), 0.0, 0, &mut out);
        assert!((out[1] - (17.0 + 17.0 + 10.0)).abs() < 1e-4 && (out[0] - (-17.0 - 10.0)).abs() < 1e-4, "{out:?}");
    }
}
