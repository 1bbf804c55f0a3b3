//! `[reward]`: the paper's Eqs. 3–7 and their constants.

use serde::{Deserialize, Serialize};

use super::episode::Episode;
use super::error::{ErrorKind, ScenarioError};
use super::learner::Learner;
use super::source::{S, Source, in_range, opt, positive};

/// How several pursuers are paid (`[reward] pursuers`); one pursuer always gets Eq. 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PursuersReward {
    /// The paper's Eqs. 4–7: spacing, approach and the centroid's approach, levels paid each tick.
    Team,
    /// Each pursuer Eq. 3 for its own distance to the evader, as if it were alone: progress is
    /// paid, not nearness, so a capture is worth more than staying near (Eqs. 5 and 7 pay up to
    /// β/α + ρ/γ a tick near the evader, a stream that a capture ends).
    Each,
}

/// `[reward]`: the paper's Eq. 3 (1v1) and Eqs. 4–7 (many-vs-one). The paper gives no values;
/// these defaults are ours (scenarios/README.md says why).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reward {
    /// How several pursuers are paid.
    pub pursuers: PursuersReward,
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
    /// Potential-based shaping of the capture hold (ours): every pursuer gets this times the
    /// change of the hold's progress (0 to 1) in a tick, so a hold that breaks (or a crash
    /// during one) charges back what it paid and only a completed hold keeps it. Without it a
    /// learner with a horizon shorter than the hold sees nothing of the capture but `near_reward`,
    /// which pays as well for hovering in and out of the radius.
    pub hold_gain: f64,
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

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawReward {
    pub(super) pursuers: Option<S<PursuersReward>>,
    pub(super) distance_gain: Option<S<f64>>,
    pub(super) far_distance: Option<S<f64>>,
    pub(super) far_penalty: Option<S<f64>>,
    pub(super) near_distance: Option<S<f64>>,
    pub(super) near_reward: Option<S<f64>>,
    pub(super) capture_reward: Option<S<f64>>,
    pub(super) hold_gain: Option<S<f64>>,
    pub(super) crash_penalty: Option<S<f64>>,
    pub(super) repulsion_penalty: Option<S<f64>>,
    pub(super) repulsion_distance: Option<S<f64>>,
    pub(super) spread_gain: Option<S<f64>>,
    pub(super) approach_beta: Option<S<f64>>,
    pub(super) approach_alpha: Option<S<f64>>,
    local_k1: Option<S<f64>>,
    local_k2: Option<S<f64>>,
    pub(super) global_rho: Option<S<f64>>,
    pub(super) global_gamma: Option<S<f64>>,
    pub(super) target_gain: Option<S<f64>>,
    pub(super) target_reward: Option<S<f64>>,
}

pub(super) fn validate_reward(source: &Source, raw: RawReward, episode: &Episode) -> Result<Reward, ScenarioError> {
    let key = |k: &str| format!("reward.{k}");
    let number = |value: &Option<S<f64>>, k: &str, default: f64| {
        value.as_ref().map_or(Ok(default), |v| in_range(source, &key(k), v, 0.0..=1e6))
    };
    let length = |value: &Option<S<f64>>, k: &str, default: f64| {
        value.as_ref().map_or(Ok(default), |v| positive(source, &key(k), v))
    };
    Ok(Reward {
        pursuers: opt(&raw.pursuers, PursuersReward::Team),
        distance_gain: number(&raw.distance_gain, "distance_gain", 10.0)?,
        far_distance: length(&raw.far_distance, "far_distance", 3.0)?,
        far_penalty: number(&raw.far_penalty, "far_penalty", 0.01)?,
        near_distance: length(&raw.near_distance, "near_distance", episode.capture_radius.max(1e-3))?,
        near_reward: number(&raw.near_reward, "near_reward", 0.1)?,
        capture_reward: number(&raw.capture_reward, "capture_reward", 10.0)?,
        hold_gain: number(&raw.hold_gain, "hold_gain", 0.0)?,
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

/// A learning pursuer must be paid more for completing a capture than for staying near the
/// evader: `near_reward` every tick within `near_distance` is worth up to
/// near_reward · action_repeat / (1 − γ) over the built-in learner's horizon, and a capture ends
/// that stream. Where it is worth more than `capture_reward + hold_gain`, the learned pursuer
/// learns to hover in and out of the radius and not to capture.
pub(super) fn check_capture_pays(
    source: &Source,
    span: Option<std::ops::Range<usize>>,
    reward: &Reward,
    learner: &Learner,
) -> Result<(), ScenarioError> {
    let near_stream = reward.near_reward * f64::from(learner.action_repeat) / (1.0 - learner.gamma).max(1e-9);
    let capture = reward.capture_reward + reward.hold_gain;
    if near_stream > capture {
        return Err(source.error(
            span,
            "reward.near_reward",
            ErrorKind::Inconsistent,
            format!(
                "staying within near_distance pays up to near_reward · [learner] action_repeat / (1 − gamma) = \
                 {near_stream:.3}, more than a capture's capture_reward + hold_gain = {capture:.3}: a learned \
                 pursuer would learn to hover instead of capturing; raise hold_gain or capture_reward, or lower \
                 near_reward"
            ),
        ));
    }
    Ok(())
}
