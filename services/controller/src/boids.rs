//! The three Boids rules among pursuers, in 3-D (the paper's §3.2, after Reynolds via Bajec et
//! al. 2007): F = K1 f_separation + K2 f_cohesion + K3 f_alignment. Not the Olfati-Saber α-lattice
//! of the paper's public code.
//!
//! Each rule is a velocity adjustment in units of the pursuer's maximum speed:
//! - separation: from each neighbour closer than `separation_radius`, a push of magnitude
//!   1 − d/r (1 at contact, 0 at the radius) straight away from it;
//! - cohesion: toward the centroid of the neighbours within `neighbour_radius`, the offset over
//!   that radius (at most 1);
//! - alignment: the neighbours' mean velocity minus one's own, over the maximum speed.
//!
//! Finite for coincident positions (pushed apart along a fixed axis by index order), zero
//! velocities and flocks of one.

use glam::DVec3;

/// Gains and radii of the rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoidsParams {
    pub k_separation: f64,
    pub k_cohesion: f64,
    pub k_alignment: f64,
    /// m: neighbours closer than this repel.
    pub separation_radius: f64,
    /// m: neighbours within this count for cohesion and alignment.
    pub neighbour_radius: f64,
    /// m/s: scales alignment into a fraction of full speed.
    pub max_speed: f64,
}

/// One member of the flock.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Boid {
    pub position: DVec3,
    pub velocity: DVec3,
}

/// Below this distance (m) two boids count as coincident.
const COINCIDENT: f64 = 1e-9;

/// The three rules for member `me` of `flock`, unweighted: (separation, cohesion, alignment).
pub fn rules(params: &BoidsParams, flock: &[Boid], me: usize) -> (DVec3, DVec3, DVec3) {
    let own = flock[me];
    let mut separation = DVec3::ZERO;
    let (mut centroid, mut heading, mut neighbours) = (DVec3::ZERO, DVec3::ZERO, 0u32);
    for (i, other) in flock.iter().enumerate().filter(|(i, _)| *i != me) {
        let away = own.position - other.position;
        let d = away.length();
        if d < params.separation_radius {
            let dir = if d > COINCIDENT {
                away / d
            } else if me > i {
                DVec3::X
            } else {
                -DVec3::X
            };
            separation += dir * (1.0 - d / params.separation_radius);
        }
        if d <= params.neighbour_radius {
            centroid += other.position;
            heading += other.velocity;
            neighbours += 1;
        }
    }
    if neighbours == 0 {
        return (separation, DVec3::ZERO, DVec3::ZERO);
    }
    let n = f64::from(neighbours);
    let cohesion = (centroid / n - own.position) / params.neighbour_radius;
    let alignment = if params.max_speed > 0.0 { (heading / n - own.velocity) / params.max_speed } else { DVec3::ZERO };
    (separation, cohesion, alignment)
}

/// F = K1 f_separation + K2 f_cohesion + K3 f_alignment for member `me`.
pub fn force(params: &BoidsParams, flock: &[Boid], me: usize) -> DVec3 {
    let (separation, cohesion, alignment) = rules(params, flock, me);
    params.k_separation * separation + params.k_cohesion * cohesion + params.k_alignment * alignment
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const PARAMS: BoidsParams = BoidsParams {
        k_separation: 1.0,
        k_cohesion: 1.0,
        k_alignment: 1.0,
        separation_radius: 0.5,
        neighbour_radius: 2.0,
        max_speed: 0.5,
    };

    fn at(x: f64, y: f64, z: f64) -> Boid {
        Boid { position: DVec3::new(x, y, z), velocity: DVec3::ZERO }
    }

    #[test]
    fn separation_pushes_close_neighbours_apart() {
        let flock = [at(0.0, 0.0, 1.0), at(0.2, 0.0, 1.0)];
        let (sep0, _, _) = rules(&PARAMS, &flock, 0);
        let (sep1, _, _) = rules(&PARAMS, &flock, 1);
        assert!(sep0.x < 0.0 && sep1.x > 0.0 && (sep0 + sep1).length() < 1e-12);
        assert!((sep0.length() - 0.6).abs() < 1e-12, "1 − 0.2/0.5");
        // Beyond the radius: no push.
        assert_eq!(rules(&PARAMS, &[at(0.0, 0.0, 1.0), at(0.6, 0.0, 1.0)], 0).0, DVec3::ZERO);
    }

    #[test]
    fn cohesion_pulls_toward_the_neighbours_centroid() {
        let flock = [at(0.0, 0.0, 1.0), at(1.0, 1.0, 1.0), at(1.0, -1.0, 1.0), at(9.0, 0.0, 1.0)];
        let (_, coh, _) = rules(&PARAMS, &flock, 0);
        // The far one is not a neighbour: the centroid is (1, 0, 1).
        assert!((coh - DVec3::new(0.5, 0.0, 0.0)).length() < 1e-12, "{coh}");
    }

    #[test]
    fn alignment_matches_the_neighbours_velocity() {
        let mut flock = [at(0.0, 0.0, 1.0), at(1.0, 0.0, 1.0), at(0.0, 1.0, 1.0)];
        flock[1].velocity = DVec3::new(0.0, 0.5, 0.0);
        flock[2].velocity = DVec3::new(0.0, 0.5, 0.0);
        flock[0].velocity = DVec3::new(0.5, 0.0, 0.0);
        let (_, _, align) = rules(&PARAMS, &flock, 0);
        assert!((align - DVec3::new(-1.0, 1.0, 0.0)).length() < 1e-12, "{align}");
        // Following the rule for a short time brings the velocity to the mean.
        flock[0].velocity += align * PARAMS.max_speed;
        assert_eq!(rules(&PARAMS, &flock, 0).2, DVec3::ZERO);
    }

    #[test]
    fn the_force_weights_the_rules() {
        let flock = [at(0.0, 0.0, 1.0), at(0.25, 0.0, 1.0)];
        let only_separation = BoidsParams { k_cohesion: 0.0, k_alignment: 0.0, k_separation: 2.0, ..PARAMS };
        assert!((force(&only_separation, &flock, 0) - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-12);
        assert_eq!(force(&PARAMS, &flock[..1], 0), DVec3::ZERO, "a flock of one feels nothing");
    }

    proptest! {
        #[test]
        fn no_nan_on_degenerate_flocks(n in 1usize..6, spread in prop::sample::select(vec![0.0, 1e-12, 0.1, 3.0]), seed in 0u64..1000) {
            // Positions on a tiny or coincident cluster, zero or equal velocities.
            let flock: Vec<Boid> = (0..n).map(|i| {
                let f = ((seed + i as u64) % 7) as f64;
                Boid { position: DVec3::new(f * spread, 0.0, 1.0), velocity: DVec3::ZERO }
            }).collect();
            let standing = BoidsParams { max_speed: 0.0, ..PARAMS };
            for me in 0..n {
                prop_assert!(force(&PARAMS, &flock, me).is_finite());
                prop_assert!(force(&standing, &flock, me).is_finite());
            }
            if n == 2 && spread == 0.0 {
                // Coincident pair: pushed apart, in opposite directions.
                let (a, b) = (rules(&PARAMS, &flock, 0).0, rules(&PARAMS, &flock, 1).0);
                prop_assert!(a.length() > 0.0 && (a + b).length() < 1e-12);
            }
        }
    }
}
