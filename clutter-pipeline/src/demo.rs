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
    use rgbd_fusion::fusion::{FusionRule, fuse_depth};
    use rgbd_fusion::metrics::DepthErrorAccumulator;
    use scene_sim::render::{Rig, render, sample_view};
    use scene_sim::scene::{Scene, SceneKind};
    use scene_sim::sensor::SensorParams;

    let scene = Scene::generate(SceneKind::Shelf, seed);
    let rig = Rig::dual_sr300(SensorParams::default());
    let frame = render(&scene, &rig, &sample_view(&scene, seed), seed);
    let (up, su) = (&frame.units[0], &rig.units[0]);
    // Trust each unit less where it has its wall artefact.
    let band = rig.wall_artifact_weights(0, 0.05);
    let mut sources = scene_sim::render::fusion_sources(&rig, &frame, &[Some(&band), Some(&band)]);
    // Stereo between the colour cameras: upper = left (reference), lower = right.
    let t0 = std::time::Instant::now();
    let stereo_rig = rgbd_fusion::stereo::StereoRig {
        left: su.color,
        right: rig.units[1].color,
        right_from_left: rig.units[1].reference_from_color.inverse() * su.reference_from_color,
    };
    let rect = rgbd_fusion::stereo::rectify(&stereo_rig, su.color.width(), su.color.height())?;
    let gray = |k: usize| rgbd_fusion::io::GrayImage::from_rgb(&frame.units[k].color);
    let (left, right) = (rect.rectify_left(&gray(0))?, rect.rectify_right(&gray(1))?);
    let disparity = rgbd_fusion::stereo::match_stereo(&left, &right, &rgbd_fusion::stereo::ElasParams::robot_2016())?;
    let stereo_depth = rect.disparity_to_depth(&disparity)?;
    let stereo_ms = t0.elapsed().as_secs_f64() * 1e3;
    let gt = &up.depth_exact_color;
    let mut acc = DepthErrorAccumulator::default();
    acc.add(&stereo_depth, gt)?;
    let ss = acc.finish();
    sources.push(rgbd_fusion::fusion::DepthSource {
        depth: &stereo_depth,
        intrinsics: &su.color,
        reference_from_source: nalgebra::Isometry3::identity(),
        role: rgbd_fusion::fusion::SourceRole::Stereo,
        calibration: Default::default(),
        pixel_weight: None,
    });
    let without_stereo = fuse_depth(&sources[..2], &su.color, &FusionRule::paper())?;
    let mut acc = DepthErrorAccumulator::default();
    acc.add(&without_stereo.depth, gt)?;
    let ws = acc.finish();
    let fused = fuse_depth(&sources, &su.color, &FusionRule::paper())?;
    let mut acc = DepthErrorAccumulator::default();
    acc.add(&fused.depth, gt)?;
    let fs = acc.finish();
    // TGV fill guided by the colour image.
    let (w, h) = (gt.width() as usize, gt.height() as usize);
    let grey = up.color.luma_unit();
    let plane = |v: Vec<f32>| tgv_upsample::Plane::new(w, h, v);
    let tgv_start = std::time::Instant::now();
    let (filled, rep) = tgv_upsample::tgv_upsample(
        &plane(fused.depth.as_slice().to_vec())?,
        &plane(fused.weight.clone())?,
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
        kind: grasp_select::ContainerKind::Shelf,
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
