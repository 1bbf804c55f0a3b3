//! f64 math for forces and control (glam's double-precision types, re-exported by rapier), and the
//! conversions to rapier's f32 types at the engine boundary.

pub use rapier3d::glamx::{DMat3, DQuat, DVec3};
use rapier3d::math::{Rotation, Vector};

/// Roll, pitch, yaw of a body→world quaternion, as Bullet's `getEulerFromQuaternion`
/// (`btQuaternion::getEulerZYX`, with its ±0.99999 gimbal guard) computes them.
pub fn euler_from_quat(q: DQuat) -> DVec3 {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let sarg = -2.0 * (x * z - w * y);
    if sarg <= -0.99999 {
        DVec3::new(0.0, -0.5 * std::f64::consts::PI, 2.0 * x.atan2(-y))
    } else if sarg >= 0.99999 {
        DVec3::new(0.0, 0.5 * std::f64::consts::PI, 2.0 * (-x).atan2(y))
    } else {
        let (sqx, sqy, sqz, sqw) = (x * x, y * y, z * z, w * w);
        DVec3::new(
            (2.0 * (y * z + w * x)).atan2(sqw - sqx - sqy + sqz),
            sarg.asin(),
            (2.0 * (x * y + w * z)).atan2(sqw + sqx - sqy - sqz),
        )
    }
}

pub fn to_f64(v: Vector) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

pub fn to_f32(v: DVec3) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

pub fn quat_to_f64(q: Rotation) -> DQuat {
    DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64)
}

pub fn quat_to_f32(q: DQuat) -> Rotation {
    Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trips_a_tilted_yawed_attitude() {
        let q = DQuat::from_euler(rapier3d::glamx::EulerRot::ZYX, 0.7, -0.2, 0.3);
        let rpy = euler_from_quat(q);
        assert!((rpy - DVec3::new(0.3, -0.2, 0.7)).abs().max_element() < 1e-12, "{rpy:?}");
    }
}
