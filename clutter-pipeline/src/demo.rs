//! The `clutter demo` command.

use std::path::Path;

use anyhow::Context as _;
use rgbd_fusion::ReprojectOptions;
use rgbd_fusion::datasets::apc::{ApcScene, ReprojectionReport, reprojection_check};

/// Runs the depth-to-colour reprojection check on an APC toolbox scene.
///
/// # Errors
/// When the scene cannot be read.
pub fn run_reprojection_demo(scene_dir: &Path) -> anyhow::Result<ReprojectionReport> {
    let scene = ApcScene::open(scene_dir).with_context(|| {
        format!(
            "cannot open the APC scene at {} (set {} to the shared data folder)",
            scene_dir.display(),
            crate::SHARED_DATA_ENV
        )
    })?;
    Ok(reprojection_check(&scene, &ReprojectOptions::default())?)
}

/// Result of [`run_reach_demo`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReachReport {
    /// Motion duration, s.
    pub duration_s: f64,
    /// Trajectory samples checked for collisions.
    pub samples: usize,
    /// True when no sample collides with the shelf or itself.
    pub collision_free: bool,
    /// How far the TCP got into bin E, m (from its opening).
    pub max_depth_in_bin_m: f64,
}

/// Plans the shipped "reach into shelf bin E" keyframe motion for the UR10
/// with the suction end effector and checks it for collisions.
///
/// # Errors
/// When the motion cannot be planned (a bug: the motion is shipped).
pub fn run_reach_demo() -> anyhow::Result<ReachReport> {
    use ur10_kinematics::collision::{KivaShelf, RobotCollisionModel};
    use ur10_kinematics::motion::{KeyframeTarget, Motion, REACH_BIN_E_YAML, check_trajectory, plan_motion};
    use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
    use ur10_kinematics::robot::Ur10Suction;

    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement())?;
    let model = RobotCollisionModel::new(&robot, 0.005)?;
    let motion = Motion::from_yaml(REACH_BIN_E_YAML)?;
    let mut params = RedundantIkParams::default();
    // Front approach: keep the rotary finger joint straight.
    params.fixed_joints[7] = true;
    let KeyframeTarget::Cartesian(c) = motion.keyframes[0].target else {
        anyhow::bail!("the shipped motion starts with a Cartesian keyframe");
    };
    let pre = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(c[0], c[1], c[2]),
        nalgebra::UnitQuaternion::from_euler_angles(c[3], c[4], c[5]),
    );
    let start = solve_redundant(&robot, &IkTarget::Pose(pre), &params.q_convenient, &params)?.q;
    let traj = plan_motion(&robot, &motion, &start, 100.0, &params)?;
    let hit = check_trajectory(&robot, &model, &shelf.scene, &traj)?;
    let bin = shelf.bin('E').ok_or_else(|| anyhow::anyhow!("shelf has bin E"))?;
    let depth = traj
        .positions
        .iter()
        .map(|q| (bin.base_from_bin.inverse() * nalgebra::Point3::from(robot.fk(q).translation.vector)).x)
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(ReachReport {
        duration_s: traj.duration(),
        samples: traj.positions.len(),
        collision_free: hit.is_none(),
        max_depth_in_bin_m: depth,
    })
}
