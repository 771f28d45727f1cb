//! Rigid alignment of two depth images: point-to-plane ICP with projective
//! data association (Chen & Medioni 1992; Rusinkiewicz & Levoy 2001).
//!
//! Each sampled source point is moved by the current `target_from_source`,
//! projected into the target camera, and paired with the target point and
//! normal at that pixel; pairs further apart than a shrinking distance gate,
//! or whose normals disagree, are dropped; the linearised point-to-plane
//! problem is solved with Huber weights. Use it to refine recorded camera
//! poses (a robot's forward kinematics, a tracker) before fusing or
//! carrying labels between views.
//!
//! ```
//! use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector3};
//! use rgbd_fusion::icp::{IcpParams, align_depth};
//! use rgbd_fusion::{CameraIntrinsics, DepthImage};
//!
//! // Looking into the corner of a box: the planes x = y = z = 0.5 m of a
//! // scene frame, the target camera at its origin looking along (1, 1, 1).
//! let cam = CameraIntrinsics::new(300.0, 300.0, 79.5, 59.5, 160, 120)?;
//! let look = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::new(1.0, 1.0, 1.0)).unwrap();
//! let scene_from_target = Isometry3::from_parts(Translation3::identity(), look);
//! let render = |scene_from_camera: Isometry3<f64>| {
//!     DepthImage::from_fn(160, 120, |u, v| {
//!         let ray = cam.ray(Point2::new(u.into(), v.into())).unwrap(); // z = 1
//!         let (o, d) = (scene_from_camera.translation.vector, scene_from_camera.rotation * ray);
//!         let hits = (0..3).map(|k| (0.5 - o[k]) / d[k]);
//!         hits.filter(|t| *t > 0.0).fold(f64::INFINITY, f64::min) as f32
//!     })
//! };
//! // The source camera is 2 cm and 1.5 degrees off from the target's.
//! let truth = Isometry3::new(Vector3::new(0.02, -0.01, 0.005), Vector3::new(0.0, 0.026, 0.0));
//! let (target, source) = (render(scene_from_target), render(scene_from_target * truth));
//! let fit = align_depth(&source, &cam, &target, &cam, &Isometry3::identity(), &IcpParams::default())?;
//! let error_m = (fit.target_from_source.translation.vector - truth.translation.vector).norm();
//! assert!(error_m < 1e-3, "{error_m} m");
//! # Ok::<(), rgbd_fusion::RgbdError>(())
//! ```

use nalgebra::{Isometry3, Matrix6, Point2, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::DepthImage;
use crate::normals::{NormalMap, normals_covariance};
use crate::transform::check_isometry;

/// Parameters of [`align_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// Most iterations.
    pub max_iterations: usize,
    /// Distance gate of the first iteration, m: the largest initial error
    /// the alignment is expected to recover.
    pub max_distance_m: f64,
    /// Smallest distance gate, m (the gate shrinks by `gate_decay` per
    /// iteration down to this; about three times the sensor noise).
    pub min_distance_m: f64,
    /// Factor the gate shrinks by per iteration.
    pub gate_decay: f64,
    /// Huber threshold of the point-to-plane residual, m.
    pub huber_m: f64,
    /// Largest angle between paired normals, rad.
    pub max_normal_angle_rad: f64,
    /// Source pixels sampled on a grid of this step.
    pub stride: usize,
    /// Window radius of the normals (px).
    pub normal_radius: usize,
    /// Fewest pairs an iteration needs.
    pub min_pairs: usize,
    /// Stop when an update moves less than this (m, and rad).
    pub tolerance: f64,
}

impl Default for IcpParams {
    /// Tuned for structured-light and time-of-flight sensors at 0.3–2 m
    /// (noise a few mm): recovers initial errors of a few centimetres and
    /// degrees.
    fn default() -> Self {
        IcpParams {
            max_iterations: 40,
            max_distance_m: 0.08,
            min_distance_m: 0.01,
            gate_decay: 0.85,
            huber_m: 0.004,
            max_normal_angle_rad: 40f64.to_radians(),
            stride: 2,
            normal_radius: 3,
            min_pairs: 200,
            tolerance: 1e-6,
        }
    }
}

impl IcpParams {
    fn validate(&self) -> Result<()> {
        let positive = [self.max_distance_m, self.min_distance_m, self.huber_m, self.max_normal_angle_rad];
        if positive.iter().any(|v| !v.is_finite() || *v <= 0.0)
            || !(self.gate_decay > 0.0 && self.gate_decay <= 1.0)
            || !(self.tolerance.is_finite() && self.tolerance >= 0.0)
            || self.stride == 0
            || self.max_iterations == 0
            || self.min_pairs < 6
            || self.min_distance_m > self.max_distance_m
        {
            return Err(RgbdError::InvalidArgument(format!(
                "ICP parameters {self:?}: distances, Huber threshold and normal angle must be positive \
                 (min_distance_m ≤ max_distance_m), gate_decay in (0, 1], stride and iterations ≥ 1, min_pairs ≥ 6"
            )));
        }
        Ok(())
    }
}

/// The outcome of [`align_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpResult {
    /// The refined pose of the source camera in the target camera.
    pub target_from_source: Isometry3<f64>,
    /// Iterations run.
    pub iterations: usize,
    /// True when the last update was below the tolerance.
    pub converged: bool,
    /// Pairs in the last iteration.
    pub pairs: usize,
    /// Share of the sampled source points with depth that were paired in
    /// the last iteration (the overlap, roughly).
    pub overlap: f64,
    /// Root-mean-square point-to-plane distance of the last pairs, m.
    pub rms_m: f64,
    /// True when the refined pose agreed with the target's depth less
    /// than the initial one did (fewer sampled points within
    /// `min_distance_m` of the target's surface): `target_from_source` is
    /// then the initial pose, so refinement never makes a pose worse by
    /// that measure (wide baselines with little overlap can pull ICP off).
    pub kept_initial: bool,
}

/// Aligns `source` to `target`: the rigid `target_from_source` that puts
/// the source camera's points onto the target's surface, starting from
/// `initial` (for recorded poses: `target_camera_from_world ·
/// world_from_source_camera`).
///
/// # Errors
/// [`RgbdError::SizeMismatch`] when a depth image does not fit its camera;
/// [`RgbdError::NonFinite`] for a NaN initial pose;
/// [`RgbdError::InvalidArgument`] for bad parameters or when an iteration
/// finds fewer than `min_pairs` pairs (the views do not overlap, or the
/// initial pose is further off than `max_distance_m`).
pub fn align_depth(
    source: &DepthImage,
    source_cam: &CameraIntrinsics,
    target: &DepthImage,
    target_cam: &CameraIntrinsics,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> Result<IcpResult> {
    let source = IcpFrame::new(source, source_cam, params.normal_radius)?;
    let target = IcpFrame::new(target, target_cam, params.normal_radius)?;
    align_frames(&source, &target, initial, params)
}

/// A depth image with its camera and normals, prepared once for several
/// [`align_frames`] calls.
#[derive(Debug, Clone)]
pub struct IcpFrame<'a> {
    depth: &'a DepthImage,
    cam: &'a CameraIntrinsics,
    normals: NormalMap,
}

impl<'a> IcpFrame<'a> {
    /// Computes the normals (covariance over a `(2·normal_radius + 1)²`
    /// window).
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] when the depth image does not fit the
    /// camera.
    pub fn new(depth: &'a DepthImage, cam: &'a CameraIntrinsics, normal_radius: usize) -> Result<Self> {
        let normals = normals_covariance(depth, cam, normal_radius, None, 6)?;
        Ok(IcpFrame { depth, cam, normals })
    }
}

/// [`align_depth`] on prepared frames.
///
/// # Errors
/// As [`align_depth`].
pub fn align_frames(
    source: &IcpFrame<'_>,
    target: &IcpFrame<'_>,
    initial: &Isometry3<f64>,
    params: &IcpParams,
) -> Result<IcpResult> {
    params.validate()?;
    check_isometry(initial, "initial ICP pose")?;
    let samples = sample_points(source.depth, source.cam, &source.normals, params.stride);
    if samples.len() < params.min_pairs {
        return Err(RgbdError::InvalidArgument(format!(
            "ICP: only {} source points with depth and normals (fewer than min_pairs {})",
            samples.len(),
            params.min_pairs
        )));
    }
    let target_view = target;
    let mut pose = *initial;
    let mut gate = params.max_distance_m;
    let cos_max = params.max_normal_angle_rad.cos();
    let mut last = Accum::default();
    let mut converged = false;
    let mut iterations = 0;
    for _ in 0..params.max_iterations {
        iterations += 1;
        let acc = samples
            .par_iter()
            .fold(Accum::default, |mut acc, s| {
                if let Some((q, t, n)) = target_view.pair(&pose, s, gate, cos_max) {
                    acc.add(&q, &t, &n, params.huber_m);
                }
                acc
            })
            .reduce(Accum::default, Accum::merge);
        if acc.pairs < params.min_pairs {
            return Err(RgbdError::InvalidArgument(format!(
                "ICP: {} pairs within {:.3} m at iteration {iterations} (fewer than min_pairs {}): \
                 the views do not overlap or the initial pose is too far off",
                acc.pairs, gate, params.min_pairs
            )));
        }
        let Some(chol) = acc.ata.cholesky() else {
            return Err(RgbdError::InvalidArgument(
                "ICP: the pairs do not constrain all six degrees of freedom (a single plane?)".into(),
            ));
        };
        let x = chol.solve(&(-acc.atb));
        let (w, t) = (Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5]));
        pose = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(w)) * pose;
        last = acc;
        gate = (gate * params.gate_decay).max(params.min_distance_m);
        if w.norm() < params.tolerance && t.norm() < params.tolerance && gate <= params.min_distance_m {
            converged = true;
            break;
        }
    }
    let kept_initial = target.agreement(&pose, &samples, params.min_distance_m)
        < target.agreement(initial, &samples, params.min_distance_m);
    if kept_initial {
        pose = *initial;
    }
    Ok(IcpResult {
        kept_initial,
        target_from_source: pose,
        iterations,
        converged,
        pairs: last.pairs,
        overlap: last.pairs as f64 / samples.len() as f64,
        rms_m: (last.sq / last.weight.max(1e-300)).sqrt(),
    })
}

/// A sampled source point and its normal (source camera frame).
struct Sample {
    p: Point3<f64>,
    n: Vector3<f64>,
}

fn sample_points(depth: &DepthImage, cam: &CameraIntrinsics, normals: &NormalMap, stride: usize) -> Vec<Sample> {
    let w = depth.width() as usize;
    let mut out = Vec::new();
    for v in (0..depth.height() as usize).step_by(stride) {
        for u in (0..w).step_by(stride) {
            let z = depth.as_slice()[v * w + u];
            if let (true, Some(n)) = (z > 0.0, normals.normals[v * w + u]) {
                let p = cam.back_project(Point2::new(u as f64, v as f64), f64::from(z));
                out.push(Sample { p, n });
            }
        }
    }
    out
}

impl IcpFrame<'_> {
    /// Share of the samples landing on target depth that lie within `gate`
    /// of it.
    fn agreement(&self, pose: &Isometry3<f64>, samples: &[Sample], gate: f64) -> f64 {
        let (near, landed) = samples
            .par_iter()
            .filter_map(|s| {
                let q = pose * s.p;
                let (u, v) = self.cam.pixel_index(self.cam.project(&q)?)?;
                let z = self.depth.get(u, v)?;
                let t = self.cam.back_project(Point2::new(f64::from(u), f64::from(v)), f64::from(z));
                Some(usize::from((q - t).norm() <= gate))
            })
            .fold(|| (0usize, 0usize), |(a, b), n| (a + n, b + 1))
            .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
        near as f64 / landed.max(1) as f64
    }

    /// The moved source point, its target point and target normal, when
    /// they pass the gates.
    fn pair(
        &self,
        pose: &Isometry3<f64>,
        s: &Sample,
        gate: f64,
        cos_max: f64,
    ) -> Option<(Point3<f64>, Point3<f64>, Vector3<f64>)> {
        let q = pose * s.p;
        let (u, v) = self.cam.pixel_index(self.cam.project(&q)?)?;
        let z = self.depth.get(u, v)?;
        let n = self.normals.normals[(v * self.depth.width() + u) as usize]?;
        let t = self.cam.back_project(Point2::new(f64::from(u), f64::from(v)), f64::from(z));
        if (q - t).norm() > gate || n.dot(&(pose.rotation * s.n)) < cos_max {
            return None;
        }
        Some((q, t, n))
    }
}

/// Normal equations of the linearised point-to-plane problem.
#[derive(Default)]
struct Accum {
    ata: Matrix6<f64>,
    atb: Vector6<f64>,
    pairs: usize,
    sq: f64,
    weight: f64,
}

impl Accum {
    fn add(&mut self, q: &Point3<f64>, t: &Point3<f64>, n: &Vector3<f64>, huber: f64) {
        let r = n.dot(&(q - t));
        let w = if r.abs() <= huber { 1.0 } else { huber / r.abs() };
        let c = q.coords.cross(n);
        let j = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
        self.ata += j * j.transpose() * w;
        self.atb += j * (w * r);
        self.pairs += 1;
        self.sq += w * r * r;
        self.weight += w;
    }

    fn merge(mut a: Accum, b: Accum) -> Accum {
        a.ata += b.ata;
        a.atb += b.atb;
        a.pairs += b.pairs;
        a.sq += b.sq;
        a.weight += b.weight;
        a
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;

    /// Depth of the box corner x = y = z = 0.5 (scene frame) seen by a
    /// camera at `scene_from_target · target_from_camera`, the target camera
    /// looking along (1, 1, 1), with a deterministic ±`noise_m` ripple.
    fn corner(cam: &CameraIntrinsics, target_from_camera: &Isometry3<f64>, noise_m: f64) -> DepthImage {
        let look = UnitQuaternion::rotation_between(&Vector3::z(), &Vector3::new(1.0, 1.0, 1.0)).unwrap();
        let pose = Isometry3::from_parts(Translation3::identity(), look) * target_from_camera;
        DepthImage::from_fn(cam.width(), cam.height(), |u, v| {
            let ray = cam.ray(Point2::new(u.into(), v.into())).unwrap();
            let (o, d) = (pose.translation.vector, pose.rotation * ray);
            let t = (0..3).map(|k| (0.5 - o[k]) / d[k]).filter(|t| *t > 0.0).fold(f64::INFINITY, f64::min);
            let ripple = noise_m * ((u * 7 + v * 13) % 5) as f64 / 2.0 - noise_m;
            (t + ripple) as f32
        })
    }

    fn cam() -> CameraIntrinsics {
        CameraIntrinsics::new(300.0, 300.0, 79.5, 59.5, 160, 120).unwrap()
    }

    #[test]
    fn recovers_a_known_motion_under_noise() {
        let c = cam();
        let truth = Isometry3::new(Vector3::new(-0.015, 0.02, 0.01), Vector3::new(0.02, -0.015, 0.01));
        let target = corner(&c, &Isometry3::identity(), 0.002);
        let source = corner(&c, &truth, 0.002);
        let fit = align_depth(&source, &c, &target, &c, &Isometry3::identity(), &IcpParams::default()).unwrap();
        let dt = (fit.target_from_source.translation.vector - truth.translation.vector).norm();
        let dr = (fit.target_from_source.rotation * truth.rotation.inverse()).angle();
        assert!(dt < 2e-3 && dr < 0.2f64.to_radians(), "error {dt} m, {} deg, {fit:?}", dr.to_degrees());
        assert!(fit.rms_m < 0.003 && fit.overlap > 0.5 && !fit.kept_initial, "{fit:?}");
        // From the true pose it stays there.
        let again = align_depth(&source, &c, &target, &c, &truth, &IcpParams::default()).unwrap();
        assert!((again.target_from_source.translation.vector - truth.translation.vector).norm() < 2e-3);
    }

    #[test]
    fn a_plane_alone_is_refused_and_bad_inputs_are_errors() {
        let c = cam();
        let wall = DepthImage::from_fn(160, 120, |_, _| 1.0);
        let p = IcpParams::default();
        let id = Isometry3::identity();
        assert!(matches!(align_depth(&wall, &c, &wall, &c, &id, &p), Err(RgbdError::InvalidArgument(_))));
        let target = corner(&c, &id, 0.0);
        let empty = DepthImage::zeros(160, 120);
        assert!(matches!(align_depth(&empty, &c, &target, &c, &id, &p), Err(RgbdError::InvalidArgument(_))));
        let small = DepthImage::zeros(80, 60);
        assert!(matches!(align_depth(&small, &c, &target, &c, &id, &p), Err(RgbdError::SizeMismatch { .. })));
        let mut nan = id;
        nan.translation.vector.x = f64::NAN;
        assert!(matches!(align_depth(&target, &c, &target, &c, &nan, &p), Err(RgbdError::NonFinite { .. })));
        for bad in [
            IcpParams { stride: 0, ..p },
            IcpParams { min_distance_m: 0.2, ..p },
            IcpParams { gate_decay: 0.0, ..p },
            IcpParams { huber_m: f64::NAN, ..p },
        ] {
            assert!(matches!(align_depth(&target, &c, &target, &c, &id, &bad), Err(RgbdError::InvalidArgument(_))));
        }
        // Views that do not overlap at all.
        let away = Isometry3::translation(5.0, 0.0, 0.0);
        assert!(matches!(align_depth(&target, &c, &target, &c, &away, &p), Err(RgbdError::InvalidArgument(_))));
    }
}
