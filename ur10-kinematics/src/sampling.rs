//! Reproducible random joint vectors and reachable shelf targets, for
//! tests, benchmarks and workspace studies.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::RngExt;

use crate::collision::KivaShelf;
use crate::robot::{DOF, Joints, Ur10Suction};

/// The seeded generator the sampling functions use: `rand`'s
/// [`Xoshiro256PlusPlus`](rand::rngs::Xoshiro256PlusPlus), named after its
/// algorithm so a seed gives the same samples on every platform.
pub fn seeded_rng(seed: u64) -> rand::rngs::Xoshiro256PlusPlus {
    rand::SeedableRng::seed_from_u64(seed)
}

/// Uniform random arm joint vector in `[−π, π)⁶`.
pub fn random_arm_joints<R: rand::Rng + ?Sized>(rng: &mut R) -> [f64; 6] {
    std::array::from_fn(|_| rng.random_range(-std::f64::consts::PI..std::f64::consts::PI))
}

/// A reachable TCP target inside a shelf bin with a witness configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShelfTarget {
    /// Bin letter.
    pub bin: char,
    /// TCP pose in `base_link`.
    pub pose: Isometry3<f64>,
    /// A joint vector (within limits) that reaches it.
    pub witness: Joints,
    /// True for a top-down approach (−z), false for a front approach (+x).
    pub top: bool,
}

/// `n` reachable targets spread over the 12 bins: TCP positions uniform in
/// each bin (3 cm inset), approach into the shelf (+x) or downwards (−z)
/// with a random tilt up to 15° and a random roll. A target is kept when the
/// closed-form IK at a random finger setting has a solution within limits
/// (the witness), so every target is reachable by construction.
pub fn shelf_targets(robot: &Ur10Suction, shelf: &KivaShelf, n: usize, seed: u64) -> Vec<ShelfTarget> {
    let mut rng = seeded_rng(seed);
    let mut out = Vec::with_capacity(n);
    let (lo, hi) = (robot.lower(), robot.upper());
    let mut attempts = 0usize;
    while out.len() < n && attempts < 200 * n + 1000 {
        attempts += 1;
        let bin = &shelf.bins[attempts % shelf.bins.len()];
        let inset = 0.03;
        let local = Vector3::new(
            rng.random_range(inset + 0.05..bin.size_m.x - inset),
            rng.random_range(-0.5 * bin.size_m.y + inset..0.5 * bin.size_m.y - inset),
            rng.random_range(inset + 0.03..bin.size_m.z - inset),
        );
        let p = bin.base_from_bin * nalgebra::Point3::from(local);
        let top = rng.random_bool(0.5);
        // TCP z axis: +x (front) = Ry(π/2); −z (top) = Ry(π).
        let base = UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            if top { std::f64::consts::PI } else { std::f64::consts::FRAC_PI_2 },
        );
        let tilt_axis = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0);
        let tilt = UnitQuaternion::from_scaled_axis(
            tilt_axis.try_normalize(1e-9).unwrap_or(Vector3::x()) * rng.random_range(0.0..15f64.to_radians()),
        );
        let roll = UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        let pose = Isometry3::from_parts(Translation3::from(p.coords), tilt * base * roll);
        let q7 = rng.random_range(0.0..0.36);
        let q8 = if top { rng.random_range(1.2..std::f64::consts::FRAC_PI_2) } else { rng.random_range(0.0..0.4) };
        let sols = robot.analytic_ik(&pose, q7, q8, 0.0);
        if let Some(s) = sols.iter().find(|s| (0..6).all(|j| s.q[j] >= lo[j] && s.q[j] <= hi[j])) {
            let mut w = [0.0; DOF];
            w[..6].copy_from_slice(&s.q);
            w[6] = q7;
            w[7] = q8;
            out.push(ShelfTarget { bin: bin.name, pose, witness: w, top });
        }
    }
    out
}
