//! Middlebury stereo scenes (2014 style: `im0.png`, `im1.png`,
//! `disp0GT.pfm`, `calib.txt`; 2003 style: `im2.png`, `im6.png`,
//! `disp2.png` scaled by an integer factor) and the usual error measures.

use std::path::Path;

use crate::error::{Result, RgbdError};
use crate::io::{GrayImage, read_gray8_png, read_luma, read_pfm};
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

impl StereoScene {
    /// The scene with its ground truth rounded to whole pixels (unknown
    /// pixels kept): the integer truth of full-size Middlebury 2006 scenes,
    /// against which any sub-pixel change of an integer match can only lose.
    pub fn with_rounded_ground_truth(mut self) -> Self {
        for g in self.ground_truth.iter_mut().filter(|g| g.is_finite() && **g >= 0.0) {
            *g = g.round();
        }
        self
    }

    /// The scene `factor` times larger: images resampled bilinearly (pixel
    /// centres aligned), ground truth by nearest neighbour with disparities
    /// multiplied by `factor`, `ndisp` too. A way to test a matcher at sizes
    /// and disparity ranges the shared scenes do not have (the resampled
    /// images are smoother than a camera's at that size would be).
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a factor of 0 or a result wider or
    /// taller than 16384 pixels.
    pub fn upscaled(&self, factor: u32) -> Result<Self> {
        let (w, h) = (self.left.width, self.left.height);
        if factor == 0 || w.saturating_mul(factor) > 16384 || h.saturating_mul(factor) > 16384 {
            return Err(RgbdError::InvalidArgument(format!(
                "upscale factor {factor} of a {w}×{h} scene: need 1 ≤ factor and a result of at most 16384 px a side"
            )));
        }
        let (nw, nh) = (w * factor, h * factor);
        let k = factor as f32;
        let src = |x: u32, n: u32| ((x as f32 + 0.5) / k - 0.5).clamp(0.0, (n - 1) as f32);
        let resample = |img: &GrayImage| {
            let mut data = Vec::with_capacity(nw as usize * nh as usize);
            for y in 0..nh {
                let sy = src(y, h);
                let (y0, fy) = (sy.floor() as u32, sy.fract());
                let y1 = (y0 + 1).min(h - 1);
                for x in 0..nw {
                    let sx = src(x, w);
                    let (x0, fx) = (sx.floor() as u32, sx.fract());
                    let x1 = (x0 + 1).min(w - 1);
                    let at = |xx: u32, yy: u32| img.data[(yy * w + xx) as usize] as f32;
                    let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
                    let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
                    data.push((top * (1.0 - fy) + bottom * fy).round() as u8);
                }
            }
            GrayImage { width: nw, height: nh, data }
        };
        let ground_truth = (0..nh)
            .flat_map(|y| (0..nw).map(move |x| (x / factor, y / factor)))
            .map(|(x, y)| {
                let g = self.ground_truth[(y * w + x) as usize];
                if g >= 0.0 { g * k } else { -1.0 }
            })
            .collect();
        Ok(Self {
            left: resample(&self.left),
            right: resample(&self.right),
            ground_truth,
            ndisp: self.ndisp.map(|n| n * factor),
        })
    }
}

/// Error measures over the pixels with ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoMetrics {
    /// Percentage with |d − gt| > 1 px or no estimate.
    pub bad1_percent: f64,
    /// Percentage with |d − gt| > 2 px or no estimate.
    pub bad2_percent: f64,
    /// Mean |d − gt| over pixels with an estimate, pixels; `None` when no
    /// pixel with ground truth has one.
    pub mae_px: Option<f64>,
    /// Percentage without an estimate.
    pub invalid_percent: f64,
    /// Pixels with ground truth.
    pub pixels: usize,
}

/// ITU-R BT.601 luma of an RGB buffer.
pub fn rgb_to_gray(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3).map(|p| crate::image::luma_bt601([p[0], p[1], p[2]]).round() as u8).collect()
}

/// `ndisp` of a Middlebury `calib.txt`: `None` without such a line, an error
/// for a value that is not a positive whole number.
fn parse_ndisp(text: &str, name: &str) -> Result<Option<u32>> {
    for (i, line) in text.lines().enumerate() {
        if let Some(v) = line.trim().strip_prefix("ndisp=") {
            return match v.trim().parse::<u32>() {
                Ok(n) if n > 0 => Ok(Some(n)),
                _ => Err(RgbdError::Parse {
                    name: name.to_owned(),
                    line: i + 1,
                    message: format!("ndisp must be a positive whole number, got {:?}", v.trim()),
                }),
            };
        }
    }
    Ok(None)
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
        let calib = dir.join("calib.txt");
        let ndisp = match std::fs::read_to_string(&calib) {
            Ok(text) => parse_ndisp(&text, &calib.display().to_string())?,
            Err(_) => None,
        };
        let data = gt.data.iter().map(|&d| if d.is_finite() && d >= 0.0 { d } else { -1.0 }).collect();
        (read_luma(dir.join("im0.png"))?, read_luma(dir.join("im1.png"))?, (gt.width, gt.height, data), ndisp)
    } else if dir.join("im2.png").is_file() {
        if !(gt_scale.is_finite() && gt_scale > 0.0) {
            return Err(RgbdError::InvalidArgument(format!(
                "gt_scale must be a positive finite number, got {gt_scale}"
            )));
        }
        let gt = read_gray8_png(dir.join("disp2.png"))?;
        let data = gt.data.iter().map(|&d| if d == 0 { -1.0 } else { d as f32 / gt_scale }).collect();
        (read_luma(dir.join("im2.png"))?, read_luma(dir.join("im6.png"))?, (gt.width, gt.height, data), None)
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
/// A size mismatch; ground truth without a single known pixel (nothing to
/// score, not a perfect score).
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
    if n == 0 {
        return Err(RgbdError::InvalidArgument("ground truth has no known pixel: nothing to evaluate".into()));
    }
    let pct = |k: usize| 100.0 * k as f64 / n as f64;
    Ok(StereoMetrics {
        bad1_percent: pct(bad1),
        bad2_percent: pct(bad2),
        mae_px: (valid > 0).then(|| sum / valid as f64),
        invalid_percent: pct(invalid),
        pixels: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> StereoScene {
        let img = |off: u8| GrayImage { width: 3, height: 2, data: (0..6).map(|i| i * 10 + off).collect() };
        StereoScene { left: img(0), right: img(5), ground_truth: vec![1.0, 2.5, -1.0, 4.0, 0.0, 3.0], ndisp: Some(16) }
    }

    #[test]
    fn rounding_keeps_unknown_pixels() {
        let mut s = scene();
        s.ground_truth[..4].copy_from_slice(&[2.4, 2.5, -1.0, 7.0]);
        let r = s.with_rounded_ground_truth();
        assert_eq!(&r.ground_truth[..4], &[2.0, 3.0, -1.0, 7.0]);
    }

    #[test]
    fn upscaling_scales_images_ground_truth_and_range() {
        let s = scene().upscaled(2).unwrap();
        assert_eq!((s.left.width, s.left.height, s.ndisp), (6, 4, Some(32)));
        // Nearest neighbour ground truth, disparities doubled, unknown kept.
        assert_eq!(&s.ground_truth[..6], &[2.0, 2.0, 5.0, 5.0, -1.0, -1.0]);
        assert_eq!(s.ground_truth[18..], [8.0, 8.0, 0.0, 0.0, 6.0, 6.0]);
        // Bilinear with pixel centres aligned: the corners keep their values,
        // (0.75, 0.25)-weighted mixes between.
        assert_eq!((s.left.data[0], s.left.data[5], s.left.data[23]), (0, 20, 50));
        assert_eq!(s.left.data[1], 3); // 0.75 · 0 + 0.25 · 10, rounded
        assert!(matches!(scene().upscaled(0), Err(RgbdError::InvalidArgument(_))));
        assert!(matches!(scene().upscaled(10_000), Err(RgbdError::InvalidArgument(_))));
    }

    #[test]
    fn ndisp_is_read_or_refused() {
        assert_eq!(parse_ndisp("cam0=[1 0 0]\nndisp=128\n", "c").unwrap(), Some(128));
        assert_eq!(parse_ndisp("width=3\n", "c").unwrap(), None);
        for bad in ["ndisp=-5", "ndisp=12x8", "ndisp=0", "ndisp="] {
            let e = parse_ndisp(&format!("width=3\n{bad}\n"), "calib.txt").unwrap_err().to_string();
            assert!(e.contains("calib.txt") && e.contains("ndisp"), "{bad}: {e}");
        }
    }

    #[test]
    fn nothing_to_score_is_an_error_not_a_perfect_score() {
        let disp = DisparityMap::from_vec(3, 2, vec![1.0; 6]).unwrap();
        assert!(matches!(evaluate_disparity(&disp, &[-1.0; 6]), Err(RgbdError::InvalidArgument(_))));
        let none = DisparityMap::from_vec(3, 2, vec![-1.0; 6]).unwrap();
        let m = evaluate_disparity(&none, &[1.0; 6]).unwrap();
        assert_eq!((m.bad1_percent, m.invalid_percent, m.mae_px), (100.0, 100.0, None));
    }
}
