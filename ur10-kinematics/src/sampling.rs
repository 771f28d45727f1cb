//! Reproducible random joint vectors and reachable shelf targets, for
//! tests, benchmarks and workspace studies.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::collision::KivaShelf;
use crate::robot::{DOF, Joints, Ur10Suction};

/// A small deterministic generator (xorshift64*), so results are
/// reproducible across platforms without a `rand` dependency.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed (0 is remapped).
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// Uniform random arm joint vector in `[−π, π)⁶`.
pub fn random_arm_joints(rng: &mut Rng) -> [f64; 6] {
    std::array::from_fn(|_| rng.range(-std::f64::consts::PI, std::f64::consts::PI))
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
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(n);
    let (lo, hi) = (robot.lower(), robot.upper());
    let mut attempts = 0usize;
    while out.len() < n && attempts < 200 * n + 1000 {
        attempts += 1;
        let bin = &shelf.bins[attempts % shelf.bins.len()];
        let inset = 0.03;
        let local = Vector3::new(
            rng.range(inset + 0.05, bin.size_m.x - inset),
            rng.range(-0.5 * bin.size_m.y + inset, 0.5 * bin.size_m.y - inset),
            rng.range(inset + 0.03, bin.size_m.z - inset),
        );
        let p = bin.base_from_bin * nalgebra::Point3::from(local);
        let top = rng.uniform() < 0.5;
        // TCP z axis: +x (front) = Ry(π/2); −z (top) = Ry(π).
        let base = UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            if top { std::f64::consts::PI } else { std::f64::consts::FRAC_PI_2 },
        );
        let tilt_axis = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0);
        let tilt = UnitQuaternion::from_scaled_axis(
            tilt_axis.try_normalize(1e-9).unwrap_or(Vector3::x()) * rng.range(0.0, 15f64.to_radians()),
        );
        let roll =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.range(-std::f64::consts::PI, std::f64::consts::PI));
        let pose = Isometry3::from_parts(Translation3::from(p.coords), tilt * base * roll);
        let q7 = rng.range(0.0, 0.36);
        let q8 = if top { rng.range(1.2, std::f64::consts::FRAC_PI_2) } else { rng.range(0.0, 0.4) };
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
