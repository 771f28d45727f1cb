//! Carrying pixel labels from labelled views of a static scene into other
//! views: each target pixel with depth is back-projected, moved into every
//! labelled view and takes the labels of the views that see that surface
//! (their depth agrees at the projected pixel, so occluded and out-of-view
//! points cast no vote); then [`snap_to_edges`] re-decides the uncertain
//! pixels — near label edges, unseen, or disputed — by a geodesic flood
//! from the certain ones that stops at colour and depth edges.
//!
//! ```
//! use nalgebra::Isometry3;
//! use rgbd_fusion::carry::{CarryParams, SourceView, carry_labels};
//! use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage};
//!
//! // A wall 1 m away, its left half labelled 1 in the source view; the
//! // target camera is the same camera moved 10 cm to the right.
//! let cam = CameraIntrinsics::new(200.0, 200.0, 49.5, 39.5, 100, 80)?;
//! let depth = DepthImage::from_fn(100, 80, |_, _| 1.0);
//! let labels = ClassMap::new(100, 80, (0..8000).map(|i| u16::from(i % 100 < 50)).collect())?;
//! let target_from_source = Isometry3::translation(-0.1, 0.0, 0.0);
//! let source = SourceView { labels: &labels, depth: &depth, cam: &cam, target_from_source };
//! let carried = carry_labels(&[source], &depth, &cam, &CarryParams::default())?;
//! // The label edge moves 0.1 m · 200 px/m = 20 px to the left.
//! assert_eq!(carried.labels.get(29, 40), Some(1));
//! assert_eq!(carried.labels.get(30, 40), Some(0));
//! // The right-most 20 columns were outside the source view.
//! assert!(!carried.seen[40 * 100 + 85] && carried.seen[40 * 100 + 75]);
//! # Ok::<(), rgbd_fusion::RgbdError>(())
//! ```

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::{Isometry3, Point2};
use rayon::prelude::*;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::{ClassMap, DepthImage, RgbImage, neighbours4};
use crate::transform::check_isometry;

/// A labelled view and where its camera is relative to the target's.
#[derive(Debug, Clone, Copy)]
pub struct SourceView<'a> {
    /// Its labels (0 = background, which votes too).
    pub labels: &'a ClassMap,
    /// Its depth, registered with the labels.
    pub depth: &'a DepthImage,
    /// Its camera.
    pub cam: &'a CameraIntrinsics,
    /// The source camera's pose in the target camera (e.g. refined by
    /// [`crate::icp::align_depth`]).
    pub target_from_source: Isometry3<f64>,
}

/// Parameters of [`carry_labels`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarryParams {
    /// A source sees a point when its depth at the projected pixel is
    /// within this of the point's depth, m …
    pub visibility_m: f64,
    /// … plus this share of the depth (sensor noise grows with range).
    pub visibility_rel: f64,
}

impl Default for CarryParams {
    fn default() -> Self {
        CarryParams { visibility_m: 0.01, visibility_rel: 0.01 }
    }
}

/// Labels carried into a target view.
#[derive(Debug, Clone, PartialEq)]
pub struct CarriedLabels {
    /// Per pixel the label most sources voted for (0 where none saw it).
    pub labels: ClassMap,
    /// True where at least one source saw the pixel's surface.
    pub seen: Vec<bool>,
    /// Share of the votes the winning label got (0 where unseen).
    pub agreement: Vec<f32>,
}

impl CarriedLabels {
    /// Share of the target's pixels with depth that some source saw.
    pub fn seen_share(&self, depth: &DepthImage) -> f64 {
        let with_depth = depth.as_slice().iter().filter(|&&z| z > 0.0).count();
        self.seen.iter().filter(|&&s| s).count() as f64 / with_depth.max(1) as f64
    }
}

/// Carries the labels of `sources` into the target view (`target_depth`
/// seen by `target_cam`).
///
/// # Errors
/// [`RgbdError::SizeMismatch`] when a depth image or label map does not fit
/// its camera; [`RgbdError::NonFinite`] for a NaN pose or parameter;
/// [`RgbdError::InvalidArgument`] when there is no source.
pub fn carry_labels(
    sources: &[SourceView<'_>],
    target_depth: &DepthImage,
    target_cam: &CameraIntrinsics,
    params: &CarryParams,
) -> Result<CarriedLabels> {
    if sources.is_empty() {
        return Err(RgbdError::InvalidArgument("carry_labels: no labelled view to carry from".into()));
    }
    if !(params.visibility_m.is_finite() && params.visibility_rel.is_finite())
        || params.visibility_m < 0.0
        || params.visibility_rel < 0.0
    {
        return Err(RgbdError::NonFinite { what: format!("carry parameters {params:?} (must be finite, ≥ 0)") });
    }
    target_depth.check_size(target_cam.width(), target_cam.height(), "target depth vs intrinsics")?;
    let classes = sources.iter().map(|s| s.labels.max_class()).max().unwrap_or(0) as usize + 1;
    let mut moves = Vec::with_capacity(sources.len());
    for (i, s) in sources.iter().enumerate() {
        s.depth.check_size(s.cam.width(), s.cam.height(), &format!("depth of source view {i} vs intrinsics"))?;
        if (s.labels.width(), s.labels.height()) != (s.depth.width(), s.depth.height()) {
            return Err(RgbdError::SizeMismatch {
                what: format!("labels vs depth of source view {i}"),
                expected_width: s.depth.width(),
                expected_height: s.depth.height(),
                found_width: s.labels.width(),
                found_height: s.labels.height(),
            });
        }
        check_isometry(&s.target_from_source, &format!("pose of source view {i}"))?;
        moves.push(s.target_from_source.inverse());
    }
    let w = target_depth.width() as usize;
    let per_pixel: Vec<(u16, bool, f32)> = target_depth
        .as_slice()
        .par_iter()
        .enumerate()
        .map_init(
            || vec![0u32; classes],
            |votes, (i, &z)| {
                if z <= 0.0 {
                    return (0, false, 0.0);
                }
                votes.iter_mut().for_each(|v| *v = 0);
                let p = target_cam.back_project(Point2::new((i % w) as f64, (i / w) as f64), f64::from(z));
                let mut total = 0;
                for (s, source_from_target) in sources.iter().zip(&moves) {
                    if let Some(label) = seen_label(s, &(source_from_target * p), params) {
                        votes[label as usize] += 1;
                        total += 1;
                    }
                }
                if total == 0 {
                    return (0, false, 0.0);
                }
                let (best, n) = votes.iter().enumerate().max_by_key(|(k, n)| (**n, Reverse(*k))).unwrap_or((0, &0));
                (best as u16, true, *n as f32 / total as f32)
            },
        )
        .collect();
    let labels = ClassMap::new(target_depth.width(), target_depth.height(), per_pixel.iter().map(|p| p.0).collect())?;
    Ok(CarriedLabels {
        labels,
        seen: per_pixel.iter().map(|p| p.1).collect(),
        agreement: per_pixel.iter().map(|p| p.2).collect(),
    })
}

/// The source's label at a point (source camera frame) when it sees it.
fn seen_label(s: &SourceView<'_>, p: &nalgebra::Point3<f64>, params: &CarryParams) -> Option<u16> {
    let (u, v) = s.cam.pixel_index(s.cam.project(p)?)?;
    let z = f64::from(s.depth.get(u, v)?);
    let tol = params.visibility_m + params.visibility_rel * p.z;
    (z > 0.0 && (z - p.z).abs() <= tol).then(|| s.labels.get(u, v)).flatten()
}

/// Parameters of [`snap_to_edges`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapParams {
    /// Pixels within this many pixels of a carried label edge are
    /// re-decided (the pose and depth errors the edge may carry).
    pub band_px: usize,
    /// Pixels whose label got less than this share of the votes are
    /// re-decided.
    pub min_agreement: f32,
    /// Weight of a relative depth jump against a colour step: the edge cost
    /// between neighbours is `‖ΔRGB‖ + depth_weight · |Δz| / z`.
    pub depth_weight: f64,
}

impl Default for SnapParams {
    fn default() -> Self {
        SnapParams { band_px: 4, min_agreement: 0.75, depth_weight: 2000.0 }
    }
}

/// The carried labels with their uncertain pixels — within `band_px` of a
/// label edge, unseen by every source (including pixels without depth), or
/// disputed — re-labelled by a geodesic flood from the certain pixels:
/// every uncertain pixel takes the label of the certain region it reaches
/// along the cheapest path, a path costing the sum of its colour steps,
/// weighted relative depth jumps and a small cost per step, so label edges
/// settle on the colour and depth edges nearest them and unseen areas take
/// the nearest region they are not cut off from.
///
/// # Errors
/// [`RgbdError::SizeMismatch`] when colour, depth and labels differ in size.
pub fn snap_to_edges(
    carried: &CarriedLabels,
    color: &RgbImage,
    depth: &DepthImage,
    params: &SnapParams,
) -> Result<ClassMap> {
    let (w, h) = (carried.labels.width() as usize, carried.labels.height() as usize);
    for (what, size) in [("colour", (color.width(), color.height())), ("depth", (depth.width(), depth.height()))] {
        if size != (w as u32, h as u32) {
            return Err(RgbdError::SizeMismatch {
                what: format!("{what} vs carried labels"),
                expected_width: w as u32,
                expected_height: h as u32,
                found_width: size.0,
                found_height: size.1,
            });
        }
    }
    let labels = carried.labels.as_slice();
    let certain = certain_pixels(carried, w, h, params);
    let (rgb, z) = (color.as_raw(), depth.as_slice());
    let cost = |a: usize, b: usize| -> u32 {
        let dc: f64 =
            (0..3).map(|k| (f64::from(rgb[3 * a + k]) - f64::from(rgb[3 * b + k])).powi(2)).sum::<f64>().sqrt();
        let dz = if z[a] > 0.0 && z[b] > 0.0 { f64::from((z[a] - z[b]).abs() / z[a].min(z[b])) } else { 0.0 };
        (dc + params.depth_weight * dz).round().min(f64::from(u32::MAX >> 1)) as u32
    };
    let mut out: Vec<Option<u16>> = (0..w * h).map(|i| certain[i].then_some(labels[i])).collect();
    let mut heap = BinaryHeap::new();
    let push_neighbours =
        |i: usize, level: u32, heap: &mut BinaryHeap<Reverse<(u32, usize, usize)>>, out: &[Option<u16>]| {
            for j in neighbours4(i, w, h).filter(|&j| out[j].is_none()) {
                heap.push(Reverse((level.saturating_add(cost(i, j)).saturating_add(STEP_COST), j, i)));
            }
        };
    for i in 0..w * h {
        if out[i].is_some() {
            push_neighbours(i, 0, &mut heap, &out);
        }
    }
    while let Some(Reverse((level, j, from))) = heap.pop() {
        if out[j].is_some() {
            continue;
        }
        out[j] = out[from];
        push_neighbours(j, level, &mut heap, &out);
    }
    // No certain pixel at all: keep the carried labels.
    ClassMap::new(w as u32, h as u32, out.iter().zip(labels).map(|(o, &l)| o.unwrap_or(l)).collect())
}

/// Cost of every step of the flood, so that of two equally easy ways the
/// shorter wins.
const STEP_COST: u32 = 4;

/// Along the line of `len` pixels starting at `start` with step `stride`:
/// sets `out` wherever a set pixel of `marks` lies within `band` pixels.
fn mark_near(marks: &[bool], out: &mut [bool], start: usize, stride: usize, len: usize, band: usize) {
    let at = |k: usize| start + k * stride;
    let mut last: Option<usize> = None;
    for k in 0..len {
        if marks[at(k)] {
            last = Some(k);
        }
        if last.is_some_and(|l| k - l <= band) {
            out[at(k)] = true;
        }
    }
    let mut next: Option<usize> = None;
    for k in (0..len).rev() {
        if marks[at(k)] {
            next = Some(k);
        }
        if next.is_some_and(|n| n - k <= band) {
            out[at(k)] = true;
        }
    }
}

/// Seen, agreed pixels farther than `band_px` from a label edge.
fn certain_pixels(carried: &CarriedLabels, w: usize, h: usize, params: &SnapParams) -> Vec<bool> {
    let labels = carried.labels.as_slice();
    let mut certain: Vec<bool> =
        (0..w * h).map(|i| carried.seen[i] && carried.agreement[i] >= params.min_agreement).collect();
    // Edge pixels: a 4-neighbour with another (seen) label.
    let edge: Vec<bool> = (0..w * h)
        .map(|i| carried.seen[i] && neighbours4(i, w, h).any(|j| carried.seen[j] && labels[j] != labels[i]))
        .collect();
    // Clear a (2·band + 1)² square around each edge pixel (separable
    // distance-to-edge along rows then columns, Chebyshev).
    let band = params.band_px;
    let mut near_row = vec![false; w * h];
    for y in 0..h {
        mark_near(&edge, &mut near_row, y * w, 1, w, band);
    }
    let mut near = vec![false; w * h];
    for x in 0..w {
        mark_near(&near_row, &mut near, x, w, h, band);
    }
    for (c, n) in certain.iter_mut().zip(&near) {
        *c &= !n;
    }
    certain
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraIntrinsics {
        CameraIntrinsics::new(200.0, 200.0, 49.5, 39.5, 100, 80).unwrap()
    }

    #[test]
    fn occluded_surfaces_cast_no_vote() {
        // Source: a wall at 1 m, all labelled 2. Target: the same camera,
        // with a box at 0.6 m covering columns 40..60 that the source never
        // saw (so those pixels stay unseen, not labelled 2).
        let c = cam();
        let wall = DepthImage::from_fn(100, 80, |_, _| 1.0);
        let labels = ClassMap::new(100, 80, vec![2; 8000]).unwrap();
        let target = DepthImage::from_fn(100, 80, |u, _| if (40..60).contains(&u) { 0.6 } else { 1.0 });
        let s = SourceView { labels: &labels, depth: &wall, cam: &c, target_from_source: Isometry3::identity() };
        let out = carry_labels(&[s], &target, &c, &CarryParams::default()).unwrap();
        assert_eq!(out.labels.get(20, 40), Some(2));
        assert!(out.seen[40 * 100 + 20] && !out.seen[40 * 100 + 50]);
        assert_eq!(out.labels.get(50, 40), Some(0));
        assert!((out.seen_share(&target) - 0.8).abs() < 1e-9);
        // Two sources that disagree: agreement one half.
        let other = ClassMap::new(100, 80, vec![1; 8000]).unwrap();
        let s2 = SourceView { labels: &other, ..s };
        let out = carry_labels(&[s, s2], &wall, &c, &CarryParams::default()).unwrap();
        assert_eq!(out.agreement[0], 0.5);
    }

    #[test]
    fn snapping_moves_a_shifted_edge_onto_the_colour_edge() {
        // Colour edge at column 50; the carried label edge 3 px off, at 47.
        let c = cam();
        let depth = DepthImage::from_fn(100, 80, |_, _| 1.0);
        let color = RgbImage::from_vec(
            100,
            80,
            (0..8000).flat_map(|i| if i % 100 < 50 { [200, 40, 40] } else { [40, 40, 200] }).collect(),
        )
        .unwrap();
        let labels = ClassMap::new(100, 80, (0..8000).map(|i| u16::from(i % 100 < 47)).collect()).unwrap();
        let s = SourceView { labels: &labels, depth: &depth, cam: &c, target_from_source: Isometry3::identity() };
        let carried = carry_labels(&[s], &depth, &c, &CarryParams::default()).unwrap();
        let snapped = snap_to_edges(&carried, &color, &depth, &SnapParams::default()).unwrap();
        for y in 0..80 {
            assert_eq!(snapped.get(49, y), Some(1), "row {y}");
            assert_eq!(snapped.get(50, y), Some(0), "row {y}");
        }
        // Unseen pixels (no depth) are filled from their region.
        let mut holes = depth.clone();
        for y in 10..20 {
            for x in 10..20 {
                holes.set(x, y, 0.0).unwrap();
            }
        }
        let carried = carry_labels(&[s], &holes, &c, &CarryParams::default()).unwrap();
        assert_eq!(carried.labels.get(15, 15), Some(0));
        let snapped = snap_to_edges(&carried, &color, &holes, &SnapParams::default()).unwrap();
        assert_eq!(snapped.get(15, 15), Some(1));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let c = cam();
        let depth = DepthImage::from_fn(100, 80, |_, _| 1.0);
        let labels = ClassMap::background(100, 80);
        let p = CarryParams::default();
        assert!(matches!(carry_labels(&[], &depth, &c, &p), Err(RgbdError::InvalidArgument(_))));
        let s = SourceView { labels: &labels, depth: &depth, cam: &c, target_from_source: Isometry3::identity() };
        let small = ClassMap::background(50, 40);
        let bad = SourceView { labels: &small, ..s };
        assert!(matches!(carry_labels(&[bad], &depth, &c, &p), Err(RgbdError::SizeMismatch { .. })));
        let mut nan = s;
        nan.target_from_source.translation.vector.y = f64::NAN;
        assert!(matches!(carry_labels(&[nan], &depth, &c, &p), Err(RgbdError::NonFinite { .. })));
        let neg = CarryParams { visibility_m: -1.0, ..p };
        assert!(carry_labels(&[s], &depth, &c, &neg).is_err());
        let carried = carry_labels(&[s], &depth, &c, &p).unwrap();
        let color = RgbImage::new_black(10, 10);
        assert!(matches!(
            snap_to_edges(&carried, &color, &depth, &SnapParams::default()),
            Err(RgbdError::SizeMismatch { .. })
        ));
    }
}
