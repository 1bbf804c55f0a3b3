//! Scripted brains: each turns an arena's frame into one agent's velocity action
//! [d_x, d_y, d_z, v_m] (a direction and a speed fraction; physics scales by the team's `max_speed`).
//!
//! - hover: zero velocity;
//! - linear: uniform linear motion at the initial velocity (heading and speed as the episode
//!   drew them; from rest, it stays put), reflected off the arena's faces so that it does not fly
//!   into them;
//! - random: a seeded direction, uniform on the sphere, drawn every `random_change_s`, reflected
//!   likewise;
//! - pure pursuit: straight at the nearest UAV of the other side, full speed;
//! - potential field: away from every UAV of the other side (∝ 1/distance) and from each of the six
//!   faces (∝ 1/distance), normalised to full speed; no detection radius.

use boidspe_shared::messages::UavState;
use boidspe_shared::rng::{self, Stream};
use boidspe_shared::scenario::{Brain, Role, Scenario, turned_from_faces};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Distance from a face at which linear and random motion turn back (m).
pub const REFLECT_MARGIN: f64 = 0.3;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn pos(s: &UavState) -> V3 {
    s.position.map(f64::from)
}

/// A direction at full speed, or hover for a zero direction.
fn full_speed(dir: V3) -> [f32; 4] {
    let n = norm(dir);
    if n > 1e-12 && n.is_finite() {
        [(dir[0] / n) as f32, (dir[1] / n) as f32, (dir[2] / n) as f32, 1.0]
    } else {
        [0.0; 4]
    }
}

/// What a brain knows of its arena, fixed for the run.
#[derive(Clone, Debug)]
pub struct ArenaView {
    pub bounds_min: V3,
    pub bounds_max: V3,
    pub roles: Vec<Role>,
    pub control_hz: f64,
}

impl ArenaView {
    pub fn new(s: &Scenario) -> Self {
        Self {
            bounds_min: s.arena.bounds_min,
            bounds_max: s.arena.bounds_max,
            roles: s.uav_teams().map(|t| t.role).collect(),
            control_hz: f64::from(s.physics.control_hz),
        }
    }

    /// Indices of the UAVs on the other side from `me`.
    fn opponents(&self, me: usize) -> impl Iterator<Item = usize> + '_ {
        let mine = self.roles[me];
        self.roles.iter().enumerate().filter(move |(_, r)| **r != mine).map(|(i, _)| i)
    }

    /// `dir` with each component that points into a face closer than the margin turned back.
    fn reflect(&self, at: V3, dir: V3) -> V3 {
        turned_from_faces(at, dir, self.bounds_min, self.bounds_max, REFLECT_MARGIN)
    }
}

/// The scripted brains: every [`Brain`] but the learned actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Script {
    Hover,
    Linear,
    Random,
    PurePursuit,
    PotentialField,
}

impl Script {
    fn of(brain: Brain) -> Option<Self> {
        match brain {
            Brain::Hover => Some(Self::Hover),
            Brain::Linear => Some(Self::Linear),
            Brain::Random => Some(Self::Random),
            Brain::PurePursuit => Some(Self::PurePursuit),
            Brain::PotentialField => Some(Self::PotentialField),
            Brain::Actor | Brain::External => None,
        }
    }
}

/// One agent's scripted brain in one arena, with its per-episode state.
#[derive(Clone, Debug)]
pub struct AgentBrain {
    kind: Script,
    seed: u64,
    agent: u32,
    arena: u32,
    change_ticks: u32,
    /// Episode whose state this holds (`u32::MAX` before the first frame).
    episode: u32,
    dir: V3,
    /// Speed fraction of the linear brain: the initial speed over the team's maximum.
    speed: f32,
    max_speed: f64,
    rng: ChaCha8Rng,
}

impl AgentBrain {
    /// Agent `agent`'s brain in arena `arena`; `None` when the agent's brain is an actor.
    pub fn new(s: &Scenario, agent: u32, arena: u32) -> Option<Self> {
        let team = s.uav_teams().nth(agent as usize).expect("agent index within the arena's UAVs");
        Some(Self {
            kind: Script::of(team.brain)?,
            seed: s.seed,
            agent,
            arena,
            change_ticks: ((team.random_change_s * f64::from(s.physics.control_hz)).round() as u32).max(1),
            episode: u32::MAX,
            dir: [0.0; 3],
            speed: 1.0,
            max_speed: team.max_speed,
            rng: rng::stream(s.seed, Stream::Brain, rng::brain_index(agent, arena), 0),
        })
    }

    fn random_direction(&mut self) -> V3 {
        let g: V3 = std::array::from_fn(|_| StandardNormal.sample(&mut self.rng));
        let n = norm(g);
        if n > 0.0 { g.map(|c| c / n) } else { [1.0, 0.0, 0.0] }
    }

    fn start_episode(&mut self, me: &UavState, episode: u32) {
        self.episode = episode;
        self.rng = rng::stream(self.seed, Stream::Brain, rng::brain_index(self.agent, self.arena), u64::from(episode));
        self.dir = match self.kind {
            Script::Linear => {
                // The initial velocity: its heading, and its speed as a fraction of the maximum.
                let v = me.linvel.map(f64::from);
                self.speed = if self.max_speed > 0.0 { (norm(v) / self.max_speed).min(1.0) as f32 } else { 0.0 };
                v
            }
            Script::Random => self.random_direction(),
            _ => [0.0; 3],
        };
    }

    /// The action for this tick; `states` are the arena's UAVs, `me` this agent's index.
    pub fn act(&mut self, view: &ArenaView, me: usize, states: &[UavState]) -> [f32; 4] {
        let own = &states[me];
        if own.episode != self.episode {
            self.start_episode(own, own.episode);
        }
        let at = pos(own);
        match self.kind {
            Script::Hover => [0.0; 4],
            Script::Linear => {
                self.dir = view.reflect(at, self.dir);
                let [x, y, z, _] = full_speed(self.dir);
                [x, y, z, self.speed]
            }
            Script::Random => {
                if own.episode_tick > 0 && own.episode_tick.is_multiple_of(self.change_ticks) {
                    self.dir = self.random_direction();
                }
                self.dir = view.reflect(at, self.dir);
                full_speed(self.dir)
            }
            Script::PurePursuit => {
                let target = view
                    .opponents(me)
                    .map(|o| pos(&states[o]))
                    .min_by(|a, b| norm(sub(*a, at)).total_cmp(&norm(sub(*b, at))));
                target.map_or([0.0; 4], |t| full_speed(sub(t, at)))
            }
            Script::PotentialField => {
                let mut force = [0.0; 3];
                for o in view.opponents(me) {
                    let away = sub(at, pos(&states[o]));
                    let d = norm(away).max(1e-3);
                    // Unit vector away, magnitude 1/d.
                    for (f, a) in force.iter_mut().zip(away) {
                        *f += a / (d * d);
                    }
                }
                for axis in 0..3 {
                    force[axis] += 1.0 / (at[axis] - view.bounds_min[axis]).max(1e-3);
                    force[axis] -= 1.0 / (view.bounds_max[axis] - at[axis]).max(1e-3);
                }
                full_speed(force)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(pursuer: &str, evader: &str) -> Scenario {
        let text = format!(
            "seed = 5\n[[team]]\nrole = \"pursuer\"\nbrain = \"{pursuer}\"\n[[team]]\nrole = \"evader\"\nbrain = \"{evader}\"\n"
        );
        Scenario::parse(&text, Path::new("t.toml")).unwrap()
    }

    fn at(x: f32, y: f32, z: f32) -> UavState {
        UavState { position: [x, y, z], orientation: [0.0, 0.0, 0.0, 1.0], ..UavState::default() }
    }

    #[test]
    fn pure_pursuit_heads_for_the_evader_and_the_field_pushes_it_away() {
        let s = scenario("pure-pursuit", "potential-field");
        let view = ArenaView::new(&s);
        let states = [at(0.0, 0.0, 1.5), at(1.0, 0.0, 1.5)];
        let chase = AgentBrain::new(&s, 0, 0).unwrap().act(&view, 0, &states);
        assert_eq!(chase, [1.0, 0.0, 0.0, 1.0]);
        let flee = AgentBrain::new(&s, 1, 0).unwrap().act(&view, 1, &states);
        assert!(flee[0] > 0.9 && flee[3] == 1.0, "{flee:?}");
    }

    #[test]
    fn the_field_pushes_off_a_close_wall_even_toward_the_pursuer() {
        let s = scenario("pure-pursuit", "potential-field");
        let view = ArenaView::new(&s);
        // Evader 5 cm from the +x wall, pursuer 2 m away on the −x side.
        let flee = AgentBrain::new(&s, 1, 0).unwrap().act(&view, 1, &[at(0.95, 0.0, 1.5), at(2.95, 0.0, 1.5)]);
        assert!(flee[0] < -0.9, "{flee:?}");
    }

    #[test]
    fn linear_motion_keeps_its_heading_and_turns_back_at_a_face() {
        let s = scenario("hover", "linear");
        let view = ArenaView::new(&s);
        let mut brain = AgentBrain::new(&s, 1, 0).unwrap();
        let mut me = at(0.0, 0.0, 1.5);
        me.linvel = [0.25, 0.0, 0.0];
        // The initial speed, 0.25 m/s of the team's 0.5 m/s.
        assert_eq!(brain.act(&view, 1, &[at(-2.0, 0.0, 1.0), me]), [1.0, 0.0, 0.0, 0.5]);
        me.position = [2.8, 0.0, 1.5];
        me.episode_tick = 50;
        assert_eq!(brain.act(&view, 1, &[at(-2.0, 0.0, 1.0), me]), [-1.0, 0.0, 0.0, 0.5]);
    }

    #[test]
    fn random_motion_is_seeded_per_episode_and_changes_on_schedule() {
        let s = scenario("hover", "random");
        let view = ArenaView::new(&s);
        let mut me = at(0.0, 0.0, 1.5);
        let act = |brain: &mut AgentBrain, me: &UavState| brain.act(&view, 1, &[at(-2.0, 0.0, 1.0), *me]);
        let (mut a, mut b) = (AgentBrain::new(&s, 1, 0).unwrap(), AgentBrain::new(&s, 1, 0).unwrap());
        let first = act(&mut a, &me);
        assert_eq!(first, act(&mut b, &me));
        me.episode_tick = 47;
        assert_eq!(act(&mut a, &me), first);
        me.episode_tick = 48;
        assert_ne!(act(&mut a, &me), first);
        me.episode = 1;
        me.episode_tick = 0;
        assert_ne!(act(&mut b, &me), first, "a new episode draws anew");
    }
}
