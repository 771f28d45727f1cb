//! Combining detection and segmentation per pixel (the paper's section
//! "Combining detection and segmentation").
//!
//! Detections are plain data ([`Detection`]: box, class, score, class
//! distribution), so any detector can feed this module. Each detection
//! becomes a Gaussian blob centred on its box, `σx = 0.5 w`, `σy = 0.5 h`
//! ([`CombineParams::sigma_scale`]), of amplitude = its score (the
//! detector's class probability); the blobs of a class are summed and the
//! map of each class normalised to a maximum of 1, giving `P_det`. Then, per
//! [`CombineRule`]:
//!
//! - [`CombineRule::Paper`] (the published rule): object classes
//!   `P = P_seg · (floor + (1 − floor) · P_det)` with floor 0.1; background
//!   unchanged. Far from every detection an object keeps a tenth of its
//!   segmentation score, so segmentation alone can still win where the
//!   detector missed.
//! - [`CombineRule::Released`] (the released code): objects
//!   `P = P_seg · P_det`, background `P_bg · (1 − max_c P_det,c)`.
//! - [`CombineRule::Competition`] (what ran at APC 2016, as we read it):
//!   hard boxes instead of blobs, each box's pixels scored by the logistic
//!   `1 / (1 + e^(−slope·(score − midpoint)))` (the best box of the class
//!   per pixel), averaged with the segmentation: objects
//!   `(P_seg + D) / 2`, background `(P_bg + 1 − max_c D_c) / 2`.
//!
//! The result is a score per class and pixel ([`ClassScores`]) whose
//! arg-max is the label ([`ClassScores::labels`], informed or not).
//!
//! ```
//! use seg_net::combine::{combine, CombineParams, Detection};
//! use seg_net::ClassScores;
//!
//! // 9 × 1 image, background + one class; the segmenter says 0.4 / 0.6 everywhere.
//! let seg = ClassScores::new(9, 1, 2, [vec![0.4; 9], vec![0.6; 9]].concat())?;
//! let det = Detection { bbox: [3.0, 0.0, 5.0, 0.0], class: 0, score: 0.9, class_probs: vec![] };
//! let out = combine(&seg, &[det], &CombineParams::default())?;
//! assert!((out.plane(1)[4] - 0.6).abs() < 1e-6); // blob maximum: P_seg kept
//! assert!(out.plane(1)[0] < 0.6 * 0.2); // far away: towards 0.1 · P_seg
//! assert_eq!(out.labels(None)?.as_slice(), &[0, 0, 0, 1, 1, 1, 0, 0, 0]); // the box, not beyond
//! # Ok::<(), seg_net::SegError>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::error::SegError;
use crate::probs::ClassScores;

/// One detection, as plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// `[x0, y0, x1, y1]` in the image's pixels (pixel centres at integers).
    pub bbox: [f32; 4],
    /// 0-based object class.
    pub class: usize,
    /// Score in `[0, 1]` (the detector's probability of `class`).
    pub score: f32,
    /// The detector's class distribution (may be empty; not used by the rules).
    pub class_probs: Vec<f32>,
}

/// How detection and segmentation are joined (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CombineRule {
    /// `P_seg · (floor + (1 − floor) · P_det)`; the paper's floor is 0.1.
    Paper {
        /// Share of the segmentation kept far from detections (0.1).
        floor: f32,
    },
    /// `P_seg · P_det`, background `· (1 − max P_det)`.
    Released,
    /// Hard boxes with a logistic score, averaged with the segmentation.
    Competition {
        /// Logistic slope per unit score.
        slope: f32,
        /// Score mapped to 0.5.
        midpoint: f32,
    },
}

impl CombineRule {
    /// The paper's rule, floor 0.1.
    pub const PAPER: Self = Self::Paper { floor: 0.1 };
    /// The competition-time rule with a logistic centred on 0.5, slope 10
    /// (our choice: the scores of the released detector are probabilities).
    pub const COMPETITION: Self = Self::Competition { slope: 10.0, midpoint: 0.5 };
}

/// Options of [`combine`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CombineParams {
    /// The rule.
    pub rule: CombineRule,
    /// Blob standard deviation as a share of the box `(width, height)`: (0.5, 0.5).
    pub sigma_scale: [f32; 2],
}

impl Default for CombineParams {
    fn default() -> Self {
        Self { rule: CombineRule::PAPER, sigma_scale: [0.5, 0.5] }
    }
}

/// Blobs beyond this many standard deviations are cut (e^−(4²/2) ≈ 3e-4).
const BLOB_CUTOFF_SIGMA: f32 = 4.0;

fn check_detections(dets: &[Detection], classes: usize) -> Result<(), SegError> {
    for (index, d) in dets.iter().enumerate() {
        if d.class >= classes {
            return Err(SegError::UnknownClass { index, class: d.class, classes });
        }
        let [x0, y0, x1, y1] = d.bbox;
        if !d.bbox.iter().all(|v| v.is_finite()) || x1 < x0 || y1 < y0 || !(0.0..=1.0).contains(&d.score) {
            return Err(SegError::InvalidInput(format!(
                "detection {index}: box {:?} / score {} (need finite x0 ≤ x1, y0 ≤ y1, score in [0, 1])",
                d.bbox, d.score
            )));
        }
    }
    Ok(())
}

/// `P_det` per object class (module doc): `classes` planes of
/// `width × height`, plane-major, each normalised to a maximum of 1 (all 0
/// for a class without detections).
///
/// # Errors
/// [`SegError::UnknownClass`], or [`SegError::InvalidInput`] for a
/// non-finite or inverted box or a score outside `[0, 1]`.
pub fn detection_map(
    dets: &[Detection],
    classes: usize,
    (width, height): (u32, u32),
    sigma_scale: [f32; 2],
) -> Result<Vec<f32>, SegError> {
    check_detections(dets, classes)?;
    let n = width as usize * height as usize;
    let mut map = vec![0f32; classes * n];
    for (c, plane) in blob_maps(dets, classes, (width as usize, height as usize), sigma_scale).into_iter().enumerate() {
        if let Some(p) = plane {
            map[c * n..(c + 1) * n].copy_from_slice(&p);
        }
    }
    Ok(map)
}

/// The normalised blob map of each class that has detections (`None`:
/// none, all 0). A blob is separable, `score · g(x) · g(y)`: two short
/// exponential tables per detection instead of one exponential per pixel.
fn blob_maps(
    dets: &[Detection],
    classes: usize,
    (w, h): (usize, usize),
    sigma_scale: [f32; 2],
) -> Vec<Option<Vec<f32>>> {
    let mut maps: Vec<Option<Vec<f32>>> = vec![None; classes];
    for d in dets {
        let [x0, y0, x1, y1] = d.bbox;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        // A box of one pixel is 1 px wide in the pixel-centre convention.
        let sx = (sigma_scale[0] * (x1 - x0 + 1.0)).max(0.5);
        let sy = (sigma_scale[1] * (y1 - y0 + 1.0)).max(0.5);
        let xr = (cx - BLOB_CUTOFF_SIGMA * sx).floor().max(0.0) as usize
            ..=((cx + BLOB_CUTOFF_SIGMA * sx).ceil().max(0.0) as usize).min(w.saturating_sub(1));
        let yr = (cy - BLOB_CUTOFF_SIGMA * sy).floor().max(0.0) as usize
            ..=((cy + BLOB_CUTOFF_SIGMA * sy).ceil().max(0.0) as usize).min(h.saturating_sub(1));
        if xr.is_empty() || yr.is_empty() {
            continue; // entirely outside the image
        }
        let gx: Vec<f32> = xr.clone().map(|x| (-0.5 * ((x as f32 - cx) / sx).powi(2)).exp()).collect();
        let plane = maps[d.class].get_or_insert_with(|| vec![0f32; w * h]);
        for y in yr {
            let gy = d.score * (-0.5 * ((y as f32 - cy) / sy).powi(2)).exp();
            let row = &mut plane[y * w + *xr.start()..=y * w + *xr.end()];
            row.iter_mut().zip(&gx).for_each(|(p, &g)| *p += gy * g);
        }
    }
    for plane in maps.iter_mut().flatten() {
        let max = plane.iter().copied().fold(0f32, f32::max);
        if max > 0.0 {
            plane.iter_mut().for_each(|v| *v /= max);
        }
    }
    maps
}

/// Hard-box logistic map of the competition rule: per class with boxes and
/// pixel the best logistic score of the class's boxes covering it.
fn box_maps(
    dets: &[Detection],
    classes: usize,
    (w, h): (usize, usize),
    slope: f32,
    midpoint: f32,
) -> Vec<Option<Vec<f32>>> {
    let mut maps: Vec<Option<Vec<f32>>> = vec![None; classes];
    for d in dets {
        let s = 1.0 / (1.0 + (-slope * (d.score - midpoint)).exp());
        let [x0, y0, x1, y1] = d.bbox;
        let xs = x0.round().max(0.0) as usize..=(x1.round().max(0.0) as usize).min(w.saturating_sub(1));
        let plane = maps[d.class].get_or_insert_with(|| vec![0f32; w * h]);
        for y in y0.round().max(0.0) as usize..=(y1.round().max(0.0) as usize).min(h.saturating_sub(1)) {
            for x in xs.clone() {
                plane[y * w + x] = plane[y * w + x].max(s);
            }
        }
    }
    maps
}

/// Joins segmentation scores and detections (module doc).
///
/// # Errors
/// As [`detection_map`].
pub fn combine(seg: &ClassScores, dets: &[Detection], params: &CombineParams) -> Result<ClassScores, SegError> {
    let classes = seg.classes();
    let (w, h) = (seg.width() as usize, seg.height() as usize);
    let n = w * h;
    check_detections(dets, classes)?;
    let det = match params.rule {
        CombineRule::Competition { slope, midpoint } => box_maps(dets, classes, (w, h), slope, midpoint),
        _ => blob_maps(dets, classes, (w, h), params.sigma_scale),
    };
    let mut out = seg.clone();
    // Per pixel the strongest class of P_det (only the rules that touch the background read it).
    let det_max = || -> Vec<f32> {
        let mut m = vec![0f32; n];
        for d in det.iter().flatten() {
            m.iter_mut().zip(d).for_each(|(m, &d)| *m = m.max(d));
        }
        m
    };
    match params.rule {
        CombineRule::Paper { floor } => {
            for (c, d) in det.iter().enumerate() {
                let plane = out.plane_mut(c + 1);
                match d {
                    Some(d) => plane.iter_mut().zip(d).for_each(|(p, &d)| *p *= floor + (1.0 - floor) * d),
                    None => plane.iter_mut().for_each(|p| *p *= floor),
                }
            }
        }
        CombineRule::Released => {
            let m = det_max();
            for (c, d) in det.iter().enumerate() {
                let plane = out.plane_mut(c + 1);
                match d {
                    Some(d) => plane.iter_mut().zip(d).for_each(|(p, &d)| *p *= d),
                    None => plane.fill(0.0),
                }
            }
            out.plane_mut(0).iter_mut().zip(&m).for_each(|(p, &m)| *p *= 1.0 - m);
        }
        CombineRule::Competition { .. } => {
            let m = det_max();
            for (c, d) in det.iter().enumerate() {
                let plane = out.plane_mut(c + 1);
                match d {
                    Some(d) => plane.iter_mut().zip(d).for_each(|(p, &d)| *p = (*p + d) / 2.0),
                    None => plane.iter_mut().for_each(|p| *p /= 2.0),
                }
            }
            out.plane_mut(0).iter_mut().zip(&m).for_each(|(p, &m)| *p = (*p + 1.0 - m) / 2.0);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(w: u32, h: u32, planes: usize, v: f32) -> ClassScores {
        ClassScores::new(w, h, planes, vec![v; planes * (w * h) as usize]).unwrap()
    }

    fn det(bbox: [f32; 4], class: usize, score: f32) -> Detection {
        Detection { bbox, class, score, class_probs: vec![] }
    }

    #[test]
    fn paper_rule_keeps_p_seg_at_the_blob_maximum_and_a_tenth_far_away() {
        let seg = uniform(200, 50, 3, 0.4);
        let out = combine(&seg, &[det([10.0, 10.0, 20.0, 20.0], 1, 0.7)], &CombineParams::default()).unwrap();
        let at = |k: usize, x: usize, y: usize| out.plane(k)[y * 200 + x];
        assert!((at(2, 15, 15) - 0.4).abs() < 1e-6, "{}", at(2, 15, 15));
        assert!((at(2, 190, 45) - 0.04).abs() < 1e-6, "{}", at(2, 190, 45));
        // A class without detections keeps 0.1 · P_seg everywhere; background is untouched.
        assert!((at(1, 15, 15) - 0.04).abs() < 1e-6);
        assert!((at(0, 15, 15) - 0.4).abs() < 1e-6);
        // One σ (0.5 · 11 px) from the centre: 0.1 + 0.9 e^−½.
        let expect = 0.4 * (0.1 + 0.9 * (-0.5f32).exp());
        let x = 15.0f32 + 5.5;
        let v = at(2, x as usize, 15) + (at(2, x as usize + 1, 15) - at(2, x as usize, 15)) * x.fract();
        assert!((v - expect).abs() < 0.01, "{v} vs {expect}");
    }

    #[test]
    fn blobs_of_a_class_are_summed_then_normalised() {
        let seg = uniform(100, 20, 2, 1.0);
        let dets = [det([10.0, 5.0, 20.0, 15.0], 0, 0.8), det([60.0, 5.0, 70.0, 15.0], 0, 0.4)];
        let map = detection_map(&dets, 1, (100, 20), [0.5, 0.5]).unwrap();
        assert!((map[10 * 100 + 15] - 1.0).abs() < 1e-5);
        assert!((map[10 * 100 + 65] - 0.5).abs() < 1e-3, "{}", map[10 * 100 + 65]);
        let released =
            combine(&seg, &dets, &CombineParams { rule: CombineRule::Released, ..Default::default() }).unwrap();
        assert!((released.plane(1)[10 * 100 + 65] - 0.5).abs() < 1e-3);
        assert!((released.plane(0)[10 * 100 + 15]).abs() < 1e-5);
    }

    #[test]
    fn boxes_outside_the_image_leave_the_map_empty() {
        let map = detection_map(&[det([500.0, 5.0, 510.0, 9.0], 0, 0.9)], 1, (40, 20), [0.5, 0.5]).unwrap();
        assert!(map.iter().all(|&v| v == 0.0));
        let seg = uniform(40, 20, 2, 0.5);
        let out = combine(&seg, &[det([500.0, 5.0, 510.0, 9.0], 0, 0.9)], &CombineParams::default()).unwrap();
        assert!((out.plane(1)[0] - 0.05).abs() < 1e-6);
    }

    #[test]
    fn competition_rule_uses_hard_boxes() {
        let seg = uniform(30, 10, 2, 0.5);
        let rule = CombineRule::COMPETITION;
        let out =
            combine(&seg, &[det([5.0, 2.0, 9.0, 6.0], 0, 0.5)], &CombineParams { rule, ..Default::default() }).unwrap();
        assert!((out.plane(1)[4 * 30 + 7] - 0.5).abs() < 1e-6); // (0.5 + σ(0) = 0.5) / 2
        assert!((out.plane(1)[4 * 30 + 20] - 0.25).abs() < 1e-6); // (0.5 + 0) / 2
        assert!((out.plane(0)[4 * 30 + 20] - 0.75).abs() < 1e-6); // (0.5 + 1) / 2
    }

    #[test]
    fn bad_detections_are_typed_errors() {
        let seg = uniform(10, 10, 3, 0.5);
        let p = CombineParams::default();
        let e = combine(&seg, &[det([0.0, 0.0, 5.0, 5.0], 2, 0.5)], &p).unwrap_err();
        assert!(matches!(e, SegError::UnknownClass { index: 0, class: 2, classes: 2 }), "{e}");
        assert!(matches!(combine(&seg, &[det([5.0, 0.0, 1.0, 5.0], 0, 0.5)], &p), Err(SegError::InvalidInput(_))));
        assert!(matches!(combine(&seg, &[det([0.0, 0.0, f32::NAN, 5.0], 0, 0.5)], &p), Err(SegError::InvalidInput(_))));
        assert!(matches!(combine(&seg, &[det([0.0, 0.0, 5.0, 5.0], 0, 1.5)], &p), Err(SegError::InvalidInput(_))));
    }
}
