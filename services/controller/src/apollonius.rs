//! Apollonius circles (spheres in 3-D) of a pursuer P and an evader E with speed ratio
//! k = v_E / v_P: the boundary ‖X − E‖ = k‖X − P‖ between the points the evader reaches first and
//! those the pursuer reaches first, both flying straight at full speed (the paper's §3.2, after
//! Barnhill 1975).
//!
//! - k < 1 (slower evader): the evader's region is the ball with centre (E − k²P)/(1 − k²) and
//!   radius k‖P − E‖/(1 − k²).
//! - k > 1 (faster evader): the pursuer's region is the ball with centre (k²P − E)/(k² − 1) and
//!   radius k‖P − E‖/(k² − 1). Seen from E it covers a cone of half-angle asin(1/k) whatever the
//!   distance, so several pursuers hold the evader only if their cones close around it.
//! - k = 1: the plane bisecting PE.
//!
//! Everything here is finite for coincident points and zero directions.

use glam::DVec3;

/// |k − 1| below which the boundary is taken as the bisecting plane.
const UNIT_RATIO_TOLERANCE: f64 = 1e-9;

/// The region boundary of one pursuer–evader pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Apollonius {
    /// k < 1: the points the evader reaches first.
    EvaderBall { centre: DVec3, radius: f64 },
    /// k > 1: the points the pursuer reaches first.
    PursuerBall { centre: DVec3, radius: f64 },
    /// k = 1: the evader reaches first the side `normal` (unit, from P toward E) points to;
    /// `normal` is zero when P = E.
    Bisector { point: DVec3, normal: DVec3 },
}

impl Apollonius {
    /// The boundary for pursuer `p`, evader `e` and speed ratio `k` (≥ 0).
    pub fn new(p: DVec3, e: DVec3, k: f64) -> Self {
        let distance = p.distance(e);
        let k2 = k * k;
        if (k - 1.0).abs() < UNIT_RATIO_TOLERANCE {
            Self::Bisector { point: (p + e) * 0.5, normal: (e - p).normalize_or_zero() }
        } else if k < 1.0 {
            Self::EvaderBall { centre: (e - k2 * p) / (1.0 - k2), radius: k * distance / (1.0 - k2) }
        } else {
            Self::PursuerBall { centre: (k2 * p - e) / (k2 - 1.0), radius: k * distance / (k2 - 1.0) }
        }
    }

    /// Whether the evader reaches `x` strictly before the pursuer.
    pub fn evader_first(&self, x: DVec3) -> bool {
        match *self {
            Self::EvaderBall { centre, radius } => x.distance(centre) < radius,
            Self::PursuerBall { centre, radius } => x.distance(centre) > radius,
            Self::Bisector { point, normal } => (x - point).dot(normal) > 0.0,
        }
    }
}

/// Where an evader at `e` flying straight along `dir` at full speed is first met by a pursuer at
/// `p` flying straight at full speed: the nearest point of the ray on the Apollonius boundary.
/// For k < 1 it always exists: it is the evader's best escape point toward `dir`, the farthest it
/// gets that way. For k ≥ 1 it exists only if the ray enters the pursuer's region. `None` also
/// for a zero `dir`, and for a pursuer that cannot move (k infinite).
pub fn interception(p: DVec3, e: DVec3, dir: DVec3, k: f64) -> Option<DVec3> {
    ray_to_boundary(p, e, dir, k).map(|t| e + dir.normalize() * t)
}

/// Distance along the ray from `e` along `dir` to the Apollonius boundary (see [`interception`]).
pub fn ray_to_boundary(p: DVec3, e: DVec3, dir: DVec3, k: f64) -> Option<f64> {
    let u = dir.try_normalize()?;
    if !k.is_finite() {
        return None;
    }
    let w = e - p;
    let (uw, ww, k2) = (u.dot(w), w.length_squared(), k * k);
    if ww == 0.0 {
        return Some(0.0);
    }
    // ‖t u‖² = k² ‖w + t u‖²  ⇔  (1 − k²) t² − 2k² (u·w) t − k² ‖w‖² = 0.
    let (a, b, c) = (1.0 - k2, -2.0 * k2 * uw, -k2 * ww);
    if (k - 1.0).abs() < UNIT_RATIO_TOLERANCE {
        return (uw < 0.0).then(|| -ww / (2.0 * uw));
    }
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return None;
    }
    let root = discriminant.sqrt();
    // The smallest non-negative root (for k < 1 one root is negative, one positive).
    let (t1, t2) = ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a));
    [t1.min(t2), t1.max(t2)].into_iter().find(|t| *t >= 0.0 && t.is_finite())
}

/// Half-angle of the cone that a faster evader (k > 1) cannot cross without entering a pursuer's
/// region: asin(1/k). `None` for k ≤ 1, where the pursuer's region surrounds the evader.
pub fn blocked_half_angle(k: f64) -> Option<f64> {
    (k > 1.0).then(|| (1.0 / k).asin())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn on_boundary(p: DVec3, e: DVec3, k: f64, x: DVec3) -> f64 {
        (x.distance(e) - k * x.distance(p)).abs()
    }

    fn v3() -> impl Strategy<Value = DVec3> {
        (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
    }

    #[test]
    fn the_balls_are_the_circles_of_the_stated_formulas() {
        let (p, e) = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
        // k = 1/1.5 (the paper's code's δ = 1.5): centre (E − k²P)/(1 − k²) = 1.8 E, radius 1.2.
        let Apollonius::EvaderBall { centre, radius } = Apollonius::new(p, e, 1.0 / 1.5) else { panic!() };
        assert!((centre - DVec3::new(1.8, 0.0, 0.0)).length() < 1e-12 && (radius - 1.2).abs() < 1e-12);
        // k = 1.3: centre (k²P − E)/(k² − 1) = −E/0.69, radius 1.3/0.69.
        let Apollonius::PursuerBall { centre, radius } = Apollonius::new(p, e, 1.3) else { panic!() };
        assert!((centre.x + 1.0 / 0.69).abs() < 1e-12 && (radius - 1.3 / 0.69).abs() < 1e-12);
        let Apollonius::Bisector { point, normal } = Apollonius::new(p, e, 1.0) else { panic!() };
        assert_eq!((point, normal), (DVec3::new(0.5, 0.0, 0.0), DVec3::X));
    }

    #[test]
    fn the_cone_a_faster_evader_cannot_cross_is_asin_of_the_inverse_ratio() {
        let half = blocked_half_angle(1.3).unwrap();
        assert!((half.to_degrees() - 50.28).abs() < 0.01);
        // A ray just inside the cone meets the pursuer's ball, one just outside does not.
        let (p, e) = (DVec3::new(2.0, 0.0, 0.0), DVec3::ZERO);
        let toward = |a: f64| DVec3::new(a.cos(), a.sin(), 0.0);
        assert!(interception(p, e, toward(half - 1e-6), 1.3).is_some());
        assert!(interception(p, e, toward(half + 1e-6), 1.3).is_none());
        assert_eq!(blocked_half_angle(1.0), None);
    }

    #[test]
    fn at_equal_speeds_the_evader_is_met_on_the_bisecting_plane_if_it_heads_for_the_pursuer() {
        let (p, e) = (DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0));
        assert_eq!(interception(p, e, DVec3::new(-1.0, 0.0, 0.0), 1.0), Some(DVec3::new(1.0, 0.0, 0.0)));
        let x = interception(p, e, DVec3::new(-1.0, 1.0, 0.0), 1.0).unwrap();
        assert!(on_boundary(p, e, 1.0, x) < 1e-12 && (x.x - 1.0).abs() < 1e-12);
        assert_eq!(interception(p, e, DVec3::new(1.0, 1.0, 0.0), 1.0), None);
    }

    proptest! {
        #[test]
        fn interception_points_lie_on_the_circle(p in v3(), e in v3(), dir in v3(), k in 0.05..3.0f64) {
            prop_assume!(p.distance(e) > 1e-3 && dir.length() > 1e-3);
            if let Some(x) = interception(p, e, dir, k) {
                prop_assert!(on_boundary(p, e, k, x) < 1e-7 * (1.0 + x.distance(e)), "{x} off the circle");
            } else {
                prop_assert!(k >= 1.0, "a slower evader is always met");
            }
        }

        #[test]
        fn a_slower_evaders_escape_point_is_the_farthest_it_gets(p in v3(), e in v3(), dir in v3(), k in 0.05..0.95f64) {
            prop_assume!(p.distance(e) > 1e-2 && dir.length() > 1e-3);
            let u = dir.normalize();
            let t = ray_to_boundary(p, e, dir, k).unwrap();
            let region = Apollonius::new(p, e, k);
            prop_assert!(region.evader_first(e + u * (t * 0.99)));
            prop_assert!(!region.evader_first(e + u * (t * 1.01 + 1e-9)));
            // On the ray the evader takes t/v_E, the pursuer its straight distance over v_P.
            let x = e + u * t;
            prop_assert!((t - k * x.distance(p)).abs() < 1e-7 * (1.0 + t));
        }

        #[test]
        fn region_membership_matches_the_arrival_times(p in v3(), e in v3(), x in v3(), k in 0.05..3.0f64) {
            let margin = x.distance(e) - k * x.distance(p);
            prop_assume!(margin.abs() > 1e-6);
            prop_assert_eq!(Apollonius::new(p, e, k).evader_first(x), margin < 0.0);
        }

        #[test]
        fn degenerate_inputs_stay_finite(p in v3(), k in 0.0..3.0f64, dir in v3()) {
            let region = Apollonius::new(p, p, k);
            let finite = match region {
                Apollonius::EvaderBall { centre, radius } | Apollonius::PursuerBall { centre, radius } => centre.is_finite() && radius.is_finite(),
                Apollonius::Bisector { point, normal } => point.is_finite() && normal.is_finite(),
            };
            prop_assert!(finite);
            prop_assert_eq!(interception(p, p, dir, k).map(|x| x.is_finite()), dir.try_normalize().map(|_| true));
            prop_assert_eq!(interception(p, p + DVec3::X, DVec3::ZERO, k), None);
        }
    }
}
