//! Cross-modal distillation (Gupta, Hoffman & Malik, CVPR 2016; paper
//! Fig. 5): a backbone ψ for HHA images is trained to reproduce, on
//! unlabelled RGB-D pairs, the stride-16 features φ(I_s) that the frozen
//! RGB backbone computes on the matching colour image:
//! `min_ψ ‖ψ(I_d) − φ(I_s)‖²` (mean over feature values), Adam at 1e-5.
//! The distilled ψ then serves as the detector's HHA CNN
//! ([`crate::features::FeatureExtractor::from_backbones`]).
//!
//! On two CPU cores a backward pass through EfficientNet-Lite0 costs
//! seconds per 720 px image, so [`DistillConfig::longest_side_px`] lets the
//! pairs be scaled down (convolution weights do not depend on the image
//! size; the features' statistics change a little) and the stem and first
//! stages can stay frozen ([`DistillConfig::frozen_stages`]). φ's targets
//! are computed once per pair.

use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use cnn_backbones::EfficientNetLite0;
use rand::seq::SliceRandom;
use rand::{SeedableRng, rngs::StdRng};
use rgbd_fusion::RgbImage;
use serde::{Deserialize, Serialize};

use crate::error::DetectError;
use crate::features::{network_input, stride16_of};
use crate::roi::to_host;

/// Distillation options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DistillConfig {
    /// Passes over the pairs.
    pub epochs: usize,
    /// Adam learning rate (paper: 1e-5).
    pub lr: f64,
    /// Pairs are scaled so their longest side is this.
    pub longest_side_px: usize,
    /// Stem and the first `frozen_stages` stages of ψ stay fixed.
    pub frozen_stages: usize,
    /// Seed of the pair order.
    pub seed: u64,
}

impl Default for DistillConfig {
    fn default() -> Self {
        Self { epochs: 1, lr: 1e-5, longest_side_px: 360, frozen_stages: 1, seed: 1 }
    }
}

/// What a distillation run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistillReport {
    /// Mean squared feature difference on the first pair before any update.
    pub initial_loss: f32,
    /// Mean loss of each epoch.
    pub epoch_loss: Vec<f32>,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// A pair image scaled so its longest side is `side`, normalised for `net`.
fn input(net: &EfficientNetLite0, img: &RgbImage, side: usize, device: &Device) -> Result<Tensor<4>, DetectError> {
    network_input(net, img, cnn_backbones::size_with_longest_side(img.width(), img.height(), side), device)
}

/// Distils `student` (ψ, on an autodiff device, e.g. a second copy of the
/// ImageNet weights) towards `teacher` (φ, frozen, any device) on
/// `(colour, HHA)` pairs of equal size. Returns ψ for inference.
///
/// # Errors
/// No pairs, pairs of unequal size, a student not on an autodiff device,
/// a non-finite loss.
pub fn distill(
    teacher: &EfficientNetLite0,
    student: EfficientNetLite0,
    pairs: &[(&RgbImage, &RgbImage)],
    cfg: &DistillConfig,
    mut progress: impl FnMut(usize, usize, f32),
) -> Result<(EfficientNetLite0, DistillReport), DetectError> {
    if pairs.is_empty() {
        return Err(DetectError::NoTrainingData("no RGB-D pairs to distil on".into()));
    }
    if let Some((c, d)) = pairs.iter().find(|(c, d)| (c.width(), c.height()) != (d.width(), d.height())) {
        return Err(DetectError::InvalidInput(format!(
            "pair of {}×{} colour and {}×{} HHA",
            c.width(),
            c.height(),
            d.width(),
            d.height()
        )));
    }
    let ad = student.stem.conv.weight.val().device();
    if !ad.is_autodiff() {
        return Err(DetectError::InvalidInput("distill needs the student on an autodiff device".into()));
    }
    let start = Instant::now();
    let plain = Device::default();
    let mut targets = Vec::with_capacity(pairs.len());
    for (rgb, _) in pairs {
        let t = stride16_of(teacher, input(teacher, rgb, cfg.longest_side_px, &plain)?)?;
        targets.push((to_host(&t)?, t.dims()));
    }
    let mut student = student.freeze_stages(cfg.frozen_stages);
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let mut order: Vec<usize> = (0..pairs.len()).collect();
    let mut rng = StdRng::seed_from_u64(cfg.seed);
    let mut report = DistillReport { initial_loss: f32::NAN, epoch_loss: vec![], seconds: 0.0 };
    for epoch in 0..cfg.epochs {
        order.shuffle(&mut rng);
        let mut sum = 0f64;
        for (k, &i) in order.iter().enumerate() {
            let x = input(&student, pairs[i].1, cfg.longest_side_px, &ad)?;
            let y = stride16_of(&student, x)?;
            let (data, dims) = &targets[i];
            let target = Tensor::<4>::from_data(TensorData::new(data.clone(), *dims), &ad);
            let loss = (y - target).powi_scalar(2).mean();
            let v = to_host(&loss)?.first().copied().unwrap_or(f32::NAN);
            if !v.is_finite() {
                return Err(DetectError::InvalidInput(format!("distillation loss became {v}")));
            }
            if epoch == 0 && k == 0 {
                report.initial_loss = v;
            }
            let grads = GradientsParams::from_grads(loss.backward(), &student);
            student = optim.step(cfg.lr, student, grads);
            sum += v as f64;
            progress(epoch, k + 1, v);
        }
        report.epoch_loss.push((sum / pairs.len() as f64) as f32);
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok((student.valid(), report))
}
