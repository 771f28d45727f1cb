//! Checks of the finished sensor and arm stages against known answers:
//! depth-to-colour registration on the real APC bin, the shipped UR10 reach
//! into shelf bin E, and the sensor chain on a simulated frame with a
//! suction grasp on the ground-truth mask. `clutter demo` runs them and
//! reports them beside the full system.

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

/// Result of [`run_perception_demo`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct PerceptionReport {
    /// Coverage of the fused depth (fraction of pixels with exact depth).
    pub fused_coverage: f64,
    /// Mean absolute error of the fused depth, m.
    pub fused_mean_abs_m: f64,
    /// Coverage of the fusion of the two RGB-D units alone (no stereo).
    pub fused_without_stereo_coverage: f64,
    /// Mean absolute error of the fusion without stereo, m.
    pub fused_without_stereo_mean_abs_m: f64,
    /// Coverage of the stereo depth (upper/lower colour cameras, robot's
    /// 2016 ELAS settings) in the reference camera.
    pub stereo_coverage: f64,
    /// Mean absolute error of the stereo depth, m.
    pub stereo_mean_abs_m: f64,
    /// Stereo matching time (rectification + matching + back to depth), ms.
    pub stereo_ms: f64,
    /// Mean absolute error after TGV filling, m (all pixels with exact depth).
    pub filled_mean_abs_m: f64,
    /// TGV iterations (full resolution).
    pub tgv_iterations: usize,
    /// TGV fill time (coarse-to-fine levels + full resolution), ms.
    pub tgv_ms: f64,
    /// Target object of the grasp.
    pub target: String,
    /// Distance of the chosen suction contact from the true object surface, m.
    pub grasp_contact_error_m: f64,
    /// Cup-disc support of the chosen grasp.
    pub grasp_support: f64,
    /// Rotary fingertip joint angle of the chosen grasp's checked sweep, rad.
    pub grasp_bend_rad: f64,
}

/// The perception chain on a synthetic shelf frame with ground truth: dense
/// stereo between the two units' colour cameras (the lower unit rotated
/// 180°), dual SR300 depth plus the stereo depth fused into the upper colour
/// camera (paper rule with the wall-artefact weights), filled with guided TGV using the fusion
/// confidence as data weight, HHA-encoded with known gravity, and a suction
/// grasp chosen on the ground-truth mask of the largest visible object
/// (detection and segmentation are not in the workspace yet).
///
/// # Errors
/// When a stage fails (a bug for this fixed scene).
pub fn run_perception_demo(seed: u64) -> anyhow::Result<PerceptionReport> {
    use rgbd_fusion::metrics::DepthErrorAccumulator;
    use scene_sim::scene::SceneKind;

    let v = crate::synthetic::render_fused(SceneKind::Shelf, seed, seed)?;
    let (scene, up, su) = (&v.scene, &v.frame.units[0], &v.rig.units[0]);
    let gt = &up.depth_exact_color;
    let stats = |d: &rgbd_fusion::DepthImage| -> anyhow::Result<rgbd_fusion::metrics::DepthErrorStats> {
        let mut acc = DepthErrorAccumulator::default();
        acc.add(d, gt)?;
        Ok(acc.finish())
    };
    let (ss, ws, fs) = (stats(&v.stereo)?, stats(&v.fused_without_stereo)?, stats(&v.fused)?);
    let stereo_ms = v.stereo_ms;
    let fused = (&v.fused, &v.weight);
    // TGV fill guided by the colour image.
    let (w, h) = (gt.width() as usize, gt.height() as usize);
    let grey = up.color.luma_unit();
    let plane = |v: Vec<f32>| tgv_upsample::Plane::new(w, h, v);
    let tgv_start = std::time::Instant::now();
    let (filled, rep) = tgv_upsample::tgv_upsample(
        &plane(fused.0.as_slice().to_vec())?,
        &plane(fused.1.clone())?,
        &plane(grey)?,
        &tgv_upsample::TgvParams::default(),
    )?;
    let tgv_ms = tgv_start.elapsed().as_secs_f64() * 1e3;
    let (filled, _) = rgbd_fusion::DepthImage::from_vec_sanitized(w as u32, h as u32, filled.into_vec())?;
    let mut acc = DepthErrorAccumulator::default();
    acc.add(&filled, gt)?;
    let filled_stats = acc.finish();
    let _hha = rgbd_fusion::hha::hha_known_gravity(
        &filled,
        &su.color,
        &up.world_from_color,
        scene.container.world_from_container.translation.vector.z,
    )?;
    // Grasp the largest visible object.
    let (obj, _) = scene
        .objects
        .iter()
        .zip(&up.objects)
        .max_by_key(|(_, t)| t.visible_pixels)
        .ok_or_else(|| anyhow::anyhow!("empty scene"))?;
    let mask: Vec<f32> = up.instance.iter().map(|&i| (i == obj.instance_id) as u8 as f32).collect();
    let container = grasp_select::Container {
        world_from_container: scene.container.world_from_container,
        size_m: scene.container.size_m,
        open_side: grasp_select::OpenSide::Front,
    };
    let input = grasp_select::GraspInput {
        mask: &mask,
        depth: &filled,
        intrinsics: &su.color,
        world_from_camera: up.world_from_color,
        container: &container,
    };
    let grasps = grasp_select::select_grasps(
        &input,
        &grasp_select::ObjectSettings::apc2016(obj.class_name),
        &grasp_select::GraspParams::default(),
    )?;
    let best = grasps[0];
    Ok(PerceptionReport {
        fused_coverage: fs.coverage,
        fused_mean_abs_m: fs.mean_abs_m,
        fused_without_stereo_coverage: ws.coverage,
        fused_without_stereo_mean_abs_m: ws.mean_abs_m,
        stereo_coverage: ss.coverage,
        stereo_mean_abs_m: ss.mean_abs_m,
        stereo_ms,
        filled_mean_abs_m: filled_stats.mean_abs_m,
        tgv_iterations: rep.iterations,
        tgv_ms,
        target: obj.class_name.to_owned(),
        grasp_contact_error_m: obj.mesh.distance_to(&obj.world_from_object, best.contact_world),
        grasp_support: best.parts.support,
        grasp_bend_rad: best.parts.bend_rad,
    })
}
