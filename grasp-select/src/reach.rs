//! Optional reachability filter (feature `ur10`): keeps the candidates that
//! the UR10 with the linear + rotary suction finger reaches without
//! collision, with their joint solution, using `ur10-kinematics`' redundant
//! IK (TCP position + approach axis, roll free) and its collision model.

use nalgebra::{Isometry3, Unit};
use ur10_kinematics::collision::{CollisionScene, RobotCollisionModel};
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::{Joints, Ur10Suction};

use crate::error::{GraspError, Result};
use crate::select::{GraspCandidate, pose_is_finite};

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
    if !pose_is_finite(&filter.base_from_world) || !filter.seed.iter().all(|v| v.is_finite()) {
        return Err(GraspError::NonFinite("reach filter pose or seed".into()));
    }
    let mut out = Vec::new();
    for c in candidates {
        let target = IkTarget::PositionApproach {
            position: filter.base_from_world * c.contact_world,
            approach: Unit::new_normalize(filter.base_from_world.rotation * c.approach_world.into_inner()),
        };
        let Ok(sol) = solve_redundant(filter.robot, &target, &filter.seed, &filter.ik) else { continue };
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
