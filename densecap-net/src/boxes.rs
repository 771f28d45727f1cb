//! Axis-aligned boxes, written once for the whole crate.
//!
//! A [`BoxXyxy`] is `[x0, y0, x1, y1]` in **input pixels** with the
//! workspace's pixel-centre convention (the centre of pixel `(i, j)` is at
//! `(i, j)`): a box covering pixel columns `a..=b` spans `x0 = a − 0.5` to
//! `x1 = b + 0.5`, so its width `x1 − x0` is the pixel count. COCO's
//! `[x, y, w, h]` (top-left corner of the top-left pixel at `(x, y)` with
//! pixel `(0, 0)` covering `[0, 1)²`) appears only at the file boundary
//! ([`BoxXyxy::to_coco_xywh`], [`BoxXyxy::from_coco_xywh`]).
//!
//! The R-CNN box parameterisation (Girshick et al. 2014, used by DenseCap):
//! with centres `(x, y)`, sizes `(w, h)` of an anchor `a` and a box `b`,
//! `t = ((x_b − x_a)/w_a, (y_b − y_a)/h_a, ln(w_b/w_a), ln(h_b/h_a))`.

use serde::{Deserialize, Serialize};

/// Largest `|t_w|`, `|t_h|` decoded (`ln(1000/16)`, as in torchvision's
/// detectors): keeps `exp` finite for wild regressions.
pub const MAX_LOG_SCALE: f32 = 4.135;

/// An axis-aligned box `[x0, y0, x1, y1]` in input pixels (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxXyxy {
    /// Left edge.
    pub x0: f32,
    /// Top edge.
    pub y0: f32,
    /// Right edge.
    pub x1: f32,
    /// Bottom edge.
    pub y1: f32,
}

impl BoxXyxy {
    /// A box from its edges.
    pub const fn new(x0: f32, y0: f32, x1: f32, y1: f32) -> Self {
        Self { x0, y0, x1, y1 }
    }

    /// A box from its centre and size.
    pub fn from_center_size(cx: f32, cy: f32, w: f32, h: f32) -> Self {
        Self::new(cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h)
    }

    /// The box covering pixel columns `x_min..=x_max` and rows `y_min..=y_max`.
    pub fn from_pixel_range(x_min: u32, y_min: u32, x_max: u32, y_max: u32) -> Self {
        Self::new(x_min as f32 - 0.5, y_min as f32 - 0.5, x_max as f32 + 0.5, y_max as f32 + 0.5)
    }

    /// `[x0, y0, x1, y1]`.
    pub fn to_array(self) -> [f32; 4] {
        [self.x0, self.y0, self.x1, self.y1]
    }

    /// Width (0 for an inverted box).
    pub fn width(&self) -> f32 {
        (self.x1 - self.x0).max(0.0)
    }

    /// Height (0 for an inverted box).
    pub fn height(&self) -> f32 {
        (self.y1 - self.y0).max(0.0)
    }

    /// Area in pixels².
    pub fn area(&self) -> f32 {
        self.width() * self.height()
    }

    /// Centre `(x, y)`.
    pub fn center(&self) -> (f32, f32) {
        (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }

    /// All four edges finite and `x1 > x0`, `y1 > y0`.
    pub fn is_valid(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite()) && self.x1 > self.x0 && self.y1 > self.y0
    }

    /// Area of the intersection with `other`.
    pub fn intersection(&self, other: &Self) -> f32 {
        let w = (self.x1.min(other.x1) - self.x0.max(other.x0)).max(0.0);
        let h = (self.y1.min(other.y1) - self.y0.max(other.y0)).max(0.0);
        w * h
    }

    /// Intersection over union (0 when both are empty).
    pub fn iou(&self, other: &Self) -> f32 {
        let inter = self.intersection(other);
        let union = self.area() + other.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    /// Clipped to an image of `width × height` pixels (`[−0.5, width − 0.5]`).
    pub fn clip(&self, width: u32, height: u32) -> Self {
        let (xm, ym) = (width as f32 - 0.5, height as f32 - 0.5);
        Self::new(self.x0.clamp(-0.5, xm), self.y0.clamp(-0.5, ym), self.x1.clamp(-0.5, xm), self.y1.clamp(-0.5, ym))
    }

    /// Every coordinate multiplied by `s` (e.g. from network input pixels
    /// back to the original image: pixel centres scale about the
    /// pixel-grid corner, so `(v + 0.5)·s − 0.5`).
    pub fn scaled(&self, sx: f32, sy: f32) -> Self {
        Self::new(
            (self.x0 + 0.5) * sx - 0.5,
            (self.y0 + 0.5) * sy - 0.5,
            (self.x1 + 0.5) * sx - 0.5,
            (self.y1 + 0.5) * sy - 0.5,
        )
    }

    /// Mirrored left–right in an image `width` pixels wide.
    pub fn flipped_x(&self, width: u32) -> Self {
        let w = width as f32 - 1.0;
        Self::new(w - self.x1, self.y0, w - self.x0, self.y1)
    }

    /// COCO `[x, y, w, h]` (file boundary only).
    pub fn to_coco_xywh(&self) -> [f32; 4] {
        [self.x0 + 0.5, self.y0 + 0.5, self.width(), self.height()]
    }

    /// From COCO `[x, y, w, h]`.
    pub fn from_coco_xywh(b: [f32; 4]) -> Self {
        Self::new(b[0] - 0.5, b[1] - 0.5, b[0] - 0.5 + b[2], b[1] - 0.5 + b[3])
    }

    /// The R-CNN regression target `t` of `self` relative to `anchor`.
    pub fn encode(&self, anchor: &Self) -> [f32; 4] {
        let (xa, ya) = anchor.center();
        let (wa, ha) = (anchor.width().max(1e-6), anchor.height().max(1e-6));
        let (xb, yb) = self.center();
        let (wb, hb) = (self.width().max(1e-6), self.height().max(1e-6));
        [(xb - xa) / wa, (yb - ya) / ha, (wb / wa).ln(), (hb / ha).ln()]
    }

    /// The box that regression `t` gives for `anchor` (inverse of
    /// [`BoxXyxy::encode`]; `t_w`, `t_h` clamped to ±[`MAX_LOG_SCALE`]).
    pub fn decode(anchor: &Self, t: [f32; 4]) -> Self {
        let (xa, ya) = anchor.center();
        let (wa, ha) = (anchor.width(), anchor.height());
        let tw = t[2].clamp(-MAX_LOG_SCALE, MAX_LOG_SCALE);
        let th = t[3].clamp(-MAX_LOG_SCALE, MAX_LOG_SCALE);
        Self::from_center_size(xa + t[0] * wa, ya + t[1] * ha, wa * tw.exp(), ha * th.exp())
    }
}

/// Greedy non-maximum suppression: indices of the kept boxes, by descending
/// score; a box is dropped when its IoU with a kept box exceeds `iou_threshold`.
/// At most `max_keep` indices. Boxes with a NaN score are dropped.
pub fn nms(boxes: &[BoxXyxy], scores: &[f32], iou_threshold: f32, max_keep: usize) -> Vec<usize> {
    debug_assert_eq!(boxes.len(), scores.len());
    let mut order: Vec<usize> = (0..boxes.len().min(scores.len())).filter(|&i| !scores[i].is_nan()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let mut keep: Vec<usize> = Vec::new();
    for i in order {
        if keep.len() >= max_keep {
            break;
        }
        if keep.iter().all(|&k| boxes[k].iou(&boxes[i]) <= iou_threshold) {
            keep.push(i);
        }
    }
    keep
}

/// Tight boxes of each label in a label image (`labels[y·width + x]`,
/// 0 = background): `(label, box)` for every label present, by label.
pub fn boxes_of_labels(labels: &[u32], width: u32) -> Vec<(u32, BoxXyxy)> {
    let mut ext: std::collections::BTreeMap<u32, [u32; 4]> = std::collections::BTreeMap::new();
    if width == 0 {
        return Vec::new();
    }
    for (i, &l) in labels.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (x, y) = ((i as u32) % width, (i as u32) / width);
        let e = ext.entry(l).or_insert([x, y, x, y]);
        e[0] = e[0].min(x);
        e[1] = e[1].min(y);
        e[2] = e[2].max(x);
        e[3] = e[3].max(y);
    }
    ext.into_iter().map(|(l, e)| (l, BoxXyxy::from_pixel_range(e[0], e[1], e[2], e[3]))).collect()
}

/// Box voting: the `scores`-weighted mean of the `boxes` overlapping
/// `boxes[kept]` at IoU ≥ `iou` (`boxes[kept]` itself included). Boxes with
/// a NaN or non-positive score, or without one (`scores` shorter than
/// `boxes`), do not vote; `boxes[kept]` is returned unchanged when no box
/// votes.
///
/// # Panics
/// When `kept` is out of range.
pub fn vote_box(boxes: &[BoxXyxy], scores: &[f32], kept: usize, iou: f32) -> BoxXyxy {
    let target = boxes[kept];
    let (mut sum, mut weight) = ([0.0f64; 4], 0.0f64);
    for (b, &s) in boxes.iter().zip(scores) {
        if s > 0.0 && b.iou(&target) >= iou {
            let s = f64::from(s);
            for (acc, v) in sum.iter_mut().zip([b.x0, b.y0, b.x1, b.y1]) {
                *acc += s * f64::from(v);
            }
            weight += s;
        }
    }
    if weight > 0.0 {
        let m = sum.map(|v| (v / weight) as f32);
        BoxXyxy::new(m[0], m[1], m[2], m[3])
    } else {
        target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_hand_cases() {
        let a = BoxXyxy::new(0.0, 0.0, 10.0, 10.0);
        let b = BoxXyxy::new(5.0, 0.0, 15.0, 10.0);
        assert!((a.iou(&b) - 50.0 / 150.0).abs() < 1e-6);
        assert_eq!(a.iou(&a), 1.0);
        assert_eq!(a.iou(&BoxXyxy::new(20.0, 20.0, 30.0, 30.0)), 0.0);
        // Contained box: 4 / 100.
        assert!((a.iou(&BoxXyxy::new(1.0, 1.0, 3.0, 3.0)) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn voting_averages_the_overlapping_boxes_by_score() {
        let boxes = [
            BoxXyxy::new(0.0, 0.0, 10.0, 10.0),   // kept, score 0.6
            BoxXyxy::new(2.0, 0.0, 12.0, 10.0),   // IoU 80 / 120: votes with 0.2
            BoxXyxy::new(5.0, 0.0, 15.0, 10.0),   // IoU 1 / 3: below 0.5
            BoxXyxy::new(20.0, 20.0, 30.0, 30.0), // disjoint, however high its score
            BoxXyxy::new(0.0, 0.0, 10.0, 10.0),   // NaN score: no vote
        ];
        let scores = [0.6, 0.2, 0.9, 0.95, f32::NAN];
        let v = vote_box(&boxes, &scores, 0, 0.5);
        // x0 = (0.6·0 + 0.2·2) / 0.8, x1 = (0.6·10 + 0.2·12) / 0.8.
        for (got, want) in v.to_array().iter().zip([0.5, 0.0, 10.5, 10.0]) {
            assert!((got - want).abs() < 1e-6, "{v:?}");
        }
        // A lone box, and a box nobody can vote for, stay as they are.
        assert_eq!(vote_box(&boxes[3..4], &[0.9], 0, 0.5), boxes[3]);
        assert_eq!(vote_box(&boxes[..1], &[0.0], 0, 0.5), boxes[0]);
    }

    #[test]
    fn encode_decode_round_trip() {
        let anchor = BoxXyxy::from_center_size(100.0, 50.0, 64.0, 128.0);
        let b = BoxXyxy::new(80.5, 10.0, 150.0, 99.0);
        let t = b.encode(&anchor);
        let back = BoxXyxy::decode(&anchor, t);
        for (u, v) in b.to_array().iter().zip(back.to_array()) {
            assert!((u - v).abs() < 1e-3, "{b:?} vs {back:?}");
        }
        // The anchor itself encodes to zero.
        assert!(anchor.encode(&anchor).iter().all(|v| v.abs() < 1e-6));
        // Known answer: twice as wide, shifted by half a width.
        let t = BoxXyxy::from_center_size(132.0, 50.0, 128.0, 128.0).encode(&anchor);
        assert!((t[0] - 0.5).abs() < 1e-6 && t[1].abs() < 1e-6 && (t[2] - 2f32.ln()).abs() < 1e-6 && t[3].abs() < 1e-6);
    }

    #[test]
    fn nms_hand_case() {
        let boxes = [
            BoxXyxy::new(0.0, 0.0, 10.0, 10.0),
            BoxXyxy::new(1.0, 0.0, 11.0, 10.0), // IoU 0.818 with 0
            BoxXyxy::new(20.0, 0.0, 30.0, 10.0),
            BoxXyxy::new(5.0, 0.0, 15.0, 10.0), // IoU 0.333 with 0
        ];
        let scores = [0.9, 0.95, 0.5, 0.8];
        assert_eq!(nms(&boxes, &scores, 0.7, 10), vec![1, 3, 2]);
        assert_eq!(nms(&boxes, &scores, 0.3, 10), vec![1, 2]);
        assert_eq!(nms(&boxes, &scores, 0.7, 2), vec![1, 3]);
    }

    #[test]
    fn coco_and_pixel_ranges() {
        let b = BoxXyxy::from_pixel_range(2, 3, 5, 3);
        assert_eq!((b.width(), b.height()), (4.0, 1.0));
        assert_eq!(b.to_coco_xywh(), [2.0, 3.0, 4.0, 1.0]);
        assert_eq!(BoxXyxy::from_coco_xywh(b.to_coco_xywh()), b);
        let f = b.flipped_x(10);
        assert_eq!(f, BoxXyxy::from_pixel_range(4, 3, 7, 3));
        let boxes = boxes_of_labels(&[0, 3, 3, 0, 0, 0, 7, 0], 4);
        assert_eq!(boxes, vec![(3, BoxXyxy::from_pixel_range(1, 0, 2, 0)), (7, BoxXyxy::from_pixel_range(2, 1, 2, 1))]);
        // Scaling by 2 maps pixel ranges onto the doubled pixel ranges.
        assert_eq!(b.scaled(2.0, 2.0), BoxXyxy::from_pixel_range(4, 6, 11, 7));
    }
}
