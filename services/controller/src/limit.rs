//! Keeps commands inside what physics accepts: velocity actions in [−1, 1]⁴, RPMs ≥ 0, and every
//! non-finite component replaced by zero (and counted).

use boidspe_shared::scenario::CommandKind;

/// Limits `command` for a UAV of the given control mode; returns how many components were not
/// finite.
pub fn limit(control: CommandKind, command: &mut [f32; 4]) -> u32 {
    let mut rejected = 0;
    for c in command.iter_mut() {
        if !c.is_finite() {
            *c = 0.0;
            rejected += 1;
        }
        *c = match control {
            CommandKind::Velocity => c.clamp(-1.0, 1.0),
            CommandKind::RotorSpeed => c.max(0.0),
        };
    }
    rejected
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_actions_are_clipped_and_non_finite_parts_zeroed() {
        let mut a = [2.0, -3.0, f32::NAN, 0.5];
        assert_eq!(limit(CommandKind::Velocity, &mut a), 1);
        assert_eq!(a, [1.0, -1.0, 0.0, 0.5]);
        let mut r = [15000.0, -1.0, f32::INFINITY, 0.0];
        assert_eq!(limit(CommandKind::RotorSpeed, &mut r), 1);
        assert_eq!(r, [15000.0, 0.0, 0.0, 0.0]);
    }
}
