//! Fusion of several depth sources (RGB-D units, stereo) into one reference
//! camera: fused depth, a per-pixel confidence weight (the data weight of
//! `tgv-upsample`) and a per-pixel mask of the contributing sources.
//!
//! Two rules:
//! - [`FusionRule::Paper`] (default, Schwarz et al. 2017):
//!   `D = Σ αᵢ Dᵢ / Σ αᵢ` with `α_stereo = 0.1`, `α_rgbd = 40`; confidence
//!   `w = exp(−(maxᵢ Dᵢ − minᵢ Dᵢ) / spread_unit)`; pixels whose spread
//!   exceeds 5 cm are dropped. The paper leaves the unit of the spread open;
//!   the default `spread_unit_m = 0.01` (cm) makes a 1 cm disagreement
//!   worth `e⁻¹` and a 5 cm one (the drop threshold) `e⁻⁵ ≈ 0.007`, so the
//!   weight spans the whole range of disagreements that are kept (in metres
//!   it would stay above 0.95 for every kept pixel and mean nothing).
//! - [`FusionRule::Released`] (the robot's released code): inlier voting
//!   with per-role weights (upper 1.0, lower 0.4, stereo 0.05); a reading
//!   is an inlier of another within 3 cm; the lower unit's reading is
//!   dropped unless it has ≥ 2 inliers (itself and one more); the reading
//!   with the largest weighted inlier support wins and the weighted mean of
//!   its inliers is the result; the stereo value wins where
//!   `fused − stereo > 6 cm`; missing pixels are prefilled from their 3 × 3
//!   window when its four corners are present and spread less than 5 cm.
//!
//! Each source can carry a linear depth calibration `z' = scale·z + offset`
//! (e.g. the released stereo 0.9648272 / 0.012853268 m, lower unit
//! 0.9813212 / 0.001032265 m), applied before reprojection.

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::DepthImage;
use crate::reproject::{ReprojectOptions, reproject_depth};

/// What kind of sensor a source is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceRole {
    /// The main RGB-D unit.
    Upper,
    /// The second RGB-D unit.
    Lower,
    /// Dense stereo between the colour cameras.
    Stereo,
}

/// Linear depth calibration `z' = scale · z + offset_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearCalibration {
    /// Scale.
    pub scale: f32,
    /// Offset, m.
    pub offset_m: f32,
}

impl Default for LinearCalibration {
    fn default() -> Self {
        LinearCalibration { scale: 1.0, offset_m: 0.0 }
    }
}

/// One depth source.
#[derive(Debug, Clone, Copy)]
pub struct DepthSource<'a> {
    /// Its depth image.
    pub depth: &'a DepthImage,
    /// Its camera.
    pub intrinsics: &'a CameraIntrinsics,
    /// Pose of its camera in the reference camera.
    pub reference_from_source: Isometry3<f64>,
    /// Role (weights of both rules).
    pub role: SourceRole,
    /// Depth calibration.
    pub calibration: LinearCalibration,
    /// Optional per-pixel confidence of this source (its own image size,
    /// values in [0, 1]) multiplying its α / weight — e.g. to down-weight
    /// the image region where a sensor is known to corrupt steep surfaces
    /// ([`one_sided_artifact_weights`]).
    pub pixel_weight: Option<&'a [f32]>,
}

/// Per-pixel source weights that trust a sensor less in the band of its own
/// image where it has a one-sided systematic artefact (the SR300 wall
/// artefact): `weight` inside the left `side_fraction` of the width, 1
/// elsewhere. For a unit mounted rotated by 180°, the band is still on the
/// left of *its own* image.
pub fn one_sided_artifact_weights(width: u32, height: u32, side_fraction: f32, weight: f32) -> Vec<f32> {
    let band = (side_fraction.clamp(0.0, 1.0) * width as f32) as u32;
    (0..height).flat_map(|_| (0..width).map(move |x| if x < band { weight } else { 1.0 })).collect()
}

/// Which rule to fuse with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FusionRule {
    /// The paper's weighted mean with a spread-based confidence.
    Paper {
        /// α of RGB-D sources.
        alpha_rgbd: f32,
        /// α of stereo.
        alpha_stereo: f32,
        /// Unit of the spread in the confidence, m.
        spread_unit_m: f32,
        /// Pixels whose spread exceeds this are dropped, m.
        max_spread_m: f32,
    },
    /// The released code's inlier voting.
    Released {
        /// Weight of the upper unit.
        weight_upper: f32,
        /// Weight of the lower unit.
        weight_lower: f32,
        /// Weight of stereo.
        weight_stereo: f32,
        /// Inlier distance, m.
        inlier_m: f32,
        /// Stereo wins where fused − stereo exceeds this, m.
        stereo_override_m: f32,
        /// Prefill corner spread limit, m.
        prefill_spread_m: f32,
    },
}

impl FusionRule {
    /// The paper's rule with its constants.
    pub fn paper() -> Self {
        FusionRule::Paper { alpha_rgbd: 40.0, alpha_stereo: 0.1, spread_unit_m: 0.01, max_spread_m: 0.05 }
    }
    /// The released code's rule with its constants.
    pub fn released() -> Self {
        FusionRule::Released {
            weight_upper: 1.0,
            weight_lower: 0.4,
            weight_stereo: 0.05,
            inlier_m: 0.03,
            stereo_override_m: 0.06,
            prefill_spread_m: 0.05,
        }
    }
}

impl Default for FusionRule {
    fn default() -> Self {
        Self::paper()
    }
}

/// Fused depth in the reference camera.
#[derive(Debug, Clone)]
pub struct FusedDepth {
    /// Fused depth (0 = none).
    pub depth: DepthImage,
    /// Confidence per pixel in [0, 1] (0 where there is no depth).
    pub weight: Vec<f32>,
    /// Bit `i` set when source `i` contributed to the pixel.
    pub source_mask: Vec<u8>,
}

const MAX_SOURCES: usize = 8;

/// Fuses `sources` into the `reference` camera.
///
/// # Errors
/// [`RgbdError::InvalidArgument`] for no sources, more than 8, or bad
/// calibration; [`RgbdError::NoValidDepth`] when no source has depth; [`RgbdError::SizeMismatch`] and
/// [`RgbdError::NonFinite`] from the reprojection.
pub fn fuse_depth(sources: &[DepthSource<'_>], reference: &CameraIntrinsics, rule: &FusionRule) -> Result<FusedDepth> {
    if sources.is_empty() || sources.len() > MAX_SOURCES {
        return Err(RgbdError::InvalidArgument(format!(
            "fusion needs 1 to {MAX_SOURCES} sources, got {}",
            sources.len()
        )));
    }
    for s in sources {
        let c = s.calibration;
        if !(c.scale.is_finite() && c.scale > 0.0 && c.offset_m.is_finite()) {
            return Err(RgbdError::InvalidArgument(format!("bad depth calibration {c:?}")));
        }
    }
    if sources.iter().all(|s| s.depth.valid_count() == 0) {
        return Err(RgbdError::NoValidDepth("every fusion source".into()));
    }
    let (w, h) = (reference.width() as usize, reference.height() as usize);
    // Calibrate and reproject every source into the reference camera.
    let mut layers = Vec::with_capacity(sources.len());
    let mut weight_layers: Vec<Option<Vec<f32>>> = Vec::with_capacity(sources.len());
    for s in sources {
        let c = s.calibration;
        let calibrated = DepthImage::from_fn(s.depth.width(), s.depth.height(), |x, y| {
            s.depth.get(x, y).map_or(0.0, |z| c.scale * z + c.offset_m)
        });
        let layer = reproject_depth(
            &calibrated,
            s.intrinsics,
            reference,
            &s.reference_from_source,
            &ReprojectOptions::default(),
        )?;
        weight_layers.push(match s.pixel_weight {
            None => None,
            Some(pw) => {
                if pw.len() != s.depth.as_slice().len() || pw.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                    return Err(RgbdError::InvalidArgument(
                        "pixel_weight must match the source size and be finite and >= 0".into(),
                    ));
                }
                Some(reproject_attribute(&calibrated, pw, s, reference, &layer))
            }
        });
        layers.push(layer);
    }
    let roles: Vec<SourceRole> = sources.iter().map(|s| s.role).collect();
    let mut depth = vec![0.0f32; w * h];
    let mut weight = vec![0.0f32; w * h];
    let mut mask = vec![0u8; w * h];
    depth.par_chunks_mut(w).zip(weight.par_chunks_mut(w)).zip(mask.par_chunks_mut(w)).enumerate().for_each(
        |(y, ((d, wt), m))| {
            let mut z = [0.0f32; MAX_SOURCES];
            let mut pw = [1.0f32; MAX_SOURCES];
            for x in 0..w {
                let i = y * w + x;
                for (k, l) in layers.iter().enumerate() {
                    z[k] = l.as_slice()[i];
                    pw[k] = weight_layers[k].as_ref().map_or(1.0, |wl| wl[i]);
                }
                let (dv, wv, mv) = fuse_pixel(&z[..layers.len()], &pw[..layers.len()], &roles, rule);
                d[x] = dv;
                wt[x] = wv;
                m[x] = mv;
            }
        },
    );
    if let FusionRule::Released { prefill_spread_m, .. } = rule {
        let src = depth.clone();
        for y in 1..h.saturating_sub(1) {
            for x in 1..w - 1 {
                let i = y * w + x;
                if src[i] > 0.0 {
                    continue;
                }
                let c = [src[i - w - 1], src[i - w + 1], src[i + w - 1], src[i + w + 1]];
                if c.iter().all(|&v| v > 0.0) {
                    let (lo, hi) = c.iter().fold((f32::INFINITY, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
                    if hi - lo < *prefill_spread_m {
                        depth[i] = 0.25 * c.iter().sum::<f32>();
                        weight[i] = 0.5
                            * [weight[i - w - 1], weight[i - w + 1], weight[i + w - 1], weight[i + w + 1]]
                                .iter()
                                .copied()
                                .fold(1.0, f32::min);
                    }
                }
            }
        }
    }
    Ok(FusedDepth { depth: DepthImage::from_valid_vec(w as u32, h as u32, depth), weight, source_mask: mask })
}

/// Carries a per-source-pixel attribute to the reference camera: each
/// reference pixel takes the attribute of the source pixel whose depth won
/// its z-buffer (matched by reprojecting again with the attribute test).
fn reproject_attribute(
    depth: &DepthImage,
    attr: &[f32],
    s: &DepthSource<'_>,
    reference: &CameraIntrinsics,
    layer: &DepthImage,
) -> Vec<f32> {
    let (rw, rh) = (reference.width() as usize, reference.height() as usize);
    let mut out = vec![1.0f32; rw * rh];
    let sw = depth.width() as usize;
    for (i, &z) in depth.as_slice().iter().enumerate() {
        if z <= 0.0 {
            continue;
        }
        let p = s.intrinsics.back_project(nalgebra::Point2::new((i % sw) as f64, (i / sw) as f64), z as f64);
        let q = s.reference_from_source * p;
        if let Some((x, y)) = reference.project(&q).and_then(|uv| reference.pixel_index(uv)) {
            let j = y as usize * rw + x as usize;
            // The splat kept the nearest surface: take that pixel's attribute.
            if (layer.as_slice()[j] - q.z as f32).abs() < 1e-6 {
                out[j] = attr[i];
            }
        }
    }
    // Prefilled crack pixels keep weight 1 only if a neighbour had a lower
    // weight: use the minimum of the 3 × 3 neighbourhood for safety.
    let src = out.clone();
    for y in 1..rh.saturating_sub(1) {
        for x in 1..rw - 1 {
            let i = y * rw + x;
            let m = [src[i - 1], src[i + 1], src[i - rw], src[i + rw]].iter().copied().fold(src[i], f32::min);
            out[i] = m;
        }
    }
    out
}

/// Fuses one pixel's readings (0 = none) with per-reading weight factors:
/// (depth, weight, source mask).
fn fuse_pixel(z: &[f32], pw: &[f32], roles: &[SourceRole], rule: &FusionRule) -> (f32, f32, u8) {
    match *rule {
        FusionRule::Paper { alpha_rgbd, alpha_stereo, spread_unit_m, max_spread_m } => {
            let (mut num, mut den, mut lo, mut hi, mut m) = (0.0f32, 0.0f32, f32::INFINITY, 0.0f32, 0u8);
            for (k, (&v, role)) in z.iter().zip(roles).enumerate() {
                if v > 0.0 && pw[k] > 0.0 {
                    let a = pw[k] * if *role == SourceRole::Stereo { alpha_stereo } else { alpha_rgbd };
                    num += a * v;
                    den += a;
                    lo = lo.min(v);
                    hi = hi.max(v);
                    m |= 1 << k;
                }
            }
            if den == 0.0 || hi - lo > max_spread_m {
                return (0.0, 0.0, 0);
            }
            (num / den, (-(hi - lo) / spread_unit_m).exp(), m)
        }
        FusionRule::Released { weight_upper, weight_lower, weight_stereo, inlier_m, stereo_override_m, .. } => {
            let role_wt = |r: SourceRole| match r {
                SourceRole::Upper => weight_upper,
                SourceRole::Lower => weight_lower,
                SourceRole::Stereo => weight_stereo,
            };
            let n = z.len();
            let inliers = |k: usize| (0..n).filter(|&j| z[j] > 0.0 && (z[j] - z[k]).abs() <= inlier_m).count();
            let usable = |k: usize| z[k] > 0.0 && (roles[k] != SourceRole::Lower || inliers(k) >= 2);
            // The reading with the largest weighted inlier support.
            let mut best: Option<(usize, f32)> = None;
            for k in (0..n).filter(|&k| usable(k)) {
                let support: f32 = (0..n)
                    .filter(|&j| usable(j) && (z[j] - z[k]).abs() <= inlier_m)
                    .map(|j| pw[j] * role_wt(roles[j]))
                    .sum();
                if best.is_none_or(|(_, s)| support > s) {
                    best = Some((k, support));
                }
            }
            let Some((k, _)) = best else { return (0.0, 0.0, 0) };
            let (mut num, mut den, mut m) = (0.0f32, 0.0f32, 0u8);
            for j in (0..n).filter(|&j| usable(j) && (z[j] - z[k]).abs() <= inlier_m) {
                num += pw[j] * role_wt(roles[j]) * z[j];
                den += pw[j] * role_wt(roles[j]);
                m |= 1 << j;
            }
            if den <= 0.0 {
                return (0.0, 0.0, 0);
            }
            let mut fused = num / den;
            if let Some(s) = (0..n).find(|&j| roles[j] == SourceRole::Stereo && z[j] > 0.0)
                && fused - z[s] > stereo_override_m
            {
                fused = z[s];
                m = 1 << s;
                den = role_wt(SourceRole::Stereo);
            }
            (fused, den.min(1.0), m)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rule_weights_and_drops() {
        let roles = [SourceRole::Upper, SourceRole::Lower, SourceRole::Stereo];
        let r = FusionRule::paper();
        let (d, w, m) = fuse_pixel(&[1.0, 1.01, 0.0], &[1.0; 3], &roles, &r);
        assert!((d - 1.005).abs() < 1e-6 && (w - (-1.0f32).exp()).abs() < 1e-4 && m == 0b011, "{d} {w} {m}");
        // Stereo has little say.
        let (d, _, _) = fuse_pixel(&[1.0, 0.0, 1.04], &[1.0; 3], &roles, &r);
        assert!((d - (40.0 + 0.1 * 1.04) / 40.1).abs() < 1e-6);
        // Spread above 5 cm: dropped.
        assert_eq!(fuse_pixel(&[1.0, 1.06, 0.0], &[1.0; 3], &roles, &r), (0.0, 0.0, 0));
    }

    #[test]
    fn released_rule_votes() {
        let roles = [SourceRole::Upper, SourceRole::Lower, SourceRole::Stereo];
        let r = FusionRule::released();
        // A lone lower reading (no inlier partner) is dropped.
        assert_eq!(fuse_pixel(&[0.0, 1.0, 0.0], &[1.0; 3], &roles, &r).0, 0.0);
        // Upper and lower agree: weighted mean.
        let (d, _, m) = fuse_pixel(&[1.0, 1.02, 0.0], &[1.0; 3], &roles, &r);
        assert!((d - (1.0 + 0.4 * 1.02) / 1.4).abs() < 1e-6 && m == 0b011);
        // Stereo sees something 10 cm closer: stereo wins.
        let (d, _, m) = fuse_pixel(&[1.0, 1.0, 0.9], &[1.0; 3], &roles, &r);
        assert!((d - 0.9).abs() < 1e-6 && m == 0b100);
        // Lower disagrees with upper by 10 cm: upper wins alone.
        let (d, _, m) = fuse_pixel(&[1.0, 1.1, 0.0], &[1.0; 3], &roles, &r);
        assert!((d - 1.0).abs() < 1e-6 && m == 0b001);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let cam = CameraIntrinsics::new(100.0, 100.0, 15.5, 11.5, 32, 24).unwrap();
        assert!(fuse_depth(&[], &cam, &FusionRule::paper()).is_err());
        let d = DepthImage::from_fn(32, 23, |_, _| 1.0);
        let s = DepthSource {
            depth: &d,
            intrinsics: &cam,
            reference_from_source: Isometry3::identity(),
            role: SourceRole::Upper,
            calibration: LinearCalibration::default(),
            pixel_weight: None,
        };
        assert!(matches!(fuse_depth(&[s], &cam, &FusionRule::paper()), Err(RgbdError::SizeMismatch { .. })));
        let d = DepthImage::from_fn(32, 24, |_, _| 1.0);
        let nan = DepthSource { depth: &d, reference_from_source: Isometry3::translation(f64::NAN, 0.0, 0.0), ..s };
        assert!(matches!(fuse_depth(&[nan], &cam, &FusionRule::paper()), Err(RgbdError::NonFinite { .. })));
        let badcal = DepthSource { depth: &d, calibration: LinearCalibration { scale: f32::NAN, offset_m: 0.0 }, ..s };
        assert!(fuse_depth(&[badcal], &cam, &FusionRule::paper()).is_err());
        let zeros = DepthImage::zeros(32, 24);
        let empty = DepthSource { depth: &zeros, ..s };
        assert!(matches!(fuse_depth(&[empty], &cam, &FusionRule::paper()), Err(RgbdError::NoValidDepth(_))));
    }
}
