//! Detection metrics of the paper and of the standard tool kits, with no
//! dependency on the network: a user scoring another detector's output
//! needs only this module, [`crate::boxes`] and [`crate::coco`].
//!
//! - [`average_precision`] / [`mean_average_precision`]: PASCAL VOC AP at
//!   IoU 0.5 in two readings ([`ApReading`]): the paper's (IoU ≥ 0.5,
//!   continuous areas, the all-points precision envelope of VOC 2010+) and
//!   the released evaluation code's (IoU strictly > 0.5 with "+1-pixel"
//!   areas `(x1 − x0 + 1)(y1 − y0 + 1)`, precision envelope sampled at 100
//!   recall points `0, 0.01, …, 0.99`).
//! - [`coco_ap50`]: COCO AP at IoU 0.5 exactly as pycocotools'
//!   `COCOeval` computes it (`iouType="bbox"`, area "all", at most 100
//!   detections per image and class, greedy matching in score order with
//!   IoU ≥ 0.5, 101 recall thresholds, categories without ground truth
//!   left out of the mean).
//! - [`localization_f1`]: the paper's picking measure — per target class
//!   of a frame, the top-scoring detection B of that class against the
//!   closest ground truth G of that class; precision `IoU(B, G)` (paper)
//!   or `|B ∩ G| / |B|` (released code, [`F1Precision`]), recall
//!   `|B ∩ G| / |G|`, F1 = 2PR / (P + R); a class with no detection scores
//!   0. Averaged over (frame, class) pairs.
//! - **Informed / uninformed**: the paper's "informed" setting knows which
//!   objects are in the container; [`Detection::restricted_to`] re-labels a
//!   detection from its class distribution restricted to those classes.
//!
//! Class ids are `0..num_classes` (object classes; background is not a class here).

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use crate::boxes::BoxXyxy;

mod coco_ap;
pub use coco_ap::coco_ap50;

/// VOC IoU threshold (paper Table 2: mAP at IoU 0.5).
pub const VOC_IOU: f32 = 0.5;
/// pycocotools' `maxDets[-1]`.
pub const COCO_MAX_DETS: usize = 100;

/// One detection in an image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Image id (any stable id; frames of a data set).
    pub image_id: u64,
    /// Object class id.
    pub class: usize,
    /// Confidence (higher = more confident); ranks detections across images.
    pub score: f32,
    /// The box.
    pub bbox: BoxXyxy,
    /// Probability of every object class (empty if the detector gives none),
    /// used by [`Detection::restricted_to`].
    #[serde(default)]
    pub class_probs: Vec<f32>,
}

impl Detection {
    /// The informed reading: the best class among `known` (the objects known
    /// to be in the container) by `class_probs`, scored by that class's
    /// share of the distribution times the detection's own score per unit
    /// of its top probability (`score · p_best_known / (Σ p · max p)`; just
    /// `p_best_known` for a softmax whose score is its top probability), so a
    /// box that looked like an absent object keeps a low score. `None` when
    /// `known` names no class of the distribution. Without `class_probs`,
    /// keeps the detection if its class is known.
    pub fn restricted_to(&self, known: &BTreeSet<usize>) -> Option<Detection> {
        if self.class_probs.is_empty() {
            return known.contains(&self.class).then(|| self.clone());
        }
        let total: f32 = self.class_probs.iter().sum();
        let (best, p) = known
            .iter()
            .filter_map(|&c| self.class_probs.get(c).map(|&p| (c, p)))
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
        let score = if total > 0.0 { p / total * self.score / self.class_prob_max() } else { 0.0 };
        Some(Detection { class: best, score, ..self.clone() })
    }

    /// `score / max(class_probs)`: the detector's objectness factor (1 if unknown).
    fn class_prob_max(&self) -> f32 {
        let m = self.class_probs.iter().copied().fold(0f32, f32::max);
        if m > 0.0 && self.score > 0.0 { m } else { 1.0 }
    }
}

/// One ground-truth object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Image id.
    pub image_id: u64,
    /// Object class id.
    pub class: usize,
    /// The box.
    pub bbox: BoxXyxy,
    /// Ignored by the metrics (PASCAL VOC's `difficult`, COCO's `iscrowd`),
    /// e.g. a sliver of a hidden object: a detection on it is neither a
    /// true nor a false positive, and it is no object to find or to pick.
    /// It still counts as present for the informed setting
    /// ([`classes_present`]). Absent in JSON: `false`.
    #[serde(default)]
    pub difficult: bool,
}

impl GroundTruth {
    /// A regular (not [`GroundTruth::difficult`]) object.
    pub fn new(image_id: u64, class: usize, bbox: BoxXyxy) -> Self {
        Self { image_id, class, bbox, difficult: false }
    }
}

/// Which VOC AP reading (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ApReading {
    /// IoU ≥ 0.5, continuous areas, all-points envelope (VOC 2010+; the paper's text).
    Paper,
    /// IoU > 0.5, "+1-pixel" areas, 100 recall points (the released evaluation code).
    Released,
}

/// IoU with "+1-pixel" areas (boxes read as inclusive integer pixel ranges).
pub fn iou_plus_one(a: &BoxXyxy, b: &BoxXyxy) -> f32 {
    let iw = (a.x1.min(b.x1) - a.x0.max(b.x0) + 1.0).max(0.0);
    let ih = (a.y1.min(b.y1) - a.y0.max(b.y0) + 1.0).max(0.0);
    let inter = iw * ih;
    let area = |r: &BoxXyxy| (r.x1 - r.x0 + 1.0).max(0.0) * (r.y1 - r.y0 + 1.0).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Per-class AP and its mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapResult {
    /// Mean AP over the classes with at least one ground-truth object.
    pub map: f32,
    /// AP per class id (`None`: no ground truth of that class).
    pub per_class: Vec<Option<f32>>,
}

/// The detections of one class in descending score (ties in input order),
/// each marked true (`true`) or false positive, and the number of
/// regular ground-truth objects. As in VOC, a detection is compared with
/// the best-IoU ground truth of its image; a second hit on an already
/// matched one is a false positive, a hit on a difficult one is left out.
fn voc_matches(dets: &[&Detection], gts: &[&GroundTruth], reading: ApReading) -> (Vec<bool>, usize) {
    // Per image: each ground truth and whether a detection has matched it.
    let mut by_image: BTreeMap<u64, Vec<(&GroundTruth, bool)>> = BTreeMap::new();
    for g in gts {
        by_image.entry(g.image_id).or_default().push((g, false));
    }
    let mut order: Vec<&&Detection> = dets.iter().collect();
    order.sort_by(|a, b| b.score.total_cmp(&a.score));
    let tp = order
        .iter()
        .filter_map(|d| {
            let Some(cands) = by_image.get_mut(&d.image_id) else { return Some(false) };
            let iou = |g: &BoxXyxy| match reading {
                ApReading::Paper => d.bbox.iou(g),
                ApReading::Released => iou_plus_one(&d.bbox, g),
            };
            let best = (0..cands.len()).max_by(|&a, &b| iou(&cands[a].0.bbox).total_cmp(&iou(&cands[b].0.bbox)));
            let Some(best) = best else { return Some(false) };
            let v = iou(&cands[best].0.bbox);
            let hit = match reading {
                ApReading::Paper => v >= VOC_IOU,
                ApReading::Released => v > VOC_IOU,
            };
            match (hit, cands[best].0.difficult, cands[best].1) {
                (true, true, _) => None, // on a difficult object
                (true, false, false) => {
                    cands[best].1 = true;
                    Some(true)
                }
                _ => Some(false),
            }
        })
        .collect();
    (tp, gts.iter().filter(|g| !g.difficult).count())
}

/// Precision and recall after each detection.
fn precision_recall(tp: &[bool], num_gt: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut t, mut f) = (0usize, 0usize);
    let mut prec = Vec::with_capacity(tp.len());
    let mut rec = Vec::with_capacity(tp.len());
    for &hit in tp {
        if hit {
            t += 1
        } else {
            f += 1
        }
        prec.push(t as f64 / (t + f) as f64);
        rec.push(t as f64 / num_gt as f64);
    }
    (prec, rec)
}

/// Precision made non-increasing from the right (the interpolated envelope).
fn envelope(prec: &[f64]) -> Vec<f64> {
    let mut p = prec.to_vec();
    for i in (0..p.len().saturating_sub(1)).rev() {
        p[i] = p[i].max(p[i + 1]);
    }
    p
}

/// VOC AP of one class. `None` when there is no regular (not
/// [`GroundTruth::difficult`]) ground truth of it.
pub fn average_precision(dets: &[&Detection], gts: &[&GroundTruth], reading: ApReading) -> Option<f32> {
    if gts.iter().all(|g| g.difficult) {
        return None;
    }
    let (tp, n) = voc_matches(dets, gts, reading);
    let (prec, rec) = precision_recall(&tp, n);
    let env = envelope(&prec);
    let ap = match reading {
        ApReading::Paper => {
            // Σ (r_i − r_{i−1}) · p_env(i) over the points where recall rises.
            let mut prev = 0.0;
            let mut ap = 0.0;
            for (r, p) in rec.iter().zip(&env) {
                ap += (r - prev) * p;
                prev = *r;
            }
            ap
        }
        ApReading::Released => {
            let points = 100;
            (0..points)
                .map(|i| {
                    let t = i as f64 / points as f64;
                    rec.iter().position(|&r| r >= t).map_or(0.0, |k| env[k])
                })
                .sum::<f64>()
                / points as f64
        }
    };
    Some(ap as f32)
}

/// Per-class VOC AP over classes `0..num_classes` and its mean over the
/// classes that have ground truth (0 when none has).
pub fn mean_average_precision(
    dets: &[Detection],
    gts: &[GroundTruth],
    num_classes: usize,
    reading: ApReading,
) -> MapResult {
    let per_class: Vec<Option<f32>> = (0..num_classes)
        .map(|c| {
            let d: Vec<&Detection> = dets.iter().filter(|d| d.class == c).collect();
            let g: Vec<&GroundTruth> = gts.iter().filter(|g| g.class == c).collect();
            average_precision(&d, &g, reading)
        })
        .collect();
    MapResult { map: mean_some(&per_class), per_class }
}

/// Mean of the present values (0 if none).
fn mean_some(v: &[Option<f32>]) -> f32 {
    let present: Vec<f32> = v.iter().flatten().copied().collect();
    if present.is_empty() { 0.0 } else { present.iter().sum::<f32>() / present.len() as f32 }
}

/// The informed detections: each restricted to the classes present in its
/// image's ground truth (or `known[image_id]` when given) with
/// [`Detection::restricted_to`].
pub fn informed(dets: &[Detection], known: &BTreeMap<u64, BTreeSet<usize>>) -> Vec<Detection> {
    dets.iter().filter_map(|d| known.get(&d.image_id).and_then(|k| d.restricted_to(k))).collect()
}

/// The classes present per image in `gts`.
pub fn classes_present(gts: &[GroundTruth]) -> BTreeMap<u64, BTreeSet<usize>> {
    let mut m: BTreeMap<u64, BTreeSet<usize>> = BTreeMap::new();
    for g in gts {
        m.entry(g.image_id).or_default().insert(g.class);
    }
    m
}

/// How the localisation F1's precision is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum F1Precision {
    /// `IoU(B, G)` (the paper's text).
    Iou,
    /// `|B ∩ G| / |B|` (the released code).
    Coverage,
}

/// Localisation F1 and its parts, averaged over (frame, target class) pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct F1Result {
    /// Mean F1.
    pub f1: f32,
    /// Mean precision.
    pub precision: f32,
    /// Mean recall.
    pub recall: f32,
    /// Mean F1 per class id (`None`: never a target).
    pub per_class: Vec<Option<f32>>,
    /// Number of (frame, class) pairs.
    pub pairs: usize,
}

/// The paper's localisation F1 (module doc): every class present in a
/// frame's ground truth is a target once; difficult objects
/// ([`GroundTruth::difficult`]) are neither targets nor the closest ground truth.
pub fn localization_f1(dets: &[Detection], gts: &[GroundTruth], num_classes: usize, mode: F1Precision) -> F1Result {
    let gts: Vec<GroundTruth> = gts.iter().filter(|g| !g.difficult).cloned().collect();
    let mut sums = vec![(0f64, 0usize); num_classes];
    let (mut sp, mut sr, mut sf, mut n) = (0f64, 0f64, 0f64, 0usize);
    for (img, classes) in classes_present(&gts) {
        for c in classes {
            let top =
                dets.iter().filter(|d| d.image_id == img && d.class == c).max_by(|a, b| a.score.total_cmp(&b.score));
            let (p, r) = match top {
                None => (0.0, 0.0),
                Some(b) => {
                    let g = gts
                        .iter()
                        .filter(|g| g.image_id == img && g.class == c)
                        .max_by(|x, y| b.bbox.iou(&x.bbox).total_cmp(&b.bbox.iou(&y.bbox)))
                        .expect("class c is present in this image");
                    let inter = b.bbox.intersection(&g.bbox) as f64;
                    let p = match mode {
                        F1Precision::Iou => b.bbox.iou(&g.bbox) as f64,
                        F1Precision::Coverage => ratio(inter, b.bbox.area() as f64),
                    };
                    (p, ratio(inter, g.bbox.area() as f64))
                }
            };
            let f = if p + r > 0.0 { 2.0 * p * r / (p + r) } else { 0.0 };
            sp += p;
            sr += r;
            sf += f;
            n += 1;
            if let Some(s) = sums.get_mut(c) {
                s.0 += f;
                s.1 += 1;
            }
        }
    }
    let mean = |s: f64| if n > 0 { (s / n as f64) as f32 } else { 0.0 };
    F1Result {
        f1: mean(sf),
        precision: mean(sp),
        recall: mean(sr),
        per_class: sums.iter().map(|&(s, k)| (k > 0).then(|| (s / k as f64) as f32)).collect(),
        pairs: n,
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn det(img: u64, class: usize, score: f32, b: [f32; 4]) -> Detection {
        Detection { image_id: img, class, score, bbox: BoxXyxy::new(b[0], b[1], b[2], b[3]), class_probs: vec![] }
    }
    pub(super) fn gt(img: u64, class: usize, b: [f32; 4]) -> GroundTruth {
        GroundTruth::new(img, class, BoxXyxy::new(b[0], b[1], b[2], b[3]))
    }

    /// Two images, two objects of class 0; detections: hit (0.9), miss (0.8), duplicate (0.7), hit (0.6).
    pub(super) fn case() -> (Vec<Detection>, Vec<GroundTruth>) {
        let gts = vec![gt(1, 0, [0.0, 0.0, 10.0, 10.0]), gt(2, 0, [0.0, 0.0, 10.0, 10.0])];
        let dets = vec![
            det(1, 0, 0.9, [0.0, 0.0, 10.0, 10.0]),
            det(1, 0, 0.8, [50.0, 50.0, 60.0, 60.0]),
            det(1, 0, 0.7, [1.0, 0.0, 11.0, 10.0]),
            det(2, 0, 0.6, [0.0, 0.0, 10.0, 9.0]),
        ];
        (dets, gts)
    }

    #[test]
    fn voc_ap_hand_computed() {
        let (dets, gts) = case();
        // tp = [1, 0, 0, 1]: precision 1, .5, .333, .5; recall .5, .5, .5, 1.
        // Envelope: 1, .5, .5, .5 → AP = .5·1 + .5·.5 = 0.75.
        let r = mean_average_precision(&dets, &gts, 1, ApReading::Paper);
        assert!((r.map - 0.75).abs() < 1e-6, "{r:?}");
        // 100 points: t = 0..0.50 (51 points) → 1, t = 0.51..0.99 (49 points) → 0.5.
        let r = mean_average_precision(&dets, &gts, 1, ApReading::Released);
        assert!((r.map - (51.0 + 49.0 * 0.5) / 100.0).abs() < 1e-6, "{r:?}");
        // COCO: 101 points, t = 0..0.5 (51) → 1, t = 0.51..1.0 (50) → 0.5.
        let r = coco_ap50(&dets, &gts, 1);
        assert!((r.map - (51.0 + 50.0 * 0.5) / 101.0).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn iou_threshold_readings_differ_at_exactly_half() {
        // IoU exactly 0.5 in continuous areas: 10×10 vs 10×20 sharing a side.
        let gts = vec![gt(1, 0, [0.0, 0.0, 10.0, 20.0])];
        let dets = vec![det(1, 0, 0.9, [0.0, 0.0, 10.0, 10.0])];
        assert_eq!(mean_average_precision(&dets, &gts, 1, ApReading::Paper).map, 1.0);
        // "+1" areas: 11·11 / (11·21) = 0.524 > 0.5: still a hit.
        assert_eq!(mean_average_precision(&dets, &gts, 1, ApReading::Released).map, 1.0);
        // 0.5 − ε continuous but just over with +1: a miss in the paper's reading only.
        let dets = vec![det(1, 0, 0.9, [0.0, 0.0, 10.0, 9.9])];
        assert_eq!(mean_average_precision(&dets, &gts, 1, ApReading::Paper).map, 0.0);
        assert_eq!(mean_average_precision(&dets, &gts, 1, ApReading::Released).map, 1.0);
    }

    #[test]
    fn a_hit_on_a_difficult_object_is_left_out_and_it_is_not_to_be_found() {
        let (mut dets, mut gts) = case();
        // A third, difficult object in image 2, found at 0.85 (else between the hit and the miss) and
        // once more at 0.5 (a second hit on a difficult object is left out too, not a false positive).
        gts.push(GroundTruth { difficult: true, ..gt(2, 0, [100.0, 100.0, 120.0, 120.0]) });
        dets.push(det(2, 0, 0.85, [100.0, 100.0, 120.0, 121.0]));
        dets.push(det(2, 0, 0.5, [101.0, 100.0, 120.0, 120.0]));
        // As `case` alone: tp = [1, 0, 0, 1] over 2 objects, AP 0.75.
        for reading in [ApReading::Paper, ApReading::Released] {
            let want = mean_average_precision(&case().0, &case().1, 1, reading).map;
            assert_eq!(mean_average_precision(&dets, &gts, 1, reading).map, want, "{reading:?}");
        }
        assert_eq!(coco_ap50(&dets, &gts, 1).map, coco_ap50(&case().0, &case().1, 1).map);
        // Left undifficult, the object counts: 3 to find, the 0.85 hit a true positive, the 0.5 one false.
        let plain: Vec<GroundTruth> = gts.iter().map(|g| GroundTruth { difficult: false, ..g.clone() }).collect();
        assert!(mean_average_precision(&dets, &plain, 1, ApReading::Paper).map != 0.75);
        // A class whose only objects are difficult is left out of the mean.
        let only = [GroundTruth { difficult: true, ..gt(1, 1, [0.0, 0.0, 5.0, 5.0]) }];
        let r = mean_average_precision(&[det(1, 1, 0.9, [0.0, 0.0, 5.0, 5.0])], &only, 2, ApReading::Paper);
        assert_eq!((r.per_class[1], r.map), (None, 0.0));
        assert_eq!(coco_ap50(&[], &only, 2).per_class[1], None);
        // Nor is it a picking target: the frame's only target is class 0.
        let f = localization_f1(&[], &[gt(1, 0, [0.0, 0.0, 5.0, 5.0]), only[0].clone()], 2, F1Precision::Iou);
        assert_eq!((f.pairs, f.per_class[1]), (1, None));
        // It still counts as present for the informed setting.
        assert!(classes_present(&only)[&1].contains(&1));
    }

    #[test]
    fn classes_without_ground_truth_are_left_out() {
        let (mut dets, gts) = case();
        dets.push(det(1, 1, 0.99, [0.0, 0.0, 5.0, 5.0]));
        let r = mean_average_precision(&dets, &gts, 3, ApReading::Paper);
        assert_eq!(r.per_class[1], None);
        assert!((r.map - 0.75).abs() < 1e-6);
        assert_eq!(mean_average_precision(&[], &[], 3, ApReading::Paper).map, 0.0);
    }

    #[test]
    fn localization_f1_hand_computed() {
        let gts = vec![gt(1, 0, [0.0, 0.0, 10.0, 10.0]), gt(1, 1, [0.0, 0.0, 10.0, 10.0])];
        // Class 0: top box covers the left half of G plus as much outside:
        // B = [5, 0, 15, 10]: inter 50, IoU 50/150, coverage 0.5, recall 0.5.
        let dets = vec![det(1, 0, 0.9, [5.0, 0.0, 15.0, 10.0]), det(1, 0, 0.2, [0.0, 0.0, 10.0, 10.0])];
        let r = localization_f1(&dets, &gts, 2, F1Precision::Iou);
        let f_iou = 2.0 * (1.0 / 3.0) * 0.5 / (1.0 / 3.0 + 0.5);
        // Class 1 has no detection: 0.
        assert!((r.f1 - f_iou / 2.0).abs() < 1e-6, "{r:?}");
        assert_eq!(r.pairs, 2);
        assert_eq!(r.per_class[1], Some(0.0));
        let r = localization_f1(&dets, &gts, 2, F1Precision::Coverage);
        assert!((r.f1 - 0.25).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn informed_relabels_from_the_distribution() {
        let d = Detection {
            image_id: 1,
            class: 2,
            score: 0.6,
            bbox: BoxXyxy::new(0.0, 0.0, 1.0, 1.0),
            class_probs: vec![0.3, 0.1, 0.6],
        };
        let known: BTreeSet<usize> = [0, 1].into_iter().collect();
        let r = d.restricted_to(&known).unwrap();
        assert_eq!(r.class, 0);
        // p = 0.3 / 1.0 · score 0.6 / max p 0.6 = 0.3.
        assert!((r.score - 0.3).abs() < 1e-6, "{r:?}");
        assert!(d.restricted_to(&BTreeSet::new()).is_none());
    }
}
