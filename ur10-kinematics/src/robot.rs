//! The UR10 + NimbRo suction end effector model (8 joints).

use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};

use crate::chain::SerialChain;
use crate::error::{KinematicsError, Result};
use crate::ur::{IkSolutions, UR10, UrGeometry};

/// The shipped URDF (arm + end effector), see `urdf/ur10_suction.urdf`.
pub const UR10_SUCTION_URDF: &str = include_str!("../urdf/ur10_suction.urdf");

/// Number of joints: 6 arm joints, `suc_finger_joint` (prismatic, m) and
/// `suc_fingertip_joint` (revolute, rad).
pub const DOF: usize = 8;

/// Extender length on the flange, m (released robot description).
pub const EXTENDER_M: f64 = 0.432;
/// Finger length from the prismatic joint to the rotary joint, m.
pub const FINGER_M: f64 = 0.504;
/// Suction cup length beyond the rotary joint axis, m (this crate's estimate).
pub const CUP_M: f64 = 0.04;

/// `base_link_from_dh_base`: the ROS `base_link` is rotated by π about z
/// from the DH base frame (`diag(−1, −1, 1)`).
pub fn base_link_from_dh_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    )
}

/// Joint vector of the 8-joint robot.
pub type Joints = [f64; DOF];

/// UR10 with the linear + rotary suction end effector.
///
/// All poses are in the ROS `base_link` frame; the tool centre point (TCP)
/// is the suction cup's rim centre, its z axis the approach direction.
#[derive(Debug, Clone)]
pub struct Ur10Suction {
    chain: SerialChain,
    robot: urdf_rs::Robot,
    lower: Joints,
    upper: Joints,
    geometry: UrGeometry,
    base_from_dh: Isometry3<f64>,
}

impl Default for Ur10Suction {
    fn default() -> Self {
        Self::new()
    }
}

impl Ur10Suction {
    /// Loads the shipped model.
    pub fn new() -> Self {
        let robot = urdf_rs::read_from_string(UR10_SUCTION_URDF).expect("the shipped URDF parses (tested)");
        let chain = SerialChain::from_urdf(&robot, "base_link", "suction_cup")
            .expect("the shipped URDF has the chain (tested)");
        let mut lower = [0.0; DOF];
        let mut upper = [0.0; DOF];
        for (i, j) in chain.joints().iter().enumerate() {
            lower[i] = j.lower;
            upper[i] = j.upper;
        }
        Ur10Suction { chain, robot, lower, upper, geometry: UR10, base_from_dh: base_link_from_dh_base() }
    }

    /// The generic chain `base_link → suction_cup` (slower, but usable for
    /// any link pose).
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }
    /// The parsed URDF (collision geometry, names).
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.robot
    }
    /// Lower joint limits.
    pub fn lower(&self) -> &Joints {
        &self.lower
    }
    /// Upper joint limits.
    pub fn upper(&self) -> &Joints {
        &self.upper
    }
    /// DH geometry of the arm.
    pub fn geometry(&self) -> &UrGeometry {
        &self.geometry
    }

    /// True when every joint is within its limits (1e-9 slack).
    pub fn within_limits(&self, q: &Joints) -> bool {
        q.iter().zip(self.lower.iter().zip(&self.upper)).all(|(v, (l, u))| *v >= l - 1e-9 && *v <= u + 1e-9)
    }

    /// `base_link_from_tool0` (the flange) for the six arm joints — closed form.
    pub fn arm_fk(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.base_from_dh * self.geometry.fk(q)
    }

    /// `tool0_from_tcp` for the finger joints (`q7` m, `q8` rad).
    pub fn flange_from_tcp(q7: f64, q8: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, EXTENDER_M + q7 + FINGER_M),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), q8),
        ) * Translation3::new(0.0, 0.0, CUP_M)
    }

    /// `base_link_from_tcp` — closed-form fast path.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        let arm = [q[0], q[1], q[2], q[3], q[4], q[5]];
        self.arm_fk(&arm) * Self::flange_from_tcp(q[6], q[7])
    }

    /// Geometric Jacobian of the TCP in `base_link` (6 × 8, linear rows
    /// first) and the TCP pose.
    pub fn jacobian(&self, q: &Joints) -> (Matrix6xX<f64>, Isometry3<f64>) {
        let (j, t) = self.chain.jacobian(q).expect("8 finite joints (checked by callers)");
        (Matrix6xX::from_iterator(DOF, j.iter().copied()), t)
    }

    /// Analytic arm IK for a TCP pose with the finger joints held at
    /// `(q7, q8)`: all UR10 solutions (arm joints only).
    pub fn analytic_ik(&self, base_from_tcp: &Isometry3<f64>, q7: f64, q8: f64, q6_hint: f64) -> IkSolutions {
        let flange = base_from_tcp * Self::flange_from_tcp(q7, q8).inverse();
        self.geometry.ik(&(self.base_from_dh.inverse() * flange), q6_hint)
    }

    /// Checks an 8-joint vector for NaN.
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`].
    pub fn check_joints(q: &Joints) -> Result<()> {
        if q.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(KinematicsError::NonFinite("joint vector".into())) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pseudo_random(n: usize) -> Vec<Joints> {
        let mut s = 0x1234_5678_9abc_def0_u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let mut q = [0.0; DOF];
                for v in q.iter_mut().take(6) {
                    *v = (next() * 2.0 - 1.0) * std::f64::consts::PI;
                }
                q[6] = next() * 0.36;
                q[7] = next() * std::f64::consts::FRAC_PI_2;
                q
            })
            .collect()
    }

    #[test]
    fn urdf_chain_matches_closed_form() {
        let r = Ur10Suction::new();
        assert_eq!(r.chain().dof(), DOF);
        assert_eq!(r.lower()[2], -std::f64::consts::PI);
        assert_eq!((r.lower()[6], r.upper()[6]), (0.0, 0.36));
        let tool0 = SerialChain::from_urdf(r.urdf(), "base_link", "tool0").unwrap();
        for q in pseudo_random(50) {
            let a = r.chain().fk(&q).unwrap().to_homogeneous();
            let b = r.fk(&q).to_homogeneous();
            assert!((a - b).abs().max() < 1e-12, "{q:?}");
            let arm = [q[0], q[1], q[2], q[3], q[4], q[5]];
            let c = tool0.fk(&arm).unwrap().to_homogeneous();
            assert!((c - r.arm_fk(&arm).to_homogeneous()).abs().max() < 1e-12);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let r = Ur10Suction::new();
        for q in pseudo_random(5) {
            let (j, t0) = r.jacobian(&q);
            for k in 0..DOF {
                let h = 1e-7;
                let mut qp = q;
                qp[k] += h;
                let t1 = r.fk(&qp);
                let dp = (t1.translation.vector - t0.translation.vector) / h;
                let dr = (t1.rotation * t0.rotation.inverse()).scaled_axis() / h;
                for i in 0..3 {
                    assert!((j[(i, k)] - dp[i]).abs() < 1e-5, "lin {i},{k}");
                    assert!((j[(i + 3, k)] - dr[i]).abs() < 1e-5, "ang {i},{k}");
                }
            }
        }
    }

    #[test]
    fn analytic_ik_with_finger_joints_round_trips() {
        let r = Ur10Suction::new();
        for q in pseudo_random(20) {
            let target = r.fk(&q);
            let sols = r.analytic_ik(&target, q[6], q[7], q[5]);
            assert!(!sols.is_empty());
            for s in sols.iter() {
                let mut full = q;
                full[..6].copy_from_slice(&s.q);
                let d = r.fk(&full).to_homogeneous() - target.to_homogeneous();
                assert!(d.abs().max() < 1e-9);
            }
        }
    }
}
