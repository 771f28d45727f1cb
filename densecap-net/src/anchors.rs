//! Anchor boxes of the region proposal network.
//!
//! DenseCap (Johnson et al., CVPR 2016, released `densecap/modules`) uses 12
//! anchors `(w, h)` for images whose longest side is 720 px
//! ([`DENSECAP_ANCHORS_720`]); they scale linearly with the input
//! ([`scaled_anchors`]). [`kmeans_anchors`] fits anchors to a data set's
//! boxes instead (k-means with the `1 − IoU` distance of YOLOv2).
//!
//! Anchor `k` at feature cell `(x, y)` of a stride-`s` map is centred on
//! that cell's centre in input pixels, `((x + ½)·s − ½, (y + ½)·s − ½)`.
//! [`AnchorGrid::boxes`] lists them in the order of a `[k, h, w]` tensor
//! flattened row-major: index `k·h·w + y·w + x`.

use crate::boxes::BoxXyxy;

/// The DenseCap anchors `(width, height)` in pixels at a 720 px longest side.
pub const DENSECAP_ANCHORS_720: [(f32, f32); 12] = [
    (45.0, 90.0),
    (90.0, 45.0),
    (64.0, 64.0),
    (90.0, 180.0),
    (180.0, 90.0),
    (128.0, 128.0),
    (181.0, 362.0),
    (362.0, 181.0),
    (256.0, 256.0),
    (362.0, 724.0),
    (724.0, 362.0),
    (512.0, 512.0),
];

/// The longest image side the DenseCap anchors were made for.
pub const DENSECAP_REFERENCE_SIDE_PX: f32 = 720.0;

/// The DenseCap anchors for an input whose longest side is `longest_side_px`.
pub fn scaled_anchors(longest_side_px: usize) -> Vec<(f32, f32)> {
    scaled_from_720(&DENSECAP_ANCHORS_720, longest_side_px).collect()
}

/// `sizes` given at a 720 px longest side, scaled to `longest_side_px`.
fn scaled_from_720(sizes: &[(f32, f32)], longest_side_px: usize) -> impl Iterator<Item = (f32, f32)> + '_ {
    let s = longest_side_px as f32 / DENSECAP_REFERENCE_SIDE_PX;
    sizes.iter().map(move |&(w, h)| (w * s, h * s))
}

/// One octave below DenseCap's smallest anchors, at a 720 px longest side:
/// half of `(45, 90)`, `(90, 45)` and `(64, 64)`, for boxes of 20–45 px
/// whose best DenseCap anchor overlaps them at IoU < 0.3.
pub const SMALL_ANCHORS_720: [(f32, f32); 3] = [(22.5, 45.0), (45.0, 22.5), (32.0, 32.0)];

/// [`SMALL_ANCHORS_720`] followed by [`DENSECAP_ANCHORS_720`], both scaled
/// to `longest_side_px` (15 anchors; worth it with
/// [`crate::DenseCapConfig::feature_stride`] 8, whose 8 px cells place
/// them finely enough).
pub fn scaled_anchors_with_small(longest_side_px: usize) -> Vec<(f32, f32)> {
    scaled_from_720(&SMALL_ANCHORS_720, longest_side_px).chain(scaled_anchors(longest_side_px)).collect()
}

/// Anchors laid on a feature map.
#[derive(Debug, Clone, PartialEq)]
pub struct AnchorGrid {
    /// Anchor sizes `(w, h)` in input pixels.
    pub sizes: Vec<(f32, f32)>,
    /// Feature map width.
    pub width: usize,
    /// Feature map height.
    pub height: usize,
    /// Feature stride in input pixels.
    pub stride: usize,
}

impl AnchorGrid {
    /// Number of anchors (`sizes · width · height`).
    pub fn len(&self) -> usize {
        self.sizes.len() * self.width * self.height
    }

    /// No anchors.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every anchor box, index `k·h·w + y·w + x` (see the module doc).
    pub fn boxes(&self) -> Vec<BoxXyxy> {
        let s = self.stride as f32;
        let mut out = Vec::with_capacity(self.len());
        for &(w, h) in &self.sizes {
            for y in 0..self.height {
                for x in 0..self.width {
                    let cx = (x as f32 + 0.5) * s - 0.5;
                    let cy = (y as f32 + 0.5) * s - 0.5;
                    out.push(BoxXyxy::from_center_size(cx, cy, w, h));
                }
            }
        }
        out
    }
}

/// IoU of two boxes of sizes `a` and `b` sharing a centre.
fn centered_iou(a: (f32, f32), b: (f32, f32)) -> f32 {
    let inter = a.0.min(b.0) * a.1.min(b.1);
    inter / (a.0 * a.1 + b.0 * b.1 - inter)
}

/// `k` anchors fitted to `boxes` by k-means on `(w, h)` with the distance
/// `1 − IoU` (boxes compared as if centred together), started from the
/// boxes at evenly spaced quantiles of area (deterministic). Sorted by area.
/// Returns fewer than `k` when there are fewer distinct boxes; empty for no
/// valid box.
pub fn kmeans_anchors(boxes: &[BoxXyxy], k: usize, iterations: usize) -> Vec<(f32, f32)> {
    let mut sizes: Vec<(f32, f32)> = boxes.iter().filter(|b| b.is_valid()).map(|b| (b.width(), b.height())).collect();
    if sizes.is_empty() || k == 0 {
        return Vec::new();
    }
    sizes.sort_by(|a, b| (a.0 * a.1).total_cmp(&(b.0 * b.1)));
    let mut centres: Vec<(f32, f32)> =
        (0..k).map(|i| sizes[((2 * i + 1) * sizes.len() / (2 * k)).min(sizes.len() - 1)]).collect();
    centres.dedup();
    for _ in 0..iterations {
        let mut sum = vec![(0f64, 0f64, 0usize); centres.len()];
        for &s in &sizes {
            let best = (0..centres.len())
                .max_by(|&a, &b| centered_iou(s, centres[a]).total_cmp(&centered_iou(s, centres[b])))
                .expect("centres is not empty");
            sum[best].0 += s.0 as f64;
            sum[best].1 += s.1 as f64;
            sum[best].2 += 1;
        }
        let next: Vec<(f32, f32)> = sum
            .iter()
            .zip(&centres)
            .map(|(&(w, h, n), &c)| if n > 0 { ((w / n as f64) as f32, (h / n as f64) as f32) } else { c })
            .collect();
        if next == centres {
            break;
        }
        centres = next;
    }
    centres.sort_by(|a, b| (a.0 * a.1).total_cmp(&(b.0 * b.1)));
    centres
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_scale_with_the_input() {
        let a = scaled_anchors(1440);
        assert_eq!(a[0], (90.0, 180.0));
        assert_eq!(a[11], (1024.0, 1024.0));
        // The small octave halves the three smallest DenseCap anchors, then DenseCap's follow.
        let small = scaled_anchors_with_small(1440);
        assert_eq!(small[..3], [(45.0, 90.0), (90.0, 45.0), (64.0, 64.0)]);
        assert_eq!(small[3..], a[..]);
        // A 20 × 20 box centred in a 32 × 32 anchor: IoU 400 / 1024 ≥ 0.3, where the 64 × 64 one gives 0.1.
        let b = BoxXyxy::from_center_size(0.0, 0.0, 20.0, 20.0);
        assert!(b.iou(&BoxXyxy::from_center_size(0.0, 0.0, 32.0, 32.0)) > 0.3);
        assert!(b.iou(&BoxXyxy::from_center_size(0.0, 0.0, 64.0, 64.0)) < 0.1);
        assert_eq!(scaled_anchors(720)[4], (180.0, 90.0));
    }

    #[test]
    fn grid_order_and_centres() {
        let g = AnchorGrid { sizes: vec![(16.0, 16.0), (32.0, 8.0)], width: 3, height: 2, stride: 16 };
        let b = g.boxes();
        assert_eq!(b.len(), 12);
        // k = 1, y = 1, x = 2 → index 1·6 + 1·3 + 2 = 11, centre (39.5, 23.5).
        assert_eq!(b[11], BoxXyxy::from_center_size(39.5, 23.5, 32.0, 8.0));
        assert_eq!(b[0].center(), (7.5, 7.5));
    }

    #[test]
    fn kmeans_finds_two_clusters() {
        let mut boxes = Vec::new();
        for i in 0..20 {
            let d = i as f32 * 0.1;
            boxes.push(BoxXyxy::from_center_size(50.0, 50.0, 20.0 + d, 40.0 - d));
            boxes.push(BoxXyxy::from_center_size(50.0, 50.0, 200.0 - d, 100.0 + d));
        }
        let a = kmeans_anchors(&boxes, 2, 50);
        assert_eq!(a.len(), 2);
        assert!((a[0].0 - 20.95).abs() < 0.01 && (a[0].1 - 39.05).abs() < 0.01, "{a:?}");
        assert!((a[1].0 - 199.05).abs() < 0.01 && (a[1].1 - 100.95).abs() < 0.01, "{a:?}");
        assert!(kmeans_anchors(&[], 3, 10).is_empty());
    }
}
