//! The learned brain of one agent across every arena: its observation (`boidspe_shared::
//! observation`), the actor's flat f32 forward pass, exploration while its team learns, and the
//! transitions (o, a, r, o', terminated, truncated) it hands the learner.
//!
//! The actor's outputs mean what `[learner] action` says; [`LearnedBrain::act`] turns them into
//! the paper's four numbers, which is all the controller and physics ever see, and the
//! transitions carry the outputs themselves, which is what the critic is trained on.
//!
//! Inference is the plain forward pass of `boidspe_shared::actor`, not burn: it is faster for one
//! observation (`benches/run.sh` measures both) and it keeps burn out of this process.

use boidspe_shared::action::{cap_outputs, flown_action};
use boidspe_shared::actor::{ActorLayout, FlatActor, WeightsError, WeightsFileError, read_weights_file};
use boidspe_shared::exploration::{Explorer, MAX_ACTION_DIM};
use boidspe_shared::messages::{UavState, transition_row_len, truncated};
use boidspe_shared::observation::Observer;
use boidspe_shared::resume::ResumePoint;
use boidspe_shared::rng::{self, Stream};
use boidspe_shared::scenario::{ActionSpace, Scenario};
use rand_chacha::ChaCha8Rng;

/// Floats in one transition row of this layout.
pub fn row_len(layout: &ActorLayout) -> usize {
    transition_row_len(layout.obs_dim as usize, layout.action_dim as usize)
}

#[derive(Clone, Debug)]
pub struct LearnedBrain {
    actor: FlatActor,
    observer: Observer,
    obs_dim: usize,
    action_dim: usize,
    action_space: ActionSpace,
    learn: bool,
    /// Ticks of warm-up actions before the actor takes over (learning only).
    warmup_ticks: u64,
    /// Ticks each decision is held for (`[learner] action_repeat`).
    repeat: u32,
    /// Per arena: its exploration and its random stream.
    explorers: Vec<Explorer>,
    noise: Vec<ChaCha8Rng>,
    /// Per arena: this tick's observation; the observation of the decision being held, its actor
    /// outputs and the paper's action they fly; whether one is held, for how many ticks so far,
    /// and the rewards it has earned.
    current: Vec<f32>,
    previous: Vec<f32>,
    previous_action: Vec<[f32; MAX_ACTION_DIM]>,
    flown: Vec<[f32; 4]>,
    has_previous: Vec<bool>,
    held_for: Vec<u32>,
    earned: Vec<f32>,
    /// Version of the weights in use; `None` before the first arrive (or a file loads).
    pub version: Option<u64>,
}

impl LearnedBrain {
    /// Agent `agent`'s actor in the arenas of a pipeline (global arenas `first_arena ..`) in the
    /// run segment that `resume` starts (see `boidspe_shared::resume`); loads the team's weights
    /// file when it names one.
    pub fn new(s: &Scenario, agent: u32, first_arena: u32, resume: &ResumePoint) -> Result<Self, WeightsFileError> {
        let team = s.uav_teams().nth(agent as usize).expect("agent index within the arena's UAVs");
        let layout = ActorLayout::of_scenario(s);
        let arenas = s.arena.count as usize;
        let obs_dim = layout.obs_dim as usize;
        let mut actor = FlatActor::zeros(layout);
        let mut version = None;
        if let Some(path) = &team.weights {
            let (hash, weights) = read_weights_file(path)?;
            actor.load(hash, &weights).map_err(|source| WeightsFileError::Refused { path: path.clone(), source })?;
            version = Some(0);
        }
        let l = &s.learner;
        Ok(Self {
            actor,
            observer: Observer::of_agent(s, agent as usize),
            obs_dim,
            action_dim: layout.action_dim as usize,
            action_space: l.action,
            learn: team.learn,
            // The warm-up counts the steps of the earlier segments too, and of every pipeline: all
            // feed the one learner.
            // A warm-up step is a decision: `action_repeat` ticks.
            warmup_ticks: (u64::from(l.warmup_steps) * u64::from(l.action_repeat))
                .saturating_sub(resume.steps_done)
                .div_ceil(u64::from(s.total_arenas())),
            repeat: l.action_repeat,
            // The explorers step once a decision.
            explorers: vec![Explorer::new(l, s.physics.control_hz as f64 / f64::from(l.action_repeat)); arenas],
            // Each segment draws its own noise, not the first segment's again.
            noise: (0..arenas)
                .map(|a| {
                    rng::stream(
                        s.seed,
                        Stream::Exploration,
                        rng::brain_index(agent, first_arena + a as u32),
                        u64::from(resume.segment),
                    )
                })
                .collect(),
            current: vec![0.0; arenas * obs_dim],
            previous: vec![0.0; arenas * obs_dim],
            previous_action: vec![[0.0; MAX_ACTION_DIM]; arenas],
            flown: vec![[0.0; 4]; arenas],
            has_previous: vec![false; arenas],
            held_for: vec![0; arenas],
            earned: vec![0.0; arenas],
            version,
        })
    }

    pub fn layout(&self) -> &ActorLayout {
        self.actor.layout()
    }

    pub fn learns(&self) -> bool {
        self.learn
    }

    /// Takes weights `version` (returns whether it did). A version older than the one held is
    /// ignored: the topic's history can hand a late subscriber version 0 after version 1, which
    /// once put a self-play run's policy back to 0 and hung the tick that needed 1. A blob of
    /// another layout or with a non-finite weight is refused and the old weights stay; its version
    /// counts as arrived all the same, since the tick waits for it and no later blob would come.
    pub fn load_weights(&mut self, version: u64, hash: u64, weights: &[f32]) -> Result<bool, WeightsError> {
        if self.version.is_some_and(|held| version < held) {
            return Ok(false);
        }
        self.version = Some(version);
        self.actor.load(hash, weights).map(|()| true)
    }

    /// Observes arena `arena` (`me` this agent's UAV in `states`) and, when the decision it holds
    /// is complete (held for `action_repeat` ticks, or its episode ended), writes its transition
    /// into `row` and returns true: r is the sum of the rewards of the ticks it was held.
    /// `final_states` are the states the arena's episode ended in when the frame says it ended
    /// (o' of its last transition; `states` are then the next episode's first).
    pub fn observe(
        &mut self,
        arena: usize,
        states: &[UavState],
        final_states: Option<&[UavState]>,
        me: usize,
        row: &mut [f32],
    ) -> bool {
        let (d, ad) = (self.obs_dim, self.action_dim);
        let obs = &mut self.current[arena * d..(arena + 1) * d];
        self.observer.observe(states, obs);
        if states[me].episode_tick == 0 {
            self.explorers[arena].reset();
        }
        if !self.has_previous[arena] {
            return false;
        }
        self.earned[arena] += states[me].reward;
        self.held_for[arena] += 1;
        let ended = states[me].ended;
        if ended == 0 && self.held_for[arena] < self.repeat {
            return false;
        }
        self.has_previous[arena] = false;
        let (o, rest) = row.split_at_mut(d);
        let (a, rest) = rest.split_at_mut(ad);
        let (r, rest) = rest.split_at_mut(1);
        let (o2, ends) = rest.split_at_mut(d);
        o.copy_from_slice(&self.previous[arena * d..(arena + 1) * d]);
        a.copy_from_slice(&self.previous_action[arena][..ad]);
        r[0] = self.earned[arena];
        match final_states {
            Some(last) if ended != 0 => self.observer.observe(last, o2),
            _ => o2.copy_from_slice(obs),
        }
        let cut_off = truncated(ended);
        ends[0] = if ended != 0 && !cut_off { 1.0 } else { 0.0 };
        ends[1] = if cut_off { 1.0 } else { 0.0 };
        true
    }

    /// The paper's action for arena `arena` at run tick `tick`: the decision held, or a new one
    /// from its last observation.
    pub fn act(&mut self, arena: usize, tick: u64) -> [f32; 4] {
        if self.has_previous[arena] {
            return self.flown[arena];
        }
        let (d, ad) = (self.obs_dim, self.action_dim);
        let obs = &self.current[arena * d..(arena + 1) * d];
        let mut output = [0.0; MAX_ACTION_DIM];
        let action = &mut output[..ad];
        let rng = &mut self.noise[arena];
        if self.learn && tick < self.warmup_ticks {
            self.explorers[arena].warm_up(rng, action);
        } else {
            self.actor.act(obs, action);
            if self.learn {
                self.explorers[arena].perturb(rng, action);
            }
        }
        cap_outputs(self.action_space, action);
        self.previous[arena * d..(arena + 1) * d].copy_from_slice(obs);
        self.previous_action[arena] = output;
        self.has_previous[arena] = true;
        self.held_for[arena] = 0;
        self.earned[arena] = 0.0;
        self.flown[arena] = flown_action(self.action_space, &output[..ad]);
        self.flown[arena]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use boidspe_shared::action::action_velocity;
    use boidspe_shared::messages::Outcome;
    use boidspe_shared::scenario::ActionSpace;
    use std::path::Path;

    fn brain_of(learner: &str, resume: &ResumePoint) -> LearnedBrain {
        let text = format!(
            "[learner]\nhidden = [8, 8]\n{learner}\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\n"
        );
        LearnedBrain::new(&Scenario::parse(&text, Path::new("l.toml")).unwrap(), 0, 0, resume).unwrap()
    }

    fn brain_at(resume: &ResumePoint) -> LearnedBrain {
        brain_of("warmup_steps = 100\nexploration_sigma = 0.01\naction_repeat = 1", resume)
    }

    fn brain() -> LearnedBrain {
        brain_at(&ResumePoint::fresh(1))
    }

    fn zero_weights(b: &mut LearnedBrain) {
        let layout = *b.layout();
        b.load_weights(0, layout.hash(), &vec![0.0; layout.param_count()]).unwrap();
    }

    /// The speed (in units of the maximum) an action flies.
    fn speed(action: [f32; 4]) -> f64 {
        action_velocity(action).length()
    }

    fn uav(x: f32) -> UavState {
        UavState { position: [x, 0.0, 1.0], orientation: [0.0, 0.0, 0.0, 1.0], ..UavState::default() }
    }

    /// Tick `tick` of arena 0 in an episode that goes on: a frame observed, then the action;
    /// returns the action and whether a transition completed (into `row`).
    fn step(b: &mut LearnedBrain, tick: u64, reward: f32, row: &mut [f32]) -> ([f32; 4], bool) {
        let mut frame = [uav(0.01 * tick as f32), uav(1.0)];
        frame[0].episode_tick = tick as u32;
        frame[0].reward = reward;
        let done = b.observe(0, &frame, None, 0, row);
        (b.act(0, tick), done)
    }

    #[test]
    fn the_warm_up_counts_the_steps_of_earlier_segments() {
        let fastest = |resume: &ResumePoint| {
            let mut b = brain_at(resume);
            zero_weights(&mut b);
            let mut row = vec![0.0; row_len(b.layout())];
            (0..50).map(|tick| speed(step(&mut b, tick, 0.0, &mut row).0)).fold(0.0, f64::max)
        };
        // Random actions during the warm-up; the zero actor and σ = 0.01 noise after it.
        assert!(fastest(&ResumePoint::fresh(1)) > 0.5);
        let past = ResumePoint { segment: 1, arena_episodes: vec![3], steps_done: 100 };
        assert!(fastest(&past) < 0.1, "a segment after 100 steps has no warm-up left");
        let partway = ResumePoint { segment: 1, arena_episodes: vec![1], steps_done: 60 };
        assert_eq!(brain_at(&partway).warmup_ticks, 40, "60 of 100 warm-up steps done, one arena");
        let repeated = brain_of("warmup_steps = 100\naction_repeat = 4", &partway);
        assert_eq!(repeated.warmup_ticks, 340, "100 warm-up decisions of 4 ticks, 60 ticks done");
    }

    #[test]
    fn the_warm_up_holds_each_random_velocity_for_half_a_second_to_a_second() {
        let mut b = brain_of("warmup_steps = 1000\naction_repeat = 1", &ResumePoint::fresh(1));
        let mut row = vec![0.0; row_len(b.layout())];
        let actions: Vec<[f32; 4]> = (0..1000).map(|tick| step(&mut b, tick, 0.0, &mut row).0).collect();
        let mut runs = vec![1u32];
        for pair in actions.windows(2) {
            if pair[0] == pair[1] {
                *runs.last_mut().unwrap() += 1;
            } else {
                runs.push(1);
            }
        }
        // Every complete hold lasts 24–48 ticks at 48 Hz (the last one is cut off by the end).
        let complete = &runs[..runs.len() - 1];
        assert!(complete.len() >= 15, "{runs:?}");
        assert!(complete.iter().all(|r| (24..=48).contains(r)), "{runs:?}");
        assert!(actions.iter().map(|a| speed(*a)).fold(0.0, f64::max) > 0.9, "full speed is among them");
    }

    #[test]
    fn a_decision_is_held_for_the_repeat_and_its_transition_sums_the_rewards() {
        let mut b = brain_of("warmup_steps = 0\nexploration_sigma = 0.3\naction_repeat = 4", &ResumePoint::fresh(1));
        zero_weights(&mut b);
        let layout = *b.layout();
        let d = layout.obs_dim as usize;
        let mut row = vec![0.0; row_len(&layout)];
        let mut actions = Vec::new();
        let mut completed = Vec::new();
        for tick in 0..13 {
            let (action, done) = step(&mut b, tick, 1.0 + tick as f32, &mut row);
            actions.push(action);
            if done {
                completed.push((tick, row[d + 3], row[0]));
            }
        }
        assert!(actions[0..4].iter().all(|a| *a == actions[0]) && actions[4] != actions[0], "{actions:?}");
        assert!(actions[4..8].iter().all(|a| *a == actions[4]));
        // Decisions at ticks 0, 4, 8; the first completes at tick 4 with the rewards of ticks 1–4.
        let first = completed[0];
        assert_eq!((first.0, first.1), (4, 2.0 + 3.0 + 4.0 + 5.0), "{completed:?}");
        assert_eq!(completed.iter().map(|c| c.0).collect::<Vec<_>>(), [4, 8, 12]);
        assert!((completed[1].2 - 0.04 / 3.0).abs() < 1e-6, "o: the observation of the decision at tick 4");
    }

    #[test]
    fn weights_of_another_layout_or_with_a_nan_are_refused_and_the_old_ones_stay() {
        let mut b = brain();
        let layout = *b.layout();
        let good = vec![0.01; layout.param_count()];
        b.load_weights(1, layout.hash(), &good).unwrap();
        let other = ActorLayout { hidden: [8, 9], ..layout };
        assert!(matches!(b.load_weights(2, other.hash(), &good), Err(WeightsError::Layout { .. })));
        let mut bad = good.clone();
        bad[3] = f32::NAN;
        assert!(matches!(b.load_weights(3, layout.hash(), &bad), Err(WeightsError::NonFinite { index: 3, .. })));
        assert_eq!(b.actor.weights(), &good[..], "the refused blobs were not taken");
        assert_eq!(b.version, Some(3), "but their versions arrived: the tick goes on with the old weights");
        assert!(
            matches!(b.load_weights(2, layout.hash(), &vec![0.02; layout.param_count()]), Ok(false)),
            "an older version is ignored"
        );
        assert_eq!((b.version, b.actor.weights()), (Some(3), &good[..]));
    }

    #[test]
    fn a_transition_carries_the_previous_observation_and_action_and_the_frame_s_reward() {
        let mut b = brain();
        zero_weights(&mut b);
        let layout = *b.layout();
        assert_eq!(layout.action_dim, 3, "the velocity action by default");
        let mut row = vec![0.0; row_len(&layout)];
        assert!(!b.observe(0, &[uav(0.0), uav(1.0)], None, 0, &mut row), "no previous step at the start");
        let action = b.act(0, u64::MAX);
        let mut next = [uav(0.3), uav(1.0)];
        next[0].reward = 2.5;
        next[0].episode_tick = 1;
        assert!(b.observe(0, &next, None, 0, &mut row));
        let d = layout.obs_dim as usize;
        assert_eq!(row[0], 0.0, "o: own x from the centre");
        assert_eq!(flown_action(ActionSpace::Velocity, &row[d..d + 3]), action, "a: the actor's outputs that flew it");
        assert_eq!(row[d + 3], 2.5);
        assert!((row[d + 4] - 0.1).abs() < 1e-6, "o': 0.3 m / 3 m");
        assert_eq!(row[2 * d + 4..], [0.0, 0.0], "neither terminated nor truncated");
    }

    #[test]
    fn an_episode_s_last_transition_ends_in_its_final_state_and_says_how_it_ended() {
        let d = brain().layout().obs_dim as usize;
        for (outcome, ends) in
            [(Outcome::Timeout, [0.0, 1.0]), (Outcome::Capture, [1.0, 0.0]), (Outcome::Crash, [1.0, 0.0])]
        {
            // With a repeat of 4 too: the episode's end completes the decision early.
            for repeat in [1, 4] {
                let mut b = brain_of(&format!("warmup_steps = 0\naction_repeat = {repeat}"), &ResumePoint::fresh(1));
                zero_weights(&mut b);
                let mut row = vec![0.0; row_len(b.layout())];
                b.observe(0, &[uav(0.0), uav(1.0)], None, 0, &mut row);
                b.act(0, 0);
                // The frame holds the next episode's first state; the episode ended at x = 0.6.
                let mut next = [uav(-1.5), uav(1.0)];
                next[0].ended = outcome as u32;
                assert!(b.observe(0, &next, Some(&[uav(0.6), uav(1.0)]), 0, &mut row));
                assert!(
                    (row[d + 4] - 0.2).abs() < 1e-6,
                    "o' is the final state, not the next episode's: {}",
                    row[d + 4]
                );
                assert_eq!(row[2 * d + 4..], ends, "{outcome:?}");
                b.act(0, 1);
                next[0].ended = 0;
                next[0].episode_tick = 1;
                for _ in 0..repeat {
                    b.observe(0, &next, None, 0, &mut row);
                }
                assert!((row[0] + 0.5).abs() < 1e-6, "the next transition starts from the new episode's first state");
            }
        }
    }
}
