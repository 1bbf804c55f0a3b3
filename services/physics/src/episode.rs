//! When an episode ends: capture (a pursuer within `capture_radius` of the evader for `hold_s`
//! without a break), timeout (`max_s`), crash (a collision of a class the scenario names) or out
//! of bounds, or the evader reaching its target area. Pure bookkeeping over the arena's state after each tick.

use boidspe_shared::messages::{EpisodeEnd, Outcome};
use boidspe_shared::scenario::{CollisionClass, Role, Scenario};

use crate::arena::Arena;
use crate::math::DVec3;

/// The scenario's episode rules in ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Rules {
    capture_radius: f64,
    hold_ticks: u32,
    max_ticks: u32,
    crash_on: [bool; 4],
    end_on_out_of_bounds: bool,
    control_dt: f64,
    /// The evader's target ball: centre, radius, and the ticks it must stay inside.
    evader_target: Option<(DVec3, f64, u32)>,
    pursuers: Vec<usize>,
    evader: usize,
}

impl Rules {
    pub fn new(s: &Scenario) -> Self {
        let hz = f64::from(s.physics.control_hz);
        let e = &s.episode;
        let class = |c| e.end_on_collision.contains(&c);
        let roles: Vec<Role> = s.uav_teams().map(|t| t.role).collect();
        Self {
            capture_radius: e.capture_radius,
            hold_ticks: (e.hold_s * hz).round() as u32,
            max_ticks: s.episode_max_ticks(),
            crash_on: [
                class(CollisionClass::Uav),
                class(CollisionClass::Floor),
                class(CollisionClass::Wall),
                class(CollisionClass::Obstacle),
            ],
            end_on_out_of_bounds: e.end_on_out_of_bounds,
            control_dt: 1.0 / hz,
            evader_target: e
                .evader_target
                .map(|t| (DVec3::from_array(t.center), t.radius, (t.dwell_s * hz).round() as u32)),
            pursuers: roles.iter().enumerate().filter(|(_, r)| **r == Role::Pursuer).map(|(i, _)| i).collect(),
            evader: roles.iter().position(|r| *r == Role::Evader).expect("a validated scenario has one evader"),
        }
    }
}

/// Consecutive ticks so far for which a condition held.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Streak(u32);

impl Streak {
    /// After a tick in which the condition did or did not hold.
    fn after(self, holds: bool) -> Self {
        if holds { Self(self.0 + 1) } else { Self(0) }
    }

    /// Whether it has lasted `ticks` ticks, and at least one.
    fn lasted(self, ticks: u32) -> bool {
        self.0 > 0 && self.0 >= ticks
    }
}

/// One arena's episode in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judge {
    /// A pursuer inside the capture radius.
    held: Streak,
    /// The evader inside its target ball.
    dwelt: Streak,
    min_distance: f64,
}

impl Default for Judge {
    fn default() -> Self {
        Self { held: Streak::default(), dwelt: Streak::default(), min_distance: f64::INFINITY }
    }
}

impl Judge {
    /// Looks at the arena after a tick; `Some` when the episode is over.
    pub fn observe(&mut self, rules: &Rules, arena: &Arena) -> Option<Outcome> {
        let evader = arena.uav_state(rules.evader).body.position;
        let closest = rules
            .pursuers
            .iter()
            .map(|&p| arena.uav_state(p).body.position.distance(evader))
            .fold(f64::INFINITY, f64::min);
        self.min_distance = self.min_distance.min(closest);
        self.held = self.held.after(closest <= rules.capture_radius);
        let reached = self.reached(rules, evader);
        let (counts, _) = arena.collisions();
        let by_class = [counts.uav_uav, counts.uav_floor, counts.uav_wall, counts.uav_obstacle];
        if self.held.lasted(rules.hold_ticks) {
            Some(Outcome::Capture)
        } else if reached {
            Some(Outcome::Reached)
        } else if by_class.iter().zip(rules.crash_on).any(|(n, on)| on && *n > 0) {
            Some(Outcome::Crash)
        } else if rules.end_on_out_of_bounds && arena.out_of_bounds() != 0 {
            Some(Outcome::OutOfBounds)
        } else if arena.tick() >= u64::from(rules.max_ticks) {
            Some(Outcome::Timeout)
        } else {
            None
        }
    }

    /// Whether the evader at `evader` after a tick has now been inside its target for the
    /// target's dwell (on entering, without one).
    fn reached(&mut self, rules: &Rules, evader: DVec3) -> bool {
        let Some((center, radius, dwell_ticks)) = rules.evader_target else { return false };
        self.dwelt = self.dwelt.after(evader.distance(center) <= radius);
        self.dwelt.lasted(dwell_ticks)
    }

    /// The capture hold's progress: ticks held over the ticks it needs (0 to 1).
    pub fn hold_progress(&self, rules: &Rules) -> f32 {
        if rules.hold_ticks == 0 { 0.0 } else { (self.held.0 as f32 / rules.hold_ticks as f32).min(1.0) }
    }

    /// The message for an episode that ended with `outcome`.
    pub fn summary(
        &self,
        rules: &Rules,
        arena: &Arena,
        arena_index: u32,
        episode: u32,
        outcome: Outcome,
        end_tick: u64,
    ) -> EpisodeEnd {
        let ticks = arena.tick() as u32;
        let (counts, touched) = arena.collisions();
        EpisodeEnd {
            arena: arena_index,
            episode,
            outcome: outcome as u32,
            end_tick,
            ticks,
            // Capture time: when the hold completed and the capture was declared.
            capture_s: if outcome == Outcome::Capture {
                (f64::from(ticks) * rules.control_dt) as f32
            } else {
                f32::NAN
            },
            min_distance: self.min_distance as f32,
            collisions: [counts.uav_uav, counts.uav_floor, counts.uav_wall, counts.uav_obstacle],
            last: 0,
            pursuer_return: 0.0,
            evader_return: 0.0,
            touched: touched.any,
            touched_faces: touched.faces,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(goal: &str) -> Rules {
        let text =
            format!("[episode]\nevader_target = {goal}\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n");
        Rules::new(&Scenario::parse(&text, std::path::Path::new("t.toml")).unwrap())
    }

    #[test]
    fn an_evader_target_with_a_dwell_is_reached_only_after_staying_inside_for_it() {
        let inside = DVec3::new(2.1, 0.0, 1.0);
        let outside = DVec3::new(1.0, 0.0, 1.0);
        let entering = rules("{ center = [2.0, 0.0, 1.0], radius = 0.3 }");
        assert!(Judge::default().reached(&entering, inside), "no dwell: reached on entering");
        assert!(!Judge::default().reached(&entering, outside));
        // 0.25 s at the default 48 Hz: 12 ticks.
        let dwelling = rules("{ center = [2.0, 0.0, 1.0], radius = 0.3, dwell_s = 0.25 }");
        let mut judge = Judge::default();
        assert!((0..11).all(|_| !judge.reached(&dwelling, inside)), "11 ticks inside are not enough");
        assert!(!judge.reached(&dwelling, outside), "leaving starts the dwell over");
        assert!((0..11).all(|_| !judge.reached(&dwelling, inside)));
        assert!(judge.reached(&dwelling, inside), "the 12th tick in a row");
    }
}
