//! The paper's alternative classifier: linear SVMs on the recognition
//! head's region features plus two depth primitives, Platt-scaled so that
//! scores rank across images.
//!
//! - Input per region: the 1024 fc features, L2-normalised (a CNN feature's
//!   scale varies with the image; the SVM's `C` is then meaningful across
//!   data sets), the box's metric area (m²) and size (its longer side, m)
//!   when projected to 3-D at the median depth of its central 5 × 5 pixels
//!   (0 when that window has no depth), and a bias feature of value
//!   `bias_scale`.
//! - One-vs-rest L2-regularised hinge-loss SVMs solved by dual coordinate
//!   descent (Hsieh et al., ICML 2008 — the method of LIBLINEAR; written
//!   here in ~40 lines rather than binding LIBLINEAR's C code).
//! - Platt scaling (Platt 1999, with the Newton method of Lin, Lin & Weng
//!   2007) maps each decision value to a probability.
//! - **Plain**: one SVM per class against all other classes and
//!   background. **Tailor** ("trained just in time"): per container, one SVM
//!   per object known to be inside against only the other objects inside
//!   and background — the negatives it must tell apart at test time
//!   ([`SvmClassifier::tailored`], cached by the object set).
//!
//! Released defaults: `C` 121.43, bias scale 9.53, positive min IoU 0.3426.

use std::collections::{BTreeMap, BTreeSet};

use rand::seq::SliceRandom;
use rand::{SeedableRng, rngs::StdRng};
use rgbd_fusion::{CameraIntrinsics, DepthImage};
use serde::{Deserialize, Serialize};

use crate::boxes::BoxXyxy;
use crate::error::DetectError;

/// SVM training options (the released defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SvmParams {
    /// Hinge-loss weight `C` (121.43).
    pub c: f64,
    /// Value of the constant bias feature (9.53).
    pub bias_scale: f32,
    /// A region with IoU ≥ this to a ground truth is a positive of its class (0.3426).
    pub positive_min_iou: f32,
    /// Background regions kept per training image at most.
    pub negatives_per_image: usize,
    /// Positive regions kept per object and image at most (besides its ground-truth box).
    pub positives_per_object: usize,
    /// Dual coordinate descent passes at most.
    pub max_passes: usize,
    /// Stop when the projected-gradient spread falls below this (LIBLINEAR: 0.1).
    pub tolerance: f64,
    /// Seed of the pass order and the negative sampling.
    pub seed: u64,
}

impl Default for SvmParams {
    fn default() -> Self {
        Self {
            c: 121.43,
            bias_scale: 9.53,
            positive_min_iou: 0.3426,
            negatives_per_image: 32,
            positives_per_object: 8,
            max_passes: 100,
            tolerance: 0.1,
            seed: 1,
        }
    }
}

/// Metric area (m²) and size (longer side, m) of `bbox` (image pixels) at
/// the median depth of its central 5 × 5 pixels; `(0, 0)` without depth there.
pub fn depth_primitives(bbox: &BoxXyxy, depth: &DepthImage, cam: &CameraIntrinsics) -> [f32; 2] {
    let (cx, cy) = bbox.center();
    let mut z: Vec<f32> = Vec::with_capacity(25);
    for dy in -2..=2 {
        for dx in -2..=2 {
            let (x, y) = ((cx + 0.5).floor() as i64 + dx, (cy + 0.5).floor() as i64 + dy);
            if x >= 0
                && y >= 0
                && let Some(d) = depth.get(x as u32, y as u32)
                && d > 0.0
            {
                z.push(d);
            }
        }
    }
    if z.is_empty() {
        return [0.0, 0.0];
    }
    z.sort_by(f32::total_cmp);
    let z = z[z.len() / 2] as f64;
    let w = bbox.width() as f64 * z / cam.fx();
    let h = bbox.height() as f64 * z / cam.fy();
    [(w * h) as f32, w.max(h) as f32]
}

/// One labelled region for SVM training: its SVM input (without the
/// bias) and its class (`None` = background).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionSample {
    /// `[normalised features…, area_m2, size_m]`.
    pub x: Vec<f32>,
    /// Class id, or `None` for background.
    pub class: Option<usize>,
}

/// The SVM input of a region: L2-normalised features and the depth primitives.
pub fn region_input(features: &[f32], primitives: [f32; 2]) -> Vec<f32> {
    let n = features.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
    features.iter().map(|v| v / n).chain(primitives).collect()
}

/// For each region, the index of the object in `gt` (`(class, box)`, same
/// pixels as `boxes`) it overlaps best, if by IoU ≥ `positive_min_iou`
/// (a positive of that object's class); `None`: background.
pub fn region_owners(boxes: &[BoxXyxy], gt: &[(usize, BoxXyxy)], positive_min_iou: f32) -> Vec<Option<usize>> {
    boxes
        .iter()
        .map(|b| {
            gt.iter()
                .enumerate()
                .map(|(j, (_, g))| (j, b.iou(g)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .filter(|&(_, iou)| iou >= positive_min_iou)
                .map(|(j, _)| j)
        })
        .collect()
}

/// A binary linear SVM with its Platt sigmoid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearSvm {
    /// Weights, the last one for the bias feature.
    pub w: Vec<f32>,
    /// Platt's `A` in `p = 1 / (1 + exp(A·f + B))`.
    pub platt_a: f64,
    /// Platt's `B`.
    pub platt_b: f64,
}

impl LinearSvm {
    /// Decision value of `x` (without the bias feature).
    pub fn decision(&self, x: &[f32], bias_scale: f32) -> f64 {
        let d = self.w.len() - 1;
        x.iter().zip(&self.w[..d]).map(|(a, b)| (*a * *b) as f64).sum::<f64>() + (self.w[d] * bias_scale) as f64
    }

    /// Platt probability of `x`.
    pub fn probability(&self, x: &[f32], bias_scale: f32) -> f32 {
        let f = self.platt_a * self.decision(x, bias_scale) + self.platt_b;
        // Numerically stable 1 / (1 + e^f).
        (if f >= 0.0 { (-f).exp() / (1.0 + (-f).exp()) } else { 1.0 / (1.0 + f.exp()) }) as f32
    }

    /// Trains on `samples` (positives where `positive(i)`), then fits Platt's sigmoid.
    fn train(samples: &[&[f32]], positive: &[bool], p: &SvmParams) -> Self {
        let n = samples.len();
        let d = samples.first().map_or(0, |s| s.len());
        let y: Vec<f64> = positive.iter().map(|&b| if b { 1.0 } else { -1.0 }).collect();
        let bias = p.bias_scale as f64;
        let mut w = vec![0f64; d + 1];
        let mut alpha = vec![0f64; n];
        let qii: Vec<f64> =
            samples.iter().map(|s| s.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() + bias * bias).collect();
        let mut order: Vec<usize> = (0..n).collect();
        let mut rng = StdRng::seed_from_u64(p.seed);
        let dot = |w: &[f64], i: usize| samples[i].iter().zip(w).map(|(a, b)| *a as f64 * b).sum::<f64>() + w[d] * bias;
        for _ in 0..p.max_passes {
            order.shuffle(&mut rng);
            let (mut pg_max, mut pg_min) = (f64::NEG_INFINITY, f64::INFINITY);
            for &i in &order {
                let g = y[i] * dot(&w, i) - 1.0;
                let pg = if alpha[i] <= 0.0 {
                    g.min(0.0)
                } else if alpha[i] >= p.c {
                    g.max(0.0)
                } else {
                    g
                };
                pg_max = pg_max.max(pg);
                pg_min = pg_min.min(pg);
                if pg.abs() > 1e-12 && qii[i] > 0.0 {
                    let old = alpha[i];
                    alpha[i] = (old - g / qii[i]).clamp(0.0, p.c);
                    let step = (alpha[i] - old) * y[i];
                    for (wk, xk) in w.iter_mut().zip(samples[i]) {
                        *wk += step * *xk as f64;
                    }
                    w[d] += step * bias;
                }
            }
            if pg_max - pg_min < p.tolerance {
                break;
            }
        }
        let decisions: Vec<f64> = (0..n).map(|i| dot(&w, i)).collect();
        let (platt_a, platt_b) = platt(&decisions, positive);
        Self { w: w.into_iter().map(|v| v as f32).collect(), platt_a, platt_b }
    }
}

/// Platt's sigmoid fit with the Newton method and backtracking of Lin, Lin
/// & Weng (2007), with Platt's smoothed targets.
fn platt(f: &[f64], positive: &[bool]) -> (f64, f64) {
    let prior1 = positive.iter().filter(|&&p| p).count() as f64;
    let prior0 = positive.len() as f64 - prior1;
    let (hi, lo) = ((prior1 + 1.0) / (prior1 + 2.0), 1.0 / (prior0 + 2.0));
    let t: Vec<f64> = positive.iter().map(|&p| if p { hi } else { lo }).collect();
    let (mut a, mut b) = (0.0, ((prior0 + 1.0) / (prior1 + 1.0)).ln());
    let objective = |a: f64, b: f64| -> f64 {
        f.iter()
            .zip(&t)
            .map(|(fi, ti)| {
                let z = fi * a + b;
                if z >= 0.0 { ti * z + (1.0 + (-z).exp()).ln() } else { (ti - 1.0) * z + (1.0 + z.exp()).ln() }
            })
            .sum()
    };
    let mut fval = objective(a, b);
    for _ in 0..100 {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (1e-12, 1e-12, 0.0, 0.0, 0.0);
        for (fi, ti) in f.iter().zip(&t) {
            let z = fi * a + b;
            let (p, q) = if z >= 0.0 {
                ((-z).exp() / (1.0 + (-z).exp()), 1.0 / (1.0 + (-z).exp()))
            } else {
                (1.0 / (1.0 + z.exp()), z.exp() / (1.0 + z.exp()))
            };
            let d2 = p * q;
            h11 += fi * fi * d2;
            h22 += d2;
            h21 += fi * d2;
            let d1 = ti - p;
            g1 += fi * d1;
            g2 += d1;
        }
        if g1.abs() < 1e-5 && g2.abs() < 1e-5 {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let (da, db) = (-(h22 * g1 - h21 * g2) / det, -(-h21 * g1 + h11 * g2) / det);
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= 1e-10 {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = objective(na, nb);
            if nf < fval + 1e-4 * step * gd {
                (a, b, fval) = (na, nb, nf);
                break;
            }
            step /= 2.0;
        }
        if step < 1e-10 {
            break;
        }
    }
    (a, b)
}

/// Per-class SVMs over a set of classes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SvmClassifier {
    /// Classes overall (the distribution's width).
    pub classes: usize,
    /// `(class id, its SVM)`.
    pub svms: Vec<(usize, LinearSvm)>,
    /// Training options.
    pub params: SvmParams,
}

impl SvmClassifier {
    /// Plain one-vs-rest SVMs for every class with positives in `samples`.
    ///
    /// # Errors
    /// [`DetectError::NoTrainingData`] without any positive sample.
    pub fn train(samples: &[RegionSample], classes: usize, params: &SvmParams) -> Result<Self, DetectError> {
        let present: BTreeSet<usize> = samples.iter().filter_map(|s| s.class).filter(|&c| c < classes).collect();
        Self::train_on(samples, classes, &present, params)
    }

    /// Tailored SVMs for a container holding `known`: each against only
    /// the other known classes and background. An empty container (`known`
    /// empty) gets no SVMs: every region scores as background.
    ///
    /// # Errors
    /// [`DetectError::NoTrainingData`] when `known` is not empty and none of
    /// its classes has a positive.
    pub fn tailored(
        samples: &[RegionSample],
        classes: usize,
        known: &BTreeSet<usize>,
        params: &SvmParams,
    ) -> Result<Self, DetectError> {
        if known.is_empty() {
            return Ok(Self { classes, svms: Vec::new(), params: *params });
        }
        let subset: Vec<RegionSample> =
            samples.iter().filter(|s| s.class.is_none_or(|c| known.contains(&c))).cloned().collect();
        Self::train_on(&subset, classes, known, params)
    }

    fn train_on(
        samples: &[RegionSample],
        classes: usize,
        targets: &BTreeSet<usize>,
        params: &SvmParams,
    ) -> Result<Self, DetectError> {
        use rayon::prelude::*;
        let xs: Vec<&[f32]> = samples.iter().map(|s| s.x.as_slice()).collect();
        let with_positives: Vec<usize> =
            targets.iter().copied().filter(|&c| samples.iter().any(|s| s.class == Some(c))).collect();
        let svms: Vec<(usize, LinearSvm)> = with_positives
            .into_par_iter()
            .map(|c| {
                let pos: Vec<bool> = samples.iter().map(|s| s.class == Some(c)).collect();
                (c, LinearSvm::train(&xs, &pos, params))
            })
            .collect();
        if svms.is_empty() {
            return Err(DetectError::NoTrainingData("no positive region for any SVM class".into()));
        }
        Ok(Self { classes, svms, params: *params })
    }

    /// `[r, classes + 1]` scores for region inputs `xs` (background first):
    /// each class's Platt probability, background `1 − max`; classes
    /// without an SVM score 0.
    pub fn score(&self, xs: &[Vec<f32>]) -> Vec<f32> {
        let mut out = vec![0f32; xs.len() * (self.classes + 1)];
        for (i, x) in xs.iter().enumerate() {
            let row = &mut out[i * (self.classes + 1)..(i + 1) * (self.classes + 1)];
            for (c, svm) in &self.svms {
                row[c + 1] = svm.probability(x, self.params.bias_scale);
            }
            let m = row[1..].iter().copied().fold(0f32, f32::max);
            row[0] = 1.0 - m;
        }
        out
    }
}

/// Tailored classifiers cached by the container's object set.
#[derive(Debug, Default)]
pub struct TailorCache {
    cache: BTreeMap<Vec<usize>, SvmClassifier>,
}

impl TailorCache {
    /// The tailored classifier for `known`, trained on first use.
    ///
    /// # Errors
    /// As [`SvmClassifier::tailored`].
    pub fn get(
        &mut self,
        samples: &[RegionSample],
        classes: usize,
        known: &BTreeSet<usize>,
        params: &SvmParams,
    ) -> Result<&SvmClassifier, DetectError> {
        let key: Vec<usize> = known.iter().copied().collect();
        if !self.cache.contains_key(&key) {
            let c = SvmClassifier::tailored(samples, classes, known, params)?;
            self.cache.insert(key.clone(), c);
        }
        Ok(&self.cache[&key])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_two_gaussian_blobs_and_calibrates() {
        let mut rng = StdRng::seed_from_u64(3);
        use rand::RngExt;
        let mut samples = Vec::new();
        for i in 0..400 {
            let c = i % 2;
            let centre = if c == 0 { [1.0f32, 0.0] } else { [-1.0, 0.5] };
            let x = vec![centre[0] + rng.random_range(-0.6..0.6), centre[1] + rng.random_range(-0.6..0.6)];
            samples.push(RegionSample { x, class: (c == 0).then_some(0) });
        }
        let p = SvmParams { c: 1.0, bias_scale: 1.0, ..SvmParams::default() };
        let svm = SvmClassifier::train(&samples, 1, &p).unwrap();
        let scores = svm.score(&[vec![1.0, 0.0], vec![-1.0, 0.5], vec![0.0, 0.25]]);
        assert!(scores[1] > 0.95, "{scores:?}");
        assert!(scores[3] < 0.05, "{scores:?}");
        // Half-way between the blobs: uncertain.
        assert!((scores[5] - 0.5).abs() < 0.35, "{scores:?}");
        assert!((scores[0] + scores[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn tailored_to_an_empty_container_scores_everything_as_background() {
        let samples =
            vec![RegionSample { x: vec![1.0, 0.0], class: Some(0) }, RegionSample { x: vec![-1.0, 0.0], class: None }];
        let p = SvmParams::default();
        let empty = SvmClassifier::tailored(&samples, 2, &BTreeSet::new(), &p).unwrap();
        assert!(empty.svms.is_empty());
        assert_eq!(empty.score(&[vec![1.0, 0.0]]), vec![1.0, 0.0, 0.0]);
        // A container of a class without any positive is still an error.
        assert!(matches!(
            SvmClassifier::tailored(&samples, 2, &BTreeSet::from([1]), &p),
            Err(DetectError::NoTrainingData(_))
        ));
        // One with a trained class gets exactly that class's SVM.
        let one = SvmClassifier::tailored(&samples, 2, &BTreeSet::from([0]), &p).unwrap();
        assert_eq!(one.svms.iter().map(|(c, _)| *c).collect::<Vec<_>>(), vec![0]);
    }

    #[test]
    fn platt_fits_a_known_sigmoid() {
        // Labels drawn as p = 1 / (1 + exp(−2f)) on a grid: A ≈ −2, B ≈ 0.
        let mut f = Vec::new();
        let mut y = Vec::new();
        for i in 0..500 {
            let v = (i as f64 / 499.0) * 6.0 - 3.0;
            let p = 1.0 / (1.0 + (-2.0 * v).exp());
            // Deterministic "sampling": the fraction of positives follows p.
            for k in 0..100 {
                f.push(v);
                y.push((k as f64 + 0.5) / 100.0 < p);
            }
        }
        let (a, b) = platt(&f, &y);
        assert!((a + 2.0).abs() < 0.05 && b.abs() < 0.02, "A {a}, B {b}");
    }

    #[test]
    fn depth_primitives_of_a_known_box() {
        let cam = CameraIntrinsics::new(500.0, 500.0, 50.0, 50.0, 100, 100).unwrap();
        let depth = DepthImage::from_fn(100, 100, |_, _| 1.0);
        // 50 × 20 px at 1 m and f = 500: 0.1 m × 0.04 m.
        let p = depth_primitives(&BoxXyxy::new(10.0, 10.0, 60.0, 30.0), &depth, &cam);
        assert!((p[0] - 0.004).abs() < 1e-6 && (p[1] - 0.1).abs() < 1e-6, "{p:?}");
        assert_eq!(
            depth_primitives(&BoxXyxy::new(10.0, 10.0, 60.0, 30.0), &DepthImage::zeros(100, 100), &cam),
            [0.0, 0.0]
        );
    }
}
