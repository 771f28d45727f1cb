//! Dense stereo: rectification of two calibrated cameras ([`rectify()`]) and
//! an ELAS-class matcher ([`match_stereo`]; Geiger, Roser, Urtasun, "Efficient
//! Large-Scale Stereo Matching", ACCV 2010), in pure Rust.
//!
//! The matcher follows ELAS: 16-byte Sobel descriptors, sparse support
//! points (texture, uniqueness ratio, left/right consistency on a candidate
//! grid, inconsistency and redundancy filtering, optional image corners), a
//! Delaunay triangulation (`spade`) of the support points as a
//! piecewise-planar prior, dense MAP matching against that prior plus
//! per-cell candidate disparities, left–right check, speckle removal, gap
//! interpolation and median / adaptive-mean filtering. Beyond LIBELAS it
//! refines disparities to sub-pixel precision (`subpixel`, on by default;
//! see [`ElasParams::subpixel`]), takes the support points' second-best
//! match away from the best one's neighbours (so half-pixel disparities are
//! not rejected as ambiguous), and median-filters the matched disparities
//! before filling gaps from them. Rows run in parallel
//! with rayon; descriptor costs compile to `psadbw`-class SIMD.
//!
//! Measured on the shared Middlebury scenes (MIDDLEBURY preset, 2 threads;
//! LIBELAS on the same machine and images, single-threaded): teddy bad2
//! 11.6 % vs 14.7 %, art 19.7 % vs 20.5 %, and on them upscaled to
//! 1388 × 1108 / 1350 × 1125 (disparities to 256 / 192) 22.0 % vs 22.2 % and
//! 21.0 % vs 21.5 %, in 0.45–0.7 × LIBELAS's time (example
//! `stereo_middlebury`; table in the crate README).
//!
//! Invalid pixels are marked ([`DisparityMap::get`] gives `None`), never
//! guessed: a textureless pair yields no support points and an all-invalid
//! map.
//!
//! ```
//! use rgbd_fusion::io::GrayImage;
//! use rgbd_fusion::stereo::{ElasParams, match_stereo};
//!
//! // A random texture shifted by 6 px: disparity 6 everywhere it is visible.
//! let (w, h) = (96u32, 64u32);
//! let tex = |x: i64, y: i64| ((x * 7919 + y * 104729 + (x * y) % 31) % 251) as u8;
//! let left = GrayImage { width: w, height: h, data: (0..w * h).map(|i| tex((i % w) as i64, (i / w) as i64)).collect() };
//! let right = GrayImage { width: w, height: h, data: (0..w * h).map(|i| tex((i % w) as i64 + 6, (i / w) as i64)).collect() };
//! let disp = match_stereo(&left, &right, &ElasParams::middlebury().with_disp_max(16))?;
//! assert!((disp.get(48, 32).unwrap() - 6.0).abs() < 0.5);
//! # Ok::<(), rgbd_fusion::RgbdError>(())
//! ```

mod dense;
mod descriptor;
mod filters;
pub mod rectify;
mod support;

pub use rectify::{Rectification, StereoRig, rectify};
pub use support::SupportPoint;

use crate::error::{Result, RgbdError};
use crate::io::GrayImage;

/// ELAS parameters (LIBELAS names). See [`ElasParams::middlebury`],
/// [`ElasParams::robotics`] and [`ElasParams::robot_2016`].
#[derive(Debug, Clone, PartialEq)]
pub struct ElasParams {
    /// Smallest disparity searched.
    pub disp_min: i32,
    /// Largest disparity searched.
    pub disp_max: i32,
    /// Support points need best / second-best cost below this ratio.
    pub support_threshold: f32,
    /// Minimal descriptor texture (Σ |byte − 128|) of a support point.
    pub support_texture: u32,
    /// Support points are matched on the centre and the four corner
    /// descriptors of a 5 × 5 window (not in LIBELAS, which takes the
    /// corners only); off, on the centre alone. On (MIDDLEBURY) it beats
    /// LIBELAS on large images, where the centre alone trailed it (bad2 of
    /// teddy upscaled 3 × 21.0 % vs 22.9 %, art 2 × 22.0 % vs 24.0 %; LIBELAS
    /// 21.5 % / 22.2 %). Off (ROBOTICS, the robot's settings): the corners
    /// carry texture's disparity onto flat surfaces beside it — on a
    /// scene-sim shelf the stereo depth error grew from under 5 cm to 13 cm.
    pub support_corners: bool,
    /// Spacing of the support-point candidate grid, pixels.
    pub candidate_stepsize: usize,
    /// Half window (grid cells) of the inconsistency check.
    pub incon_window_size: usize,
    /// Disparity difference that counts as consistent.
    pub incon_threshold: i32,
    /// Consistent neighbours a support point needs.
    pub incon_min_support: usize,
    /// Extend the support points to the four image corners.
    pub add_corners: bool,
    /// Cell size of the candidate-disparity grid, pixels.
    pub grid_size: usize,
    /// Weight of the image likelihood against the prior (≤ 0 disables the prior bonus).
    pub beta: f32,
    /// Uniform part of the prior.
    pub gamma: f32,
    /// Standard deviation of the Gaussian prior around the plane, pixels.
    pub sigma: f32,
    /// Disparities searched around the plane: ± `sradius`.
    pub sradius: i32,
    /// Minimal descriptor texture for dense matching (0 = match everywhere).
    pub match_texture: u32,
    /// Left/right consistency threshold, pixels.
    pub lr_threshold: i32,
    /// Neighbours within this many pixels of disparity belong to one segment.
    pub speckle_sim_threshold: f32,
    /// Segments smaller than this are removed.
    pub speckle_size: usize,
    /// Interpolate gaps up to this width (0: none; wider than the image:
    /// also extrapolate to the borders, i.e. a dense map).
    pub ipol_gap_width: usize,
    /// 3 × 3 median filter (applied after gap interpolation as in LIBELAS,
    /// and also before it).
    pub filter_median: bool,
    /// Image-guided adaptive mean filter.
    pub filter_adaptive_mean: bool,
    /// Redundancy check distance, grid cells.
    pub redun_max_dist: usize,
    /// Redundancy check disparity threshold.
    pub redun_threshold: i32,
    /// Sub-pixel refinement (not in LIBELAS): the vertex of the equiangular
    /// (V-shaped) fit through the matching costs at `d − 1, d, d + 1`, added
    /// after gap filling and before the smoothing filters, only where it is
    /// trustworthy: a strict cost minimum, the window around the pixel one
    /// surface (all matches within 1 px over 9 × 9), and the left and right
    /// refined disparities agreeing within 0.1 px. Elsewhere (discontinuities,
    /// filled gaps, ambiguous curves) the integer result stays. Against ground
    /// truth in whole pixels any change can only lose bad pixels (an integer
    /// error of exactly 1 is not bad, 1.1 is); there the refinement keeps
    /// bad1 / bad2 of the shared scenes within 0.01 points of the integer
    /// result, and within 0.12 / 0.01 on them upscaled 2–3 × (a parabola
    /// through the matching energies lost 2.9 on teddy, 4.2 on art, 8.2 on
    /// art × 2), while the mean error on real-valued truth drops.
    pub subpixel: bool,
}

impl ElasParams {
    /// LIBELAS `MIDDLEBURY` defaults (dense output).
    pub fn middlebury() -> Self {
        Self {
            disp_min: 0,
            disp_max: 255,
            support_threshold: 0.95,
            support_texture: 10,
            support_corners: true,
            candidate_stepsize: 5,
            incon_window_size: 5,
            incon_threshold: 5,
            incon_min_support: 5,
            add_corners: true,
            grid_size: 20,
            beta: 0.02,
            gamma: 5.0,
            sigma: 1.0,
            sradius: 3,
            match_texture: 0,
            lr_threshold: 2,
            speckle_sim_threshold: 1.0,
            speckle_size: 200,
            ipol_gap_width: 5000,
            filter_median: true,
            filter_adaptive_mean: false,
            redun_max_dist: 5,
            redun_threshold: 1,
            subpixel: true,
        }
    }

    /// LIBELAS `ROBOTICS` defaults (leaves unmatched areas invalid).
    pub fn robotics() -> Self {
        Self {
            support_threshold: 0.85,
            support_corners: false,
            add_corners: false,
            gamma: 3.0,
            sradius: 2,
            match_texture: 1,
            ipol_gap_width: 3,
            filter_median: false,
            filter_adaptive_mean: true,
            ..Self::middlebury()
        }
    }

    /// The settings the APC 2016 robot used (ROBOTICS with disp_max 150,
    /// support_threshold 0.95, add_corners, beta 0, gamma 15, no gap
    /// interpolation, lr_threshold 1).
    pub fn robot_2016() -> Self {
        Self {
            disp_max: 150,
            support_threshold: 0.95,
            add_corners: true,
            beta: 0.0,
            gamma: 15.0,
            ipol_gap_width: 0,
            lr_threshold: 1,
            ..Self::robotics()
        }
    }

    /// The same parameters with another `disp_max`.
    pub fn with_disp_max(mut self, disp_max: i32) -> Self {
        self.disp_max = disp_max;
        self
    }

    fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(RgbdError::InvalidArgument(format!("stereo parameters: {m}")));
        if self.disp_min < 0 || self.disp_max <= self.disp_min {
            return bad("need 0 <= disp_min < disp_max");
        }
        if !(self.support_threshold > 0.0 && self.support_threshold <= 1.0) {
            return bad("support_threshold must be in (0, 1]");
        }
        if self.candidate_stepsize == 0 || self.grid_size == 0 {
            return bad("candidate_stepsize and grid_size must be positive");
        }
        if !(self.sigma > 0.0 && self.gamma > 0.0 && self.beta.is_finite()) || self.sradius < 0 || self.lr_threshold < 0
        {
            return bad("sigma, gamma must be > 0, beta finite, sradius and lr_threshold >= 0");
        }
        Ok(())
    }
}

/// A disparity map of the left image: `x_left − x_right` in pixels, invalid
/// pixels marked.
#[derive(Debug, Clone, PartialEq)]
pub struct DisparityMap {
    width: u32,
    height: u32,
    data: Vec<f32>,
}

impl DisparityMap {
    /// The stored value of invalid pixels.
    pub const INVALID: f32 = -1.0;

    /// Wraps row-major values (negative or non-finite = invalid, stored as [`Self::INVALID`]).
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] if `data.len() != width · height`.
    pub fn from_vec(width: u32, height: u32, mut data: Vec<f32>) -> Result<Self> {
        let n = width as usize * height as usize;
        if data.len() != n {
            return Err(RgbdError::BufferLength { what: "disparity map".into(), expected: n, found: data.len() });
        }
        data.iter_mut().filter(|d| !(d.is_finite() && **d >= 0.0)).for_each(|d| *d = Self::INVALID);
        Ok(Self { width, height, data })
    }

    /// Width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Disparity at `(x, y)`; `None` if invalid or outside.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let d = self.data[y as usize * self.width as usize + x as usize];
        (d >= 0.0).then_some(d)
    }

    /// Row-major values, [`Self::INVALID`] where invalid.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// Number of valid pixels.
    pub fn valid_count(&self) -> usize {
        self.data.iter().filter(|d| **d >= 0.0).count()
    }
}

/// Output of [`match_stereo_full`].
#[derive(Debug, Clone)]
pub struct StereoOutput {
    /// Left disparities (after the left–right check and post-processing).
    pub left: DisparityMap,
    /// Right disparities (raw dense matching, before post-processing).
    pub right: DisparityMap,
    /// The support points (left-image coordinates).
    pub support: Vec<SupportPoint>,
}

fn check_pair(left: &GrayImage, right: &GrayImage) -> Result<()> {
    if (left.width, left.height) != (right.width, right.height) {
        return Err(RgbdError::SizeMismatch {
            what: "stereo pair (right image vs left image)".into(),
            expected_width: left.width,
            expected_height: left.height,
            found_width: right.width,
            found_height: right.height,
        });
    }
    for (img, name) in [(left, "left"), (right, "right")] {
        let n = img.width as usize * img.height as usize;
        if img.data.len() != n {
            return Err(RgbdError::BufferLength { what: format!("{name} image"), expected: n, found: img.data.len() });
        }
    }
    if left.width < 16 || left.height < 16 {
        return Err(RgbdError::InvalidArgument(format!(
            "stereo images must be at least 16×16, got {}×{}",
            left.width, left.height
        )));
    }
    Ok(())
}

/// Dense disparity of a rectified pair (left image's view).
///
/// # Errors
/// Mismatched image sizes or buffer lengths, images under 16 × 16, invalid parameters.
pub fn match_stereo(left: &GrayImage, right: &GrayImage, params: &ElasParams) -> Result<DisparityMap> {
    Ok(match_stereo_full(left, right, params)?.left)
}

/// [`match_stereo`] with the right-image disparities and support points.
///
/// # Errors
/// As [`match_stereo`].
pub fn match_stereo_full(left: &GrayImage, right: &GrayImage, params: &ElasParams) -> Result<StereoOutput> {
    check_pair(left, right)?;
    params.validate()?;
    let (w, h) = (left.width as usize, left.height as usize);
    let mut p = params.clone();
    p.disp_max = p.disp_max.min(w as i32 - 5);
    if p.disp_max <= p.disp_min {
        return Err(RgbdError::InvalidArgument("disparity range does not fit the image width".into()));
    }
    let (dl, dr) = rayon::join(|| descriptor::compute(&left.data, w, h), || descriptor::compute(&right.data, w, h));
    let support = support::support_points(&dl, &dr, &p);
    let (left_dense, right_dense) =
        rayon::join(|| dense::dense(&dl, &dr, &support, -1, &p), || dense::dense(&dr, &dl, &support, 1, &p));
    let mut d_left = left_dense.disp.clone();
    filters::left_right_check(&mut d_left, &right_dense.disp, w, p.lr_threshold as f32);
    filters::remove_speckles(&mut d_left, w, h, p.speckle_sim_threshold, p.speckle_size);
    if p.filter_median && p.ipol_gap_width > 0 {
        // Beyond LIBELAS: smooth the matched disparities before they are
        // propagated into the gaps, not only afterwards.
        filters::median3(&mut d_left, w, h);
    }
    filters::interpolate_gaps(&mut d_left, w, h, p.ipol_gap_width, p.ipol_gap_width >= w.max(h));
    if p.subpixel {
        // Refined where the pixel's own match survived, before the smoothing
        // filters (which then act on the refined values).
        filters::apply_subpixel(&mut d_left, (&left_dense, &dl), (&right_dense, &dr), &p);
    }
    if p.filter_adaptive_mean {
        filters::adaptive_mean(&mut d_left, &left.data, w, h);
    }
    if p.filter_median {
        filters::median3(&mut d_left, w, h);
    }
    let d_right = right_dense.disp;
    Ok(StereoOutput {
        left: DisparityMap::from_vec(left.width, left.height, d_left)?,
        right: DisparityMap::from_vec(left.width, left.height, d_right)?,
        support,
    })
}
