//! Optional reachability filter (feature `ur10`): keeps the candidates that
//! the UR10 with the linear + rotary suction finger reaches without
//! collision, with their joint solution, using `ur10-kinematics`' redundant
//! IK and its collision model. With [`ReachFilter::follow_sweep`] each
//! candidate is reached the way its clearance check swept it: the rotary
//! fingertip joint at [`ScoreParts::bend_rad`](crate::ScoreParts::bend_rad)
//! and the finger along
//! [`GraspCandidate::finger_axis_world`] (a full TCP pose); otherwise by TCP
//! position and approach axis alone, roll and fingertip joint free.

use nalgebra::{Isometry3, Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use rgbd_fusion::transform::isometry_is_finite;
use ur10_kinematics::collision::{CollisionScene, RobotCollisionModel};
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::{Joints, Ur10Suction};

use crate::error::{GraspError, Result};
use crate::select::GraspCandidate;

/// Index of the rotary fingertip joint (`suc_fingertip_joint`).
const FINGERTIP: usize = 7;

/// The robot and its environment for [`filter_reachable`].
pub struct ReachFilter<'a> {
    /// The arm model.
    pub robot: &'a Ur10Suction,
    /// Its collision shapes.
    pub collision: &'a RobotCollisionModel,
    /// Obstacles in the robot's base frame (shelf or tote; not the target).
    pub scene: &'a CollisionScene,
    /// Pose of the grasp selection's world frame in the robot base frame.
    pub base_from_world: Isometry3<f64>,
    /// IK seed (e.g. the current joint state).
    pub seed: Joints,
    /// IK parameters.
    pub ik: RedundantIkParams,
    /// Reach each candidate as its swept volume assumed (fingertip joint
    /// fixed at the candidate's bend, finger along its finger axis), so the
    /// checked clearance holds for the returned joints. `false`: position
    /// and approach only; the IK may bend the fingertip as it likes.
    pub follow_sweep: bool,
}

/// TCP orientation (z = approach) for a finger along `finger` bent by the
/// rotary joint (about the finger link's y axis) onto `approach`; `None`
/// when the two are parallel (a straight finger: roll is free).
fn bent_tcp_rotation(approach: &Vector3<f64>, finger: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    // approach = cos θ · finger + sin θ · x_finger, and the joint axis
    // y = finger × x_finger is shared by the finger and the TCP.
    let y = finger.cross(approach).try_normalize(1e-6)?;
    let z = *approach;
    let x = y.cross(&z);
    Some(UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))))
}

/// A candidate the robot reaches, with the joints that reach it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachableGrasp {
    /// The grasp candidate.
    pub candidate: GraspCandidate,
    /// Joint solution reaching the contact along the approach axis.
    pub q: Joints,
}

/// Keeps, in their order, the candidates the robot reaches without
/// collision.
///
/// # Errors
/// [`GraspError::Unreachable`] when none is reachable;
/// [`GraspError::NonFinite`] for a NaN pose or seed.
pub fn filter_reachable(candidates: &[GraspCandidate], filter: &ReachFilter<'_>) -> Result<Vec<ReachableGrasp>> {
    if !isometry_is_finite(&filter.base_from_world) || !filter.seed.iter().all(|v| v.is_finite()) {
        return Err(GraspError::NonFinite("reach filter pose or seed".into()));
    }
    let mut out = Vec::new();
    for c in candidates {
        let position = filter.base_from_world * c.contact_world;
        let approach = Unit::new_normalize(filter.base_from_world.rotation * c.approach_world.into_inner());
        let finger = filter.base_from_world.rotation * c.finger_axis_world.into_inner();
        let (mut seed, mut ik) = (filter.seed, filter.ik.clone());
        let target = match filter.follow_sweep.then(|| bent_tcp_rotation(&approach, &finger)) {
            Some(Some(rotation)) => {
                (seed[FINGERTIP], ik.fixed_joints[FINGERTIP]) = (c.parts.bend_rad, true);
                IkTarget::Pose(Isometry3::from_parts(position.coords.into(), rotation))
            }
            Some(None) => {
                (seed[FINGERTIP], ik.fixed_joints[FINGERTIP]) = (0.0, true);
                IkTarget::PositionApproach { position, approach }
            }
            None => IkTarget::PositionApproach { position, approach },
        };
        let Ok(sol) = solve_redundant(filter.robot, &target, &seed, &ik) else { continue };
        match filter.collision.check(filter.robot, &sol.q, filter.scene) {
            Ok(hits) if hits.is_empty() => out.push(ReachableGrasp { candidate: *c, q: sol.q }),
            _ => {}
        }
    }
    if out.is_empty() {
        return Err(GraspError::Unreachable { candidates: candidates.len() });
    }
    Ok(out)
}
