//! Redundant IK for the 8-joint arm + end effector: selectively damped least
//! squares (Buss & Kim 2005) with a null-space cost, initialised from the
//! closed-form UR10 solutions.
//!
//! # Method
//! 1. **Analytic initialisation** (beyond the robot's original solver): for
//!    a few finger settings `(q7, q8)` — the seed's first — and, for
//!    approach-only targets, a few rolls about the cup axis (the seed's roll
//!    first), the TCP target is turned into a flange target and solved in
//!    closed form. Every solution, moved by multiples of 2π into the joint
//!    limits, is scored with the null-space cost `H`; the cheapest starts
//!    the iteration. Such a start already reaches the target exactly.
//! 2. **SDLS iterations** (at most [`RedundantIkParams::max_iterations`],
//!    default 20): task step clamped per singular direction with
//!    `γ_max = π/4`, plus the null-space step `(I − J⁺J)(−α_k ∇H)` with
//!    `α_k = 0.05 · 0.9ᵏ`. Joint values are clamped to their limits. The
//!    loop stops when the task error is within tolerance and the cost no
//!    longer improves by more than `cost_tolerance`.
//!
//! The null-space cost `H(q)` is
//! `w_c Σ (0.1 (q − q_convenient))² + w_s Σ (q − q_seed)² + Σ barrier`, where
//! each barrier term rises linearly with slope 10 inside a margin of 0.1π
//! (10 % of the range for prismatic joints) from either limit.
//!
//! For [`IkTarget::PositionApproach`] only the TCP position and its z axis
//! are constrained: the roll about the cup axis is left to the null space.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, SMatrix, SVector, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{KinematicsError, Result, pose_is_finite};
use crate::robot::{DOF, Joints, Ur10Suction};

/// What the TCP must reach, in `base_link`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkTarget {
    /// Full 6-D pose of the TCP.
    Pose(Isometry3<f64>),
    /// TCP position and approach axis (TCP z); roll about it is free.
    PositionApproach {
        /// TCP position, m.
        position: Point3<f64>,
        /// Direction of the TCP z axis (the direction the cup moves to
        /// touch the object).
        approach: Unit<Vector3<f64>>,
    },
}

/// Parameters of [`solve_redundant`]; defaults from the robot's solver.
#[derive(Debug, Clone, PartialEq)]
pub struct RedundantIkParams {
    /// Largest joint step per iteration and singular direction, rad.
    pub gamma_max: f64,
    /// Iteration limit of the SDLS loop.
    pub max_iterations: usize,
    /// Null-space step size α at the first iteration.
    pub step: f64,
    /// Per-iteration decay of α.
    pub step_decay: f64,
    /// Preferred configuration of the convenience term.
    pub q_convenient: Joints,
    /// Weight of `Σ (0.1 (q − q_convenient))²`.
    pub convenient_weight: f64,
    /// Weight of `Σ (q − q_seed)²`.
    pub seed_weight: f64,
    /// Barrier margin from each revolute limit, rad.
    pub limit_margin_rad: f64,
    /// Barrier margin of prismatic joints as a fraction of their range.
    pub limit_margin_fraction: f64,
    /// Barrier slope.
    pub limit_slope: f64,
    /// Position tolerance, m.
    pub position_tolerance_m: f64,
    /// Orientation (or approach-axis) tolerance, rad.
    pub angle_tolerance_rad: f64,
    /// Stop once the cost improves by less than this per iteration.
    pub cost_tolerance: f64,
    /// Use the closed-form initialisation (disable to get the plain SDLS
    /// solver of the robot).
    pub analytic_init: bool,
    /// Joints held at their seed value (e.g. the rotary finger joint at 0
    /// for a straight front approach). Fixing an arm joint disables the
    /// closed-form initialisation.
    pub fixed_joints: [bool; DOF],
}

impl Default for RedundantIkParams {
    fn default() -> Self {
        RedundantIkParams {
            gamma_max: std::f64::consts::FRAC_PI_4,
            max_iterations: 20,
            step: 0.05,
            step_decay: 0.9,
            q_convenient: [0.0, -1.9, 1.9, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.18, 0.0],
            convenient_weight: 1.0,
            seed_weight: 0.05,
            limit_margin_rad: 0.1 * std::f64::consts::PI,
            limit_margin_fraction: 0.1,
            limit_slope: 10.0,
            position_tolerance_m: 1e-4,
            angle_tolerance_rad: 1e-3,
            cost_tolerance: 1e-3,
            analytic_init: true,
            fixed_joints: [false; DOF],
        }
    }
}

/// A redundant IK solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RedundantIkSolution {
    /// Joint values, within limits.
    pub q: Joints,
    /// SDLS iterations run.
    pub iterations: usize,
    /// Whether the closed-form initialisation provided the start.
    pub analytic_start: bool,
    /// Final TCP position error, m.
    pub position_error_m: f64,
    /// Final orientation / approach-axis error, rad.
    pub angle_error_rad: f64,
    /// Final null-space cost `H`.
    pub cost: f64,
}

fn check_target(t: &IkTarget) -> Result<()> {
    let finite = match t {
        IkTarget::Pose(p) => pose_is_finite(p),
        IkTarget::PositionApproach { position, approach } => {
            position.coords.iter().chain(approach.iter()).all(|v| v.is_finite())
        }
    };
    if finite { Ok(()) } else { Err(KinematicsError::NonFinite("IK target".into())) }
}

struct Problem<'a> {
    robot: &'a Ur10Suction,
    params: &'a RedundantIkParams,
    seed: Joints,
    margins: Joints,
}

impl Problem<'_> {
    fn cost(&self, q: &Joints) -> f64 {
        let p = self.params;
        let (lo, hi) = (self.robot.lower(), self.robot.upper());
        let mut h = 0.0;
        for j in 0..DOF {
            h += p.convenient_weight * (0.1 * (q[j] - p.q_convenient[j])).powi(2);
            h += p.seed_weight * (q[j] - self.seed[j]).powi(2);
            let m = self.margins[j];
            h += p.limit_slope * ((m - (q[j] - lo[j])).max(0.0) + (m - (hi[j] - q[j])).max(0.0));
        }
        h
    }

    fn gradient(&self, q: &Joints) -> SVector<f64, DOF> {
        let p = self.params;
        let (lo, hi) = (self.robot.lower(), self.robot.upper());
        SVector::from_fn(|j, _| {
            if p.fixed_joints[j] {
                return 0.0;
            }
            let mut g = 2.0 * p.convenient_weight * 0.01 * (q[j] - p.q_convenient[j])
                + 2.0 * p.seed_weight * (q[j] - self.seed[j]);
            if q[j] - lo[j] < self.margins[j] {
                g -= p.limit_slope;
            }
            if hi[j] - q[j] < self.margins[j] {
                g += p.limit_slope;
            }
            g
        })
    }

    /// Task error `[dp; dθ]` and its Jacobian (approach targets project the
    /// angular rows so that roll about the cup axis is free).
    fn error_and_jacobian(&self, target: &IkTarget, q: &Joints) -> (SVector<f64, 6>, SMatrix<f64, 6, DOF>, f64, f64) {
        let (jd, pose) = self.robot.jacobian(q);
        let mut jac = SMatrix::<f64, 6, DOF>::from_iterator(jd.iter().copied());
        for j in 0..DOF {
            if self.params.fixed_joints[j] {
                jac.column_mut(j).fill(0.0);
            }
        }
        let (dp, dth) = match target {
            IkTarget::Pose(t) => {
                (t.translation.vector - pose.translation.vector, (t.rotation * pose.rotation.inverse()).scaled_axis())
            }
            IkTarget::PositionApproach { position, approach } => {
                let a = pose.rotation * Vector3::z();
                let axis = a.cross(approach);
                let s = axis.norm();
                let angle = s.atan2(a.dot(approach));
                let dth = if s > 1e-12 {
                    axis * (angle / s)
                } else if angle > 1.0 {
                    // Opposite: any axis perpendicular to a.
                    a.cross(&Vector3::x()).try_normalize(1e-6).unwrap_or_else(|| a.cross(&Vector3::y()).normalize())
                        * angle
                } else {
                    Vector3::zeros()
                };
                let proj = Matrix3::identity() - a * a.transpose();
                let ang = proj * jac.fixed_rows::<3>(3);
                jac.fixed_rows_mut::<3>(3).copy_from(&ang);
                (position.coords - pose.translation.vector, dth)
            }
        };
        let mut e = SVector::<f64, 6>::zeros();
        e.fixed_rows_mut::<3>(0).copy_from(&dp);
        e.fixed_rows_mut::<3>(3).copy_from(&dth);
        (e, jac, dp.norm(), dth.norm())
    }

    fn converged(&self, pos: f64, ang: f64) -> bool {
        pos <= self.params.position_tolerance_m && ang <= self.params.angle_tolerance_rad
    }

    fn clamp(&self, q: &mut Joints) {
        for j in 0..DOF {
            q[j] = q[j].clamp(self.robot.lower()[j], self.robot.upper()[j]);
        }
    }

    /// Candidate full TCP poses for the analytic initialisation.
    fn candidate_poses(&self, target: &IkTarget) -> Vec<Isometry3<f64>> {
        match target {
            IkTarget::Pose(p) => vec![*p],
            IkTarget::PositionApproach { position, approach } => {
                // Roll closest to the seed's TCP orientation, then quarter turns.
                let seed_rot = self.robot.fk(&self.seed).rotation;
                let a = approach.into_inner();
                let xs = seed_rot * Vector3::x();
                let x = (xs - a * xs.dot(&a))
                    .try_normalize(1e-6)
                    .unwrap_or_else(|| (seed_rot * Vector3::y() - a * (seed_rot * Vector3::y()).dot(&a)).normalize());
                let y = a.cross(&x);
                let base = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, a]));
                [0.0, std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, std::f64::consts::PI]
                    .iter()
                    .map(|roll| {
                        Isometry3::from_parts(
                            Translation3::from(position.coords),
                            base * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *roll),
                        )
                    })
                    .collect()
            }
        }
    }

    /// Cheapest closed-form start within limits, if any.
    fn analytic_start(&self, target: &IkTarget) -> Option<Joints> {
        let (lo, hi) = (self.robot.lower(), self.robot.upper());
        if self.params.fixed_joints[..6].iter().any(|&f| f) {
            return None;
        }
        let fixed = &self.params.fixed_joints;
        let mut finger = vec![(self.seed[6], self.seed[7])];
        for q7 in [0.0, 0.18, 0.36] {
            for q8 in [0.0, std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2] {
                let c = (if fixed[6] { self.seed[6] } else { q7 }, if fixed[7] { self.seed[7] } else { q8 });
                if !finger.contains(&c) {
                    finger.push(c);
                }
            }
        }
        let lo6: [f64; 6] = lo[..6].try_into().expect("6 arm joints");
        let hi6: [f64; 6] = hi[..6].try_into().expect("6 arm joints");
        let seed6: [f64; 6] = self.seed[..6].try_into().expect("6 arm joints");
        let mut best: Option<(Joints, f64)> = None;
        for pose in self.candidate_poses(target) {
            for &(q7, q8) in &finger {
                for s in self.robot.analytic_ik(&pose, q7, q8, self.seed[5]).iter() {
                    let mut q6 = [0.0; 6];
                    let mut ok = true;
                    for j in 0..6 {
                        match crate::ur::nearest_equivalent(s.q[j], seed6[j], lo6[j], hi6[j]) {
                            Some(v) => q6[j] = v,
                            None => ok = false,
                        }
                    }
                    if !ok {
                        continue;
                    }
                    let q = [q6[0], q6[1], q6[2], q6[3], q6[4], q6[5], q7, q8];
                    let c = self.cost(&q);
                    if best.is_none_or(|(_, b)| c < b) {
                        best = Some((q, c));
                    }
                }
            }
            // The seed's roll is preferred: stop at the first pose with a solution.
            if best.is_some() {
                break;
            }
        }
        best.map(|(q, _)| q)
    }

    /// One SDLS step (Buss & Kim 2005) plus the null-space step.
    fn step(&self, e: &SVector<f64, 6>, jac: &SMatrix<f64, 6, DOF>, q: &Joints, alpha: f64) -> SVector<f64, DOF> {
        let gmax = self.params.gamma_max;
        let svd = jac.svd(true, true);
        let u = svd.u.expect("requested U");
        let vt = svd.v_t.expect("requested V^T");
        // ρ_j: norms of each column's position and orientation blocks.
        let rho: SVector<f64, DOF> =
            SVector::from_fn(|j, _| jac.fixed_view::<3, 1>(0, j).norm() + jac.fixed_view::<3, 1>(3, j).norm());
        let smax = svd.singular_values.max();
        let mut dq = SVector::<f64, DOF>::zeros();
        let mut null = SMatrix::<f64, DOF, DOF>::identity();
        for i in 0..svd.singular_values.len() {
            let s = svd.singular_values[i];
            if s <= 1e-9 * smax.max(1e-12) {
                continue;
            }
            let ui = u.column(i);
            let vi = vt.row(i).transpose();
            null -= vi * vi.transpose();
            let alpha_i = ui.dot(e);
            let n_i = ui.fixed_rows::<3>(0).norm() + ui.fixed_rows::<3>(3).norm();
            let m_i = (1.0 / s) * vi.iter().zip(rho.iter()).map(|(v, r)| v.abs() * r).sum::<f64>();
            let gamma_i = gmax * (n_i / m_i).min(1.0);
            let phi = clamp_max_abs(vi * (alpha_i / s), gamma_i);
            dq += phi;
        }
        let dq = clamp_max_abs(dq, gmax);
        dq + null * (-alpha * self.gradient(q))
    }
}

fn clamp_max_abs<const N: usize>(v: SVector<f64, N>, limit: f64) -> SVector<f64, N> {
    let m = v.amax();
    if m > limit { v * (limit / m) } else { v }
}

/// Solves the redundant IK for the 8-joint robot (see the module docs).
///
/// # Errors
/// [`KinematicsError::NonFinite`] for NaN targets or seeds,
/// [`KinematicsError::Unreachable`] when no solution within tolerance and
/// joint limits was found (the message gives the best residual).
pub fn solve_redundant(
    robot: &Ur10Suction,
    target: &IkTarget,
    seed: &Joints,
    params: &RedundantIkParams,
) -> Result<RedundantIkSolution> {
    check_target(target)?;
    Ur10Suction::check_joints(seed)?;
    let mut margins = [params.limit_margin_rad; DOF];
    for (j, joint) in robot.chain().joints().iter().enumerate() {
        if joint.kind == crate::chain::JointKind::Prismatic {
            margins[j] = params.limit_margin_fraction * (joint.upper - joint.lower);
        }
    }
    let problem = Problem { robot, params, seed: *seed, margins };
    let start = if params.analytic_init { problem.analytic_start(target) } else { None };
    let analytic_start = start.is_some();
    let mut q = start.unwrap_or(*seed);
    problem.clamp(&mut q);
    let mut alpha = params.step;
    let mut iterations = 0;
    let mut cost = problem.cost(&q);
    let (mut e, mut jac, mut pos, mut ang) = problem.error_and_jacobian(target, &q);
    while iterations < params.max_iterations {
        let dq = problem.step(&e, &jac, &q, alpha);
        let mut next = q;
        for j in 0..DOF {
            next[j] += dq[j];
        }
        problem.clamp(&mut next);
        let (e2, j2, p2, a2) = problem.error_and_jacobian(target, &next);
        let c2 = problem.cost(&next);
        iterations += 1;
        alpha *= params.step_decay;
        let was_converged = problem.converged(pos, ang);
        if was_converged && (!problem.converged(p2, a2) || c2 > cost - params.cost_tolerance) {
            // Converged and the null-space step no longer pays: keep q.
            break;
        }
        (q, e, jac, pos, ang, cost) = (next, e2, j2, p2, a2, c2);
    }
    if problem.converged(pos, ang) && robot.within_limits(&q) {
        Ok(RedundantIkSolution { q, iterations, analytic_start, position_error_m: pos, angle_error_rad: ang, cost })
    } else {
        Err(KinematicsError::Unreachable {
            reason: format!(
                "best residual {:.2e} m / {:.2e} rad after {iterations} iterations (tolerances {:.0e} m / {:.0e} rad)",
                pos, ang, params.position_tolerance_m, params.angle_tolerance_rad
            ),
        })
    }
}
