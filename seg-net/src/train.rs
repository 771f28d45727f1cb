//! Training the three layers on cached front features.
//!
//! The front is frozen, so its output is computed once per frame and per
//! mirror image ([`FeatureCache`]); an epoch then costs only the trained
//! layers (and the fine-tuned blocks, when the config has them: they run
//! forward and backward on the cached activations entering them). Per step (one image, as the released code): softmax at the
//! front's stride, resized to the label grid (the image subsampled by
//! [`FeatureCache::loss_stride`], 2 by default) the way inference resizes
//! it, and the negative log-likelihood weighted per class by
//! `1 − (class pixel ratio in the training set)` ([`class_weights`]),
//! normalised by the summed weights (PyTorch's weighted mean).
//!
//! SGD as published: lr 1e-3, momentum 0.9 (dampening 0), weight decay
//! 1e-4; dropout as the config says; deterministic seeds (order and
//! dropout); checkpoints with resume.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{GradientsParams, SgdConfig};
use burn::tensor::activation::softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rgbd_fusion::{ClassMap, RgbImage};
use serde::{Deserialize, Serialize};

use crate::error::SegError;
use crate::front::FrozenFront;
use crate::model::{SegNet, to_host, upsample_probs};

/// Training options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Passes over the training images (each view once per epoch).
    pub epochs: usize,
    /// SGD learning rate (1e-3).
    pub lr: f64,
    /// Momentum (0.9, dampening 0).
    pub momentum: f64,
    /// L2 weight decay (1e-4).
    pub weight_decay: f32,
    /// Train on the mirrored views too (when cached).
    pub flips: bool,
    /// Seed of the order and dropout.
    pub seed: u64,
}

impl TrainConfig {
    /// The published SGD settings for `epochs` epochs.
    pub fn paper(epochs: usize) -> Self {
        Self { epochs, lr: 1e-3, momentum: 0.9, weight_decay: 1e-4, flips: true, seed: 1 }
    }

    /// Checks the options [`train`] relies on: at least one epoch, a
    /// positive finite rate, momentum in [0, 1), a finite decay ≥ 0.
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<(), SegError> {
        let bad = |field, message: String| Err(SegError::InvalidConfig { field, message });
        if self.epochs == 0 {
            return bad("epochs", "must be ≥ 1".into());
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad("lr", format!("{} is not a positive finite rate", self.lr));
        }
        if !(0.0..1.0).contains(&self.momentum) {
            return bad("momentum", format!("{} is not in [0, 1)", self.momentum));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad("weight_decay", format!("{} is not a finite decay ≥ 0", self.weight_decay));
        }
        Ok(())
    }
}

/// One view of one frame: front features and labels on the loss grid
/// (shared, not copied, by clones: a [`FeatureCache::subset`] costs no
/// feature memory).
#[derive(Debug, Clone)]
pub struct CachedView {
    features: Arc<[f32]>,
    dims: [usize; 4],
    /// The activations entering the fine-tuned blocks, if the net has them.
    tuned_input: Option<(Arc<[f32]>, [usize; 4])>,
    /// The stride-32 context, if the net reads it.
    context: Option<(Arc<[f32]>, [usize; 4])>,
    labels: Arc<[i64]>,
    label_dims: [usize; 2],
    flipped: bool,
}

impl CachedView {
    /// The features, the tuned blocks' input and the context back on `device`.
    fn tensors(&self, device: &Device) -> (Tensor<4>, Option<Tensor<4>>, Option<Tensor<4>>) {
        let tensor = |data: &Arc<[f32]>, dims| Tensor::from_data(TensorData::new(data.to_vec(), dims), device);
        let optional = |t: &Option<(Arc<[f32]>, [usize; 4])>| t.as_ref().map(|(d, dims)| tensor(d, *dims));
        (tensor(&self.features, self.dims), optional(&self.tuned_input), optional(&self.context))
    }

    /// Whether this is the mirrored view.
    pub fn is_flipped(&self) -> bool {
        self.flipped
    }
}

/// Cached front features of a training set.
#[derive(Debug, Clone)]
pub struct FeatureCache {
    /// Views per frame (1, or 2 with the mirror image).
    pub frames: Vec<Vec<CachedView>>,
    loss_stride: usize,
    planes: usize,
}

/// `labels` subsampled every `s` pixels: `[⌈h/s⌉, ⌈w/s⌉]`.
fn subsample(labels: &ClassMap, s: usize) -> (Vec<i64>, [usize; 2]) {
    let (w, h) = (labels.width() as usize, labels.height() as usize);
    let (lw, lh) = (w.div_ceil(s), h.div_ceil(s));
    let v = labels.as_slice();
    let data = (0..lh).flat_map(|y| (0..lw).map(move |x| v[(y * s) * w + x * s] as i64)).collect();
    (data, [lh, lw])
}

impl FeatureCache {
    /// An empty cache for a net of `planes` outputs; the loss is computed on
    /// labels subsampled every `loss_stride` pixels (≥ 1; 2 is a quarter of
    /// the pixels and the same optimum on smooth masks).
    pub fn new(planes: usize, loss_stride: usize) -> Self {
        Self { frames: vec![], loss_stride: loss_stride.max(1), planes }
    }

    /// The label subsampling.
    pub fn loss_stride(&self) -> usize {
        self.loss_stride
    }

    /// Runs `front` on one labelled frame (and its mirror image with `flips`)
    /// and keeps the result.
    ///
    /// # Errors
    /// Front errors; [`SegError::InvalidInput`] for labels of another size
    /// than the colour or a class value outside the planes.
    pub fn add(
        &mut self,
        front: &FrozenFront,
        rgb: &RgbImage,
        depth: Option<&RgbImage>,
        labels: &ClassMap,
        flips: bool,
    ) -> Result<(), SegError> {
        if (labels.width(), labels.height()) != (rgb.width(), rgb.height()) {
            return Err(SegError::InvalidInput(format!(
                "labels are {}×{}, colour is {}×{}",
                labels.width(),
                labels.height(),
                rgb.width(),
                rgb.height()
            )));
        }
        if labels.max_class() as usize >= self.planes {
            return Err(SegError::InvalidInput(format!(
                "label value {} but the net has {} classes",
                labels.max_class(),
                self.planes - 1
            )));
        }
        let mut views = vec![];
        for flip in [false, true].into_iter().take(if flips { 2 } else { 1 }) {
            let f = front.extract(rgb, depth, flip)?;
            let (l, label_dims) = if flip {
                subsample(&labels.flipped_x(), self.loss_stride)
            } else {
                subsample(labels, self.loss_stride)
            };
            let host = |t: &Option<Tensor<4>>| -> Result<_, SegError> {
                Ok(match t {
                    Some(t) => Some((Arc::<[f32]>::from(to_host(t)?), t.dims())),
                    None => None,
                })
            };
            let (tuned_input, context) = (host(&f.tuned_input)?, host(&f.context)?);
            views.push(CachedView {
                features: to_host(&f.tensor)?.into(),
                dims: f.tensor.dims(),
                tuned_input,
                context,
                labels: l.into(),
                label_dims,
                flipped: flip,
            });
        }
        self.frames.push(views);
        Ok(())
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        let len = |t: &Option<(Arc<[f32]>, _)>| t.as_ref().map_or(0, |t| t.0.len());
        self.frames
            .iter()
            .flatten()
            .map(|v| (v.features.len() + len(&v.tuned_input) + len(&v.context)) * 4 + v.labels.len() * 8)
            .sum()
    }

    /// A cache of frames `frames` (indices into [`FeatureCache::frames`], in
    /// that order), so several nets can be trained on parts of one cache
    /// (cross-validation) without running the front again; the class
    /// weights of [`class_weights`] are then the subset's.
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] for an index past the end.
    pub fn subset(&self, frames: &[usize]) -> Result<Self, SegError> {
        let picked = frames
            .iter()
            .map(|&i| {
                self.frames.get(i).cloned().ok_or_else(|| {
                    SegError::InvalidInput(format!("frame {i} of a cache of {} frames", self.frames.len()))
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { frames: picked, loss_stride: self.loss_stride, planes: self.planes })
    }
}

/// `1 − (pixel share of the class)` per plane over the unmirrored views.
pub fn class_weights(cache: &FeatureCache) -> Vec<f32> {
    let mut counts = vec![0u64; cache.planes];
    for v in cache.frames.iter().filter_map(|f| f.first()) {
        for &l in v.labels.iter() {
            counts[l as usize] += 1;
        }
    }
    let total = counts.iter().sum::<u64>().max(1) as f64;
    counts.iter().map(|&c| (1.0 - c as f64 / total) as f32).collect()
}

/// Progress of a training run, after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainProgress {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Step within the epoch (1-based).
    pub step: usize,
    /// Steps per epoch.
    pub steps: usize,
    /// Loss of this step.
    pub loss: f32,
}

/// What a training run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// First epoch run now (> 0 after a resume).
    pub first_epoch: usize,
    /// Mean loss per epoch run now.
    pub epoch_loss: Vec<f32>,
    /// Wall time per epoch run now, seconds.
    pub epoch_seconds: Vec<f64>,
    /// The class weights used.
    pub class_weights: Vec<f32>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct CheckpointState {
    epochs_done: usize,
    train: TrainConfig,
}

/// Probabilities are clamped here before the log (a resampled distribution
/// can reach 0 only where every neighbour is 0; the clamp bounds the loss).
const PROB_FLOOR: f32 = 1e-7;

const STATE_FILE: &str = "train_state.json";
const OPTIMIZER_FILE: &str = "optimizer.bpk";

/// The weighted NLL of one view (module doc).
fn view_loss(net: &SegNet, view: &CachedView, weights: &[f32], device: &Device) -> Tensor<1> {
    let (frozen, tuned_input, context) = view.tensors(device);
    let logits = net.head.forward(net.head.trunk(frozen, tuned_input, context)); // [1, p, h/s, w/s]
    let [lh, lw] = view.label_dims;
    let p = logits.dims()[1];
    // Softmax at the front's stride, resampled as inference does: [1, p, lh, lw].
    let probs = upsample_probs(softmax(logits, 1), net.config.upsample, [lh, lw]);
    let n = lh * lw;
    let logp = probs.clamp_min(PROB_FLOOR).log().reshape([p, n]).swap_dims(0, 1); // [n, p]
    let idx = Tensor::<2, Int>::from_data(TensorData::new(view.labels.to_vec(), [n, 1]), device);
    let w: Vec<f32> = view.labels.iter().map(|&l| weights[l as usize]).collect();
    let wsum: f32 = w.iter().sum::<f32>().max(f32::MIN_POSITIVE);
    let w = Tensor::<2>::from_data(TensorData::new(w, [n, 1]), device);
    (logp.gather(1, idx) * w).sum().neg().div_scalar(wsum)
}

/// Trains `net` (its head on an autodiff device, e.g.
/// `Device::default().autodiff()`) on `cache`. With `checkpoint`, the
/// model, optimizer state and epoch count are written there after every
/// epoch, and a run finding a checkpoint of the same options (the epoch
/// count aside) resumes after its last epoch.
///
/// A run is repeatable: each epoch reseeds the backend's random stream from
/// [`TrainConfig::seed`] and holds it
/// ([`cnn_backbones::layers::hold_random_stream`]) until its last step, so
/// trainings and seeded builds on other threads wait instead of moving it
/// (`progress` runs inside that hold).
///
/// # Errors
/// [`SegError::InvalidConfig`] for options [`TrainConfig::validate`]
/// refuses; [`SegError::NoTrainingData`] for an empty cache; features that do not
/// fit the net; a non-finite loss; checkpoint I/O errors.
pub fn train(
    net: &mut SegNet,
    cache: &FeatureCache,
    tc: &TrainConfig,
    checkpoint: Option<&Path>,
    mut progress: impl FnMut(&TrainProgress),
) -> Result<TrainReport, SegError> {
    tc.validate()?;
    if cache.frames.is_empty() {
        return Err(SegError::NoTrainingData("no frames cached".into()));
    }
    if cache.planes != net.config.planes() {
        return Err(SegError::ModelMismatch {
            path: "<cache>".into(),
            message: format!("cache for {} planes, net has {}", cache.planes, net.config.planes()),
        });
    }
    let device = net.head.conv1.weight.val().device();
    if !device.is_autodiff() {
        return Err(SegError::InvalidInput("train needs the net on an autodiff device".into()));
    }
    let weights = class_weights(cache);
    let mut optim = SgdConfig::new()
        .with_momentum(Some(MomentumConfig { momentum: tc.momentum, dampening: 0.0, nesterov: false }))
        .with_weight_decay(Some(WeightDecayConfig { penalty: tc.weight_decay }))
        .init();
    let mut first_epoch = 0;
    if let Some(dir) = checkpoint
        && let Some(state) = read_state(dir)?
    {
        if (TrainConfig { epochs: tc.epochs, ..state.train.clone() }) != *tc {
            return Err(SegError::ModelMismatch {
                path: dir.join(STATE_FILE),
                message: "the checkpoint was written with other training options".into(),
            });
        }
        net.head = SegNet::load(dir, Some(&net.config), &device)?.head;
        optim = optim
            .load(dir.join(OPTIMIZER_FILE))
            .map_err(|e| SegError::ModelMismatch { path: dir.join(OPTIMIZER_FILE), message: e.to_string() })?;
        first_epoch = state.epochs_done;
    }
    let mut report =
        TrainReport { first_epoch, epoch_loss: vec![], epoch_seconds: vec![], class_weights: weights.clone() };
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
            (0..cache.frames.len()).flat_map(|i| (0..views.min(cache.frames[i].len())).map(move |v| (i, v))).collect();
        order.shuffle(&mut rng);
        let steps = order.len();
        let mut sum = 0f64;
        for (k, &(i, v)) in order.iter().enumerate() {
            let view = &cache.frames[i][v];
            net.check_shapes(view.dims, view.tuned_input.as_ref().map(|t| t.1), view.context.as_ref().map(|t| t.1))?;
            let loss = view_loss(net, view, &weights, &device);
            let value = to_host(&loss)?.first().copied().unwrap_or(f32::NAN);
            if !value.is_finite() {
                return Err(SegError::InvalidInput(format!("loss became {value} at epoch {epoch}, step {k}")));
            }
            let grads = GradientsParams::from_grads(loss.backward(), &net.head);
            net.head = optim.step(tc.lr, net.head.clone(), grads);
            sum += value as f64;
            progress(&TrainProgress { epoch, step: k + 1, steps, loss: value });
        }
        drop(stream);
        report.epoch_loss.push((sum / steps.max(1) as f64) as f32);
        report.epoch_seconds.push(start.elapsed().as_secs_f64());
        if let Some(dir) = checkpoint {
            net.save(dir)?;
            optim
                .save(dir.join(OPTIMIZER_FILE))
                .map_err(|e| SegError::Json { path: dir.join(OPTIMIZER_FILE), message: e.to_string() })?;
            write_state(dir, &CheckpointState { epochs_done: epoch + 1, train: tc.clone() })?;
        }
    }
    Ok(report)
}

fn read_state(dir: &Path) -> Result<Option<CheckpointState>, SegError> {
    let p = dir.join(STATE_FILE);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| SegError::io(&p, e))?;
    serde_json::from_str(&text).map(Some).map_err(|e| SegError::Json { path: p, message: e.to_string() })
}

fn write_state(dir: &Path, s: &CheckpointState) -> Result<(), SegError> {
    let p = dir.join(STATE_FILE);
    let json =
        serde_json::to_string_pretty(s).map_err(|e| SegError::Json { path: p.clone(), message: e.to_string() })?;
    std::fs::write(&p, json).map_err(|e| SegError::io(&p, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_settings_pass_and_bad_ones_are_named() {
        let ok = TrainConfig::paper(3);
        assert!(ok.validate().is_ok());
        let cases = [
            ("epochs", TrainConfig { epochs: 0, ..ok.clone() }),
            ("lr", TrainConfig { lr: f64::NAN, ..ok.clone() }),
            ("lr", TrainConfig { lr: -1e-3, ..ok.clone() }),
            ("momentum", TrainConfig { momentum: 1.0, ..ok.clone() }),
            ("weight_decay", TrainConfig { weight_decay: -1e-4, ..ok.clone() }),
        ];
        for (want, tc) in &cases {
            match tc.validate() {
                Err(SegError::InvalidConfig { field, .. }) => assert_eq!(field, *want),
                other => panic!("{want}: expected InvalidConfig, got {other:?}"),
            }
        }
    }

    #[test]
    fn class_weights_are_one_minus_the_pixel_share_of_unmirrored_views() {
        let view = |labels: Vec<i64>, flipped| CachedView {
            features: Arc::from([]),
            dims: [1, 0, 0, 0],
            tuned_input: None,
            context: None,
            label_dims: [1, labels.len()],
            labels: labels.into(),
            flipped,
        };
        let mut cache = FeatureCache::new(3, 1);
        cache.frames.push(vec![view(vec![0, 0, 1, 2], false), view(vec![2, 2, 2, 2], true)]);
        cache.frames.push(vec![view(vec![0, 0, 0, 1], false)]);
        // 8 pixels: background 5, class 1 2, class 2 1 (the mirrored view is not counted).
        assert_eq!(class_weights(&cache), vec![1.0 - 5.0 / 8.0, 1.0 - 2.0 / 8.0, 1.0 - 1.0 / 8.0]);
    }

    #[test]
    fn a_subset_keeps_the_chosen_frames_in_order_and_weighs_its_own_pixels() {
        let view = |labels: Vec<i64>| CachedView {
            features: Arc::from([]),
            dims: [1, 0, 0, 0],
            tuned_input: None,
            context: None,
            label_dims: [1, labels.len()],
            labels: labels.into(),
            flipped: false,
        };
        let mut cache = FeatureCache::new(3, 2);
        cache.frames.push(vec![view(vec![0, 0, 1, 2])]);
        cache.frames.push(vec![view(vec![0, 0, 0, 1])]);
        cache.frames.push(vec![view(vec![2, 2, 2, 0])]);
        let sub = cache.subset(&[2, 0]).unwrap();
        assert_eq!(sub.loss_stride(), 2);
        assert_eq!(
            sub.frames.iter().map(|f| f[0].labels.to_vec()).collect::<Vec<_>>(),
            [vec![2, 2, 2, 0], vec![0, 0, 1, 2]]
        );
        assert!(Arc::ptr_eq(&sub.frames[1][0].labels, &cache.frames[0][0].labels), "views copied");
        // 8 pixels: background 3, class 1 once, class 2 four times.
        assert_eq!(class_weights(&sub), vec![1.0 - 3.0 / 8.0, 1.0 - 1.0 / 8.0, 1.0 - 4.0 / 8.0]);
        let e = cache.subset(&[0, 3]).unwrap_err();
        assert!(e.to_string().contains("frame 3 of a cache of 3 frames"), "{e}");
    }

    #[test]
    fn labels_are_subsampled_on_the_loss_grid() {
        let m = ClassMap::new(5, 3, (0..15).collect()).unwrap();
        let (l, dims) = subsample(&m, 2);
        assert_eq!(dims, [2, 3]);
        assert_eq!(l, vec![0, 2, 4, 10, 12, 14]);
    }
}
