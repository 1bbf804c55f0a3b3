//! The scenario file: TOML parsed into a raw form that remembers where every value stood, then
//! validated into typed values. Every failure is one [`ScenarioError`] naming the file, the line
//! and the key.
//!
//! The sections and their defaults are documented in `scenarios/README.md`.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml::Spanned;

/// What is wrong with a scenario file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file cannot be read.
    Io,
    /// The file has no settings at all.
    Empty,
    /// Not valid TOML.
    Syntax,
    /// A key the scenario format does not have.
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A value of the wrong type (a string for a number, …).
    WrongType,
    /// A value outside its allowed range or set of names.
    OutOfRange,
    /// Values that contradict each other (rates that do not divide, counts that do not add up).
    Inconsistent,
}

/// One failure, located in the file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    pub file: PathBuf,
    /// 1-based; 0 when the failure has no place in the file (unreadable, empty).
    pub line: usize,
    /// Dotted key, e.g. `physics.control_hz` or `team[1].max_speed`.
    pub key: String,
    pub kind: ErrorKind,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Which side a team plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    Pursuer,
    Evader,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Pursuer => "pursuer",
            Role::Evader => "evader",
        }
    }

    /// 0 for pursuers, 1 for the evader (a per-role topic's instance).
    pub fn index(self) -> u32 {
        match self {
            Role::Pursuer => 0,
            Role::Evader => 1,
        }
    }
}

/// How a team's commands drive the rotors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Control {
    /// The paper's velocity action [v_x, v_y, v_z, v_m] through the DSLPID cascade.
    Velocity,
    /// Four rotor speeds in RPM.
    RotorSpeed,
}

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

/// s: how far a flown cf2x's horizontal velocity lags a velocity command through the DSLPID
/// cascade, as a first-order lag: the velocity loop's time constant m / D, 0.027 kg over the
/// loop's gain D = 0.2 N·s/m along x and y (`flight-model.md`). The attitude loop and its dead
/// time add a little: the flown step response's first moment ∫(1 − v/v_final) dt is 0.15–0.17 s
/// (`services/physics/tests/flight.rs`). `scripts/controller-sweep.sh` sets the striker's lag to
/// none and to 0.3 s for comparison.
pub const QUADROTOR_VELOCITY_LAG_S: f64 = 0.135;

/// Where the DSLPID attitude loop runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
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

/// Where the encirclement drives the evader (`[controller] herding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Herding {
    /// Into the nearest ceiling corner: gates on its edges and diagonal, the striker beside the
    /// evader.
    Corner,
    /// Down to the floor: a ring of gates around the evader and above it, the striker straight
    /// above it, pinning it against the floor.
    Floor,
    /// Into the nearest of the eight corners from the far side: the gates form a cap around the
    /// evader on the side away from the corner, and the nearest strikes once the evader is in it.
    Cap,
}

impl Herding {
    /// The axes on which the layout keeps `corner_inset` off the faces: all three for a corner
    /// (the gates of the ceiling corner, the herding corner of the cap), only the walls' for the
    /// floor, so that the ring can come down.
    pub fn inset_axes(self) -> std::ops::Range<usize> {
        match self {
            Herding::Corner | Herding::Cap => 0..3,
            Herding::Floor => 0..2,
        }
    }

    /// The axes on which the gates keep `corner_inset` off the faces: the corner's and the floor's
    /// as [`Herding::inset_axes`]; none for the cap, whose gates stand off the corner already.
    pub fn gate_inset_axes(self) -> std::ops::Range<usize> {
        match self {
            Herding::Corner | Herding::Floor => self.inset_axes(),
            Herding::Cap => 0..0,
        }
    }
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

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "kebab-case")]
pub enum Obstacle {
    Box { center: [f64; 3], half_extents: [f64; 3] },
    Cylinder { center: [f64; 3], radius: f64, half_height: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arena {
    /// Independent arenas stepped together by one physics process.
    pub count: u32,
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
    pub boundary: Boundary,
    pub obstacles: Vec<Obstacle>,
    /// The world axes along which UAVs move; the others are locked (the paper's one-dimensional
    /// pursuit-evasion: `["x"]`).
    pub axes: Vec<Axis>,
}

/// A world axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Arena {
    /// Whether UAVs move along x, y, z.
    pub fn free_axes(&self) -> [bool; 3] {
        [Axis::X, Axis::Y, Axis::Z].map(|a| self.axes.contains(&a))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Team {
    pub role: Role,
    pub count: u32,
    pub control: Control,
    /// m/s at |v_m| = 1.
    pub max_speed: f64,
    pub spawn_min: [f64; 3],
    pub spawn_max: [f64; 3],
    /// Initial horizontal speed along the initial heading, drawn uniformly from this range.
    pub initial_speed: [f64; 2],
    pub brain: Brain,
    /// Seconds between the random brain's direction changes.
    pub random_change_s: f64,
    /// An actor team that learns: it explores, and its transitions go to the learner.
    pub learn: bool,
    /// An actor's initial weights (a `.weights` file a learner wrote); zero weights without one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<PathBuf>,
    /// This team's λ of `[learner] action_penalty`, in its place: a residual actor (its action
    /// added to the module's command) wants one, an actor that is the whole command may not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_penalty: Option<f64>,
    /// Another program in the place of the `policy` process of each of the team's agents (its
    /// arguments; the orchestrator appends `--agent N` and the stage arguments), as
    /// `[learner] command` replaces the learner.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
}

/// What drives an agent: a scripted brain or a learned actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Brain {
    /// Holds its position.
    Hover,
    /// Uniform linear motion at its initial velocity, reflecting off the arena's faces.
    Linear,
    /// A seeded random direction every `random_change_s`, reflecting off the faces.
    Random,
    /// Straight at the evader, full speed.
    PurePursuit,
    /// Away from every pursuer (∝ 1/distance) and from the six faces (∝ 1/distance), at full speed.
    PotentialField,
    /// A learned actor network (`[learner]`): trained while its team learns, else run as loaded.
    Actor,
}

/// Kinds of collision, as counted per episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CollisionClass {
    Uav,
    Floor,
    Wall,
    Obstacle,
}

/// When an episode ends.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Episode {
    /// Capture: a pursuer's centre within this distance of the evader's (m)…
    pub capture_radius: f64,
    /// …for this long without a break (s).
    pub hold_s: f64,
    /// Timeout (s).
    pub max_s: f64,
    /// Collisions that end the episode as a crash.
    pub end_on_collision: Vec<CollisionClass>,
    /// Leaving the arena's box ends the episode.
    pub end_on_out_of_bounds: bool,
    /// The evader reaching this ball ends the episode (outcome `reached`): the goal or the safe
    /// area of self-play, which sets it in each phase's scenario.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader_target: Option<Target>,
}

/// A ball in the arena: self-play's goal and safe area.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    pub center: [f64; 3],
    /// m.
    pub radius: f64,
}

/// How a self-play gate counts its successes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum GateForm {
    /// `successes` episodes in a row.
    Consecutive,
    /// `successes` of the last `window` episodes.
    Window,
}

/// `[self_play]`: the paper's Sec. 3.4. The run alternates which side learns (the other is
/// frozen): the evader learns to reach `goal`, then the pursuers learn to capture it, then the
/// evader learns to escape into `safe_area`, and the last two alternate until `steps` are spent.
/// A phase passes its gate after `successes` (consecutive, or of the last `window` episodes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SelfPlay {
    /// Environment steps (ticks × arenas) of the whole run.
    pub steps: u64,
    pub gate: GateForm,
    pub successes: u32,
    /// Episodes the `window` gate looks back over (`successes` for a consecutive gate).
    pub window: u32,
    pub goal: Target,
    pub safe_area: Target,
}

/// What `orchestrator up` does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// Episodes to finish, all arenas together; physics stops after the last.
    pub episodes: u32,
    /// Write the per-tick trajectory recording.
    pub record: bool,
    /// Seconds without progress after which the run counts as hung.
    pub stall_timeout_s: f64,
    /// Input polls (each followed by a yield) before a stage blocks; 0 always blocks.
    pub poll_spins: u32,
    /// After a learning run, `up` evaluates what was learned: this many trials of this many
    /// episodes (the paper's protocol is 5 × 20).
    pub eval_trials: u32,
    pub eval_episodes: u32,
}

/// What the orchestrator does when a process of the run fails (exits, is killed, or hangs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// The run ends with exit 1, naming the process.
    Never,
    /// The pipeline restarts from the last episode boundary (see `Restart`), up to the limit.
    OnFailure,
}

/// Restart policy per process kind, and how many restarts a run may take in all.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Restart {
    pub physics: RestartPolicy,
    pub controller: RestartPolicy,
    /// Every policy process.
    pub policy: RestartPolicy,
    pub learner: RestartPolicy,
    /// Restarts over the whole run, all processes together; one more failure ends it.
    pub limit: u32,
}

impl Restart {
    /// The policy for the process in `slot`.
    pub fn of(&self, slot: crate::messages::ProcessSlot) -> RestartPolicy {
        use crate::messages::ProcessSlot;
        match slot {
            ProcessSlot::Physics => self.physics,
            ProcessSlot::Controller => self.controller,
            ProcessSlot::Policy(_) => self.policy,
            ProcessSlot::Learner => self.learner,
            // A run split across hosts does not restart (`orchestrator up --role`).
            ProcessSlot::Link => RestartPolicy::Never,
        }
    }
}

/// How the controller fuses each pursuer's high-level action with the bio-inspired module into
/// its velocity command: v = policy_weight·a + boids_weight·F_boids + apollonius_weight·S, where
/// a is the action as a velocity (fraction of full speed), F_boids = K1 f_sep + K2 f_coh + K3 f_align
/// among the pursuers, and S the encirclement steering; then limited to full speed. The
/// evader's command passes through.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Controller {
    pub policy_weight: f64,
    pub boids_weight: f64,
    pub apollonius_weight: f64,
    pub k1_separation: f64,
    pub k2_cohesion: f64,
    pub k3_alignment: f64,
    /// m: pursuers closer than this repel.
    pub separation_radius: f64,
    /// m: pursuers within this count for cohesion and alignment.
    pub neighbour_radius: f64,
    /// Where the evader is driven: a ceiling corner, the floor, or the nearest corner (cap).
    pub herding: Herding,
    /// m: corner herding: how much farther from the herding corner than the evader the gates
    /// stand…; floor herding: the ring's horizontal radius around the evader; cap herding: the
    /// cap's distance from the evader.
    pub ring_radius: f64,
    /// m: …and while a pursuer strikes (corner herding).
    pub strike_ring_radius: f64,
    /// m: floor herding: how far above the evader the ring flies.
    pub ring_height: f64,
    /// m: corner and cap herding: the herding corner's distance from each face; corner and floor
    /// herding: the gates' least distance from the faces on `Herding::gate_inset_axes`.
    pub corner_inset: f64,
    /// m: cap herding: the nearest pursuer strikes once the evader is this close to the herding
    /// corner.
    pub strike_corner_distance: f64,
    /// m: an escape direction is open if the evader can run this far along it unmet.
    pub escape_distance: f64,
    /// m: inside this distance of its target a pursuer slows in proportion.
    pub approach_radius: f64,
    /// Fraction of escape directions blocked at which the nearest pursuer strikes.
    pub strike_coverage: f64,
    /// m: how close the striker flies to the evader (beside it when herding to a corner, above it
    /// when herding to the floor, on its own side of it in the cap); the default is 3/4 of the
    /// capture radius.
    pub strike_distance: f64,
    /// m: corner and floor herding: farther than this from the evader the striker heads for its
    /// interception point, nearer for its place at `strike_distance`; the default is twice that.
    pub intercept_distance: f64,
    /// s: how far the evader's horizontal velocity lags its command, for the striker to fly the
    /// command it estimates; absent, the flight's ([`Scenario::evader_lag_s`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader_lag_s: Option<f64>,
}

impl Controller {
    /// Whether the controller needs the frame (the bio-inspired module is on).
    pub fn uses_states(&self) -> bool {
        self.boids_weight > 0.0 || self.apollonius_weight > 0.0
    }
}

/// The learning algorithm behind the learner's `Algorithm` trait.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlgorithmKind {
    Ddpg,
    Td3,
    /// Soft Actor-Critic (Haarnoja et al. 2018): twin critics, a squashed Gaussian actor and an
    /// entropy temperature tuned toward −action_dim; the policies run its mean.
    Sac,
}

/// How the learner meets the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LearnMode {
    /// Every `sync_ticks` ticks the policies wait for the weights made by `updates_per_sync`
    /// updates on everything up to that tick: one seed, one result, bit for bit.
    Deterministic,
    /// The learner trains without pause; policies take new weights whenever they arrive.
    Throughput,
}

/// What a learned actor's outputs mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionSpace {
    /// a ∈ [−1, 1]³, the velocity max_speed · a with its length capped at max_speed: every output
    /// moves the flown velocity from the start (ours; the policy turns it into the paper's four
    /// numbers before it leaves, so the controller and physics see what they always do).
    Velocity,
    /// The paper's [v_x, v_y, v_z, v_m] ∈ [−1, 1]⁴, max_speed · |v_m| · v/‖v‖ (Sec. 3.5).
    Paper,
}

impl ActionSpace {
    /// Outputs of the actor.
    pub fn dim(self) -> u32 {
        match self {
            Self::Velocity => 3,
            Self::Paper => 4,
        }
    }
}

/// Exploration noise added to a learning actor's action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Exploration {
    /// Independent N(0, σ²) per component and tick.
    Gaussian,
    /// Ornstein–Uhlenbeck: dx = −θx + σ N(0, 1) per tick, reset each episode.
    Ou,
}

/// `[learner]`: the algorithm and its hyper-parameters (defaults: the published ones, the DDPG
/// paper's, Lillicrap et al. 2016, and CleanRL's, where the Boids-PE paper names none, except
/// where scenarios/README.md says why; Adam's ε is PyTorch's 1e-8, not burn's 1e-5).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Learner {
    /// The program that runs as the learner, with its arguments (the stage arguments follow);
    /// empty: the workspace's `learner` binary.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
    pub algorithm: AlgorithmKind,
    pub mode: LearnMode,
    /// Widths of the actor's and the critic's two hidden layers.
    pub hidden: [u32; 2],
    pub replay_capacity: u32,
    pub batch_size: u32,
    /// Discount γ.
    pub gamma: f64,
    /// Soft target update rate τ.
    pub tau: f64,
    pub actor_lr: f64,
    pub critic_lr: f64,
    pub adam_epsilon: f64,
    pub action: ActionSpace,
    /// Control ticks each decision of a learned actor is held for: its transitions span them,
    /// their reward summed, and γ discounts per decision.
    pub action_repeat: u32,
    /// Transitions gathered with random velocities before the first update (all agents and
    /// arenas together).
    pub warmup_steps: u32,
    /// s: the warm-up holds each random velocity for a time drawn uniformly from this range, so
    /// that the airframe flies it (its velocity lags a command by about 0.135 s).
    pub warmup_hold_s: [f64; 2],
    /// M: ticks between the meetings of the loop and the learner (deterministic mode), and
    /// between weight publications (throughput mode counts updates instead: `updates_per_sync`).
    pub sync_ticks: u32,
    /// Gradient updates per transition taken (all agents and arenas together; fractions carry
    /// over from one meeting to the next).
    pub updates_per_transition: f64,
    pub exploration: Exploration,
    /// σ of the exploration noise, in action units.
    pub exploration_sigma: f64,
    /// θ of the Ornstein–Uhlenbeck noise.
    pub ou_theta: f64,
    /// λ of the actor's loss term λ·mean ‖a‖² (0: plain DDPG/TD3).
    pub action_penalty: f64,
    /// TD3: actor and target updates once every this many critic updates.
    pub policy_delay: u32,
    /// TD3: σ of the target policy's smoothing noise, and its clip.
    pub target_noise: f64,
    pub target_noise_clip: f64,
    /// Publications between two checkpoints of the networks and the replay buffer (and one at
    /// every stop): what a restart after a killed learner goes on from.
    pub checkpoint_every: u32,
}

/// `[reward]`: the paper's Eq. 3 (1v1) and Eqs. 4–7 (many-vs-one). The paper gives no values;
/// these defaults are ours (scenarios/README.md says why).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reward {
    /// Eq. 3's k: reward per metre closed on the evader in a tick.
    pub distance_gain: f64,
    /// Eq. 3's D_f and R: farther than this, −R per tick.
    pub far_distance: f64,
    pub far_penalty: f64,
    /// Eq. 3's D_n and R_f: nearer than this, +R_f per tick.
    pub near_distance: f64,
    pub near_reward: f64,
    /// Added once on a capture (every pursuer), and −this for the evader.
    pub capture_reward: f64,
    /// Subtracted from a UAV whose collision ended the episode.
    pub crash_penalty: f64,
    /// Eq. 4: R_r inside x_1, −a·d_ij beyond.
    pub repulsion_penalty: f64,
    pub repulsion_distance: f64,
    pub spread_gain: f64,
    /// Eq. 5: β / (d_ie + α).
    pub approach_beta: f64,
    pub approach_alpha: f64,
    /// Eq. 6: k_1, k_2.
    pub local_k1: f64,
    pub local_k2: f64,
    /// Eq. 7: ρ / (d_ce + γ).
    pub global_rho: f64,
    pub global_gamma: f64,
    /// Where the episode sets an evader target (self-play's goal and safe area; ours, the paper
    /// gives no values): the evader's reward per metre it closes on the target in a tick…
    pub target_gain: f64,
    /// …and once on reaching it (−this for every pursuer).
    pub target_reward: f64,
}

/// `[scale]`: rollout pipelines (physics, controller and policies each) feeding the one learner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scale {
    /// Each runs `arena.count` arenas of its own: pipeline p holds the global arenas
    /// p·count … (p+1)·count − 1, and plays its share of `[run] episodes`.
    pub pipelines: u32,
}

/// Most rollout pipelines of one run.
pub const MAX_PIPELINES: u32 = 16;

/// A validated scenario. Serialised, it is the resolved copy saved in every run directory: every
/// default filled in, and it parses back to the same value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    pub seed: u64,
    pub physics: Physics,
    pub arena: Arena,
    pub episode: Episode,
    pub run: Run,
    pub controller: Controller,
    pub learner: Learner,
    pub reward: Reward,
    pub restart: Restart,
    pub scale: Scale,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_play: Option<SelfPlay>,
    #[serde(rename = "team")]
    pub teams: Vec<Team>,
}

impl Scenario {
    /// Arenas of all the pipelines together (what the episode table and the resume point index).
    pub fn total_arenas(&self) -> u32 {
        self.scale.pipelines * self.arena.count
    }

    /// The global index of pipeline `pipeline`'s first arena.
    pub fn first_arena(&self, pipeline: u32) -> u32 {
        pipeline * self.arena.count
    }

    /// Pipeline `pipeline`'s share of `[run] episodes`: an even split, the first ones one more.
    pub fn pipeline_budget(&self, pipeline: u32) -> u64 {
        let (episodes, pipelines) = (u64::from(self.run.episodes), u64::from(self.scale.pipelines));
        episodes / pipelines + u64::from(u64::from(pipeline) < episodes % pipelines)
    }

    /// The learner of `team`'s role: `[learner]` with the team's own action penalty, if it has one.
    pub fn learner_of(&self, team: &Team) -> Learner {
        Learner { action_penalty: team.action_penalty.unwrap_or(self.learner.action_penalty), ..self.learner.clone() }
    }

    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: path.into(),
            line: 0,
            key: String::new(),
            kind: ErrorKind::Io,
            message: format!("cannot read the file: {e}"),
        })?;
        Self::parse(&text, path)
    }

    /// Parses `text` as the contents of `file` (the name only labels errors).
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let source = Source { text, file };
        if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
            return Err(source.error(None, "", ErrorKind::Empty, "the file has no settings".into()));
        }
        let raw: RawScenario = toml::from_str(text).map_err(|e| source.toml_error(&e))?;
        raw.validate(&source)
    }

    /// UAVs per arena, all teams together.
    pub fn uavs_per_arena(&self) -> u32 {
        self.teams.iter().map(|t| t.count).sum()
    }

    /// The team of each UAV of an arena, in UAV order.
    pub fn uav_teams(&self) -> impl Iterator<Item = &Team> {
        self.teams.iter().flat_map(|t| std::iter::repeat_n(t, t.count as usize))
    }

    /// The arena's UAV index of its evader (a validated scenario has exactly one).
    pub fn evader_uav(&self) -> usize {
        self.uav_teams().position(|t| t.role == Role::Evader).expect("a validated scenario has one evader")
    }

    /// Control ticks of an episode's time limit (`[episode] max_s`, at least one).
    pub fn episode_max_ticks(&self) -> u32 {
        ((self.episode.max_s * f64::from(self.physics.control_hz)).round() as u32).max(1)
    }

    /// Whether any team learns (the run then has a learner process).
    pub fn learns(&self) -> bool {
        self.teams.iter().any(|t| t.learn)
    }

    /// The layout of the actor of a scenario's arena.
    pub fn actor_layout(&self) -> crate::actor::ActorLayout {
        crate::actor::ActorLayout {
            obs_dim: crate::observation::obs_dim(self.uavs_per_arena()),
            hidden: self.learner.hidden,
            action_dim: self.learner.action.dim(),
        }
    }

    /// This scenario flown as `flight` instead of its own `[physics] flight`; an error says why it
    /// cannot be.
    pub fn flown(mut self, flight: Flight) -> Result<Self, String> {
        match flight_conflict(flight, &self.teams) {
            Some(message) => Err(message),
            None => {
                self.physics.flight = flight;
                Ok(self)
            }
        }
    }

    /// s: the lag of the evader's horizontal velocity behind its command that the controller's
    /// striker assumes (`[controller] evader_lag_s`). By default the flight's:
    /// [`QUADROTOR_VELOCITY_LAG_S`] for a quadrotor flown on velocity commands; none flown
    /// kinematically, where the velocity is the command, or on rotor speeds, where there is no
    /// velocity command.
    pub fn evader_lag_s(&self) -> f64 {
        self.controller.evader_lag_s.unwrap_or_else(|| {
            let on_velocity = self.teams.iter().filter(|t| t.role == Role::Evader).all(|t| t.control == Control::Velocity);
            if self.physics.flight == Flight::Quadrotor && on_velocity { QUADROTOR_VELOCITY_LAG_S } else { 0.0 }
        })
    }

    /// The resolved scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated scenario serialises")
    }
}

/// Default bounds: the paper's Table 2.
pub const DEFAULT_BOUNDS_MIN: [f64; 3] = [-3.0, -3.0, 0.0];
pub const DEFAULT_BOUNDS_MAX: [f64; 3] = [3.0, 3.0, 3.0];
/// Default spawn box: the bounds, inset so that no airframe starts inside the floor or a wall.
pub const SPAWN_INSET: f64 = 0.1;
/// Most UAVs in one arena.
pub const MAX_UAVS_PER_ARENA: u32 = 64;
/// Input polls before a stage blocks (measurements: `stage::StageLinks::serve`).
pub const DEFAULT_POLL_SPINS: u32 = 200;
/// Most arenas one physics process steps.
pub const MAX_ARENAS: u32 = 4096;

// ---------------------------------------------------------------------------------------------
// Raw form: what the file says, with spans.

type S<T> = Spanned<T>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<S<String>>,
    seed: Option<S<u64>>,
    physics: Option<S<RawPhysics>>,
    arena: Option<S<RawArena>>,
    episode: Option<S<RawEpisode>>,
    run: Option<S<RawRun>>,
    controller: Option<S<RawController>>,
    learner: Option<S<RawLearner>>,
    reward: Option<S<RawReward>>,
    restart: Option<S<RawRestart>>,
    scale: Option<S<RawScale>>,
    self_play: Option<S<RawSelfPlay>>,
    team: Option<Vec<S<RawTeam>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSelfPlay {
    steps: S<u64>,
    gate: Option<S<GateForm>>,
    successes: Option<S<u32>>,
    window: Option<S<u32>>,
    goal: S<Target>,
    safe_area: S<Target>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawLearner {
    command: Option<S<Vec<String>>>,
    algorithm: Option<S<AlgorithmKind>>,
    mode: Option<S<LearnMode>>,
    hidden: Option<S<[u32; 2]>>,
    replay_capacity: Option<S<u32>>,
    batch_size: Option<S<u32>>,
    gamma: Option<S<f64>>,
    tau: Option<S<f64>>,
    actor_lr: Option<S<f64>>,
    critic_lr: Option<S<f64>>,
    adam_epsilon: Option<S<f64>>,
    action: Option<S<ActionSpace>>,
    action_repeat: Option<S<u32>>,
    warmup_steps: Option<S<u32>>,
    warmup_hold_s: Option<S<[f64; 2]>>,
    sync_ticks: Option<S<u32>>,
    updates_per_transition: Option<S<f64>>,
    exploration: Option<S<Exploration>>,
    exploration_sigma: Option<S<f64>>,
    ou_theta: Option<S<f64>>,
    action_penalty: Option<S<f64>>,
    policy_delay: Option<S<u32>>,
    target_noise: Option<S<f64>>,
    target_noise_clip: Option<S<f64>>,
    checkpoint_every: Option<S<u32>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawReward {
    distance_gain: Option<S<f64>>,
    far_distance: Option<S<f64>>,
    far_penalty: Option<S<f64>>,
    near_distance: Option<S<f64>>,
    near_reward: Option<S<f64>>,
    capture_reward: Option<S<f64>>,
    crash_penalty: Option<S<f64>>,
    repulsion_penalty: Option<S<f64>>,
    repulsion_distance: Option<S<f64>>,
    spread_gain: Option<S<f64>>,
    approach_beta: Option<S<f64>>,
    approach_alpha: Option<S<f64>>,
    local_k1: Option<S<f64>>,
    local_k2: Option<S<f64>>,
    global_rho: Option<S<f64>>,
    global_gamma: Option<S<f64>>,
    target_gain: Option<S<f64>>,
    target_reward: Option<S<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawController {
    policy_weight: Option<S<f64>>,
    boids_weight: Option<S<f64>>,
    apollonius_weight: Option<S<f64>>,
    k1_separation: Option<S<f64>>,
    k2_cohesion: Option<S<f64>>,
    k3_alignment: Option<S<f64>>,
    separation_radius: Option<S<f64>>,
    neighbour_radius: Option<S<f64>>,
    herding: Option<S<Herding>>,
    ring_radius: Option<S<f64>>,
    strike_ring_radius: Option<S<f64>>,
    ring_height: Option<S<f64>>,
    corner_inset: Option<S<f64>>,
    strike_corner_distance: Option<S<f64>>,
    escape_distance: Option<S<f64>>,
    approach_radius: Option<S<f64>>,
    strike_coverage: Option<S<f64>>,
    strike_distance: Option<S<f64>>,
    intercept_distance: Option<S<f64>>,
    evader_lag_s: Option<S<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawEpisode {
    capture_radius: Option<S<f64>>,
    hold_s: Option<S<f64>>,
    max_s: Option<S<f64>>,
    end_on_collision: Option<S<Vec<CollisionClass>>>,
    end_on_out_of_bounds: Option<S<bool>>,
    evader_target: Option<S<Target>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawScale {
    pipelines: Option<S<u32>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRestart {
    physics: Option<S<RestartPolicy>>,
    controller: Option<S<RestartPolicy>>,
    policy: Option<S<RestartPolicy>>,
    learner: Option<S<RestartPolicy>>,
    limit: Option<S<u32>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRun {
    episodes: Option<S<u32>>,
    record: Option<S<bool>>,
    stall_timeout_s: Option<S<f64>>,
    poll_spins: Option<S<u32>>,
    eval_trials: Option<S<u32>>,
    eval_episodes: Option<S<u32>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPhysics {
    flight: Option<S<Flight>>,
    physics_hz: Option<S<u32>>,
    control_hz: Option<S<u32>>,
    solver_iterations: Option<S<u32>>,
    attitude_rate: Option<S<AttitudeRate>>,
    drag: Option<S<bool>>,
    ground_effect: Option<S<bool>>,
    downwash: Option<S<Downwash>>,
    base_damping: Option<S<bool>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawArena {
    count: Option<S<u32>>,
    bounds_min: Option<S<[f64; 3]>>,
    bounds_max: Option<S<[f64; 3]>>,
    boundary: Option<S<Boundary>>,
    obstacles: Option<Vec<S<RawObstacle>>>,
    axes: Option<S<Vec<Axis>>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
enum Shape {
    Box,
    Cylinder,
}

/// One table for both shapes (serde's tagged enums would lose the spans); validation checks
/// that each shape has exactly its own keys.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObstacle {
    shape: S<Shape>,
    center: S<[f64; 3]>,
    half_extents: Option<S<[f64; 3]>>,
    radius: Option<S<f64>>,
    half_height: Option<S<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTeam {
    role: S<Role>,
    count: Option<S<u32>>,
    control: Option<S<Control>>,
    max_speed: Option<S<f64>>,
    spawn_min: Option<S<[f64; 3]>>,
    spawn_max: Option<S<[f64; 3]>>,
    initial_speed: Option<S<[f64; 2]>>,
    brain: Option<S<Brain>>,
    random_change_s: Option<S<f64>>,
    learn: Option<S<bool>>,
    weights: Option<S<PathBuf>>,
    action_penalty: Option<S<f64>>,
    command: Option<S<Vec<String>>>,
}

struct Source<'a> {
    text: &'a str,
    file: &'a Path,
}

impl Source<'_> {
    fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())].bytes().filter(|&b| b == b'\n').count() + 1
    }

    fn error(&self, span: Option<Range<usize>>, key: &str, kind: ErrorKind, message: String) -> ScenarioError {
        ScenarioError { file: self.file.into(), line: span.map_or(0, |s| self.line_of(s.start)), key: key.into(), kind, message }
    }

    /// A deserialisation error, classified, with the key read off the line it points at.
    fn toml_error(&self, e: &toml::de::Error) -> ScenarioError {
        let message = e.message().trim().to_string();
        let kind = if message.starts_with("unknown field") {
            ErrorKind::UnknownKey
        } else if message.starts_with("missing field") {
            ErrorKind::MissingKey
        } else if message.starts_with("invalid type") || message.starts_with("invalid length") {
            ErrorKind::WrongType
        } else if message.starts_with("invalid value") || message.starts_with("unknown variant") {
            ErrorKind::OutOfRange
        } else {
            ErrorKind::Syntax
        };
        let span = e.span();
        let key = span.clone().map(|s| self.key_at(s.start, &message)).unwrap_or_default();
        self.error(span, &key, kind, message)
    }

    /// The dotted key of the line holding `offset`: the last table header above it, then the key
    /// on the line itself (or the unknown/missing field the message names).
    fn key_at(&self, offset: usize, message: &str) -> String {
        let line_start = self.text[..offset.min(self.text.len())].rfind('\n').map_or(0, |i| i + 1);
        let line = self.text[line_start..].lines().next().unwrap_or_default().trim();
        let before = &self.text[..line_start];
        let table = before.lines().rev().map(str::trim).find(|l| l.starts_with('[')).map(|header| {
            let name = header.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if header.starts_with("[[") {
                // The n-th table of an array: `team[n]`.
                let index = before.lines().filter(|l| l.trim() == header).count() - 1;
                format!("{name}[{index}]")
            } else {
                name
            }
        });
        let named = message.split('`').nth(1).filter(|_| message.contains("field `"));
        let on_line = line.split_once('=').map(|(k, _)| k.trim().to_string()).filter(|k| !k.starts_with('['));
        let own = named.map(str::to_string).or(on_line);
        // An error on a table header is about that table itself (an unknown section, say).
        if let Some(header) = line.strip_prefix('[').map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string()) {
            return header;
        }
        match (table, own) {
            (Some(t), Some(k)) => format!("{t}.{k}"),
            (Some(t), None) => t,
            (None, Some(k)) => k,
            (None, None) => String::new(),
        }
    }
}

/// Checks a spanned number against a range.
fn in_range<T: PartialOrd + Copy + fmt::Display>(
    source: &Source,
    key: &str,
    value: &S<T>,
    range: std::ops::RangeInclusive<T>,
) -> Result<T, ScenarioError> {
    let v = *value.get_ref();
    if range.contains(&v) {
        Ok(v)
    } else {
        Err(source.error(
            Some(value.span()),
            key,
            ErrorKind::OutOfRange,
            format!("{v} is outside [{}, {}]", range.start(), range.end()),
        ))
    }
}

fn finite3(source: &Source, key: &str, value: &S<[f64; 3]>) -> Result<[f64; 3], ScenarioError> {
    let v = *value.get_ref();
    if v.iter().all(|c| c.is_finite()) {
        Ok(v)
    } else {
        Err(source.error(Some(value.span()), key, ErrorKind::OutOfRange, format!("{v:?} has a non-finite component")))
    }
}

fn positive(source: &Source, key: &str, value: &S<f64>) -> Result<f64, ScenarioError> {
    let v = *value.get_ref();
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(source.error(Some(value.span()), key, ErrorKind::OutOfRange, format!("{v} must be a positive finite number")))
    }
}

fn below(source: &Source, key: &str, min: &[f64; 3], max: &S<[f64; 3]>) -> Result<(), ScenarioError> {
    if min.iter().zip(max.get_ref()).all(|(a, b)| a < b) {
        Ok(())
    } else {
        Err(source.error(
            Some(max.span()),
            key,
            ErrorKind::Inconsistent,
            format!("{:?} must exceed the minimum {min:?} on every axis", max.get_ref()),
        ))
    }
}

/// Why `teams` cannot be flown as `flight`, if they cannot.
fn flight_conflict(flight: Flight, teams: &[Team]) -> Option<String> {
    (flight == Flight::Kinematic && teams.iter().any(|t| t.control == Control::RotorSpeed))
        .then(|| "kinematic flight moves each UAV at its commanded velocity; a team has control = \"rotor-speed\"".into())
}

fn opt<T: Copy>(v: &Option<S<T>>, default: T) -> T {
    v.as_ref().map_or(default, |s| *s.get_ref())
}

impl RawScenario {
    fn validate(self, source: &Source) -> Result<Scenario, ScenarioError> {
        let name = self.name.map(|n| n.into_inner()).unwrap_or_else(|| {
            source.file.file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        let seed = opt(&self.seed, 0);
        let raw_physics = self.physics.map(|p| p.into_inner()).unwrap_or_default();
        let flight_span = raw_physics.flight.as_ref().map(|f| f.span());
        let physics = validate_physics(source, raw_physics)?;
        let arena = validate_arena(source, self.arena.map(|a| a.into_inner()).unwrap_or_default())?;
        let Some(raw_teams) = self.team else {
            return Err(source.error(None, "team", ErrorKind::MissingKey, "at least one [[team]] is required".into()));
        };
        let teams_span = raw_teams.first().map(|t| t.span());
        let mut teams = Vec::new();
        for (i, t) in raw_teams.into_iter().enumerate() {
            teams.push(validate_team(source, i, &arena, t.into_inner())?);
        }
        let total: u32 = teams.iter().map(|t| t.count).sum();
        if teams.is_empty() || total > MAX_UAVS_PER_ARENA {
            return Err(source.error(
                teams_span.clone(),
                "team",
                ErrorKind::Inconsistent,
                format!("the teams hold {total} UAVs per arena; 1 to {MAX_UAVS_PER_ARENA} are supported"),
            ));
        }
        if let Some(message) = flight_conflict(physics.flight, &teams) {
            return Err(source.error(flight_span, "physics.flight", ErrorKind::Inconsistent, message));
        }
        let count = |role| teams.iter().filter(|t| t.role == role).map(|t| t.count).sum::<u32>();
        if count(Role::Evader) != 1 || count(Role::Pursuer) == 0 {
            return Err(source.error(
                teams_span.clone(),
                "team",
                ErrorKind::Inconsistent,
                format!(
                    "an arena needs one evader and at least one pursuer; the teams give {} evaders and {} pursuers",
                    count(Role::Evader),
                    count(Role::Pursuer)
                ),
            ));
        }
        let raw_episode = self.episode.map(|e| e.into_inner()).unwrap_or_default();
        let raw_target_span = raw_episode.evader_target.as_ref().map(|t| t.span());
        let episode = validate_episode(source, raw_episode, &physics)?;
        let run = validate_run(source, self.run.map(|r| r.into_inner()).unwrap_or_default())?;
        let controller_span = self.controller.as_ref().map(|c| c.span());
        let controller = validate_controller(source, self.controller.map(|c| c.into_inner()).unwrap_or_default(), &episode, &arena)?;
        if controller.uses_states() && teams.iter().any(|t| t.role == Role::Pursuer && t.control == Control::RotorSpeed) {
            return Err(source.error(
                controller_span,
                "controller",
                ErrorKind::Inconsistent,
                "the Boids and Apollonius terms steer velocity commands; a pursuer team has control = \"rotor-speed\"".into(),
            ));
        }
        let learner = validate_learner(source, self.learner.map(|l| l.into_inner()).unwrap_or_default())?;
        // One learner per role: its teams cannot ask for two penalties.
        for (i, team) in teams.iter().enumerate() {
            if let Some(other) = teams[..i].iter().find(|o| o.role == team.role && o.learn && team.learn && o.action_penalty != team.action_penalty) {
                return Err(source.error(
                    teams_span.clone(),
                    &format!("team[{i}].action_penalty"),
                    ErrorKind::Inconsistent,
                    format!("{:?} differs from {:?} of another learning {} team: one learner trains a role", team.action_penalty, other.action_penalty, team.role.name()),
                ));
            }
        }
        let reward = validate_reward(source, self.reward.map(|r| r.into_inner()).unwrap_or_default(), &episode)?;
        let raw_restart = self.restart.map(|r| r.into_inner()).unwrap_or_default();
        let self_play = match self.self_play {
            Some(raw) => Some(validate_self_play(source, raw, &arena, &teams, &learner)?),
            None => None,
        };
        let restart = Restart {
            physics: opt(&raw_restart.physics, RestartPolicy::Never),
            controller: opt(&raw_restart.controller, RestartPolicy::Never),
            policy: opt(&raw_restart.policy, RestartPolicy::Never),
            learner: opt(&raw_restart.learner, RestartPolicy::Never),
            limit: raw_restart.limit.as_ref().map_or(Ok(3), |v| in_range(source, "restart.limit", v, 0..=1_000))?,
        };
        if let Some(t) = &episode.evader_target {
            check_target(source, "episode.evader_target", raw_target_span.clone(), t, &arena)?;
        }
        let scale = validate_scale(source, self.scale.map(|s| s.into_inner()).unwrap_or_default(), &run, &learner)?;
        Ok(Scenario { name, seed, physics, arena, episode, run, controller, learner, reward, restart, scale, self_play, teams })
    }
}

fn validate_physics(source: &Source, raw: RawPhysics) -> Result<Physics, ScenarioError> {
    let physics_hz = raw.physics_hz.as_ref().map_or(Ok(240), |v| in_range(source, "physics.physics_hz", v, 1..=100_000))?;
    let control_hz = raw.control_hz.as_ref().map_or(Ok(48), |v| in_range(source, "physics.control_hz", v, 1..=100_000))?;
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

fn validate_arena(source: &Source, raw: RawArena) -> Result<Arena, ScenarioError> {
    let count = raw.count.as_ref().map_or(Ok(1), |v| in_range(source, "arena.count", v, 1..=MAX_ARENAS))?;
    let bounds_min = raw.bounds_min.as_ref().map_or(Ok(DEFAULT_BOUNDS_MIN), |v| finite3(source, "arena.bounds_min", v))?;
    let bounds_max = match &raw.bounds_max {
        Some(v) => {
            let max = finite3(source, "arena.bounds_max", v)?;
            below(source, "arena.bounds_max", &bounds_min, v)?;
            max
        }
        None if bounds_min.iter().zip(DEFAULT_BOUNDS_MAX).all(|(a, b)| *a < b) => DEFAULT_BOUNDS_MAX,
        None => {
            return Err(source.error(
                raw.bounds_min.as_ref().map(|s| s.span()),
                "arena.bounds_min",
                ErrorKind::Inconsistent,
                format!("{bounds_min:?} must be below the default maximum {DEFAULT_BOUNDS_MAX:?}; set arena.bounds_max"),
            ));
        }
    };
    let mut obstacles = Vec::new();
    for (i, o) in raw.obstacles.unwrap_or_default().into_iter().enumerate() {
        let key = |k: &str| format!("arena.obstacles[{i}].{k}");
        let span = o.span();
        let o = o.into_inner();
        let center = finite3(source, &key("center"), &o.center)?;
        let missing = |k: &str| source.error(Some(span.clone()), &key(k), ErrorKind::MissingKey, format!("a {k} is required for this shape"));
        let extra = |k: &str, sp: Range<usize>| source.error(Some(sp), &key(k), ErrorKind::UnknownKey, format!("`{k}` does not apply to this shape"));
        obstacles.push(match *o.shape.get_ref() {
            Shape::Box => {
                if let Some(r) = &o.radius {
                    return Err(extra("radius", r.span()));
                }
                if let Some(h) = &o.half_height {
                    return Err(extra("half_height", h.span()));
                }
                let half_extents = o.half_extents.as_ref().ok_or_else(|| missing("half_extents"))?;
                let he = *half_extents.get_ref();
                if !he.iter().all(|c| c.is_finite() && *c > 0.0) {
                    return Err(source.error(
                        Some(half_extents.span()),
                        &key("half_extents"),
                        ErrorKind::OutOfRange,
                        format!("{he:?}: every half extent must be positive"),
                    ));
                }
                Obstacle::Box { center, half_extents: he }
            }
            Shape::Cylinder => {
                if let Some(h) = &o.half_extents {
                    return Err(extra("half_extents", h.span()));
                }
                Obstacle::Cylinder {
                    center,
                    radius: positive(source, &key("radius"), o.radius.as_ref().ok_or_else(|| missing("radius"))?)?,
                    half_height: positive(source, &key("half_height"), o.half_height.as_ref().ok_or_else(|| missing("half_height"))?)?,
                }
            }
        });
    }
    let axes = match &raw.axes {
        Some(a) => {
            let mut axes = a.get_ref().clone();
            axes.sort();
            axes.dedup();
            if axes.is_empty() || axes.len() != a.get_ref().len() {
                let message = format!("{:?}: one to three different axes of \"x\", \"y\", \"z\"", a.get_ref());
                return Err(source.error(Some(a.span()), "arena.axes", ErrorKind::OutOfRange, message));
            }
            axes
        }
        None => vec![Axis::X, Axis::Y, Axis::Z],
    };
    Ok(Arena { count, bounds_min, bounds_max, boundary: opt(&raw.boundary, Boundary::Colliders), obstacles, axes })
}

fn validate_episode(source: &Source, raw: RawEpisode, physics: &Physics) -> Result<Episode, ScenarioError> {
    let capture_radius = raw.capture_radius.as_ref().map_or(Ok(0.2), |v| in_range(source, "episode.capture_radius", v, 0.0..=10.0))?;
    let hold_s = raw.hold_s.as_ref().map_or(Ok(0.5), |v| in_range(source, "episode.hold_s", v, 0.0..=3600.0))?;
    let max_s = raw.max_s.as_ref().map_or(Ok(20.0), |v| in_range(source, "episode.max_s", v, 0.0..=86_400.0))?;
    let tick = 1.0 / f64::from(physics.control_hz);
    if max_s < tick {
        return Err(source.error(
            raw.max_s.as_ref().map(|s| s.span()),
            "episode.max_s",
            ErrorKind::OutOfRange,
            format!("{max_s} s is shorter than one control tick ({tick} s)"),
        ));
    }
    Ok(Episode {
        capture_radius,
        hold_s,
        max_s,
        end_on_collision: raw
            .end_on_collision
            .map(|v| v.into_inner())
            .unwrap_or_else(|| vec![CollisionClass::Floor, CollisionClass::Wall, CollisionClass::Obstacle]),
        end_on_out_of_bounds: opt(&raw.end_on_out_of_bounds, true),
        evader_target: raw.evader_target.map(|t| t.into_inner()),
    })
}

/// A target ball lies inside the arena, with a positive radius.
fn check_target(source: &Source, key: &str, span: Option<std::ops::Range<usize>>, t: &Target, arena: &Arena) -> Result<(), ScenarioError> {
    let inside = t.center.iter().enumerate().all(|(a, c)| c.is_finite() && (arena.bounds_min[a]..=arena.bounds_max[a]).contains(c));
    if !inside {
        return Err(source.error(
            span,
            key,
            ErrorKind::Inconsistent,
            format!("its center {:?} lies outside the arena bounds {:?}..{:?}", t.center, arena.bounds_min, arena.bounds_max),
        ));
    }
    if !(t.radius.is_finite() && t.radius > 0.0) {
        return Err(source.error(span, key, ErrorKind::OutOfRange, format!("its radius {} must be a positive finite number", t.radius)));
    }
    Ok(())
}

fn validate_self_play(source: &Source, raw: S<RawSelfPlay>, arena: &Arena, teams: &[Team], learner: &Learner) -> Result<SelfPlay, ScenarioError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let key = |k: &str| format!("self_play.{k}");
    if let Some(t) = teams.iter().position(|t| t.brain != Brain::Actor) {
        return Err(source.error(
            Some(span),
            &format!("team[{t}].brain"),
            ErrorKind::Inconsistent,
            format!("in self-play both sides learn in turn: every team needs brain = \"actor\" (team {t} is {:?})", teams[t].brain),
        ));
    }
    if !learner.command.is_empty() {
        return Err(source.error(
            Some(span),
            "learner.command",
            ErrorKind::Inconsistent,
            "self-play resumes the built-in learner from its checkpoint at every phase switch; `[learner] command` cannot".into(),
        ));
    }
    let steps = in_range(source, &key("steps"), &raw.steps, 1..=u64::MAX / 2)?;
    let gate = opt(&raw.gate, GateForm::Window);
    let successes = raw.successes.as_ref().map_or(Ok(5), |v| in_range(source, &key("successes"), v, 1..=100_000))?;
    let window = match (gate, &raw.window) {
        (GateForm::Consecutive, Some(w)) => {
            return Err(source.error(Some(w.span()), &key("window"), ErrorKind::Inconsistent, "a consecutive gate has no window".into()));
        }
        (GateForm::Consecutive, None) => successes,
        (GateForm::Window, w) => {
            let window = w.as_ref().map_or(Ok(successes * 2), |v| in_range(source, &key("window"), v, 1..=100_000))?;
            if window < successes {
                return Err(source.error(
                    w.as_ref().map(|v| v.span()),
                    &key("window"),
                    ErrorKind::Inconsistent,
                    format!("{successes} successes cannot fit in a window of {window} episodes"),
                ));
            }
            window
        }
    };
    for (name, t) in [("goal", &raw.goal), ("safe_area", &raw.safe_area)] {
        check_target(source, &key(name), Some(t.span()), t.get_ref(), arena)?;
    }
    Ok(SelfPlay { steps, gate, successes, window, goal: raw.goal.into_inner(), safe_area: raw.safe_area.into_inner() })
}

fn validate_scale(source: &Source, raw: RawScale, run: &Run, learner: &Learner) -> Result<Scale, ScenarioError> {
    let pipelines = raw.pipelines.as_ref().map_or(Ok(1), |v| in_range(source, "scale.pipelines", v, 1..=MAX_PIPELINES))?;
    let span = raw.pipelines.as_ref().map(|v| v.span());
    if pipelines > 1 && !learner.command.is_empty() {
        return Err(source.error(
            span,
            "scale.pipelines",
            ErrorKind::Inconsistent,
            "`[learner] command` speaks docs/learner-protocol.md, which has one pipeline's services".into(),
        ));
    }
    if run.episodes < pipelines {
        return Err(source.error(span, "scale.pipelines", ErrorKind::Inconsistent, format!("{pipelines} pipelines cannot share {} episodes", run.episodes)));
    }
    Ok(Scale { pipelines })
}

fn validate_run(source: &Source, raw: RawRun) -> Result<Run, ScenarioError> {
    Ok(Run {
        episodes: raw.episodes.as_ref().map_or(Ok(10), |v| in_range(source, "run.episodes", v, 1..=10_000_000))?,
        record: opt(&raw.record, true),
        stall_timeout_s: raw.stall_timeout_s.as_ref().map_or(Ok(10.0), |v| in_range(source, "run.stall_timeout_s", v, 0.5..=3600.0))?,
        poll_spins: raw.poll_spins.as_ref().map_or(Ok(DEFAULT_POLL_SPINS), |v| in_range(source, "run.poll_spins", v, 0..=1_000_000))?,
        eval_trials: raw.eval_trials.as_ref().map_or(Ok(5), |v| in_range(source, "run.eval_trials", v, 1..=1_000))?,
        eval_episodes: raw.eval_episodes.as_ref().map_or(Ok(20), |v| in_range(source, "run.eval_episodes", v, 1..=100_000))?,
    })
}

fn validate_controller(source: &Source, raw: RawController, episode: &Episode, arena: &Arena) -> Result<Controller, ScenarioError> {
    let key = |k: &str| format!("controller.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64, range: std::ops::RangeInclusive<f64>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let length = |value: &Option<S<f64>>, k: &str, default: f64| value.as_ref().map_or(Ok(default), |v| positive(source, &key(k), v));
    let weight = |value: &Option<S<f64>>, k: &str, default: f64| number(value, k, default, 0.0..=100.0);
    let strike_distance = length(&raw.strike_distance, "strike_distance", 0.75 * episode.capture_radius)?;
    let c = Controller {
        policy_weight: weight(&raw.policy_weight, "policy_weight", 1.0)?,
        boids_weight: weight(&raw.boids_weight, "boids_weight", 0.0)?,
        apollonius_weight: weight(&raw.apollonius_weight, "apollonius_weight", 0.0)?,
        k1_separation: weight(&raw.k1_separation, "k1_separation", 0.5)?,
        k2_cohesion: weight(&raw.k2_cohesion, "k2_cohesion", 0.1)?,
        k3_alignment: weight(&raw.k3_alignment, "k3_alignment", 0.1)?,
        separation_radius: length(&raw.separation_radius, "separation_radius", 0.3)?,
        neighbour_radius: length(&raw.neighbour_radius, "neighbour_radius", 1.5)?,
        herding: opt(&raw.herding, Herding::Corner),
        ring_radius: length(&raw.ring_radius, "ring_radius", 0.7)?,
        strike_ring_radius: length(&raw.strike_ring_radius, "strike_ring_radius", 0.3)?,
        ring_height: number(&raw.ring_height, "ring_height", 0.25, 0.0..=100.0)?,
        corner_inset: number(&raw.corner_inset, "corner_inset", 0.5, 0.0..=100.0)?,
        strike_corner_distance: length(&raw.strike_corner_distance, "strike_corner_distance", 0.7)?,
        escape_distance: length(&raw.escape_distance, "escape_distance", 2.0)?,
        approach_radius: length(&raw.approach_radius, "approach_radius", 0.3)?,
        strike_coverage: number(&raw.strike_coverage, "strike_coverage", 0.85, 0.0..=1.0)?,
        strike_distance,
        intercept_distance: length(&raw.intercept_distance, "intercept_distance", 2.0 * strike_distance)?,
        evader_lag_s: raw.evader_lag_s.as_ref().map(|v| in_range(source, &key("evader_lag_s"), v, 0.0..=10.0)).transpose()?,
    };
    if c.policy_weight + c.boids_weight + c.apollonius_weight == 0.0 {
        let span = raw.policy_weight.as_ref().map(|v| v.span());
        return Err(source.error(span, "controller.policy_weight", ErrorKind::Inconsistent, "the three weights are all zero: no command would move a pursuer".into()));
    }
    // The gates keep corner_inset off the faces of the layout's axes: from half the arena's extent
    // on, there is no room left between the faces for them.
    let room = c.herding.inset_axes().map(|a| arena.bounds_max[a] - arena.bounds_min[a]).fold(f64::INFINITY, f64::min);
    if c.apollonius_weight > 0.0 && 2.0 * c.corner_inset >= room {
        let span = raw.corner_inset.as_ref().map(|v| v.span());
        return Err(source.error(
            span,
            "controller.corner_inset",
            ErrorKind::Inconsistent,
            format!("{} m leaves no room for the gates: it must be less than half the arena's narrowest extent the layout uses ({room} m)", c.corner_inset),
        ));
    }
    Ok(c)
}

fn validate_learner(source: &Source, raw: RawLearner) -> Result<Learner, ScenarioError> {
    let key = |k: &str| format!("learner.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64, range: std::ops::RangeInclusive<f64>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let count = |value: &Option<S<u32>>, k: &str, default: u32, range: std::ops::RangeInclusive<u32>| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, range))
    };
    let hidden = opt(&raw.hidden, [64, 64]);
    if let Some(h) = &raw.hidden
        && !hidden.iter().all(|w| (1..=4096).contains(w))
    {
        return Err(source.error(Some(h.span()), &key("hidden"), ErrorKind::OutOfRange, format!("{hidden:?}: each width must be in [1, 4096]")));
    }
    let warmup_hold_s = opt(&raw.warmup_hold_s, [0.5, 1.0]);
    if let Some(h) = &raw.warmup_hold_s
        && !(warmup_hold_s[0] > 0.0 && warmup_hold_s[0] <= warmup_hold_s[1] && warmup_hold_s[1] <= 3600.0)
    {
        return Err(source.error(Some(h.span()), &key("warmup_hold_s"), ErrorKind::OutOfRange, format!("{warmup_hold_s:?}: [shortest, longest] with 0 < shortest ≤ longest ≤ 3600")));
    }
    let command = raw.command.as_ref().map(|c| c.get_ref().clone()).unwrap_or_default();
    if let Some(c) = &raw.command
        && c.get_ref().first().is_none_or(|program| program.is_empty())
    {
        return Err(source.error(Some(c.span()), &key("command"), ErrorKind::OutOfRange, "the command needs a program".into()));
    }
    let learner = Learner {
        command,
        algorithm: opt(&raw.algorithm, AlgorithmKind::Ddpg),
        mode: opt(&raw.mode, LearnMode::Deterministic),
        hidden,
        replay_capacity: count(&raw.replay_capacity, "replay_capacity", 200_000, 1..=50_000_000)?,
        batch_size: count(&raw.batch_size, "batch_size", 256, 1..=65_536)?,
        gamma: number(&raw.gamma, "gamma", 0.95, 0.0..=1.0)?,
        tau: number(&raw.tau, "tau", 0.005, 0.0..=1.0)?,
        actor_lr: number(&raw.actor_lr, "actor_lr", 3e-4, 0.0..=1.0)?,
        critic_lr: number(&raw.critic_lr, "critic_lr", 3e-4, 0.0..=1.0)?,
        adam_epsilon: number(&raw.adam_epsilon, "adam_epsilon", 1e-8, 0.0..=1.0)?,
        action: opt(&raw.action, ActionSpace::Velocity),
        action_repeat: count(&raw.action_repeat, "action_repeat", 4, 1..=1_000)?,
        warmup_steps: count(&raw.warmup_steps, "warmup_steps", 2_500, 0..=u32::MAX)?,
        warmup_hold_s,
        sync_ticks: count(&raw.sync_ticks, "sync_ticks", 48, 1..=(crate::messages::TRANSITION.buffer as u32 - 2))?,
        updates_per_transition: number(&raw.updates_per_transition, "updates_per_transition", 1.0, 0.0..=1_000.0)?,
        exploration: opt(&raw.exploration, Exploration::Ou),
        exploration_sigma: number(&raw.exploration_sigma, "exploration_sigma", 0.2, 0.0..=10.0)?,
        ou_theta: number(&raw.ou_theta, "ou_theta", 0.15, 0.0..=1.0)?,
        action_penalty: number(&raw.action_penalty, "action_penalty", 0.0, 0.0..=1e6)?,
        policy_delay: count(&raw.policy_delay, "policy_delay", 2, 1..=1_000)?,
        target_noise: number(&raw.target_noise, "target_noise", 0.2, 0.0..=10.0)?,
        target_noise_clip: number(&raw.target_noise_clip, "target_noise_clip", 0.5, 0.0..=10.0)?,
        checkpoint_every: count(&raw.checkpoint_every, "checkpoint_every", 100, 1..=10_000_000)?,
    };
    if learner.batch_size > learner.replay_capacity {
        let span = raw.batch_size.as_ref().or(raw.replay_capacity.as_ref()).map(|s| s.span());
        return Err(source.error(
            span,
            "learner.batch_size",
            ErrorKind::Inconsistent,
            format!("a batch of {} cannot come from a buffer of {}", learner.batch_size, learner.replay_capacity),
        ));
    }
    Ok(learner)
}

fn validate_reward(source: &Source, raw: RawReward, episode: &Episode) -> Result<Reward, ScenarioError> {
    let key = |k: &str| format!("reward.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64| value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, 0.0..=1e6));
    let length = |value: &Option<S<f64>>, k: &str, default: f64| value.as_ref().map_or(Ok(default), |v| positive(source, &key(k), v));
    Ok(Reward {
        distance_gain: number(&raw.distance_gain, "distance_gain", 10.0)?,
        far_distance: length(&raw.far_distance, "far_distance", 3.0)?,
        far_penalty: number(&raw.far_penalty, "far_penalty", 0.01)?,
        near_distance: length(&raw.near_distance, "near_distance", episode.capture_radius.max(1e-3))?,
        near_reward: number(&raw.near_reward, "near_reward", 0.1)?,
        capture_reward: number(&raw.capture_reward, "capture_reward", 10.0)?,
        crash_penalty: number(&raw.crash_penalty, "crash_penalty", 10.0)?,
        repulsion_penalty: number(&raw.repulsion_penalty, "repulsion_penalty", 1.0)?,
        repulsion_distance: length(&raw.repulsion_distance, "repulsion_distance", 0.3)?,
        spread_gain: number(&raw.spread_gain, "spread_gain", 0.01)?,
        approach_beta: number(&raw.approach_beta, "approach_beta", 0.1)?,
        approach_alpha: length(&raw.approach_alpha, "approach_alpha", 0.1)?,
        local_k1: number(&raw.local_k1, "local_k1", 1.0)?,
        local_k2: number(&raw.local_k2, "local_k2", 1.0)?,
        global_rho: number(&raw.global_rho, "global_rho", 0.1)?,
        global_gamma: length(&raw.global_gamma, "global_gamma", 0.1)?,
        target_gain: number(&raw.target_gain, "target_gain", 10.0)?,
        target_reward: number(&raw.target_reward, "target_reward", 10.0)?,
    })
}

fn validate_team(source: &Source, index: usize, arena: &Arena, raw: RawTeam) -> Result<Team, ScenarioError> {
    let key = |k: &str| format!("team[{index}].{k}");
    let command = raw.command.as_ref().map(|c| c.get_ref().clone()).unwrap_or_default();
    if let Some(c) = &raw.command
        && c.get_ref().first().is_none_or(|program| program.is_empty())
    {
        return Err(source.error(Some(c.span()), &key("command"), ErrorKind::OutOfRange, "the command needs a program".into()));
    }
    let count = raw.count.as_ref().map_or(Ok(1), |v| in_range(source, &key("count"), v, 1..=MAX_UAVS_PER_ARENA))?;
    let max_speed = raw.max_speed.as_ref().map_or(Ok(0.5), |v| in_range(source, &key("max_speed"), v, 0.0..=10.0))?;
    let inset = |b: [f64; 3], sign: f64| b.map(|c| c + sign * SPAWN_INSET);
    let spawn_min = raw.spawn_min.as_ref().map_or(Ok(inset(arena.bounds_min, 1.0)), |v| finite3(source, &key("spawn_min"), v))?;
    let spawn_max = match &raw.spawn_max {
        Some(v) => {
            below(source, &key("spawn_max"), &spawn_min, v)?;
            finite3(source, &key("spawn_max"), v)?
        }
        None => inset(arena.bounds_max, -1.0),
    };
    let inside = |p: &[f64; 3]| p.iter().enumerate().all(|(a, c)| (arena.bounds_min[a]..=arena.bounds_max[a]).contains(c));
    for (name, corner, span) in [("spawn_min", spawn_min, &raw.spawn_min), ("spawn_max", spawn_max, &raw.spawn_max)] {
        if !inside(&corner) {
            return Err(source.error(
                span.as_ref().map(|s| s.span()),
                &key(name),
                ErrorKind::Inconsistent,
                format!("{corner:?} lies outside the arena bounds {:?}..{:?}", arena.bounds_min, arena.bounds_max),
            ));
        }
    }
    let initial_speed = opt(&raw.initial_speed, [0.0, 0.0]);
    if let Some(s) = &raw.initial_speed
        && !(initial_speed[0] >= 0.0 && initial_speed[0] <= initial_speed[1] && initial_speed[1] <= 10.0)
    {
        return Err(source.error(
            Some(s.span()),
            &key("initial_speed"),
            ErrorKind::OutOfRange,
            format!("{initial_speed:?} must be a range [low, high] with 0 ≤ low ≤ high ≤ 10 m/s"),
        ));
    }
    let role = *raw.role.get_ref();
    let default_brain = if role == Role::Pursuer { Brain::PurePursuit } else { Brain::Linear };
    let brain = opt(&raw.brain, default_brain);
    let learn = opt(&raw.learn, brain == Brain::Actor);
    if learn && brain != Brain::Actor {
        return Err(source.error(
            raw.learn.as_ref().map(|l| l.span()),
            &key("learn"),
            ErrorKind::Inconsistent,
            format!("only an actor learns; this team's brain is {brain:?}"),
        ));
    }
    let control = opt(&raw.control, Control::Velocity);
    if brain == Brain::Actor && control == Control::RotorSpeed {
        return Err(source.error(
            raw.control.as_ref().map(|c| c.span()),
            &key("control"),
            ErrorKind::Inconsistent,
            "an actor's action is the velocity action; rotor-speed teams are scripted".into(),
        ));
    }
    if let Some(w) = &raw.weights
        && brain != Brain::Actor
    {
        return Err(source.error(Some(w.span()), &key("weights"), ErrorKind::Inconsistent, "weights load into an actor brain only".into()));
    }
    let action_penalty = match &raw.action_penalty {
        Some(v) if brain != Brain::Actor => {
            return Err(source.error(Some(v.span()), &key("action_penalty"), ErrorKind::Inconsistent, "only an actor's loss has an action penalty".into()));
        }
        Some(v) => Some(in_range(source, &key("action_penalty"), v, 0.0..=1e6)?),
        None => None,
    };
    Ok(Team {
        role,
        count,
        brain,
        learn,
        weights: raw.weights.map(|w| w.into_inner()),
        action_penalty,
        command,
        random_change_s: raw.random_change_s.as_ref().map_or(Ok(1.0), |v| positive(source, &key("random_change_s"), v))?,
        control,
        max_speed,
        spawn_min,
        spawn_max,
        initial_speed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, Path::new("s.toml"))
    }

    const MINIMAL: &str = "seed = 3\n[[team]]\nrole = \"pursuer\"\n[[team]]\nrole = \"evader\"\n";

    #[test]
    fn every_ready_scenario_is_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let files: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
        assert!(files.len() > 10, "{files:?}");
        for file in files {
            if let Err(e) = Scenario::load(&file) {
                panic!("{e}");
            }
        }
    }

    #[test]
    fn a_minimal_file_gets_the_documented_defaults() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.name, "s");
        assert_eq!((s.physics.physics_hz, s.physics.control_hz, s.physics.solver_iterations), (240, 48, 1));
        assert_eq!(s.arena.bounds_min, DEFAULT_BOUNDS_MIN);
        assert_eq!(s.teams[1].spawn_min, [-2.9, -2.9, 0.1]);
        assert_eq!(s.uavs_per_arena(), 2);
        assert_eq!((s.teams[0].brain, s.teams[1].brain), (Brain::PurePursuit, Brain::Linear));
    }

    #[test]
    fn the_resolved_copy_parses_back_to_the_same_scenario() {
        let text = format!("{MINIMAL}[[arena.obstacles]]\nshape = \"box\"\ncenter = [0.0, 0.0, 1.0]\nhalf_extents = [0.1, 0.1, 0.1]\n");
        let s = parse(&text).unwrap();
        let resolved = s.to_toml();
        assert_eq!(parse(&resolved).unwrap(), s, "{resolved}");
    }

    fn fails(text: &str, line: usize, key: &str, kind: ErrorKind) {
        let e = parse(text).unwrap_err();
        assert_eq!((e.line, e.key.as_str(), e.kind), (line, key, kind), "{e}");
        assert!(e.to_string().starts_with("s.toml"), "{e}");
    }

    #[test]
    fn each_kind_of_broken_file_names_its_line_and_key() {
        fails("", 0, "", ErrorKind::Empty);
        fails("# only a comment\n", 0, "", ErrorKind::Empty);
        fails("seed = \n", 1, "seed", ErrorKind::Syntax);
        fails(&format!("{MINIMAL}[physics]\nphysic_hz = 3\n"), 7, "physics.physic_hz", ErrorKind::UnknownKey);
        fails(&format!("{MINIMAL}[physics]\ncontrol_hz = \"fast\"\n"), 7, "physics.control_hz", ErrorKind::WrongType);
        fails(&format!("{MINIMAL}[physics]\nsolver_iterations = 0\n"), 7, "physics.solver_iterations", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[physics]\nphysics_hz = 240\ncontrol_hz = 50\n"), 8, "physics.control_hz", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[physics]\nflight = \"ballistic\"\n"), 7, "physics.flight", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}control = \"rotor-speed\"\n[physics]\nflight = \"kinematic\"\n"), 8, "physics.flight", ErrorKind::Inconsistent);
        let rotor_speed = parse(&format!("{MINIMAL}control = \"rotor-speed\"\n")).unwrap();
        assert!(rotor_speed.flown(Flight::Kinematic).unwrap_err().contains("rotor-speed"));
        fails("seed = 1\n", 0, "team", ErrorKind::MissingKey);
        fails(&format!("{MINIMAL}max_speed = -1.0\n"), 6, "team[1].max_speed", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}spawn_min = [0.0, 0.0, 5.0]\nspawn_max = [1.0, 1.0, 6.0]\n"), 6, "team[1].spawn_min", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[arena]\nbounds_max = [1.0, 1.0, -1.0]\n"), 7, "arena.bounds_max", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[arena]\nboundary = \"rubber\"\n"), 7, "arena.boundary", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[controller]\nherding = \"ceiling\"\n"), 7, "controller.herding", ErrorKind::OutOfRange);
        // The default arena is 3 m high: an inset of 1.5 m leaves the corner layout no room, but
        // the floor layout keeps it off the 6 m wide walls only.
        fails(&format!("{MINIMAL}[controller]\napollonius_weight = 1.0\ncorner_inset = 1.5\n"), 8, "controller.corner_inset", ErrorKind::Inconsistent);
        assert!(parse(&format!("{MINIMAL}[controller]\napollonius_weight = 1.0\nherding = \"floor\"\ncorner_inset = 1.5\n")).is_ok());
        fails(&format!("{MINIMAL}[[arena.obstacles]]\nshape = \"cone\"\n"), 7, "arena.obstacles[0].shape", ErrorKind::OutOfRange);
        fails(
            &format!("{MINIMAL}[[arena.obstacles]]\nshape = \"box\"\ncenter = [0.0, 0.0, 1.0]\nradius = 1.0\n"),
            9,
            "arena.obstacles[0].radius",
            ErrorKind::UnknownKey,
        );
        fails(&format!("{MINIMAL}count = 70\n"), 6, "team[1].count", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}count = 2\n"), 2, "team", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[episode]\nmax_s = 0.001\n"), 7, "episode.max_s", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}brain = \"telepathy\"\n"), 6, "team[1].brain", ErrorKind::OutOfRange);
    }

    #[test]
    fn the_evaders_velocity_lag_is_the_flights_unless_the_controller_names_one() {
        let flown = parse(MINIMAL).unwrap();
        assert_eq!(flown.evader_lag_s(), QUADROTOR_VELOCITY_LAG_S);
        assert_eq!(flown.clone().flown(Flight::Kinematic).unwrap().evader_lag_s(), 0.0);
        assert_eq!(parse(&format!("{MINIMAL}control = \"rotor-speed\"\n")).unwrap().evader_lag_s(), 0.0);
        let named = parse(&format!("{MINIMAL}[controller]\nevader_lag_s = 0.3\n")).unwrap();
        assert_eq!((named.evader_lag_s(), named.clone().flown(Flight::Kinematic).unwrap().evader_lag_s()), (0.3, 0.3));
        assert_eq!(parse(&named.to_toml()).unwrap(), named);
        fails(&format!("{MINIMAL}[controller]\nevader_lag_s = -0.1\n"), 7, "controller.evader_lag_s", ErrorKind::OutOfRange);
    }

    #[test]
    fn the_strike_distances_default_to_the_capture_radius_unless_named() {
        let c = parse(&format!("{MINIMAL}[episode]\ncapture_radius = 0.4\n")).unwrap().controller;
        assert_eq!((c.strike_distance, c.intercept_distance), (0.75 * 0.4, 2.0 * 0.75 * 0.4));
        let c = parse(&format!("{MINIMAL}[controller]\nstrike_distance = 0.05\n")).unwrap().controller;
        assert_eq!((c.strike_distance, c.intercept_distance), (0.05, 0.1));
        let named = parse(&format!("{MINIMAL}[controller]\nstrike_distance = 0.05\nintercept_distance = 0.5\n")).unwrap();
        assert_eq!((named.controller.strike_distance, named.controller.intercept_distance), (0.05, 0.5));
        assert_eq!(parse(&named.to_toml()).unwrap(), named);
        fails(&format!("{MINIMAL}[controller]\nintercept_distance = 0.0\n"), 7, "controller.intercept_distance", ErrorKind::OutOfRange);
    }

    #[test]
    fn a_team_action_penalty_replaces_the_learners_for_its_role_only() {
        let actors = "[learner]\naction_penalty = 0.5\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\naction_penalty = 2.0\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n";
        let s = parse(actors).unwrap();
        assert_eq!((s.learner_of(&s.teams[0]).action_penalty, s.learner_of(&s.teams[1]).action_penalty), (2.0, 0.5));
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        fails(&format!("{MINIMAL}action_penalty = 1.0\n"), 6, "team[1].action_penalty", ErrorKind::Inconsistent);
        fails(&actors.replace("2.0", "-1.0"), 6, "team[0].action_penalty", ErrorKind::OutOfRange);
        let two = format!("{actors}[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n");
        fails(&two, 3, "team[2].action_penalty", ErrorKind::Inconsistent);
    }

    #[test]
    fn an_arena_locks_the_axes_it_does_not_name() {
        assert_eq!(parse(MINIMAL).unwrap().arena.free_axes(), [true; 3]);
        let s = parse(&format!("{MINIMAL}[arena]\naxes = [\"x\"]\n")).unwrap();
        assert_eq!(s.arena.free_axes(), [true, false, false]);
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        fails(&format!("{MINIMAL}[arena]\naxes = []\n"), 7, "arena.axes", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[arena]\naxes = [\"x\", \"x\"]\n"), 7, "arena.axes", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[arena]\naxes = [\"w\"]\n"), 7, "arena.axes", ErrorKind::OutOfRange);
    }

    #[test]
    fn pipelines_split_the_episode_budget_and_refuse_what_they_cannot_run() {
        let s = parse(&format!("{MINIMAL}[arena]\ncount = 3\n[run]\nepisodes = 7\n[scale]\npipelines = 3\n")).unwrap();
        assert_eq!(s.total_arenas(), 9);
        assert_eq!((0..3).map(|p| s.pipeline_budget(p)).collect::<Vec<_>>(), [3, 2, 2]);
        assert_eq!(parse(&s.to_toml()).unwrap(), s);
        assert_eq!(parse(MINIMAL).unwrap().pipeline_budget(0), u64::from(parse(MINIMAL).unwrap().run.episodes));
        fails(&format!("{MINIMAL}[scale]\npipelines = 0\n"), 7, "scale.pipelines", ErrorKind::OutOfRange);
        fails(&format!("{MINIMAL}[run]\nepisodes = 2\n[scale]\npipelines = 3\n"), 9, "scale.pipelines", ErrorKind::Inconsistent);
        fails(&format!("{MINIMAL}[learner]\ncommand = [\"python3\"]\n[scale]\npipelines = 2\n"), 9, "scale.pipelines", ErrorKind::Inconsistent);
    }

    const SELF_PLAY: &str = "[self_play]\nsteps = 1000\nsuccesses = 2\ngoal = { center = [2.0, 0.0, 1.5], radius = 0.3 }\nsafe_area = { center = [-2.0, -2.0, 1.5], radius = 0.5 }\n[[team]]\nrole = \"pursuer\"\nbrain = \"actor\"\n[[team]]\nrole = \"evader\"\nbrain = \"actor\"\n";

    #[test]
    fn a_self_play_section_resolves_its_gate_and_parses_back() {
        let s = parse(SELF_PLAY).unwrap();
        let sp = s.self_play.unwrap();
        assert_eq!((sp.steps, sp.gate, sp.successes, sp.window), (1000, GateForm::Window, 2, 4), "the window defaults to twice the successes");
        assert_eq!(sp.safe_area, Target { center: [-2.0, -2.0, 1.5], radius: 0.5 });
        assert_eq!(parse(&s.to_toml()).unwrap(), s, "{}", s.to_toml());
        let consecutive = parse(&SELF_PLAY.replace("successes = 2", "successes = 2\ngate = \"consecutive\"")).unwrap();
        assert_eq!(consecutive.self_play.unwrap().window, 2);
        let mut targeted = s.clone();
        targeted.episode.evader_target = Some(sp.goal);
        assert_eq!(parse(&targeted.to_toml()).unwrap(), targeted);
    }

    #[test]
    fn a_broken_self_play_section_names_its_key() {
        fails(&SELF_PLAY.replace("successes = 2", "successes = 2\ngate = \"consecutive\"\nwindow = 3"), 5, "self_play.window", ErrorKind::Inconsistent);
        fails(&SELF_PLAY.replace("successes = 2", "successes = 4\nwindow = 3"), 4, "self_play.window", ErrorKind::Inconsistent);
        fails(&SELF_PLAY.replace("[2.0, 0.0, 1.5]", "[2.0, 0.0, 9.0]"), 4, "self_play.goal", ErrorKind::Inconsistent);
        fails(&SELF_PLAY.replace("radius = 0.5", "radius = 0.0"), 5, "self_play.safe_area", ErrorKind::OutOfRange);
        fails(&SELF_PLAY.replacen("brain = \"actor\"\n", "brain = \"pure-pursuit\"\n", 1), 1, "team[0].brain", ErrorKind::Inconsistent);
        fails(&SELF_PLAY.replace("steps = 1000\n", ""), 1, "self_play", ErrorKind::MissingKey);
        fails(&format!("{MINIMAL}[episode]\nevader_target = {{ center = [0.0, 0.0, -1.0], radius = 0.2 }}\n"), 7, "episode.evader_target", ErrorKind::Inconsistent);
    }
}
