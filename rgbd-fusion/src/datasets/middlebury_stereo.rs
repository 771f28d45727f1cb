//! Middlebury stereo scenes (2014 style: `im0.png`, `im1.png`,
//! `disp0GT.pfm`, `calib.txt`; 2003 style: `im2.png`, `im6.png`,
//! `disp2.png` scaled by an integer factor) and the usual error measures.

use std::path::Path;

use crate::error::{Result, RgbdError};
use crate::io::{GrayImage, read_gray8_png, read_pfm, read_rgb_png};
use crate::stereo::DisparityMap;

/// A rectified pair with ground truth.
#[derive(Debug, Clone)]
pub struct StereoScene {
    /// Left image, grayscale.
    pub left: GrayImage,
    /// Right image, grayscale.
    pub right: GrayImage,
    /// Left ground-truth disparity, row-major; negative = unknown.
    pub ground_truth: Vec<f32>,
    /// `ndisp` from `calib.txt` (2014 style), if known.
    pub ndisp: Option<u32>,
}

/// Error measures over the pixels with ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoMetrics {
    /// Percentage with |d − gt| > 1 px or no estimate.
    pub bad1_percent: f64,
    /// Percentage with |d − gt| > 2 px or no estimate.
    pub bad2_percent: f64,
    /// Mean |d − gt| over pixels with an estimate, pixels.
    pub mae_px: f64,
    /// Percentage without an estimate.
    pub invalid_percent: f64,
    /// Pixels with ground truth.
    pub pixels: usize,
}

/// ITU-R BT.601 luma of an RGB buffer.
pub fn rgb_to_gray(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3).map(|p| crate::image::luma_bt601([p[0], p[1], p[2]]).round() as u8).collect()
}

fn read_gray_any(path: &Path) -> Result<GrayImage> {
    match read_rgb_png(path) {
        Ok(rgb) => Ok(GrayImage::from_rgb(&rgb)),
        Err(RgbdError::UnsupportedPixelFormat { .. }) => read_gray8_png(path),
        Err(e) => Err(e),
    }
}

fn parse_ndisp(text: &str) -> Option<u32> {
    text.lines().find_map(|l| l.trim().strip_prefix("ndisp=").and_then(|v| v.trim().parse().ok()))
}

/// Loads a scene folder in either layout. `gt_scale` divides the 2003-style
/// 8-bit ground truth (e.g. 4 for quarter size; 0 there means unknown).
///
/// # Errors
/// Missing files, unreadable images, ground truth of another size.
pub fn load_stereo_scene(dir: impl AsRef<Path>, gt_scale: f32) -> Result<StereoScene> {
    let dir = dir.as_ref();
    let (left, right, ground_truth, ndisp) = if dir.join("im0.png").is_file() {
        let gt = read_pfm(dir.join("disp0GT.pfm"))?;
        let ndisp = std::fs::read_to_string(dir.join("calib.txt")).ok().as_deref().and_then(parse_ndisp);
        let data = gt.data.iter().map(|&d| if d.is_finite() && d >= 0.0 { d } else { -1.0 }).collect();
        (read_gray_any(&dir.join("im0.png"))?, read_gray_any(&dir.join("im1.png"))?, (gt.width, gt.height, data), ndisp)
    } else if dir.join("im2.png").is_file() {
        if gt_scale.is_nan() || gt_scale <= 0.0 {
            return Err(RgbdError::InvalidArgument("gt_scale must be positive".into()));
        }
        let gt = read_gray8_png(dir.join("disp2.png"))?;
        let data = gt.data.iter().map(|&d| if d == 0 { -1.0 } else { d as f32 / gt_scale }).collect();
        (read_gray_any(&dir.join("im2.png"))?, read_gray_any(&dir.join("im6.png"))?, (gt.width, gt.height, data), None)
    } else {
        return Err(RgbdError::Missing {
            name: dir.display().to_string(),
            what: "im0.png (2014 layout) or im2.png (2003 layout)".into(),
        });
    };
    let (gw, gh, ground_truth) = ground_truth;
    if (gw, gh) != (left.width, left.height) {
        return Err(RgbdError::SizeMismatch {
            what: "ground truth vs left image".into(),
            expected_width: left.width,
            expected_height: left.height,
            found_width: gw,
            found_height: gh,
        });
    }
    Ok(StereoScene { left, right, ground_truth, ndisp })
}

/// Bad-pixel rates and mean error of `disparity` against `ground_truth`
/// (negative = unknown); missing estimates count as bad.
///
/// # Errors
/// A size mismatch.
pub fn evaluate_disparity(disparity: &DisparityMap, ground_truth: &[f32]) -> Result<StereoMetrics> {
    let est = disparity.as_slice();
    if est.len() != ground_truth.len() {
        return Err(RgbdError::BufferLength {
            what: "ground truth".into(),
            expected: est.len(),
            found: ground_truth.len(),
        });
    }
    let (mut n, mut bad1, mut bad2, mut invalid, mut sum, mut valid) = (0usize, 0usize, 0usize, 0usize, 0f64, 0usize);
    for (&d, &g) in est.iter().zip(ground_truth) {
        if g < 0.0 {
            continue;
        }
        n += 1;
        if d < 0.0 {
            invalid += 1;
            bad1 += 1;
            bad2 += 1;
            continue;
        }
        let e = (d - g).abs() as f64;
        sum += e;
        valid += 1;
        bad1 += (e > 1.0) as usize;
        bad2 += (e > 2.0) as usize;
    }
    let pct = |k: usize| if n == 0 { 0.0 } else { 100.0 * k as f64 / n as f64 };
    Ok(StereoMetrics {
        bad1_percent: pct(bad1),
        bad2_percent: pct(bad2),
        mae_px: if valid == 0 { f64::NAN } else { sum / valid as f64 },
        invalid_percent: pct(invalid),
        pixels: n,
    })
}
