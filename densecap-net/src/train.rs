//! Training the RPN and the recognition head on cached backbone features.
//!
//! The backbone is frozen, so its stride-16 output is computed once per
//! frame and per flip ([`FeatureCache`]); an epoch then costs only the heads
//! (≈ 0.1–0.3 s per image on two cores at 720 px instead of seconds).
//!
//! Per image and step (one image per batch, as DenseCap):
//! - **RPN**: anchors with IoU > 0.7 to a ground-truth box (and each
//!   box's best anchor, or with [`TrainConfig::rpn_tied_positives`] every
//!   anchor tied with it) are positive, below 0.3 negative; 256 are sampled,
//!   at most half positive. Losses: logistic objectness (weight 0.1, "mid
//!   objectness") and smooth-L1 box regression on the positives (0.05).
//! - **Recognition**: the RPN's current proposals (NMS 0.7, best 300) plus
//!   the ground-truth boxes; IoU ≥ 0.5 to a ground truth takes its class,
//!   else background; `head_samples` are sampled with at most
//!   `head_positive_fraction` positives. Losses: softmax cross-entropy over
//!   the classes and background (1), smooth-L1 refinement on the positives
//!   (0.1, "end box-reg"), logistic end objectness (0.1).
//! - Box-regression weight decay 5e-5 (L2 on both box layers).
//! - Adam (β 0.9 / 0.999, ε 1e-8) with [`crate::schedule::LrSchedule`].
//!
//! Deviation from DenseCap, stated: DenseCap feeds the recognition network
//! the RPN's own sampled boxes and back-propagates through the sampler into
//! the box coordinates; here the head trains on detached proposals plus
//! the ground truth (Faster R-CNN's approximate joint training), so the
//! head sees positives from the first step, and the distribution it is
//! trained on is the one it sees at test time. [`crate::roi::RoiSampler`]
//! is differentiable in the boxes all the same.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

use crate::boxes::BoxXyxy;
use crate::detector::{DenseCap, rank_proposals};
use crate::error::DetectError;
use crate::features::Features;
use crate::roi::to_host;

mod options;
pub use options::{LossWeights, TrainConfig};

/// One training image: its id and its objects (class, box in image pixels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainTarget {
    /// Image id.
    pub image_id: u64,
    /// `(class id, box)` in the original image's pixels.
    pub objects: Vec<(usize, BoxXyxy)>,
}

/// Backbone features of one image kept on the host (shared, not copied,
/// by clones: a [`FeatureCache::subset`] costs no feature memory).
#[derive(Debug, Clone)]
pub struct CachedFeatures {
    data: Arc<[f32]>,
    dims: [usize; 4],
    fine: Option<(Arc<[f32]>, [usize; 4])>,
    input_size: (usize, usize),
    image_size: (u32, u32),
    flipped: bool,
}

impl CachedFeatures {
    /// Copies `f` to the host.
    ///
    /// # Errors
    /// Tensor read-back failures.
    pub fn new(f: &Features) -> Result<Self, DetectError> {
        Ok(Self {
            data: to_host(&f.tensor)?.into(),
            dims: f.tensor.dims(),
            fine: f.fine.as_ref().map(|t| Ok::<_, DetectError>((to_host(t)?.into(), t.dims()))).transpose()?,
            input_size: f.input_size,
            image_size: f.image_size,
            flipped: f.flipped,
        })
    }

    /// Back on `device`.
    pub fn to_features(&self, device: &Device) -> Features {
        let on_device = |data: &[f32], dims| Tensor::from_data(TensorData::new(data.to_vec(), dims), device);
        Features {
            tensor: on_device(&self.data, self.dims),
            fine: self.fine.as_ref().map(|(data, dims)| on_device(data, *dims)),
            input_size: self.input_size,
            image_size: self.image_size,
            flipped: self.flipped,
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.data.len() + self.fine.as_ref().map_or(0, |f| f.0.len())) * 4
    }

    /// Whether these are the mirrored image's features.
    pub fn is_flipped(&self) -> bool {
        self.flipped
    }
}

/// Cached features of a training set: per image its target and one
/// (unflipped) or two (with the mirrored) feature maps.
#[derive(Debug, Clone, Default)]
pub struct FeatureCache {
    /// `(target, features)` per image.
    pub items: Vec<(TrainTarget, Vec<CachedFeatures>)>,
}

impl FeatureCache {
    /// Adds one image.
    pub fn push(&mut self, target: TrainTarget, features: Vec<CachedFeatures>) {
        self.items.push((target, features));
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.items.iter().flat_map(|(_, f)| f).map(CachedFeatures::bytes).sum()
    }

    /// A cache of images `images` (indices into [`FeatureCache::items`], in
    /// that order), so several models can be trained on parts of one cache
    /// (cross-validation) without running the backbone again; the feature
    /// maps are shared with `self`, not copied.
    ///
    /// # Errors
    /// [`DetectError::InvalidInput`] for an index past the end.
    pub fn subset(&self, images: &[usize]) -> Result<Self, DetectError> {
        let items = images
            .iter()
            .map(|&i| {
                self.items.get(i).cloned().ok_or_else(|| {
                    DetectError::InvalidInput(format!("image {i} of a cache of {} images", self.items.len()))
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { items })
    }
}

/// Progress of a training run, reported after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainProgress {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Step within the epoch (1-based).
    pub step: usize,
    /// Steps per epoch.
    pub steps: usize,
    /// Total loss of this step.
    pub loss: f32,
    /// Learning rate of this step.
    pub lr: f64,
}

/// What a training run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Epochs run now (after any resumed ones).
    pub epochs_run: usize,
    /// First epoch run now (> 0 after a resume).
    pub first_epoch: usize,
    /// Mean loss per epoch run.
    pub epoch_loss: Vec<f32>,
    /// Wall time per epoch, seconds.
    pub epoch_seconds: Vec<f64>,
}

/// Checkpoint state next to the model files.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct CheckpointState {
    epochs_done: usize,
    train: TrainConfig,
}

const STATE_FILE: &str = "train_state.json";
const OPTIMIZER_FILE: &str = "optimizer.bpk";

/// Trains `model` (its heads must live on an autodiff device, e.g.
/// `Device::default().autodiff()`) on `cache`.
///
/// With `checkpoint`, the model, the optimizer state and the epoch count
/// are written there after every epoch, and a run finding a checkpoint
/// written with the same options (the epoch count aside, so a run can be
/// extended) resumes after its last epoch.
///
/// A run is repeatable: each epoch reseeds the backend's random stream from
/// [`TrainConfig::seed`] and holds it
/// ([`cnn_backbones::layers::hold_random_stream`]) until its last step, so
/// trainings and seeded builds on other threads wait instead of moving it
/// (`progress` runs inside that hold).
///
/// # Errors
/// [`DetectError::InvalidConfig`] for options [`TrainConfig::validate`]
/// refuses; [`DetectError::NoTrainingData`] for a cache without objects,
/// features that do not fit the model, checkpoint I/O errors.
pub fn train(
    model: &mut DenseCap,
    cache: &FeatureCache,
    tc: &TrainConfig,
    checkpoint: Option<&Path>,
    mut progress: impl FnMut(&TrainProgress),
) -> Result<TrainReport, DetectError> {
    tc.validate()?;
    let objects: usize = cache.items.iter().map(|(t, _)| t.objects.len()).sum();
    if cache.items.is_empty() || objects == 0 {
        return Err(DetectError::NoTrainingData(format!("{} images with {objects} objects", cache.items.len())));
    }
    let device = model.heads.rpn.conv.weight.val().device();
    if !device.is_autodiff() {
        return Err(DetectError::InvalidInput("train needs the heads on an autodiff device".into()));
    }
    let mut optim = AdamConfig::new().with_beta_1(0.9).with_beta_2(0.999).with_epsilon(1e-8).init();
    let mut first_epoch = 0;
    if let Some(dir) = checkpoint
        && let Some(state) = read_state(dir)?
    {
        if (TrainConfig { epochs: tc.epochs, ..state.train.clone() }) != *tc {
            return Err(DetectError::ModelMismatch {
                path: dir.join(STATE_FILE),
                message: "the checkpoint was written with other training options".into(),
            });
        }
        let loaded = DenseCap::load(dir, Some(&model.config), &device)?;
        model.heads = loaded.heads;
        optim = optim
            .load(dir.join(OPTIMIZER_FILE))
            .map_err(|e| DetectError::ModelMismatch { path: dir.join(OPTIMIZER_FILE), message: e.to_string() })?;
        first_epoch = state.epochs_done;
    }
    let mut report = TrainReport { epochs_run: 0, first_epoch, epoch_loss: vec![], epoch_seconds: vec![] };
    let views = if tc.flips { 2 } else { 1 };
    for epoch in first_epoch..tc.epochs {
        let start = Instant::now();
        // Dropout draws from the backend's one random stream per process:
        // held over the epoch, another thread's training or seeded build
        // cannot move it between this seed and this epoch's draws.
        let stream = cnn_backbones::layers::hold_random_stream();
        let mut rng = StdRng::seed_from_u64(tc.seed.wrapping_mul(1_000_003).wrapping_add(epoch as u64));
        device.seed(rng.random());
        let mut order: Vec<(usize, usize)> =
            (0..cache.items.len()).flat_map(|i| (0..views.min(cache.items[i].1.len())).map(move |v| (i, v))).collect();
        order.shuffle(&mut rng);
        let steps = order.len();
        let mut sum = 0f64;
        for (k, &(i, v)) in order.iter().enumerate() {
            let lr = tc.lr.lr(epoch as f64 + k as f64 / steps as f64);
            let (target, feats) = &cache.items[i];
            let features = feats[v].to_features(&device);
            model.check_features(&features)?;
            let loss = image_loss(model, &features, target, tc, &mut rng)?;
            let value = to_host(&loss)?.first().copied().unwrap_or(f32::NAN);
            if !value.is_finite() {
                return Err(DetectError::InvalidInput(format!("loss became {value} at epoch {epoch}, step {k}")));
            }
            let grads = GradientsParams::from_grads(loss.backward(), &model.heads);
            model.heads = optim.step(lr, model.heads.clone(), grads);
            sum += value as f64;
            progress(&TrainProgress { epoch, step: k + 1, steps, loss: value, lr });
        }
        drop(stream);
        report.epochs_run += 1;
        report.epoch_loss.push((sum / steps.max(1) as f64) as f32);
        report.epoch_seconds.push(start.elapsed().as_secs_f64());
        if let Some(dir) = checkpoint {
            model.save(dir)?;
            optim
                .save(dir.join(OPTIMIZER_FILE))
                .map_err(|e| DetectError::Json { path: dir.join(OPTIMIZER_FILE), message: e.to_string() })?;
            write_state(dir, &CheckpointState { epochs_done: epoch + 1, train: tc.clone() })?;
        }
    }
    Ok(report)
}

fn read_state(dir: &Path) -> Result<Option<CheckpointState>, DetectError> {
    let p = dir.join(STATE_FILE);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| DetectError::io(&p, e))?;
    serde_json::from_str(&text).map(Some).map_err(|e| DetectError::Json { path: p, message: e.to_string() })
}

fn write_state(dir: &Path, s: &CheckpointState) -> Result<(), DetectError> {
    let p: PathBuf = dir.join(STATE_FILE);
    let json =
        serde_json::to_string_pretty(s).map_err(|e| DetectError::Json { path: p.clone(), message: e.to_string() })?;
    std::fs::write(&p, json).map_err(|e| DetectError::io(&p, e))
}

/// Index of the best ground truth and its IoU for every box.
fn best_match(boxes: &[BoxXyxy], gt: &[BoxXyxy]) -> Vec<(usize, f32)> {
    best_of(&iou_rows(gt, boxes), boxes.len())
}

/// `rows[g][b]`: the IoU of ground truth `g` and box `b`.
fn iou_rows(gt: &[BoxXyxy], boxes: &[BoxXyxy]) -> Vec<Vec<f32>> {
    gt.iter().map(|t| boxes.iter().map(|b| b.iou(t)).collect()).collect()
}

/// For each of `n` boxes, the first ground truth of highest IoU in `rows`
/// (as [`iou_rows`]) and that IoU; `(0, 0.0)` where none overlaps.
fn best_of(rows: &[Vec<f32>], n: usize) -> Vec<(usize, f32)> {
    (0..n)
        .map(|b| rows.iter().enumerate().map(|(g, r)| (g, r[b])).fold((0, 0.0), |a, x| if x.1 > a.1 { x } else { a }))
        .collect()
}

/// The RPN's anchor labels: each anchor's ground truth and IoU, the
/// positive anchors (IoU above `rpn_positive_iou`, and each ground truth's
/// best anchor, or all anchors tied with it), the negative ones.
fn rpn_labels(anchors: &[BoxXyxy], gt: &[BoxXyxy], tc: &TrainConfig) -> (Vec<(usize, f32)>, Vec<usize>, Vec<usize>) {
    let rows = iou_rows(gt, anchors);
    let mut matches = best_of(&rows, anchors.len());
    let mut forced = vec![false; anchors.len()];
    for (g, ious) in rows.iter().enumerate() {
        let Some(best) = (0..anchors.len()).max_by(|&a, &b| ious[a].total_cmp(&ious[b])) else { continue };
        let tied =
            |a: usize| a == best || (tc.rpn_tied_positives && ious[a] > 0.0 && ious[a] >= ious[best] * (1.0 - 1e-5));
        for a in (0..anchors.len()).filter(|&a| tied(a)) {
            forced[a] = true;
            matches[a] = (g, ious[a]);
        }
    }
    let pos = (0..anchors.len()).filter(|&a| forced[a] || matches[a].1 > tc.rpn_positive_iou).collect();
    let neg = (0..anchors.len()).filter(|&a| !forced[a] && matches[a].1 < tc.rpn_negative_iou).collect();
    (matches, pos, neg)
}

/// Up to `n` indices: at most `n · fraction` from `pos`, the rest from `neg`.
fn sample(
    mut pos: Vec<usize>,
    mut neg: Vec<usize>,
    n: usize,
    fraction: f32,
    rng: &mut StdRng,
) -> (Vec<usize>, Vec<usize>) {
    pos.shuffle(rng);
    neg.shuffle(rng);
    pos.truncate(((n as f32 * fraction) as usize).max(1).min(n));
    neg.truncate(n - pos.len());
    (pos, neg)
}

fn int_tensor(v: &[usize], device: &Device) -> Tensor<1, Int> {
    let d: Vec<i64> = v.iter().map(|&i| i as i64).collect();
    Tensor::from_data(TensorData::new(d, [v.len()]), device)
}

fn float_tensor<const D: usize>(v: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

/// Mean logistic loss of `logits` against 0/1 `targets`.
fn bce_with_logits(logits: Tensor<1>, targets: Tensor<1>) -> Tensor<1> {
    // max(x, 0) − x·z + ln(1 + e^−|x|)
    let softplus = logits.clone().abs().neg().exp().add_scalar(1.0).log();
    (logits.clone().clamp_min(0.0) - logits * targets + softplus).mean()
}

/// Smooth-L1 (β = 1) summed over coordinates, averaged over rows.
fn smooth_l1(pred: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    let rows = pred.dims()[0].max(1) as f32;
    let d = (pred - target).abs();
    let m = d.clone().clamp_max(1.0);
    (m.clone() * m.clone() * 0.5 + d - m).sum().div_scalar(rows)
}

/// The total loss of one image (module doc).
fn image_loss(
    model: &DenseCap,
    features: &Features,
    target: &TrainTarget,
    tc: &TrainConfig,
    rng: &mut StdRng,
) -> Result<Tensor<1>, DetectError> {
    let device = features.tensor.device();
    let (sx, sy) = features.scale_to_image();
    let iw = features.input_size.0 as u32;
    let gt: Vec<BoxXyxy> = target
        .objects
        .iter()
        .map(|(_, b)| {
            let b = b.scaled(1.0 / sx, 1.0 / sy);
            if features.flipped { b.flipped_x(iw) } else { b }
        })
        .collect();
    let gt_class: Vec<usize> = target.objects.iter().map(|(c, _)| *c).collect();
    let w = tc.weights;

    // --- RPN ---
    let trunk = model.trunk(features)?;
    let [_, _, fh, fw] = trunk.dims();
    let anchors = model.anchor_grid(fw, fh).boxes();
    let out = model.heads.rpn.forward(trunk.clone());
    let (matches, pos, neg) = rpn_labels(&anchors, &gt, tc);
    let (pos, neg) = sample(pos, neg, tc.rpn_samples, tc.rpn_positive_fraction, rng);
    let sampled: Vec<usize> = pos.iter().chain(&neg).copied().collect();
    let labels: Vec<f32> = pos.iter().map(|_| 1.0).chain(neg.iter().map(|_| 0.0)).collect();
    let n = sampled.len();
    let obj_logits = out.objectness.clone().select(0, int_tensor(&sampled, &device));
    let mut loss = bce_with_logits(obj_logits, float_tensor(labels, [n], &device)).mul_scalar(w.mid_objectness);
    if !pos.is_empty() {
        let pred = out.box_reg.clone().select(0, int_tensor(&pos, &device));
        let t: Vec<f32> = pos.iter().flat_map(|&a| gt[matches[a].0].encode(&anchors[a])).collect();
        loss = loss + smooth_l1(pred, float_tensor(t, [pos.len(), 4], &device)).mul_scalar(w.mid_box);
    }

    // --- Recognition on detached proposals + ground truth ---
    let scores = to_host(&out.objectness)?;
    let deltas = to_host(&out.box_reg)?;
    let mut props: Vec<BoxXyxy> =
        rank_proposals(&scores, &deltas, &anchors, features.input_size, &model.config.inference, tc.head_proposals)
            .into_iter()
            .map(|p| p.bbox)
            .collect();
    props.extend(gt.iter().copied());
    let pm = best_match(&props, &gt);
    let hp: Vec<usize> = (0..props.len()).filter(|&i| pm[i].1 >= tc.head_positive_iou).collect();
    let hn: Vec<usize> = (0..props.len()).filter(|&i| pm[i].1 < tc.head_positive_iou).collect();
    let (hp, hn) = sample(hp, hn, tc.head_samples, tc.head_positive_fraction, rng);
    let regions: Vec<usize> = hp.iter().chain(&hn).copied().collect();
    let r = regions.len();
    let flat: Vec<f32> = regions.iter().flat_map(|&i| props[i].to_array()).collect();
    let rois = model.roi_sampler().forward(trunk, float_tensor(flat, [r, 4], &device))?;
    let head = model.heads.head.forward(rois);
    let classes: Vec<i64> = hp.iter().map(|&i| gt_class[pm[i].0] as i64 + 1).chain(hn.iter().map(|_| 0)).collect();
    let class_idx = Tensor::<2, Int>::from_data(TensorData::new(classes, [r, 1]), &device);
    let ce = log_softmax(head.class_logits, 1).gather(1, class_idx).mean().neg();
    loss = loss + ce.mul_scalar(w.classification);
    let end_labels: Vec<f32> = hp.iter().map(|_| 1.0).chain(hn.iter().map(|_| 0.0)).collect();
    loss = loss + bce_with_logits(head.objectness, float_tensor(end_labels, [r], &device)).mul_scalar(w.end_objectness);
    if !hp.is_empty() {
        let rows: Vec<usize> = (0..hp.len()).collect();
        let pred = head.box_reg.select(0, int_tensor(&rows, &device));
        let t: Vec<f32> = hp.iter().flat_map(|&i| gt[pm[i].0].encode(&props[i])).collect();
        loss = loss + smooth_l1(pred, float_tensor(t, [hp.len(), 4], &device)).mul_scalar(w.end_box);
    }
    let decay = model.heads.rpn.box_reg.weight.val().powi_scalar(2).sum()
        + model.heads.head.box_reg.weight.val().powi_scalar(2).sum();
    Ok(loss + decay.mul_scalar(0.5 * w.box_weight_decay))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// burn's random stream is one per process: each epoch holds it, so a
    /// training beside another (dropout drawing all the while) gives the
    /// losses it gives alone.
    #[test]
    fn a_training_beside_others_gives_what_it_gives_alone() {
        let device = Device::default().autodiff();
        let mut config = crate::DenseCapConfig::fast(vec!["a".into(), "b".into()]);
        config.longest_side_px = 160;
        let (h, w) = (8, 10);
        let mut cache = FeatureCache::default();
        for id in 0..2u64 {
            let n = config.frozen_channels() * h * w;
            let values: Vec<f32> = (0..n).map(|i| ((i as u64 * 7919 + id * 104_729) % 1000) as f32 / 1000.0).collect();
            let features = Features {
                tensor: Tensor::from_data(TensorData::new(values, [1, config.frozen_channels(), h, w]), &device),
                fine: None,
                input_size: (160, 128),
                image_size: (160, 128),
                flipped: false,
            };
            let objects = vec![(0, BoxXyxy::new(20.0, 20.0, 70.0, 60.0)), (1, BoxXyxy::new(90.0, 50.0, 150.0, 120.0))];
            cache.push(TrainTarget { image_id: id, objects }, vec![CachedFeatures::new(&features).unwrap()]);
        }
        let run = |seed: u64| {
            let mut model = DenseCap::new_seeded(config.clone(), seed, &device).unwrap();
            let mut tc = TrainConfig::short(4);
            tc.seed = seed;
            train(&mut model, &cache, &tc, None, |_| {}).unwrap().epoch_loss
        };
        let run = &run;
        let alone = run(1);
        let beside = std::thread::scope(|s| {
            let others: Vec<_> = (2..4).map(|seed| s.spawn(move || run(seed))).collect();
            let mine = run(1);
            for other in others {
                assert_ne!(other.join().unwrap(), alone, "another seed trained alike");
            }
            mine
        });
        assert_eq!(beside, alone);
    }

    #[test]
    fn a_subset_keeps_the_chosen_images_in_order() {
        let device = Device::default();
        let view = |v: f32| {
            CachedFeatures::new(&Features {
                tensor: Tensor::from_data(TensorData::new(vec![v; 2], [1, 2, 1, 1]), &device),
                fine: None,
                input_size: (16, 16),
                image_size: (16, 16),
                flipped: false,
            })
            .unwrap()
        };
        let mut cache = FeatureCache::default();
        for id in 0..3u64 {
            cache.push(TrainTarget { image_id: id, objects: vec![] }, vec![view(id as f32)]);
        }
        let sub = cache.subset(&[2, 0]).unwrap();
        assert_eq!(sub.items.iter().map(|(t, _)| t.image_id).collect::<Vec<_>>(), [2, 0]);
        assert_eq!(*sub.items[0].1[0].data, [2.0, 2.0]);
        assert!(Arc::ptr_eq(&sub.items[1].1[0].data, &cache.items[0].1[0].data), "features copied");
        assert_eq!(sub.bytes(), 16);
        let e = cache.subset(&[1, 5]).unwrap_err();
        assert!(e.to_string().contains("image 5 of a cache of 3 images"), "{e}");
    }

    #[test]
    fn a_small_box_inside_several_anchors_is_positive_for_the_tied_ones() {
        let b = |x0: f32, y0: f32, x1: f32, y1: f32| BoxXyxy { x0, y0, x1, y1 };
        // Three 64 × 64 anchors contain the 20 × 20 box (IoU 400 / 4096 each),
        // the fourth misses it, the fifth overlaps it at IoU 0.8.
        let anchors = [
            b(0., 0., 64., 64.),
            b(16., 0., 80., 64.),
            b(32., 0., 96., 64.),
            b(100., 0., 164., 64.),
            b(200., 0., 260., 48.),
        ];
        let gt = [b(40., 10., 60., 30.), b(200., 0., 260., 60.)];
        let mut tc = TrainConfig::short(1);
        let (matches, pos, neg) = rpn_labels(&anchors, &gt, &tc);
        assert_eq!(pos.len(), 2, "one best anchor for the small box, the IoU-0.8 one: {pos:?}");
        assert!(pos.contains(&4) && pos.iter().any(|&a| a < 3));
        assert_eq!(neg, [0, 1, 2, 3].into_iter().filter(|a| !pos.contains(a)).collect::<Vec<_>>());
        assert_eq!(matches[4].0, 1);
        tc.rpn_tied_positives = true;
        let (matches, pos, neg) = rpn_labels(&anchors, &gt, &tc);
        assert_eq!(pos, [0, 1, 2, 4]);
        assert_eq!(neg, [3]);
        assert!(matches[..3].iter().all(|&(g, iou)| g == 0 && (iou - 400.0 / 4096.0).abs() < 1e-6));
    }
}
