//! Pixel-level segmentation metrics, usable without the network: a user
//! scoring another segmenter's class maps needs only this module.
//!
//! Two readings are kept side by side:
//! - **released** (the evaluation code released with the paper): per frame
//!   and class `P = TP / |predicted|` (0 when nothing is predicted) and
//!   `R = TP / |ground truth|`; frames whose ground truth lacks the class
//!   are skipped for that class; per class the mean P and mean R over its
//!   frames, and `F1 = 2 P R / (P + R)` from those means; the headline is
//!   the mean of that F1 over the classes present in the ground truth.
//! - **data set level**: TP, FP, FN summed over all frames, then per class
//!   P, R, F1 and IoU = TP / (TP + FP + FN), and their means over the same
//!   classes.
//!
//! Class 0 is background: it is left out of every mean, and scored on its
//! own in [`PixelMetrics::background`] (the same two readings), for a
//! report that asks for the background's F1 beside the objects'.
//!
//! ```
//! use rgbd_fusion::ClassMap;
//! use seg_net::metrics::PixelEvaluator;
//!
//! let gt = ClassMap::new(4, 1, vec![1, 1, 0, 0])?;
//! let pred = ClassMap::new(4, 1, vec![1, 0, 0, 1])?;
//! let mut eval = PixelEvaluator::default();
//! eval.add(&pred, &gt)?;
//! let m = eval.finish();
//! let c = &m.per_class[&1];
//! assert_eq!((c.precision, c.recall), (0.5, 0.5));
//! assert!((c.iou - 1.0 / 3.0).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeMap;

use rgbd_fusion::ClassMap;
use serde::{Deserialize, Serialize};

use crate::error::SegError;

/// Scores of one class.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClassPixelScore {
    /// Released reading: mean per-frame precision.
    pub precision: f64,
    /// Released reading: mean per-frame recall.
    pub recall: f64,
    /// Released reading: F1 of the mean precision and recall.
    pub f1: f64,
    /// Frames whose ground truth holds the class.
    pub frames: usize,
    /// Data-set level precision.
    pub dataset_precision: f64,
    /// Data-set level recall.
    pub dataset_recall: f64,
    /// Data-set level F1.
    pub dataset_f1: f64,
    /// Data-set level IoU.
    pub iou: f64,
}

/// Scores over a set of frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PixelMetrics {
    /// Per class present in the ground truth (1-based class value).
    pub per_class: BTreeMap<u16, ClassPixelScore>,
    /// Mean released F1 over those classes (the paper's pixel F1).
    pub mean_f1: f64,
    /// Mean data-set level F1.
    pub mean_dataset_f1: f64,
    /// Mean IoU.
    pub mean_iou: f64,
    /// Frames added.
    pub frames: usize,
    /// Class 0 (background) in both readings; in no mean. `None` when no
    /// frame's ground truth has background.
    #[serde(default)]
    pub background: Option<ClassPixelScore>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Accum {
    precision_sum: f64,
    recall_sum: f64,
    frames: usize,
    tp: u64,
    fp: u64,
    fn_: u64,
}

impl Accum {
    /// One frame's counts of a class: right, predicted, in the ground truth.
    fn add(&mut self, tp: u64, pred: u64, gt: u64) {
        self.tp += tp;
        self.fp += pred - tp;
        self.fn_ += gt - tp;
        if gt > 0 {
            self.precision_sum += ratio(tp as f64, pred as f64);
            self.recall_sum += tp as f64 / gt as f64;
            self.frames += 1;
        }
    }

    /// Both readings; `None` when no frame's ground truth held the class.
    fn score(&self) -> Option<ClassPixelScore> {
        if self.frames == 0 {
            return None;
        }
        let precision = self.precision_sum / self.frames as f64;
        let recall = self.recall_sum / self.frames as f64;
        let dp = ratio(self.tp as f64, (self.tp + self.fp) as f64);
        let dr = ratio(self.tp as f64, (self.tp + self.fn_) as f64);
        Some(ClassPixelScore {
            precision,
            recall,
            f1: f1(precision, recall),
            frames: self.frames,
            dataset_precision: dp,
            dataset_recall: dr,
            dataset_f1: f1(dp, dr),
            iou: ratio(self.tp as f64, (self.tp + self.fp + self.fn_) as f64),
        })
    }
}

/// Accumulates frames, then [`PixelEvaluator::finish`]es.
#[derive(Debug, Clone, Default)]
pub struct PixelEvaluator {
    per_class: BTreeMap<u16, Accum>,
    background: Accum,
    frames: usize,
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

fn f1(p: f64, r: f64) -> f64 {
    ratio(2.0 * p * r, p + r)
}

impl PixelEvaluator {
    /// Adds one frame's prediction and ground truth.
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] when the two maps differ in size.
    pub fn add(&mut self, predicted: &ClassMap, truth: &ClassMap) -> Result<(), SegError> {
        if (predicted.width(), predicted.height()) != (truth.width(), truth.height()) {
            return Err(SegError::InvalidInput(format!(
                "prediction is {}×{}, ground truth {}×{}",
                predicted.width(),
                predicted.height(),
                truth.width(),
                truth.height()
            )));
        }
        let n = predicted.max_class().max(truth.max_class()) as usize + 1;
        // [class] → (tp, |pred|, |gt|)
        let mut counts = vec![(0u64, 0u64, 0u64); n];
        for (&p, &t) in predicted.as_slice().iter().zip(truth.as_slice()) {
            counts[p as usize].1 += 1;
            counts[t as usize].2 += 1;
            if p == t {
                counts[p as usize].0 += 1;
            }
        }
        let (tp, pred, gt) = counts[0];
        self.background.add(tp, pred, gt);
        for (k, &(tp, pred, gt)) in counts.iter().enumerate().skip(1) {
            if pred == 0 && gt == 0 {
                continue;
            }
            self.per_class.entry(k as u16).or_default().add(tp, pred, gt);
        }
        self.frames += 1;
        Ok(())
    }

    /// The scores of the frames added (classes never in the ground truth are
    /// left out; their false positives still lower the other classes' recall
    /// nowhere, as in the released code).
    pub fn finish(&self) -> PixelMetrics {
        let per_class: BTreeMap<u16, ClassPixelScore> =
            self.per_class.iter().filter_map(|(&k, a)| Some((k, a.score()?))).collect();
        let mean = |f: fn(&ClassPixelScore) -> f64| {
            if per_class.is_empty() { 0.0 } else { per_class.values().map(f).sum::<f64>() / per_class.len() as f64 }
        };
        PixelMetrics {
            mean_f1: mean(|c| c.f1),
            mean_dataset_f1: mean(|c| c.dataset_f1),
            mean_iou: mean(|c| c.iou),
            per_class,
            frames: self.frames,
            background: self.background.score(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: u32, v: &[u16]) -> ClassMap {
        ClassMap::new(w, v.len() as u32 / w, v.to_vec()).unwrap()
    }

    #[test]
    fn released_reading_averages_per_frame_then_takes_f1() {
        let mut e = PixelEvaluator::default();
        // Frame 1: class 1 gt 4 px, predicted 2 px both right → P 1, R 0.5.
        e.add(&map(4, &[1, 1, 0, 0, 0, 0, 0, 0]), &map(4, &[1, 1, 1, 1, 0, 0, 0, 0])).unwrap();
        // Frame 2: class 1 gt 2 px, nothing predicted → P 0, R 0.
        e.add(&map(4, &[0, 0, 0, 0, 0, 0, 0, 0]), &map(4, &[1, 1, 0, 0, 0, 0, 0, 0])).unwrap();
        // Frame 3: class 1 absent from gt but predicted: skipped for the released
        // reading, a false positive at data-set level.
        e.add(&map(4, &[0, 0, 0, 1, 0, 0, 0, 0]), &map(4, &[0, 0, 0, 0, 0, 0, 0, 0])).unwrap();
        let m = e.finish();
        let c = m.per_class[&1];
        assert_eq!(c.frames, 2);
        assert_eq!((c.precision, c.recall), (0.5, 0.25));
        assert!((c.f1 - 2.0 * 0.5 * 0.25 / 0.75).abs() < 1e-12);
        // Data set: tp 2, fp 1, fn 4.
        assert!((c.dataset_precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((c.dataset_recall - 2.0 / 6.0).abs() < 1e-12);
        assert!((c.iou - 2.0 / 7.0).abs() < 1e-12);
        assert_eq!(m.frames, 3);
    }

    #[test]
    fn classes_absent_from_ground_truth_are_not_scored_and_background_never() {
        let mut e = PixelEvaluator::default();
        e.add(&map(3, &[2, 1, 0]), &map(3, &[1, 1, 0])).unwrap();
        let m = e.finish();
        assert_eq!(m.per_class.keys().copied().collect::<Vec<_>>(), vec![1]);
        assert_eq!(m.per_class[&1].precision, 1.0);
        assert_eq!(m.per_class[&1].recall, 0.5);
        assert!((m.mean_f1 - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn background_is_scored_apart_in_both_readings_and_in_no_mean() {
        let mut e = PixelEvaluator::default();
        // Frame 1: background gt 3 px, predicted 2 px both right → P 1, R 2/3.
        e.add(&map(4, &[0, 0, 1, 1]), &map(4, &[0, 0, 0, 1])).unwrap();
        // Frame 2: no background in the gt (skipped by the released reading),
        // 1 px predicted as background: a false positive at data-set level.
        e.add(&map(2, &[0, 1]), &map(2, &[1, 1])).unwrap();
        let m = e.finish();
        let b = m.background.unwrap();
        assert_eq!(b.frames, 1);
        assert_eq!(b.precision, 1.0);
        assert!((b.recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((b.f1 - 0.8).abs() < 1e-12);
        // Data set: tp 2, fp 1, fn 1.
        assert!((b.dataset_precision - 2.0 / 3.0).abs() < 1e-12 && (b.dataset_recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((b.iou - 0.5).abs() < 1e-12);
        // The means are the objects' alone: class 1 (frame 1 P 1/2 R 1, frame 2 P 1 R 1/2).
        assert_eq!(m.per_class.keys().copied().collect::<Vec<_>>(), vec![1]);
        assert!((m.mean_f1 - m.per_class[&1].f1).abs() < 1e-12 && (m.mean_f1 - 0.75).abs() < 1e-12);
        // All object: no background score.
        let mut o = PixelEvaluator::default();
        o.add(&map(2, &[1, 1]), &map(2, &[1, 1])).unwrap();
        assert_eq!(o.finish().background, None);
    }

    #[test]
    fn perfect_prediction_scores_one_and_size_mismatch_is_an_error() {
        let gt = map(2, &[1, 2, 0, 2]);
        let mut e = PixelEvaluator::default();
        e.add(&gt, &gt).unwrap();
        let m = e.finish();
        assert_eq!((m.mean_f1, m.mean_dataset_f1, m.mean_iou), (1.0, 1.0, 1.0));
        assert!(matches!(e.add(&map(3, &[0, 0, 0]), &gt), Err(SegError::InvalidInput(_))));
    }
}
