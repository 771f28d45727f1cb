//! RGB-D segment proposals: organised connected components over the RGB-D
//! image, as external box proposals for the detector.
//!
//! Neighbouring pixels (4-connectivity) are joined when their 3-D distance,
//! the angle between their normals and their colour (hue, saturation,
//! value) are all close. Components with enough points and a box area
//! inside the bounds are kept, largest first, up to a maximum count.
//!
//! Beyond the paper: a second segmentation with the geometric criteria
//! only (no colour) is added, so that textured objects that the colour test
//! splits into pieces are still proposed whole; duplicate boxes are removed.

use nalgebra::Point2;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::{DepthImage, RgbImage, check_size};
use crate::normals::normals_least_squares;

/// Thresholds of [`rgbd_proposals`].
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalParams {
    /// Max 3-D distance between joined neighbours, m.
    pub max_distance_m: f64,
    /// Max angle between joined neighbours' normals, degrees.
    pub max_normal_angle_deg: f64,
    /// Max hue difference, degrees (ignored for unsaturated colours).
    pub max_hue_deg: f64,
    /// Max saturation difference (0–1).
    pub max_saturation: f64,
    /// Max value difference (0–1).
    pub max_value: f64,
    /// Minimum points per component.
    pub min_points: usize,
    /// Minimum box area at 1920 × 1080, px (scaled with the resolution).
    pub min_box_area_1080p: f64,
    /// Maximum box area as a fraction of the image.
    pub max_box_fraction: f64,
    /// At most this many proposals.
    pub max_proposals: usize,
    /// Normal window radius, px.
    pub normal_radius: usize,
}

impl Default for ProposalParams {
    fn default() -> Self {
        ProposalParams {
            max_distance_m: 0.005,
            max_normal_angle_deg: 50.0,
            max_hue_deg: 10.0,
            max_saturation: 0.15,
            max_value: 0.15,
            min_points: 50,
            min_box_area_1080p: 10_000.0,
            max_box_fraction: 0.5,
            max_proposals: 1000,
            normal_radius: 2,
        }
    }
}

/// One proposal.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    /// Box `[x0, y0, x1, y1]`, inclusive pixels.
    pub bbox: [u32; 4],
    /// Pixel indices of the component.
    pub pixels: Vec<u32>,
}

fn hsv(c: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = c.map(|v| v as f64 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, if max > 0.0 { d / max } else { 0.0 }, max)
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Segment proposals from registered colour and depth.
///
/// # Errors
/// [`RgbdError::SizeMismatch`] for inconsistent sizes,
/// [`RgbdError::NoValidDepth`] when the depth image is empty.
pub fn rgbd_proposals(
    color: &RgbImage,
    depth: &DepthImage,
    cam: &CameraIntrinsics,
    p: &ProposalParams,
) -> Result<Vec<Proposal>> {
    check_size("colour vs depth", (depth.width(), depth.height()), (color.width(), color.height()))?;
    depth.check_size(cam.width(), cam.height(), "depth vs intrinsics")?;
    if depth.valid_count() == 0 {
        return Err(RgbdError::NoValidDepth("depth image".into()));
    }
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let normals = normals_least_squares(depth, cam, p.normal_radius, None, 5)?;
    let pts: Vec<Option<nalgebra::Vector3<f64>>> = depth
        .as_slice()
        .iter()
        .enumerate()
        .map(|(i, &z)| {
            (z > 0.0).then(|| cam.back_project(Point2::new((i % w) as f64, (i / w) as f64), z as f64).coords)
        })
        .collect();
    let colors: Vec<(f64, f64, f64)> = color.as_raw().chunks_exact(3).map(|c| hsv([c[0], c[1], c[2]])).collect();
    let cos_max = p.max_normal_angle_deg.to_radians().cos();
    let similar = |a: usize, b: usize, use_color: bool| -> bool {
        let (Some(pa), Some(pb)) = (pts[a], pts[b]) else { return false };
        if (pa - pb).norm() > p.max_distance_m.max(0.0015 * pa.z) {
            return false;
        }
        if let (Some(na), Some(nb)) = (normals.normals[a], normals.normals[b])
            && na.dot(&nb) < cos_max
        {
            return false;
        }
        if !use_color {
            return true;
        }
        let (ca, cb) = (colors[a], colors[b]);
        let dh = (ca.0 - cb.0).abs();
        let dh = dh.min(360.0 - dh);
        let saturated = ca.1 > 0.2 && cb.1 > 0.2;
        (!saturated || dh <= p.max_hue_deg)
            && (ca.1 - cb.1).abs() <= p.max_saturation
            && (ca.2 - cb.2).abs() <= p.max_value
    };
    let segment = |use_color: bool| {
        let mut parent: Vec<u32> = (0..(w * h) as u32).collect();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                for j in [(x + 1 < w).then(|| i + 1), (y + 1 < h).then(|| i + w)].into_iter().flatten() {
                    if similar(i, j, use_color) {
                        let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                        if a != b {
                            parent[a.max(b) as usize] = a.min(b);
                        }
                    }
                }
            }
        }
        let mut comps: std::collections::BTreeMap<u32, Vec<u32>> = std::collections::BTreeMap::new();
        for i in 0..w * h {
            if pts[i].is_some() {
                let r = find(&mut parent, i as u32);
                comps.entry(r).or_default().push(i as u32);
            }
        }
        comps.into_values().collect::<Vec<_>>()
    };
    let mut comps = segment(true);
    comps.extend(segment(false));
    let min_area = p.min_box_area_1080p * (w * h) as f64 / (1920.0 * 1080.0);
    let max_area = p.max_box_fraction * (w * h) as f64;
    let mut out: Vec<Proposal> = comps
        .into_iter()
        .filter(|px| px.len() >= p.min_points)
        .filter_map(|pixels| {
            let mut b = [u32::MAX, u32::MAX, 0, 0];
            for &i in &pixels {
                let (x, y) = (i % w as u32, i / w as u32);
                b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
            let area = ((b[2] - b[0] + 1) * (b[3] - b[1] + 1)) as f64;
            (area >= min_area && area <= max_area).then_some(Proposal { bbox: b, pixels })
        })
        .collect();
    out.sort_by(|a, b| b.pixels.len().cmp(&a.pixels.len()).then(a.bbox.cmp(&b.bbox)));
    out.dedup_by(|a, b| a.bbox == b.bbox);
    out.truncate(p.max_proposals);
    Ok(out)
}

/// Intersection over union of two inclusive boxes.
pub fn box_iou(a: [u32; 4], b: [u32; 4]) -> f64 {
    let ix = (a[2].min(b[2]) as i64 - a[0].max(b[0]) as i64 + 1).max(0);
    let iy = (a[3].min(b[3]) as i64 - a[1].max(b[1]) as i64 + 1).max(0);
    let inter = (ix * iy) as f64;
    let area = |r: [u32; 4]| ((r[2] - r[0] + 1) as f64) * ((r[3] - r[1] + 1) as f64);
    inter / (area(a) + area(b) - inter)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_boxes_on_a_floor_are_separated() {
        let cam = CameraIntrinsics::new(300.0, 300.0, 79.5, 59.5, 160, 120).unwrap();
        // Floor at 1 m, two raised blocks of different colours.
        let inside = |x: u32, y: u32, x0: u32| (x0..x0 + 30).contains(&x) && (40..80).contains(&y);
        let depth = DepthImage::from_fn(160, 120, |x, y| if inside(x, y, 20) || inside(x, y, 100) { 0.9 } else { 1.0 });
        let mut color = RgbImage::new_black(160, 120);
        for y in 0..120 {
            for x in 0..160 {
                let c = if inside(x, y, 20) {
                    [200, 30, 30]
                } else if inside(x, y, 100) {
                    [30, 30, 200]
                } else {
                    [120, 120, 120]
                };
                color.put_pixel(x, y, c);
            }
        }
        let props = rgbd_proposals(&color, &depth, &cam, &ProposalParams::default()).unwrap();
        for truth in [[20, 40, 49, 79], [100, 40, 129, 79]] {
            let best = props.iter().map(|p| box_iou(p.bbox, truth)).fold(0.0, f64::max);
            assert!(best > 0.9, "{truth:?}: best IoU {best}");
        }
        assert!(rgbd_proposals(&color, &DepthImage::zeros(160, 120), &cam, &ProposalParams::default()).is_err());
        assert!(rgbd_proposals(&RgbImage::new_black(10, 10), &depth, &cam, &ProposalParams::default()).is_err());
    }

    #[test]
    fn iou_of_boxes() {
        assert_eq!(box_iou([0, 0, 9, 9], [0, 0, 9, 9]), 1.0);
        assert!((box_iou([0, 0, 9, 9], [5, 0, 14, 9]) - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(box_iou([0, 0, 1, 1], [5, 5, 6, 6]), 0.0);
    }
}
