//! [`DenseCap`]: the trainable detector on the backbone's features — proposals,
//! RoI sampling, recognition and the final per-class NMS — and its model
//! directory (`config.json` + `heads.bpk`).

use std::collections::BTreeSet;
use std::path::Path;

use burn::module::Module;
use burn::tensor::activation::{sigmoid, softmax};
use burn::tensor::{Device, Tensor, TensorData};

use cnn_backbones::MbConvBlock;

use crate::anchors::AnchorGrid;
use crate::boxes::{BoxXyxy, nms};
use crate::config::{DenseCapConfig, InferenceParams, STRIDE16_BLOCKS};
use crate::error::DetectError;
use crate::features::{FeatureExtractor, Features};
use crate::net::{DetectorHeads, RecognitionHead, Rpn};
use crate::roi::{RoiSampler, to_host};

/// File name of the config in a model directory.
pub const CONFIG_FILE: &str = "config.json";
/// File name of the trained weights in a model directory (burnpack).
pub const WEIGHTS_FILE: &str = "heads.bpk";

/// The detector's trainable part with its config.
#[derive(Debug)]
pub struct DenseCap {
    /// What the detector is.
    pub config: DenseCapConfig,
    /// RPN and recognition head (and the fine-tuned backbone blocks).
    pub heads: DetectorHeads,
}

/// One scored proposal in network-input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    /// The box.
    pub bbox: BoxXyxy,
    /// RPN objectness probability (1 for external proposals).
    pub score: f32,
}

/// Seed of [`DenseCap::new`]'s initialisation.
pub const INIT_SEED: u64 = 0x0de5_eca9;

impl DenseCap {
    /// A detector with freshly initialised heads, from seed [`INIT_SEED`]
    /// (so training runs are repeatable; this seeds `device`'s random number
    /// generator).
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`].
    pub fn new(config: DenseCapConfig, device: &Device) -> Result<Self, DetectError> {
        Self::new_seeded(config, INIT_SEED, device)
    }

    /// [`DenseCap::new`] initialised from `seed`.
    ///
    /// A config with [`DenseCapConfig::tuned_blocks`] is refused: its
    /// tuned blocks start from the pretrained ones
    /// ([`DenseCap::from_pretrained`]).
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`].
    pub fn new_seeded(config: DenseCapConfig, seed: u64, device: &Device) -> Result<Self, DetectError> {
        if config.tuned_blocks > 0 {
            return Err(DetectError::InvalidConfig {
                field: "tuned_blocks",
                message: "fine-tuned blocks start from the pretrained ones: use DenseCap::from_pretrained".into(),
            });
        }
        Self::build(config, Some(seed), Vec::new(), device)
    }

    /// A detector for `extractor`'s config with fresh heads (from `seed`)
    /// and, when the config fine-tunes backbone blocks, those blocks copied
    /// from the extractor's pretrained backbone onto `device` (the training
    /// device, usually with autodiff).
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`].
    pub fn from_pretrained(extractor: &FeatureExtractor, seed: u64, device: &Device) -> Result<Self, DetectError> {
        let tuned = extractor.pretrained_tuned_blocks()?.into_iter().map(|b| b.for_training(device)).collect();
        Self::build(extractor.config().clone(), Some(seed), tuned, device)
    }

    /// The net of `config`; with `seed`, its fresh layers drawn from it
    /// now, without, left lazy (a skeleton whose values a record replaces
    /// without any being drawn).
    fn build(
        config: DenseCapConfig,
        seed: Option<u64>,
        tuned: Vec<MbConvBlock>,
        device: &Device,
    ) -> Result<Self, DetectError> {
        config.validate()?;
        let c = config.feature_channels();
        let make = || DetectorHeads {
            rpn: Rpn::new(c, config.anchors.len(), device),
            head: RecognitionHead::new(
                config.roi_size * config.roi_size * c,
                config.classes.len(),
                config.dropout,
                config.box_branch,
                device,
            ),
            tuned,
        };
        let heads = match seed {
            Some(seed) => cnn_backbones::layers::build_seeded(device, seed, make),
            None => make(),
        };
        Ok(Self { config, heads })
    }

    /// A detector of `config` whose tuned blocks (if any) are random
    /// stand-ins of the right shapes, for loading trained weights into.
    fn skeleton(config: DenseCapConfig, device: &Device) -> Result<Self, DetectError> {
        config.validate()?; // tuned_blocks ≤ MAX_TUNED_BLOCKS < STRIDE16_BLOCKS from here
        let tuned = (STRIDE16_BLOCKS - config.tuned_blocks..STRIDE16_BLOCKS)
            .map(|i| MbConvBlock::random(i, INIT_SEED, device))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| DetectError::InvalidConfig {
                field: "tuned_blocks",
                message: format!("{} blocks are not in the backbone", config.tuned_blocks),
            })?;
        // Left lazy: drawing the head's millions of random values only for the
        // record to replace them took a sixth of a `clutter pick`.
        Self::build(config, None, tuned, device)
    }

    /// The RoI sampler of this config.
    pub fn roi_sampler(&self) -> RoiSampler {
        RoiSampler { output_size: self.config.roi_size, stride: self.config.feature_stride }
    }

    /// The anchors on a feature map of `width × height` cells (of
    /// [`DenseCapConfig::feature_stride`] pixels).
    pub fn anchor_grid(&self, width: usize, height: usize) -> AnchorGrid {
        AnchorGrid { sizes: self.config.anchors.clone(), width, height, stride: self.config.feature_stride }
    }

    /// What the RPN and the RoI sampler see for `features` ([`crate::net::DetectorHeads::trunk`]).
    pub(crate) fn trunk(&self, features: &Features) -> Result<Tensor<4>, DetectError> {
        self.heads.trunk(features.tensor.clone(), features.fine.clone())
    }

    /// Checks that `features` fit this detector.
    pub(crate) fn check_features(&self, features: &Features) -> Result<(), DetectError> {
        let [n, c, h, w] = features.tensor.dims();
        let want = self.config.frozen_channels();
        if n != 1 || c != want || h == 0 || w == 0 {
            return Err(DetectError::InvalidInput(format!(
                "features are [{n}, {c}, {h}, {w}]; this detector needs [1, {want}, h, w]"
            )));
        }
        let want = self.config.fine_channels();
        match features.fine.as_ref().map(Tensor::dims) {
            None if want == 0 => Ok(()),
            // The stride-8 map halves to the stride-16 one (rounded up or down by the backbone).
            Some([1, fc, fh, fw])
                if fc == want && [fh.div_ceil(2), fh / 2].contains(&h) && [fw.div_ceil(2), fw / 2].contains(&w) =>
            {
                Ok(())
            }
            got => Err(DetectError::InvalidInput(format!(
                "stride-8 features are {got:?}; this detector needs {}",
                if want == 0 { "none".to_owned() } else { format!("[1, {want}, ≈{}, ≈{}]", 2 * h, 2 * w) }
            ))),
        }
    }

    /// RPN proposals in network-input pixels: decoded, clipped, small ones
    /// dropped, NMS at `rpn_nms_iou`, the best `proposals` kept.
    ///
    /// # Errors
    /// Features that do not fit.
    pub fn proposals(&self, features: &Features) -> Result<Vec<Proposal>, DetectError> {
        self.check_features(features)?;
        self.proposals_on(&self.trunk(features)?, features)
    }

    /// [`DenseCap::proposals`] on `trunk` = the trunk of `features`.
    fn proposals_on(&self, trunk: &Tensor<4>, features: &Features) -> Result<Vec<Proposal>, DetectError> {
        let [_, _, h, w] = trunk.dims();
        let out = self.heads.rpn.forward(trunk.clone());
        let scores = to_host(&sigmoid(out.objectness))?;
        let deltas = to_host(&out.box_reg)?;
        let anchors = self.anchor_grid(w, h).boxes();
        Ok(rank_proposals(
            &scores,
            &deltas,
            &anchors,
            features.input_size,
            &self.config.inference,
            self.config.inference.proposals,
        ))
    }

    /// The recognition head's view of every proposal: RPN proposals plus
    /// `external` ones (image pixels; used when the config's
    /// `depth.external_proposals` is set).
    ///
    /// # Errors
    /// Features that do not fit; non-finite external boxes.
    pub fn regions(&self, features: &Features, external: &[BoxXyxy]) -> Result<Regions, DetectError> {
        self.check_features(features)?;
        let trunk = self.trunk(features)?;
        let mut props: Vec<BoxXyxy> = self.proposals_on(&trunk, features)?.into_iter().map(|p| p.bbox).collect();
        let (sx, sy) = features.scale_to_image();
        let (iw, ih) = (features.input_size.0 as u32, features.input_size.1 as u32);
        if self.config.depth.external_proposals {
            for b in external {
                if !b.to_array().iter().all(|v| v.is_finite()) {
                    return Err(DetectError::InvalidInput(format!("external proposal {b:?} is not finite")));
                }
                let mut b = b.scaled(1.0 / sx, 1.0 / sy);
                if features.flipped {
                    b = b.flipped_x(iw);
                }
                let b = b.clip(iw, ih);
                if b.is_valid() {
                    props.push(b);
                }
            }
        }
        self.regions_on(trunk, features, props)
    }

    /// The recognition head on given boxes (network-input pixels).
    ///
    /// # Errors
    /// Features that do not fit.
    pub fn regions_of(&self, features: &Features, boxes: Vec<BoxXyxy>) -> Result<Regions, DetectError> {
        self.check_features(features)?;
        self.regions_on(self.trunk(features)?, features, boxes)
    }

    /// [`DenseCap::regions_of`] on `trunk` = the trunk of `features`.
    fn regions_on(&self, trunk: Tensor<4>, features: &Features, boxes: Vec<BoxXyxy>) -> Result<Regions, DetectError> {
        let classes = self.config.classes.len();
        if boxes.is_empty() {
            return Ok(Regions { boxes, probs: vec![], deltas: vec![], features: vec![], classes });
        }
        let device = features.tensor.device();
        let r = boxes.len();
        let flat: Vec<f32> = boxes.iter().flat_map(|b| b.to_array()).collect();
        let t = Tensor::<2>::from_data(TensorData::new(flat, [r, 4]), &device);
        let rois = self.roi_sampler().forward(trunk.clone(), t)?; // [r, s·s, c]
        let out = self.heads.head.forward(rois);
        let (mut boxes, mut deltas) = (boxes, to_host(&out.box_reg)?); // deltas: [r, 4]
        for _ in 1..self.config.inference.refine_passes {
            (boxes, deltas) = self.refine_again(&trunk, features, &boxes, &deltas)?;
        }
        Ok(Regions {
            boxes,
            probs: to_host(&softmax(out.class_logits, 1))?, // [r, classes + 1]
            deltas,
            features: to_host(&out.features)?, // [r, 1024]
            classes,
        })
    }

    /// One more localisation pass: each box refined by its `deltas`, then the
    /// head's regression at the refined box. A box whose refinement leaves
    /// the image keeps box and regression (so [`DenseCap::finish`] drops it,
    /// as after one pass).
    fn refine_again(
        &self,
        trunk: &Tensor<4>,
        features: &Features,
        boxes: &[BoxXyxy],
        deltas: &[f32],
    ) -> Result<(Vec<BoxXyxy>, Vec<f32>), DetectError> {
        let (iw, ih) = (features.input_size.0 as u32, features.input_size.1 as u32);
        let refined: Vec<Option<BoxXyxy>> = boxes
            .iter()
            .zip(deltas.chunks_exact(4))
            .map(|(b, d)| Some(BoxXyxy::decode(b, [d[0], d[1], d[2], d[3]]).clip(iw, ih)).filter(BoxXyxy::is_valid))
            .collect();
        let next: Vec<BoxXyxy> = refined.iter().zip(boxes).map(|(r, b)| r.unwrap_or(*b)).collect();
        let flat: Vec<f32> = next.iter().flat_map(|b| b.to_array()).collect();
        let t = Tensor::<2>::from_data(TensorData::new(flat, [next.len(), 4]), &features.tensor.device());
        let out = self.heads.head.forward(self.roi_sampler().forward(trunk.clone(), t)?);
        let mut again = to_host(&out.box_reg)?;
        for ((r, d), old) in refined.iter().zip(again.chunks_exact_mut(4)).zip(deltas.chunks_exact(4)) {
            if r.is_none() {
                d.copy_from_slice(old);
            }
        }
        Ok((next, again))
    }

    /// Saves the model directory `dir` (`config.json` + `heads.bpk`), creating it.
    ///
    /// # Errors
    /// I/O errors.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), DetectError> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|e| DetectError::io(dir, e))?;
        let cfg = dir.join(CONFIG_FILE);
        let json = serde_json::to_string_pretty(&self.config)
            .map_err(|e| DetectError::Json { path: cfg.clone(), message: e.to_string() })?;
        std::fs::write(&cfg, json).map_err(|e| DetectError::io(&cfg, e))?;
        cnn_backbones::weights::record::save_record(&self.heads, dir.join(WEIGHTS_FILE))?;
        Ok(())
    }

    /// Reads only the config of a model directory.
    ///
    /// # Errors
    /// A missing or unparsable `config.json`.
    pub fn read_config(dir: impl AsRef<Path>) -> Result<DenseCapConfig, DetectError> {
        let cfg = dir.as_ref().join(CONFIG_FILE);
        let text = std::fs::read_to_string(&cfg).map_err(|e| DetectError::io(&cfg, e))?;
        serde_json::from_str(&text).map_err(|e| DetectError::Json { path: cfg, message: e.to_string() })
    }

    /// Loads a model directory. With `expected`, the stored config must
    /// have the same backbone, classes, input size, anchors and depth options.
    /// Loading leaves `device`'s random stream as it was: the heads' layers
    /// are not drawn at random first, the record fills them.
    ///
    /// # Errors
    /// [`DetectError::ModelMismatch`] for another architecture or class list,
    /// or weights that do not fit the config; I/O and JSON errors.
    pub fn load(
        dir: impl AsRef<Path>,
        expected: Option<&DenseCapConfig>,
        device: &Device,
    ) -> Result<Self, DetectError> {
        let dir = dir.as_ref();
        let config = Self::read_config(dir)?;
        if let Some(e) = expected {
            let what = [
                (e.backbone != config.backbone, "backbone"),
                (e.classes != config.classes, "class list"),
                (e.longest_side_px != config.longest_side_px, "input size"),
                (e.anchors != config.anchors, "anchors"),
                (e.roi_size != config.roi_size, "RoI size"),
                (e.depth != config.depth, "depth options"),
                (e.tuned_blocks != config.tuned_blocks, "tuned blocks"),
                (e.feature_stride != config.feature_stride, "feature stride"),
                (e.box_branch != config.box_branch, "box branch"),
            ];
            let differ: Vec<&str> = what.iter().filter(|w| w.0).map(|w| w.1).collect();
            if !differ.is_empty() {
                return Err(DetectError::ModelMismatch {
                    path: dir.to_owned(),
                    message: format!("the model's {} differ from the ones asked for", differ.join(", ")),
                });
            }
        }
        let mut model = Self::skeleton(config, device)
            .map_err(|e| DetectError::ModelMismatch { path: dir.join(CONFIG_FILE), message: e.to_string() })?;
        cnn_backbones::weights::record::load_record(&mut model.heads, dir.join(WEIGHTS_FILE)).map_err(|e| match e {
            cnn_backbones::WeightsError::Mismatch(m) => {
                DetectError::ModelMismatch { path: dir.join(WEIGHTS_FILE), message: m.to_string() }
            }
            other => DetectError::Weights(other),
        })?;
        Ok(model)
    }

    /// Sets the test-time parameters (proposal counts, NMS, refinement
    /// passes) of a trained or loaded model, after checking them; the model
    /// keeps its old ones on error. Prefer this to writing
    /// `config.inference` directly.
    ///
    /// # Errors
    /// [`DetectError::InvalidConfig`] naming the bad field
    /// ([`InferenceParams::validate`]).
    pub fn set_inference(&mut self, params: InferenceParams) -> Result<(), DetectError> {
        params.validate()?;
        self.config.inference = params;
        Ok(())
    }

    /// An inference copy (no autodiff, dropout off).
    pub fn valid(&self) -> Self {
        Self { config: self.config.clone(), heads: self.heads.valid() }
    }
}

/// Proposals from per-anchor scores and regressions: the best
/// `p.pre_nms_top` by score, decoded, clipped to the `(w, h)` input, those
/// with a side under `p.min_box_px` dropped, NMS at `p.rpn_nms_iou`, at most
/// `keep` returned (best first). Scores may be logits or probabilities.
pub fn rank_proposals(
    scores: &[f32],
    deltas: &[f32],
    anchors: &[BoxXyxy],
    input_size: (usize, usize),
    p: &crate::config::InferenceParams,
    keep: usize,
) -> Vec<Proposal> {
    let (iw, ih) = (input_size.0 as u32, input_size.1 as u32);
    let mut order: Vec<usize> = (0..anchors.len()).filter(|&i| scores[i].is_finite()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    order.truncate(p.pre_nms_top);
    let mut boxes = Vec::with_capacity(order.len());
    let mut s = Vec::with_capacity(order.len());
    for i in order {
        let t = [deltas[4 * i], deltas[4 * i + 1], deltas[4 * i + 2], deltas[4 * i + 3]];
        let b = BoxXyxy::decode(&anchors[i], t).clip(iw, ih);
        if b.is_valid() && b.width() >= p.min_box_px && b.height() >= p.min_box_px {
            boxes.push(b);
            s.push(scores[i]);
        }
    }
    nms(&boxes, &s, p.rpn_nms_iou, keep).into_iter().map(|i| Proposal { bbox: boxes[i], score: s[i] }).collect()
}

/// The recognition head's outputs for a set of boxes, on the host.
#[derive(Debug, Clone, PartialEq)]
pub struct Regions {
    /// Boxes in network-input pixels: the proposals, or with
    /// `inference.refine_passes` = n > 1 the proposals refined n − 1 times.
    pub boxes: Vec<BoxXyxy>,
    /// `[r, classes + 1]` softmax probabilities, background first (of the
    /// proposals).
    pub probs: Vec<f32>,
    /// `[r, 4]` final box refinements of `boxes`.
    pub deltas: Vec<f32>,
    /// `[r, 1024]` region features (the SVM's input).
    pub features: Vec<f32>,
    /// Object classes.
    pub classes: usize,
}

impl Regions {
    /// The boxes in the original image's pixels.
    pub fn image_boxes(&self, features: &Features) -> Vec<BoxXyxy> {
        let (sx, sy) = features.scale_to_image();
        let iw = features.input_size.0 as u32;
        self.boxes.iter().map(|b| if features.flipped { b.flipped_x(iw) } else { *b }.scaled(sx, sy)).collect()
    }

    /// Width of a region feature vector.
    pub fn feature_len(&self) -> usize {
        if self.boxes.is_empty() { 0 } else { self.features.len() / self.boxes.len() }
    }
}

/// Restricts each `[classes + 1]` row of probabilities (background first)
/// to background and the `known` classes, renormalised.
pub fn restrict_rows(probs: &mut [f32], classes: usize, known: &BTreeSet<usize>) {
    for row in probs.chunks_exact_mut(classes + 1) {
        for (c, p) in row.iter_mut().enumerate().skip(1) {
            if !known.contains(&(c - 1)) {
                *p = 0.0;
            }
        }
        let s: f32 = row.iter().sum();
        if s > 0.0 {
            row.iter_mut().for_each(|p| *p /= s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MAX_REFINE_PASSES;

    #[test]
    fn initialisation_follows_the_seed() {
        let device = Device::default();
        let config = || DenseCapConfig::fast(vec!["a".into(), "b".into()]);
        let weights = |d: &DenseCap| d.heads.rpn.conv.weight.val().into_data().iter::<f32>().collect::<Vec<_>>();
        // Read after the next net's construction reseeded the device: the values were drawn at construction.
        let a = DenseCap::new(config(), &device).unwrap();
        let b = DenseCap::new(config(), &device).unwrap();
        let c = DenseCap::new_seeded(config(), INIT_SEED + 1, &device).unwrap();
        assert_eq!(weights(&a), weights(&b));
        assert_ne!(weights(&a), weights(&c));
    }

    /// That loading draws no random values is `tests/lazy_load.rs` (alone in
    /// its binary: the random stream is one per process).
    #[test]
    fn loading_restores_the_weights() {
        let device = Device::default();
        let config = DenseCapConfig::fast(vec!["a".into(), "b".into()]);
        let saved = DenseCap::new_seeded(config.clone(), 5, &device).unwrap();
        let dir = std::env::temp_dir().join(format!("densecap-load-{}", std::process::id()));
        saved.save(&dir).unwrap();
        let loaded = DenseCap::load(&dir, Some(&config), &device).unwrap();
        let fc = |d: &DenseCap| d.heads.head.fc1.weight.val().into_data().iter::<f32>().collect::<Vec<_>>();
        assert_eq!(fc(&loaded), fc(&saved));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn box_voting_moves_each_kept_box_to_its_class_candidates_mean() {
        let device = Device::default();
        let mut config = DenseCapConfig::fast(vec!["a".into(), "b".into()]);
        config.longest_side_px = 160;
        let mut model = DenseCap::new(config.clone(), &device).unwrap();
        let features = Features {
            tensor: Tensor::zeros([1, config.frozen_channels(), 8, 10], &device),
            fine: None,
            input_size: (160, 128),
            image_size: (160, 128),
            flipped: false,
        };
        // Two class-"a" candidates (IoU 80 / 120, so NMS keeps the first) and
        // a class-"b" one on the second box; rows: background, a, b.
        let boxes = vec![
            BoxXyxy::new(20.0, 20.0, 60.0, 60.0),
            BoxXyxy::new(28.0, 20.0, 68.0, 60.0),
            BoxXyxy::new(28.0, 20.0, 68.0, 60.0),
        ];
        let probs = vec![0.4, 0.6, 0.0, 0.8, 0.2, 0.0, 0.1, 0.0, 0.9];
        let regions = Regions { boxes, probs, deltas: vec![0.0; 12], features: Vec::new(), classes: 2 };
        let close = |b: BoxXyxy, want: [f32; 4]| b.to_array().iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-4);
        let plain = model.finish(&features, &regions, &regions.probs, 0);
        assert_eq!(plain.iter().map(|d| (d.class, d.score)).collect::<Vec<_>>(), [(1, 0.9), (0, 0.6)]);
        assert!(close(plain[1].bbox, regions.boxes[0].to_array()), "{:?}", plain[1].bbox);
        model.set_inference(InferenceParams { box_voting: true, ..model.config.inference }).unwrap();
        let voted = model.finish(&features, &regions, &regions.probs, 0);
        assert_eq!(voted.iter().map(|d| (d.class, d.score)).collect::<Vec<_>>(), [(1, 0.9), (0, 0.6)]);
        // Class a: x0 = (0.6·20 + 0.2·28) / 0.8 = 22, x1 = 62; class b alone keeps its box.
        assert!(close(voted[1].bbox, [22.0, 20.0, 62.0, 60.0]), "{:?}", voted[1].bbox);
        assert!(close(voted[0].bbox, regions.boxes[2].to_array()), "{:?}", voted[0].bbox);
    }

    #[test]
    fn each_refine_pass_applies_the_head_regression_at_the_refined_box() {
        let device = Device::default();
        let mut config = DenseCapConfig::fast(vec!["a".into()]);
        config.longest_side_px = 160;
        let mut model = DenseCap::new(config.clone(), &device).unwrap();
        // The head's regression is zero-initialised; its bias now moves every box right by a fifth of its width.
        let bias = Tensor::<1>::from_data(TensorData::new(vec![0.2f32, 0.0, 0.0, 0.0], [4]), &device);
        model.heads.head.box_reg.bias = Some(burn::module::Param::from_tensor(bias));
        let c = config.frozen_channels();
        let features = Features {
            tensor: Tensor::zeros([1, c, 8, 10], &device),
            fine: None,
            input_size: (160, 128),
            image_size: (160, 128),
            flipped: false,
        };
        let proposal = BoxXyxy::new(20.0, 20.0, 60.0, 80.0); // 40 px wide
        let one = model.regions_of(&features, vec![proposal]).unwrap();
        assert_eq!((one.boxes[0], &one.deltas[..]), (proposal, &[0.2, 0.0, 0.0, 0.0][..]));
        let three_passes = InferenceParams { refine_passes: 3, ..model.config.inference };
        model.set_inference(three_passes).unwrap();
        let three = model.regions_of(&features, vec![proposal]).unwrap();
        // Two passes moved the box by 8 px each; the third's regression is left for `finish`.
        let moved = three.boxes[0].to_array();
        for (got, want) in moved.iter().zip([36.0, 20.0, 76.0, 80.0]) {
            assert!((got - want).abs() < 1e-3, "{moved:?}");
        }
        assert_eq!(three.deltas, one.deltas);
        assert_eq!(three.probs, one.probs, "classes come from the first pass");
        // A refinement that leaves the image keeps box and regression: dropped at the end, as after one pass.
        let edge = BoxXyxy::new(150.0, 20.0, 159.0, 60.0);
        model.heads.head.box_reg.bias = Some(burn::module::Param::from_tensor(Tensor::<1>::from_data(
            TensorData::new(vec![5.0f32, 0.0, 0.0, 0.0], [4]),
            &device,
        )));
        let out = model.regions_of(&features, vec![edge]).unwrap();
        assert_eq!((out.boxes[0], &out.deltas[..]), (edge, &[5.0, 0.0, 0.0, 0.0][..]));
        assert!(model.finish(&features, &out, &out.probs, 0).is_empty());
        for passes in [0, MAX_REFINE_PASSES + 1] {
            let bad = InferenceParams { refine_passes: passes, ..model.config.inference };
            let err = model.set_inference(bad).unwrap_err();
            assert!(matches!(err, DetectError::InvalidConfig { field: "inference.refine_passes", .. }), "{err}");
            assert_eq!(model.config.inference, three_passes, "a refused setting leaves the model's");
        }
        let bad_nms = InferenceParams { final_nms_iou: f32::NAN, ..three_passes };
        assert!(matches!(
            model.set_inference(bad_nms),
            Err(DetectError::InvalidConfig { field: "inference.final_nms_iou", .. })
        ));
    }
}
