//! The paper's velocity action [v_x, v_y, v_z, v_m] ∈ [−1, 1]⁴: a direction and a speed
//! fraction; the target velocity is max_speed · |v_m| · v/‖v‖ (zero for a zero direction).
//! Physics flies it; the controller fuses actions as velocities and turns the sum back.

use glam::DVec3;

use crate::scenario::ActionSpace;

/// The action as a velocity in units of the team's maximum speed (‖·‖ ≤ 1). Components outside
/// [−1, 1] are clipped and non-finite ones read as zero, so the result is always finite.
pub fn action_velocity(action: [f32; 4]) -> DVec3 {
    let a = action.map(|c| if c.is_finite() { f64::from(c.clamp(-1.0, 1.0)) } else { 0.0 });
    let dir = DVec3::new(a[0], a[1], a[2]);
    let norm = dir.length();
    if norm == 0.0 { DVec3::ZERO } else { dir * (a[3].abs() / norm) }
}

/// The action that flies `velocity` (in units of the maximum speed), limited to full speed; a
/// zero or non-finite velocity gives hover.
pub fn velocity_action(velocity: DVec3) -> [f32; 4] {
    let speed = velocity.length();
    if speed > 0.0 && speed.is_finite() {
        let dir = velocity / speed;
        [dir.x as f32, dir.y as f32, dir.z as f32, speed.min(1.0) as f32]
    } else {
        [0.0; 4]
    }
}

/// A learned actor's outputs `a` as they fly, in place: the velocity action's length capped at
/// full speed (beyond it every output of a direction flies the same velocity); the paper's as
/// they are. Transitions carry these, so that the critic learns one value per flown velocity.
pub fn cap_outputs(space: ActionSpace, a: &mut [f32]) {
    if space == ActionSpace::Velocity {
        let length = a.iter().map(|x| x * x).sum::<f32>().sqrt();
        if length > 1.0 {
            a.iter_mut().for_each(|x| *x /= length);
        }
    }
}

/// The paper's four numbers for a learned actor's outputs `a` under `[learner] action`.
pub fn flown_action(space: ActionSpace, a: &[f32]) -> [f32; 4] {
    match space {
        // velocity_action caps the length at full speed and keeps a zero velocity a hover.
        ActionSpace::Velocity => velocity_action(DVec3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]))),
        ActionSpace::Paper => [a[0], a[1], a[2], a[3]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_and_velocities_convert_both_ways() {
        let close = |a: DVec3, b: DVec3| (a - b).length() < 1e-6;
        assert!(close(action_velocity([0.6, 0.8, 0.0, -0.5]), DVec3::new(0.3, 0.4, 0.0)));
        // Clipped to [−1, 1] first: (3, 4) reads as (1, 1).
        assert!(close(action_velocity([3.0, 4.0, 0.0, 1.0]), DVec3::new(1.0, 1.0, 0.0).normalize()));
        assert_eq!(action_velocity([0.0, 0.0, 0.0, 1.0]), DVec3::ZERO);
        assert_eq!(action_velocity([f32::NAN, 0.0, f32::INFINITY, 1.0]), DVec3::ZERO);
        let near = |a: [f32; 4], b: [f32; 4]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(near(velocity_action(DVec3::new(0.0, 0.3, 0.4)), [0.0, 0.6, 0.8, 0.5]));
        assert!(near(velocity_action(DVec3::new(0.0, 3.0, 4.0)), [0.0, 0.6, 0.8, 1.0]), "limited to full speed");
        assert_eq!(velocity_action(DVec3::splat(f64::NAN)), [0.0; 4]);
        let a = [0.6f32, 0.0, -0.8, 0.25];
        assert!(near(velocity_action(action_velocity(a)), a));
    }

    #[test]
    fn a_velocity_action_flies_its_outputs_capped_at_full_speed() {
        let close = |a: [f32; 4], v: DVec3| (action_velocity(a) - v).length() < 1e-6;
        assert!(close(flown_action(ActionSpace::Velocity, &[0.3, -0.4, 0.0]), DVec3::new(0.3, -0.4, 0.0)));
        assert!(close(flown_action(ActionSpace::Velocity, &[1.0, 1.0, 0.0]), DVec3::new(1.0, 1.0, 0.0).normalize()));
        assert!(close(flown_action(ActionSpace::Velocity, &[0.0, 0.0, 0.0]), DVec3::ZERO));
        // Small outputs fly small velocities: no flat spot where an actor starts.
        assert!(close(flown_action(ActionSpace::Velocity, &[0.008, 0.0, 0.0]), DVec3::new(0.008, 0.0, 0.0)));
        assert_eq!(flown_action(ActionSpace::Paper, &[0.6, 0.0, -0.8, 0.25]), [0.6, 0.0, -0.8, 0.25]);
        let mut beyond = [1.0, 1.0, 0.0];
        cap_outputs(ActionSpace::Velocity, &mut beyond);
        assert!(
            close(flown_action(ActionSpace::Velocity, &beyond), DVec3::new(1.0, 1.0, 0.0).normalize()),
            "capped outputs fly the same"
        );
        assert!((beyond[0] - 0.5f32.sqrt()).abs() < 1e-6 && beyond[2] == 0.0, "{beyond:?}");
        let mut within = [0.3, -0.4, 0.0];
        cap_outputs(ActionSpace::Velocity, &mut within);
        assert_eq!(within, [0.3, -0.4, 0.0]);
    }
}
