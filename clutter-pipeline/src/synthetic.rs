//! The picking setup's sensor front end on a simulated shelf frame (scene-sim
//! with its sensor models and ground truth): dense stereo between the two
//! units' colour cameras (the lower unit rotated 180°), the two SR300 depth
//! images and the stereo depth fused into the upper colour camera (the
//! paper's rule, with the units' wall-artefact bands trusted less). The
//! fused depth and its confidence then go to [`crate::prepare`] (TGV fill
//! weighted by that confidence, HHA) like a recorded frame's.

use std::time::Instant;

use nalgebra::Isometry3;
use rgbd_fusion::fusion::{DepthSource, FusionRule, SourceRole, fuse_depth};
use rgbd_fusion::{CameraIntrinsics, DepthImage};
use scene_sim::render::{Frame, Rig, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

/// A rendered frame and its fused depth.
#[derive(Debug, Clone)]
pub struct FusedView {
    /// The scene (objects, container, ground truth meshes).
    pub scene: Scene,
    /// The rig (upper unit first).
    pub rig: Rig,
    /// Everything rendered: per unit colour, sensor depth, exact depth, labels.
    pub frame: Frame,
    /// Stereo depth in the upper colour camera.
    pub stereo: DepthImage,
    /// The two SR300 units fused without stereo.
    pub fused_without_stereo: DepthImage,
    /// All three fused.
    pub fused: DepthImage,
    /// Per-pixel confidence of `fused` (the TGV data weight).
    pub weight: Vec<f32>,
    /// Stereo time (rectification, matching, back to depth), ms.
    pub stereo_ms: f64,
    /// Fusion time, ms.
    pub fusion_ms: f64,
}

impl FusedView {
    /// The upper (reference) colour camera.
    pub fn camera(&self) -> &CameraIntrinsics {
        &self.rig.units[0].color
    }

    /// Pose of the upper colour camera.
    pub fn world_from_camera(&self) -> Isometry3<f64> {
        self.frame.units[0].world_from_color
    }

    /// 0-based classes of the scene's objects (sorted, unique).
    pub fn known_classes(&self) -> Vec<usize> {
        let mut k: Vec<usize> =
            self.scene.objects.iter().filter(|o| o.class_id > 0).map(|o| usize::from(o.class_id) - 1).collect();
        k.sort_unstable();
        k.dedup();
        k
    }
}

/// Renders scene `scene_seed` of `kind` (`Scene::generate`'s seed, as a
/// scene-sim data set numbers its scenes) from viewpoint `view_seed` with
/// the dual SR300 rig and fuses its depth.
///
/// # Errors
/// Stereo or fusion errors (a bug for the simulated rig).
pub fn render_fused(kind: SceneKind, scene_seed: u64, view_seed: u64) -> anyhow::Result<FusedView> {
    let scene = Scene::generate(kind, scene_seed);
    let rig = Rig::dual_sr300(SensorParams::default());
    let frame = render(&scene, &rig, &sample_view(&scene, view_seed), view_seed);
    let (upper, lower) = (&rig.units[0], &rig.units[1]);
    // Trust each unit less where it has its wall artefact.
    let band = rig.wall_artifact_weights(0, 0.05);
    let mut sources = scene_sim::render::fusion_sources(&rig, &frame, &[Some(&band), Some(&band)]);
    // Stereo between the colour cameras: upper = left (reference), lower = right.
    let t = Instant::now();
    let stereo_rig = rgbd_fusion::stereo::StereoRig {
        left: upper.color,
        right: lower.color,
        right_from_left: lower.reference_from_color.inverse() * upper.reference_from_color,
    };
    let rect = rgbd_fusion::stereo::rectify(&stereo_rig, upper.color.width(), upper.color.height())?;
    let gray = |k: usize| rgbd_fusion::io::GrayImage::from_rgb(&frame.units[k].color);
    let (left, right) = (rect.rectify_left(&gray(0))?, rect.rectify_right(&gray(1))?);
    let disparity = rgbd_fusion::stereo::match_stereo(&left, &right, &rgbd_fusion::stereo::ElasParams::robot_2016())?;
    let stereo = rect.disparity_to_depth(&disparity)?;
    let stereo_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let without = fuse_depth(&sources[..2], &upper.color, &FusionRule::paper())?;
    sources.push(DepthSource {
        depth: &stereo,
        intrinsics: &upper.color,
        reference_from_source: Isometry3::identity(),
        role: SourceRole::Stereo,
        calibration: Default::default(),
        pixel_weight: None,
    });
    let fused = fuse_depth(&sources, &upper.color, &FusionRule::paper())?;
    let fusion_ms = t.elapsed().as_secs_f64() * 1e3;
    drop(sources);
    Ok(FusedView {
        scene,
        rig,
        frame,
        stereo,
        fused_without_stereo: without.depth,
        fused: fused.depth,
        weight: fused.weight,
        stereo_ms,
        fusion_ms,
    })
}
