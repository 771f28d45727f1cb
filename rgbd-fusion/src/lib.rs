//! # rgbd-fusion
//!
//! Camera models, depth images and the file formats of common RGB-D data
//! sets, and reprojection of depth between cameras — the shared core of the
//! clutter-perception workspace (after Schwarz et al., "RGB-D Object
//! Detection and Semantic Segmentation for Autonomous Manipulation in
//! Clutter", IJRR 2017).
//!
//! - [`CameraIntrinsics`]: pinhole + optional Brown–Conrady distortion,
//!   projection, back-projection, rescaling, cropping (pixel centres at
//!   integer coordinates, see [`camera`]).
//! - Extrinsics are [`nalgebra::Isometry3<f64>`] named
//!   `target_from_source` ([`transform`]).
//! - [`DepthImage`] (f32 metres, **0 = missing**, never NaN), [`RgbImage`],
//!   [`RgbdFrame`].
//! - [`io`]: 16-bit depth PNG (mm, 1/10000 m, TUM 1/5000 m, APC 2016
//!   bit-rotated), colour/label PNG, the APC toolbox `cam.info.txt`, ROS
//!   `CameraInfo` YAML, Open3D intrinsic JSON, PFM float maps, PLY point
//!   clouds.
//! - [`reproject_depth`]: z-buffered forward splatting into another camera,
//!   nearest surface wins, optional one-pixel crack prefill.
//! - [`fusion`]: several depth sources (RGB-D units, stereo) fused into one
//!   camera with the paper's weighted rule or the robot's released inlier
//!   voting, per-source calibration and per-pixel source weights; outputs
//!   depth, a confidence weight (for `tgv-upsample`) and a source mask.
//! - [`normals`]: least-squares (Gupta, inverse depth) and integral-image
//!   covariance normals; [`hha`]: the HHA encoding (faithful Gupta port and
//!   a known-gravity variant); [`proposals`]: RGB-D segment proposals.
//! - [`stereo`]: rectification of two calibrated cameras with any relative
//!   pose (e.g. one unit rotated 180°) and an ELAS-class dense matcher
//!   (LIBELAS presets), disparity back to depth for [`fusion`].
//! - [`datasets::apc`]: APC toolbox scene folders;
//!   [`datasets::middlebury_stereo`]: Middlebury stereo scenes and scores;
//!   [`metrics`]: depth error
//!   statistics; [`viz`]: false-colour depth.
//!
//! All fallible functions return [`Result`] with a typed [`RgbdError`].
//!
//! ## Example: register depth to colour and write a point cloud
//! ```
//! use rgbd_fusion::{io, reproject_depth, CameraIntrinsics, DepthImage, PointCloud, ReprojectOptions};
//! use nalgebra::Isometry3;
//!
//! let depth_cam = CameraIntrinsics::new(477.6, 477.6, 314.2, 245.9, 640, 480)?;
//! let color_cam = CameraIntrinsics::new(615.2, 615.2, 298.4, 247.5, 640, 480)?;
//! // A wall 0.8 m in front of the depth camera.
//! let depth = DepthImage::from_fn(640, 480, |_, _| 0.8);
//! let color_from_depth = Isometry3::translation(0.0257, -0.0007, 0.0043);
//! let registered = reproject_depth(&depth, &depth_cam, &color_cam, &color_from_depth,
//!                                  &ReprojectOptions::default())?;
//! assert!((registered.get(320, 240).unwrap() - 0.8043).abs() < 1e-4);
//!
//! // Round-trip through the APC toolbox's PNG encoding.
//! let png = io::encode_depth_png(&registered, io::DepthEncoding::Apc2016BitRotated)?;
//! let back = io::decode_depth_png(&png, io::DepthEncoding::Apc2016BitRotated, "mem")?;
//! assert_eq!(back.valid_count(), registered.valid_count());
//!
//! let cloud = PointCloud::from_depth(&registered, &color_cam, None, &Isometry3::identity())?;
//! let mut ply = Vec::new();
//! io::write_ply_to(&mut ply, &cloud, io::PlyFormat::BinaryLittleEndian)?;
//! # Ok::<(), rgbd_fusion::RgbdError>(())
//! ```

pub mod camera;
pub mod carry;
pub mod container;
pub mod datasets;
mod error;
pub mod fusion;
pub mod hha;
pub mod icp;
mod image;
pub mod interop;
pub mod io;
pub mod metrics;
pub mod normals;
mod pointcloud;
pub mod proposals;
mod reproject;
pub mod stereo;
pub mod transform;
pub mod viz;

pub use self::image::{ClassMap, Crop, DepthImage, RgbImage, RgbdFrame, luma_bt601};
pub use camera::{BrownConrady, CameraIntrinsics};
pub use container::{Container, OpenSide};
pub use error::{BoxedSource, Result, RgbdError};
pub use pointcloud::PointCloud;
pub use reproject::{ReprojectOptions, reproject_depth};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
