//! Closed-form forward and inverse kinematics of the 6-DoF UR arm family in
//! Denavit–Hartenberg frames.
//!
//! Frames follow the standard DH parameters published by Universal Robots
//! (`a = [0, a2, a3, 0, 0, 0]`, `d = [d1, 0, 0, d4, d5, d6]`,
//! `α = [π/2, 0, 0, π/2, −π/2, 0]`). [`UrGeometry::fk`] returns
//! `dh_base_from_flange`; the ROS `base_link` frame is rotated by π about
//! z from the DH base (see [`crate::robot::base_link_from_dh_base`]).
//!
//! The inverse is derived directly in these frames (same structure as the
//! ROS-Industrial `ur_kinematics` solver: shoulder, wrist 2, wrist 3, then the
//! planar elbow) but without its thresholds and frame juggling, so returned
//! solutions reproduce the target to floating-point accuracy.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// DH lengths of a UR arm, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrGeometry {
    /// Base to shoulder height.
    pub d1: f64,
    /// Upper arm length (negative by UR convention).
    pub a2: f64,
    /// Forearm length (negative by UR convention).
    pub a3: f64,
    /// Shoulder-to-wrist lateral offset.
    pub d4: f64,
    /// Wrist 1 to wrist 2.
    pub d5: f64,
    /// Wrist 2 to flange.
    pub d6: f64,
}

/// The UR10 (CB series), as published by Universal Robots.
pub const UR10: UrGeometry = UrGeometry { d1: 0.1273, a2: -0.612, a3: -0.5723, d4: 0.163941, d5: 0.1157, d6: 0.0922 };

/// Which singular configurations a solution is at or near.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Singularity {
    /// The wrist centre lies on the shoulder axis cylinder of radius d4: the
    /// two shoulder branches coincide.
    pub shoulder: bool,
    /// The arm is fully stretched or folded (`sin q3 ≈ 0`).
    pub elbow: bool,
    /// Wrists 1 and 3 are aligned (`sin q5 ≈ 0`): q6 is not determined by
    /// the pose and was taken from the `q6` hint.
    pub wrist: bool,
}

impl Singularity {
    /// True when any flag is set.
    pub fn any(&self) -> bool {
        self.shoulder || self.elbow || self.wrist
    }
}

/// One analytic IK solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles, each in `(−π, π]`.
    pub q: [f64; 6],
    /// Singularity flags of this solution.
    pub singular: Singularity,
}

/// Up to 8 analytic IK solutions, without heap allocation.
///
/// Order: for shoulder branch `q1 ∈ {φ + asin, φ + π − asin}` ("left",
/// "right"), wrist branch `q5 ∈ {+acos, −acos}` ("wrist up / down"), elbow
/// branch `q3 ∈ {+acos, −acos}`; branches that do not exist are skipped, so
/// indices are not stable across targets — use [`IkSolutions::closest_to`]
/// to pick one.
#[derive(Debug, Clone, Copy)]
pub struct IkSolutions {
    sols: [IkSolution; 8],
    len: usize,
}

impl IkSolutions {
    const EMPTY: IkSolution =
        IkSolution { q: [0.0; 6], singular: Singularity { shoulder: false, elbow: false, wrist: false } };

    /// Number of solutions (0 = unreachable).
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when the target is unreachable.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The solutions as a slice.
    pub fn as_slice(&self) -> &[IkSolution] {
        &self.sols[..self.len]
    }
    /// Iterates over the solutions.
    pub fn iter(&self) -> std::slice::Iter<'_, IkSolution> {
        self.as_slice().iter()
    }

    /// The solution closest to `seed` (Euclidean joint distance), after
    /// shifting each joint by a multiple of 2π to the representative
    /// closest to the seed that lies within `[lower, upper]`. Returns `None`
    /// if no solution fits the limits.
    pub fn closest_to(&self, seed: &[f64; 6], lower: &[f64; 6], upper: &[f64; 6]) -> Option<[f64; 6]> {
        let mut best: Option<([f64; 6], f64)> = None;
        'sols: for s in self.iter() {
            let mut q = s.q;
            let mut dist = 0.0;
            for j in 0..6 {
                match nearest_equivalent(q[j], seed[j], lower[j], upper[j]) {
                    Some(v) => q[j] = v,
                    None => continue 'sols,
                }
                dist += (q[j] - seed[j]).powi(2);
            }
            if best.is_none_or(|(_, d)| dist < d) {
                best = Some((q, dist));
            }
        }
        best.map(|(q, _)| q)
    }

    fn push(&mut self, s: IkSolution) {
        self.sols[self.len] = s;
        self.len += 1;
    }
}

/// The value `q + 2πk` closest to `seed` within `[lower, upper]`.
pub fn nearest_equivalent(q: f64, seed: f64, lower: f64, upper: f64) -> Option<f64> {
    use std::f64::consts::TAU;
    let k = ((seed - q) / TAU).round();
    let mut best: Option<f64> = None;
    for dk in [-1.0, 0.0, 1.0] {
        let v = q + (k + dk) * TAU;
        if v >= lower - 1e-12 && v <= upper + 1e-12 && best.is_none_or(|b| (v - seed).abs() < (b - seed).abs()) {
            best = Some(v.clamp(lower, upper));
        }
    }
    best
}

/// Wraps an angle into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    if !a.is_finite() {
        return a;
    }
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// Relative tolerance under which `|x| > 1` in an `acos`/`asin` argument is
/// treated as rounding and clamped (marking a singularity) rather than as
/// unreachable.
const CLAMP_TOL: f64 = 1e-10;
/// `|sin|` below which a configuration is flagged singular.
const SINGULAR_SIN: f64 = 1e-7;

impl UrGeometry {
    /// Forward kinematics: the flange (DH frame 6) in the DH base frame.
    pub fn fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        let (r, p) = self.fk_rt(q);
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    /// Forward kinematics as a rotation matrix and a position (the fast
    /// path: no quaternion conversion).
    #[inline]
    pub fn fk_rt(&self, q: &[f64; 6]) -> (Matrix3<f64>, Vector3<f64>) {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        let (s4, c4) = q[3].sin_cos();
        let (s5, c5) = q[4].sin_cos();
        let (s6, c6) = q[5].sin_cos();
        let (s23, c23) = (s2 * c3 + c2 * s3, c2 * c3 - s2 * s3);
        let (s234, c234) = (s23 * c4 + c23 * s4, c23 * c4 - s23 * s4);
        // R4 = Rz(q1) Rx(π/2) Rz(q234) Rx(π/2), expanded.
        let r4 = [[c1 * c234, s1, c1 * s234], [s1 * c234, -c1, s1 * s234], [s234, 0.0, -c234]];
        // R5 = R4 Rz(q5) Rx(−π/2); R6 = R5 Rz(q6).
        let mut r6 = Matrix3::zeros();
        let mut z5 = Vector3::zeros();
        for i in 0..3 {
            let r50 = r4[i][0] * c5 + r4[i][1] * s5;
            let r51 = -r4[i][2];
            let r52 = -r4[i][0] * s5 + r4[i][1] * c5;
            r6[(i, 0)] = r50 * c6 + r51 * s6;
            r6[(i, 1)] = -r50 * s6 + r51 * c6;
            r6[(i, 2)] = r52;
            z5[i] = r52;
        }
        let x = self.a2 * c2 + self.a3 * c23;
        let y = self.a2 * s2 + self.a3 * s23;
        let p = Vector3::new(
            c1 * x + s1 * self.d4 + self.d5 * r4[0][2] + self.d6 * z5[0],
            s1 * x - c1 * self.d4 + self.d5 * r4[1][2] + self.d6 * z5[1],
            self.d1 + y + self.d5 * r4[2][2] + self.d6 * z5[2],
        );
        (r6, p)
    }

    /// Positions of the DH frame origins 1…6 (for collision shapes and
    /// plotting), in the DH base frame.
    pub fn joint_origins(&self, q: &[f64; 6]) -> [Point3<f64>; 6] {
        let mut out = [Point3::origin(); 6];
        let mut t = Isometry3::identity();
        let alpha =
            [std::f64::consts::FRAC_PI_2, 0.0, 0.0, std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, 0.0];
        let a = [0.0, self.a2, self.a3, 0.0, 0.0, 0.0];
        let d = [self.d1, 0.0, 0.0, self.d4, self.d5, self.d6];
        for i in 0..6 {
            t *= dh_transform(q[i], d[i], a[i], alpha[i]);
            out[i] = Point3::from(t.translation.vector);
        }
        out
    }

    /// All analytic inverse-kinematics solutions for `dh_base_from_flange`.
    ///
    /// `q6_hint` is used for wrist 3 where the pose does not determine it
    /// (wrist singularity, flagged). Non-finite targets give no solutions.
    pub fn ik(&self, target: &Isometry3<f64>, q6_hint: f64) -> IkSolutions {
        let r = target.rotation.to_rotation_matrix().into_inner();
        let p = target.translation.vector;
        self.ik_rt(&r, &p, q6_hint)
    }

    /// [`ik`](Self::ik) for a rotation matrix and position.
    pub fn ik_rt(&self, r: &Matrix3<f64>, p: &Vector3<f64>, q6_hint: f64) -> IkSolutions {
        let mut out = IkSolutions { sols: [IkSolutions::EMPTY; 8], len: 0 };
        if r.iter().chain(p.iter()).any(|v| !v.is_finite()) {
            return out;
        }
        let x6 = r.column(0).into_owned();
        let y6 = r.column(1).into_owned();
        let z6 = r.column(2).into_owned();
        // Origin of frame 5 (wrist centre of joints 5/6).
        let p5 = p - z6 * self.d6;
        // q1: z1 · p5 = d4 with z1 = (s1, −c1, 0).
        let rho = p5.x.hypot(p5.y);
        if rho < 1e-12 {
            return out;
        }
        let mut ratio = self.d4 / rho;
        let shoulder = (ratio.abs() - 1.0).abs() < 1e-9;
        if ratio.abs() > 1.0 {
            if ratio.abs() > 1.0 + CLAMP_TOL {
                return out;
            }
            ratio = ratio.signum();
        }
        let phi = p5.y.atan2(p5.x);
        let asn = ratio.asin();
        let (sphi, cphi) = (p5.y / rho, p5.x / rho);
        let cos_asn = (1.0 - ratio * ratio).max(0.0).sqrt();
        // sin/cos of q1 = φ + asin and φ + π − asin by angle addition.
        for (q1, ca) in [(phi + asn, cos_asn), (phi + std::f64::consts::PI - asn, -cos_asn)] {
            let s1 = sphi * ca + cphi * ratio;
            let c1 = cphi * ca - sphi * ratio;
            let z1 = Vector3::new(s1, -c1, 0.0);
            // q5: z6 · z1 = cos q5.
            let c5 = z6.dot(&z1).clamp(-1.0, 1.0);
            // z1 expressed in frame 6 is (s5 c6, −s5 s6, c5): |s5| is the
            // norm of its first two components, well conditioned near the
            // wrist singularity where acos(c5) is not.
            let (wx, wy) = (x6.dot(&z1), y6.dot(&z1));
            let wn = wx.hypot(wy);
            let q5a = wn.atan2(c5);
            let s5a = wn;
            for (q5, s5) in [(q5a, s5a), (-q5a, -s5a)] {
                let wrist = s5.abs() < SINGULAR_SIN;
                let (q6, s6, c6) = if wrist || wn < 1e-300 {
                    let (s, c) = q6_hint.sin_cos();
                    (q6_hint, s, c)
                } else {
                    // s5 c6 = wx, −s5 s6 = wy.
                    let (c6, s6) = (wx / wn * s5.signum(), -wy / wn * s5.signum());
                    (s6.atan2(c6), s6, c6)
                };
                let x5 = x6 * c6 - y6 * s6;
                let y5 = x6 * s6 + y6 * c6;
                let x4 = x5 * c5 - z6 * s5;
                let z4 = -y5;
                let p4 = p5 - z4 * self.d5;
                // Planar 2R problem in frame 1.
                let (px, py, pz) = (p4.x, p4.y, p4.z - self.d1);
                let xx = c1 * px + s1 * py;
                let yy = pz;
                let mut c3 = (xx * xx + yy * yy - self.a2 * self.a2 - self.a3 * self.a3) / (2.0 * self.a2 * self.a3);
                if c3.abs() > 1.0 {
                    if c3.abs() > 1.0 + CLAMP_TOL {
                        continue;
                    }
                    c3 = c3.signum();
                }
                let q3a = c3.acos();
                let s3a = (1.0 - c3 * c3).max(0.0).sqrt();
                let q234 = x4.z.atan2(c1 * x4.x + s1 * x4.y);
                for (q3, s3) in [(q3a, s3a), (-q3a, -s3a)] {
                    let q2 = yy.atan2(xx) - (self.a3 * s3).atan2(self.a2 + self.a3 * c3);
                    let q4 = q234 - q2 - q3;
                    out.push(IkSolution {
                        q: [
                            wrap_angle(q1),
                            wrap_angle(q2),
                            wrap_angle(q3),
                            wrap_angle(q4),
                            wrap_angle(q5),
                            wrap_angle(q6),
                        ],
                        singular: Singularity { shoulder, elbow: s3.abs() < SINGULAR_SIN, wrist },
                    });
                }
            }
        }
        out
    }
}

/// The standard DH transform `Rz(θ) Tz(d) Tx(a) Rx(α)`.
pub fn dh_transform(theta: f64, d: f64, a: f64, alpha: f64) -> Isometry3<f64> {
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.0), rz)
        * Isometry3::from_parts(Translation3::new(a, 0.0, d), UnitQuaternion::identity())
        * Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.0), rx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dh_fk(q: &[f64; 6]) -> Isometry3<f64> {
        let g = UR10;
        let alpha =
            [std::f64::consts::FRAC_PI_2, 0.0, 0.0, std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, 0.0];
        let a = [0.0, g.a2, g.a3, 0.0, 0.0, 0.0];
        let d = [g.d1, 0.0, 0.0, g.d4, g.d5, g.d6];
        (0..6).fold(Isometry3::identity(), |t, i| t * dh_transform(q[i], d[i], a[i], alpha[i]))
    }

    #[test]
    fn closed_form_fk_matches_dh_product() {
        for q in [[0.0; 6], [0.1, -0.5, 1.2, -2.0, 0.7, 3.0], [-3.0, 2.0, -1.0, 0.5, -0.2, -1.5]] {
            let a = UR10.fk(&q).to_homogeneous();
            let b = dh_fk(&q).to_homogeneous();
            assert!((a - b).abs().max() < 1e-12, "{q:?}");
        }
        // Zero pose: arm stretched along −x of the DH base.
        let t = UR10.fk(&[0.0; 6]).translation.vector;
        assert!((t - Vector3::new(-1.1843, -0.256141, 0.0116)).norm() < 1e-12, "{t}");
    }

    #[test]
    fn ik_recovers_input() {
        let q = [0.3, -1.1, 1.4, -0.9, 1.2, -2.5];
        let sols = UR10.ik(&UR10.fk(&q), 0.0);
        assert_eq!(sols.len(), 8);
        assert!(sols.iter().any(|s| s.q.iter().zip(&q).all(|(a, b)| (wrap_angle(a - b)).abs() < 1e-9)));
        for s in sols.iter() {
            let d = UR10.fk(&s.q).to_homogeneous() - UR10.fk(&q).to_homogeneous();
            assert!(d.abs().max() < 1e-12);
            assert!(!s.singular.any());
        }
    }

    #[test]
    fn unreachable_and_nan_targets_give_no_solution() {
        let far = Isometry3::translation(3.0, 0.0, 0.0);
        assert!(UR10.ik(&far, 0.0).is_empty());
        let mut nan = UR10.fk(&[0.1; 6]);
        nan.translation.vector.x = f64::NAN;
        assert!(UR10.ik(&nan, 0.0).is_empty());
    }

    #[test]
    fn wrist_singularity_is_flagged_and_uses_hint() {
        let q = [0.4, -1.0, 1.0, 0.3, 0.0, 0.9];
        let sols = UR10.ik(&UR10.fk(&q), 0.9);
        assert!(!sols.is_empty());
        let target = UR10.fk(&q).to_homogeneous();
        for s in sols.iter() {
            assert!((UR10.fk(&s.q).to_homogeneous() - target).abs().max() < 1e-9);
        }
        assert!(sols.iter().any(|s| s.singular.wrist && (s.q[5] - 0.9).abs() < 1e-12));
    }

    #[test]
    fn nearest_equivalent_respects_limits() {
        use std::f64::consts::{PI, TAU};
        assert_eq!(nearest_equivalent(0.5, 0.4 + TAU, -TAU, TAU), Some(0.5 + TAU - TAU));
        assert!((nearest_equivalent(0.5, 0.4 + TAU, -2.0 * TAU, 2.0 * TAU).unwrap() - (0.5 + TAU)).abs() < 1e-12);
        assert!((nearest_equivalent(3.0, -3.0, -PI, PI).unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(nearest_equivalent(3.0, 0.0, -1.0, 1.0), None);
        assert!((wrap_angle(3.0 * PI).abs() - PI).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - TAU)).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
    }
}
