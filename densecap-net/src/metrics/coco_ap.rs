//! COCO AP at IoU 0.5 as pycocotools' `COCOeval` computes it, ignored
//! ("crowd") ground truth included.

use std::collections::BTreeSet;

use super::{COCO_MAX_DETS, Detection, GroundTruth, MapResult, VOC_IOU, envelope, mean_some, precision_recall};
use crate::boxes::BoxXyxy;

/// pycocotools' 101 recall thresholds `numpy.linspace(0, 1, 101)`.
const REC_THRS: usize = 101;

/// COCO AP at IoU 0.5 exactly as pycocotools computes it (module doc of
/// [`crate::metrics`]); the per-class values and their mean over classes
/// with ground truth that is not ignored.
///
/// [`GroundTruth::difficult`] objects are pycocotools' crowd annotations
/// (`iscrowd` 1, as [`crate::coco`] writes and reads them): matched only
/// when no regular object is, by intersection over the *detection's* area,
/// any number of times; a detection matched to one is neither a true nor a
/// false positive, and they are not objects to find.
pub fn coco_ap50(dets: &[Detection], gts: &[GroundTruth], num_classes: usize) -> MapResult {
    let images: BTreeSet<u64> = gts.iter().map(|g| g.image_id).chain(dets.iter().map(|d| d.image_id)).collect();
    let per_class = (0..num_classes)
        .map(|c| {
            let npig = gts.iter().filter(|g| g.class == c && !g.difficult).count();
            if npig == 0 {
                return None;
            }
            // evaluateImg per image, then accumulate: scores and matches in image order.
            let (mut scores, mut matched) = (Vec::new(), Vec::new());
            for &img in &images {
                let g: Vec<&GroundTruth> = gts.iter().filter(|g| g.class == c && g.image_id == img).collect();
                let mut d: Vec<&Detection> = dets.iter().filter(|d| d.class == c && d.image_id == img).collect();
                d.sort_by(|a, b| b.score.total_cmp(&a.score)); // stable, as numpy's mergesort
                d.truncate(COCO_MAX_DETS);
                for (det, m) in d.iter().zip(match_image(&d, &g)) {
                    match m {
                        Some(true) => continue, // on an ignored object: left out
                        m => {
                            scores.push(det.score);
                            matched.push(m.is_some());
                        }
                    }
                }
            }
            let mut order: Vec<usize> = (0..scores.len()).collect();
            order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a])); // stable
            let tp: Vec<bool> = order.iter().map(|&i| matched[i]).collect();
            let (prec, rec) = precision_recall(&tp, npig);
            let env = envelope(&prec);
            let ap: f64 = (0..REC_THRS)
                .map(|i| {
                    // numpy.linspace(0, 1, 101): i · 0.01, the last exactly 1 (not i / 100:
                    // the two differ in the last bit, which decides ties with a recall).
                    let t = if i == REC_THRS - 1 { 1.0 } else { i as f64 * (1.0 / (REC_THRS - 1) as f64) };
                    // np.searchsorted(rc, t, side='left')
                    let k = rec.partition_point(|&r| r < t);
                    if k < env.len() { env[k] } else { 0.0 }
                })
                .sum::<f64>()
                / REC_THRS as f64;
            Some(ap as f32)
        })
        .collect::<Vec<_>>();
    MapResult { map: mean_some(&per_class), per_class }
}

/// pycocotools' `evaluateImg` at IoU 0.5 for one image and class: for each
/// of `dets` (in descending score) `None` when unmatched, else whether the
/// object it matched is ignored (`difficult`). Regular objects come first
/// (a stable sort on the flag); each is matched once, ignored ones any
/// number of times, and once a regular object is matched no ignored one
/// can take the detection.
fn match_image(dets: &[&Detection], gts: &[&GroundTruth]) -> Vec<Option<bool>> {
    let mut g: Vec<&GroundTruth> = gts.to_vec();
    g.sort_by_key(|g| g.difficult);
    let mut used = vec![false; g.len()];
    dets.iter()
        .map(|det| {
            let mut best_iou = (VOC_IOU as f64).min(1.0 - 1e-10);
            let mut m: Option<usize> = None;
            for (gi, gt) in g.iter().enumerate() {
                if used[gi] && !gt.difficult {
                    continue;
                }
                if m.is_some_and(|m| !g[m].difficult) && gt.difficult {
                    break;
                }
                let iou = coco_iou(&det.bbox, &gt.bbox, gt.difficult);
                if iou < best_iou {
                    continue;
                }
                best_iou = iou;
                m = Some(gi);
            }
            m.map(|gi| {
                used[gi] = true;
                g[gi].difficult
            })
        })
        .collect()
}

/// pycocotools' box IoU (`maskUtils.iou`): for a crowd object the
/// intersection over the detection's area.
fn coco_iou(det: &BoxXyxy, gt: &BoxXyxy, crowd: bool) -> f64 {
    if !crowd {
        return det.iou(gt) as f64;
    }
    let a = det.area() as f64;
    if a > 0.0 { det.intersection(gt) as f64 / a } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{det, gt};
    use super::*;

    #[test]
    fn coco_recall_thresholds_are_numpy_linspace() {
        // 10 objects; 7 hits, a miss, a hit: recall 0.7 reached exactly.
        let gts: Vec<GroundTruth> =
            (0..10).map(|i| gt(1, 0, [i as f32 * 20.0, 0.0, i as f32 * 20.0 + 10.0, 10.0])).collect();
        let mut dets: Vec<Detection> =
            (0..7).map(|i| det(1, 0, 0.9 - 0.05 * i as f32, gts[i].bbox.to_array())).collect();
        dets.push(det(1, 0, 0.5, [500.0, 500.0, 510.0, 510.0]));
        dets.push(det(1, 0, 0.45, gts[7].bbox.to_array()));
        // pycocotools' 71st threshold is 70 · 0.01 = 0.7000000000000001 > 0.7 (not 70 / 100),
        // so it reads precision 8/9 there: AP = (70 + 11 · 8/9) / 101 = 0.789879, as pycocotools gives
        // (with i / 100 it would be 0.790979).
        let r = coco_ap50(&dets, &gts, 1);
        assert!((r.map - (70.0 + 11.0 * 8.0 / 9.0) / 101.0).abs() < 1e-6, "{r:?}");
    }

    #[test]
    fn crowds_match_by_the_detections_area_and_are_left_out() {
        let crowd = GroundTruth { difficult: true, ..gt(1, 0, [0.0, 0.0, 100.0, 100.0]) };
        let gts = vec![gt(1, 0, [200.0, 0.0, 210.0, 10.0]), crowd];
        // Two small boxes inside the crowd (IoU 0.01, but all of their area in it): both left out,
        // not false positives; then the regular object found: AP 1.
        let dets = vec![
            det(1, 0, 0.9, [10.0, 10.0, 20.0, 20.0]),
            det(1, 0, 0.8, [30.0, 30.0, 40.0, 40.0]),
            det(1, 0, 0.7, [200.0, 0.0, 210.0, 10.0]),
        ];
        assert_eq!(coco_ap50(&dets, &gts, 1).map, 1.0);
        // 60 % outside the crowd: unmatched, a false positive before the hit (precision 1/2 at recall 1).
        let half = vec![det(1, 0, 0.9, [96.0, 10.0, 106.0, 20.0]), dets[2].clone()];
        assert!((coco_ap50(&half, &gts, 1).map - 0.5).abs() < 1e-6);
        // A regular object is preferred: a box on both is its true positive, not left out.
        let overlap = [gt(1, 0, [10.0, 10.0, 20.0, 20.0]), gts[1].clone()];
        let m = match_image(&[&dets[0]], &overlap.iter().rev().collect::<Vec<_>>());
        assert_eq!(m, [Some(false)]);
    }
}
