//! Generic serial kinematic chains loaded from URDF: forward kinematics of
//! every link and the geometric Jacobian.

use nalgebra::{DMatrix, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{KinematicsError, Result, pose_is_finite};

/// Type of a movable joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (radians).
    Revolute,
    /// Rotation about the axis without limits (radians).
    Continuous,
    /// Translation along the axis (metres).
    Prismatic,
}

/// A movable joint of a [`SerialChain`].
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad or m; `-inf` for continuous joints).
    pub lower: f64,
    /// Upper limit (rad or m; `+inf` for continuous joints).
    pub upper: f64,
    /// Velocity limit from the URDF (rad/s or m/s; 0 if absent).
    pub max_velocity: f64,
}

/// One URDF joint on the chain, fixed or movable.
#[derive(Debug, Clone, PartialEq)]
struct Element {
    /// `parent_link_from_joint_frame` at zero joint value.
    origin: Isometry3<f64>,
    /// Index into `joints`, or `None` for a fixed joint.
    joint: Option<usize>,
    /// Name of the child link.
    child: String,
}

/// A serial chain from a root link to a tip link of a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    root: String,
    elements: Vec<Element>,
    joints: Vec<Joint>,
}

/// `parent_from_child` for a URDF origin (xyz, fixed-axis roll-pitch-yaw).
pub fn urdf_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl SerialChain {
    /// Extracts the chain `root → tip` from a parsed URDF.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidChain`] if either link is missing, `tip` is
    /// not below `root`, or a joint on the path is floating/planar/spherical
    /// or has a zero axis.
    pub fn from_urdf(robot: &urdf_rs::Robot, root: &str, tip: &str) -> Result<Self> {
        let bad = |m: String| KinematicsError::InvalidChain(m);
        if !robot.links.iter().any(|l| l.name == root) {
            return Err(bad(format!("no link named {root:?}")));
        }
        if !robot.links.iter().any(|l| l.name == tip) {
            return Err(bad(format!("no link named {tip:?}")));
        }
        // Walk up from the tip.
        let mut path = Vec::new();
        let mut link = tip.to_owned();
        while link != root {
            let j = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| bad(format!("link {link:?} has no parent joint: {tip:?} is not below {root:?}")))?;
            path.push(j);
            link = j.parent.link.clone();
            if path.len() > robot.joints.len() {
                return Err(bad("the URDF's joints form a cycle".into()));
            }
        }
        path.reverse();
        let mut elements = Vec::new();
        let mut joints = Vec::new();
        for j in path {
            let origin = urdf_origin(*j.origin.xyz, *j.origin.rpy);
            if !pose_is_finite(&origin) {
                return Err(KinematicsError::NonFinite(format!("origin of joint {:?}", j.name)));
            }
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute => Some(JointKind::Revolute),
                urdf_rs::JointType::Continuous => Some(JointKind::Continuous),
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                ref other => return Err(bad(format!("joint {:?} has unsupported type {other:?}", j.name))),
            };
            let index = match kind {
                None => None,
                Some(kind) => {
                    let axis = Vector3::from(*j.axis.xyz);
                    let axis =
                        Unit::try_new(axis, 1e-9).ok_or_else(|| bad(format!("joint {:?} has a zero axis", j.name)))?;
                    let (lower, upper) = match kind {
                        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                        _ => (j.limit.lower, j.limit.upper),
                    };
                    if lower.is_nan() || upper.is_nan() || lower > upper {
                        return Err(bad(format!("joint {:?} has limits [{lower}, {upper}]", j.name)));
                    }
                    joints.push(Joint {
                        name: j.name.clone(),
                        kind,
                        axis,
                        lower,
                        upper,
                        max_velocity: j.limit.velocity,
                    });
                    Some(joints.len() - 1)
                }
            };
            elements.push(Element { origin, joint: index, child: j.child.link.clone() });
        }
        Ok(SerialChain { root: root.to_owned(), elements, joints })
    }

    /// Parses URDF text and extracts `root → tip`.
    ///
    /// # Errors
    /// [`KinematicsError::Urdf`] for malformed XML, else as
    /// [`from_urdf`](Self::from_urdf).
    pub fn from_urdf_str(urdf: &str, root: &str, tip: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| KinematicsError::Urdf(e.to_string()))?;
        Self::from_urdf(&robot, root, tip)
    }

    /// The movable joints, root to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// Number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    /// Name of the root link.
    pub fn root(&self) -> &str {
        &self.root
    }
    /// Names of the links after each URDF joint on the chain, root excluded.
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.elements.iter().map(|e| e.child.as_str())
    }

    fn check(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.joints.len() {
            return Err(KinematicsError::JointCount { expected: self.joints.len(), found: q.len() });
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite("joint vector".into()));
        }
        Ok(())
    }

    fn motion(&self, e: &Element, q: &[f64]) -> Isometry3<f64> {
        match e.joint {
            None => e.origin,
            Some(i) => {
                let j = &self.joints[i];
                match j.kind {
                    JointKind::Prismatic => e.origin * Translation3::from(j.axis.into_inner() * q[i]),
                    _ => e.origin * UnitQuaternion::from_axis_angle(&j.axis, q[i]),
                }
            }
        }
    }

    /// `root_from_link` of every link after the root (same order as
    /// [`link_names`](Self::link_names)).
    ///
    /// # Errors
    /// [`KinematicsError::JointCount`] or [`KinematicsError::NonFinite`].
    pub fn link_poses(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        self.check(q)?;
        let mut t = Isometry3::identity();
        Ok(self
            .elements
            .iter()
            .map(|e| {
                t *= self.motion(e, q);
                t
            })
            .collect())
    }

    /// `root_from_tip`.
    ///
    /// # Errors
    /// As [`link_poses`](Self::link_poses).
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.check(q)?;
        Ok(self.elements.iter().fold(Isometry3::identity(), |t, e| t * self.motion(e, q)))
    }

    /// Geometric Jacobian of the tip in the root frame (6 × dof: linear
    /// velocity rows 0–2, angular velocity rows 3–5) and the tip pose.
    ///
    /// # Errors
    /// As [`link_poses`](Self::link_poses).
    pub fn jacobian(&self, q: &[f64]) -> Result<(DMatrix<f64>, Isometry3<f64>)> {
        self.check(q)?;
        let mut axes = Vec::with_capacity(self.joints.len());
        let mut t = Isometry3::identity();
        for e in &self.elements {
            if let Some(i) = e.joint {
                let frame = t * e.origin;
                axes.push((i, frame.rotation * self.joints[i].axis.into_inner(), frame.translation.vector));
            }
            t *= self.motion(e, q);
        }
        let tip = t.translation.vector;
        let mut jac = DMatrix::zeros(6, self.joints.len());
        for (i, axis, origin) in axes {
            match self.joints[i].kind {
                JointKind::Prismatic => jac.fixed_view_mut::<3, 1>(0, i).copy_from(&axis),
                _ => {
                    jac.fixed_view_mut::<3, 1>(0, i).copy_from(&axis.cross(&(tip - origin)));
                    jac.fixed_view_mut::<3, 1>(3, i).copy_from(&axis);
                }
            }
        }
        Ok((jac, t))
    }
}
