//! A [rerun](https://rerun.io) recording of picks (feature `rerun`): every
//! stage of each pick (or each frame's perception) in one `.rrd` file, for the
//! rerun viewer (`rerun recording.rrd`; the viewer of the same minor
//! version, 0.36: `pip install rerun-sdk==0.36.*` or `cargo install
//! rerun-cli --version ~0.36`).
//!
//! What each pick logs (entity paths):
//!
//! | entity | archetype | what |
//! |---|---|---|
//! | `world` | `ViewCoordinates` (static) | the recording's world frame, z up |
//! | `world/camera` | `Transform3D` | `world_from_camera` of the colour camera |
//! | `world/camera/image` | `Pinhole` | its intrinsics (distortion, if any, is not drawn) |
//! | `world/camera/image/colour` | `EncodedImage` | the colour image (PNG) |
//! | `world/camera/image/segmentation` | `SegmentationImage` | the segmenter's arg-max alone (uninformed) |
//! | `world/camera/image/combined` | `SegmentationImage` | detection + segmentation, the labels the grasp used |
//! | `world/camera/image/detections` | `Boxes2D` | detections scoring ≥ [`crate::report::MIN_DETECTION_SCORE`], class and score as labels |
//! | `world/camera/points` | `Points3D` | the filled depth back-projected, coloured (every [`POINT_STEP`]th pixel) |
//! | `world/grasp` | `Arrows3D` | the suction approach, 10 cm ending at the contact |
//! | `world/robot` | `LineStrips3D` | the UR10's link origins at the grasp joints |
//! | `sensors/filled_depth` | `DepthImage` | the depth both nets read, after the TGV fill (16-bit, mm) |
//! | `sensors/NAME` | `DepthImage` / `Image` | each sensor's own depth (raw units, stereo, fused); cleared at each step, so a view shows only its own sensors |
//! | `sensors/encoded_depth` | `EncodedImage` | the depth encoding both nets read (HHA, or raw depth in three channels; PNG) |
//! | `pick` | `TextDocument` | object, grasp, joints, stage times, or why the pick failed; for a frame without a pick its detections |
//!
//! [`Recording::log_pick`] logs a pick at the next step of the `pick`
//! timeline; [`Recording::log_frame`] a frame's perception alone (no
//! grasp, no arm) at its number on the `frame` timeline (`clutter run`).
//!
//! Colour and the depth encoding are stored as PNG (lossless), depth as
//! 16-bit whole millimetres with `meter` 1000 (the viewer shows metres;
//! depth under 0.5 mm or beyond 65.535 m is drawn as missing), half the
//! bytes of 32-bit metres; the SDK LZ4-compresses the file. A sensor's own
//! colour image (`sensors/NAME`, which a step may leave out) stays raw, not
//! PNG: the rerun 0.36 viewer keeps showing an encoded image after a
//! `Clear`; the colour image and the depth encoding are logged at every step.
//!
//! Class ids are the 1-based labels of the segmentation (0 = background),
//! named and coloured by an annotation context as the report colours them
//! ([`rgbd_fusion::viz::label_color`]).

use nalgebra::Isometry3;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};

#[cfg(feature = "rerun")]
mod rrd;
#[cfg(feature = "rerun")]
pub use rrd::Recording;
#[cfg(not(feature = "rerun"))]
mod stub;
#[cfg(not(feature = "rerun"))]
pub use stub::Recording;

/// Every this many pixels in x and y become a point of `world/camera/points`.
pub const POINT_STEP: u32 = 2;
/// Length of the drawn approach arrow, m.
pub const APPROACH_M: f32 = 0.1;

/// Whether this build can write a recording to `path`.
///
/// # Errors
/// A build without the `rerun` feature: the error says how to build one.
pub fn check_available(path: &std::path::Path) -> anyhow::Result<()> {
    if cfg!(feature = "rerun") { Ok(()) } else { Err(unavailable(path)) }
}

/// The error of a build without the `rerun` feature.
fn unavailable(path: &std::path::Path) -> anyhow::Error {
    anyhow::anyhow!(
        "cannot write the rerun recording {}: this clutter was built without the `rerun` feature \
         (build it with `cargo build --release -p clutter-pipeline --features rerun`)",
        path.display()
    )
}

/// A sensor image logged under `sensors/NAME` (own size, no camera).
#[derive(Debug, Clone, Copy)]
pub enum SensorImage<'a> {
    /// Depth in metres (0 = missing).
    Depth(&'a DepthImage),
    /// A colour picture (e.g. HHA).
    Colour(&'a RgbImage),
}

/// One view a pick ran on, and what to log beside the trace.
#[derive(Debug, Clone)]
pub struct RecordedView<'a> {
    /// Shown in the `pick` text, e.g. "real frame-000007, kleenex_tissue_box".
    pub title: String,
    /// Colour image the nets saw.
    pub rgb: &'a RgbImage,
    /// Its camera.
    pub cam: &'a CameraIntrinsics,
    /// Its pose in the recording's world.
    pub world_from_camera: Isometry3<f64>,
    /// Extra sensor images, `(name, image)`; a name is one entity-path part.
    pub sensors: Vec<(String, SensorImage<'a>)>,
}
