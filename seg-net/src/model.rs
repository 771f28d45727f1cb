//! The trained part of the segmenter and its model directory ([`SegNet`]),
//! and the whole segmenter on images ([`Segmenter`]).

use std::path::Path;

use burn::module::Module;
use burn::tensor::activation::softmax;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor};
use cnn_backbones::MbConvBlock;
use rgbd_fusion::RgbImage;

use crate::config::{STRIDE16_BLOCKS, SegNetConfig, Upsample};
use crate::error::SegError;
use crate::front::{FrontFeatures, FrozenFront};
use crate::net::{ContextProjection, SegHead};
use crate::probs::ClassScores;

/// Seed of [`SegNet::new`]'s initialisation.
pub const INIT_SEED: u64 = 0x5e9_4e7;

/// File of the config in a model directory.
pub const CONFIG_FILE: &str = "config.json";
/// File of the trained weights in a model directory.
pub const WEIGHTS_FILE: &str = "head.bpk";

/// A [`SegError::ModelMismatch`] about front features.
fn features_mismatch(message: String) -> SegError {
    SegError::ModelMismatch { path: "<features>".into(), message }
}

/// What [`check_part`] says about one optional part of the front's output.
struct OptionalPart {
    what: &'static str,
    unexpected: &'static str,
    missing: &'static str,
}

/// Checks an optional part of the front's output (`got`, its dims) against
/// what the net takes (`want`: `[items, channels]`, or `None` when it
/// takes none of it).
fn check_part(got: Option<[usize; 4]>, want: Option<[usize; 2]>, part: OptionalPart) -> Result<(), SegError> {
    match (got, want) {
        (None, None) => Ok(()),
        (Some(t), Some(w)) if t[..2] == w => Ok(()),
        (Some(t), Some([n, c])) => {
            Err(features_mismatch(format!("{} is {t:?}, the net takes {n} items of {c} channels", part.what)))
        }
        (Some(_), None) => Err(features_mismatch(part.unexpected.into())),
        (None, Some(_)) => Err(features_mismatch(part.missing.into())),
    }
}

/// A tensor's values on the host.
pub(crate) fn to_host<const D: usize>(t: &Tensor<D>) -> Result<Vec<f32>, SegError> {
    t.to_data().try_to_vec::<f32>().map_err(|e| SegError::InvalidInput(format!("tensor read-back: {e:?}")))
}

/// Probabilities `[1, p, h, w]` resized to `[out_h, out_w]` the config's
/// way (the differentiable twin of [`ClassScores::resized`]).
pub(crate) fn upsample_probs(probs: Tensor<4>, mode: Upsample, [h, w]: [usize; 2]) -> Tensor<4> {
    let [_, _, lh, lw] = probs.dims();
    if (lh, lw) == (h, w) {
        return probs;
    }
    let mode = match mode {
        Upsample::Nearest => InterpolateMode::Nearest,
        Upsample::Bilinear => InterpolateMode::Bilinear,
    };
    interpolate(probs, InterpolateOptions::new(mode).with_align_corners(false).with_output_size([h, w]))
}

/// The trained layers with their config; a model is a directory of
/// `config.json` + `head.bpk`.
#[derive(Debug, Clone)]
pub struct SegNet {
    /// Shape and input of the net.
    pub config: SegNetConfig,
    /// The three trained layers.
    pub head: SegHead,
}

impl SegNet {
    /// A fresh (untrained) net for `config`, initialised from seed
    /// [`INIT_SEED`] (so training runs are repeatable; this seeds `device`'s
    /// random number generator).
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`].
    pub fn new(config: SegNetConfig, device: &Device) -> Result<Self, SegError> {
        Self::new_seeded(config, INIT_SEED, device)
    }

    /// [`SegNet::new`] initialised from `seed`.
    ///
    /// A config with [`SegNetConfig::tuned_blocks`] is refused: its tuned
    /// blocks start from the pretrained ones ([`SegNet::from_pretrained`]).
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`].
    pub fn new_seeded(config: SegNetConfig, seed: u64, device: &Device) -> Result<Self, SegError> {
        if config.tuned_blocks > 0 {
            return Err(SegError::InvalidConfig {
                field: "tuned_blocks",
                message: "fine-tuned blocks start from the pretrained ones: use SegNet::from_pretrained".into(),
            });
        }
        Self::build(config, Some(seed), Vec::new(), device)
    }

    /// A net for `front`'s config with fresh layers (from `seed`) and, when
    /// the config fine-tunes blocks, those blocks copied from the front's
    /// pretrained network onto `device` (the training device, usually with
    /// autodiff, where they are made trainable).
    ///
    /// # Errors
    /// [`SegError::InvalidConfig`].
    pub fn from_pretrained(front: &FrozenFront, seed: u64, device: &Device) -> Result<Self, SegError> {
        let tuned = front.pretrained_tuned_blocks()?.into_iter().map(|b| b.for_training(device)).collect();
        Self::build(front.config().clone(), Some(seed), tuned, device)
    }

    /// The net of `config`; with `seed`, its fresh layers drawn from it
    /// now, without, left lazy (a skeleton whose values a record replaces
    /// without any being drawn).
    fn build(
        config: SegNetConfig,
        seed: Option<u64>,
        tuned: Vec<MbConvBlock>,
        device: &Device,
    ) -> Result<Self, SegError> {
        config.validate()?;
        let make = || {
            let mut head = SegHead::new(config.feature_channels(), config.planes(), &config.head, device);
            head.tuned = tuned;
            head.context = config.context_channels().map(|c| ContextProjection::new(c, config.context, device));
            head
        };
        let head = match seed {
            Some(seed) => cnn_backbones::layers::build_seeded(device, seed, make),
            None => make(),
        };
        Ok(Self { config, head })
    }

    /// A net of `config` whose tuned blocks (if any) are random stand-ins
    /// of the right shapes, for loading trained weights into.
    fn skeleton(config: SegNetConfig, device: &Device) -> Result<Self, SegError> {
        config.validate()?; // tuned_blocks ≤ MAX_TUNED_BLOCKS from here
        let tuned = (STRIDE16_BLOCKS - config.tuned_blocks..STRIDE16_BLOCKS)
            .map(|i| MbConvBlock::random(i, INIT_SEED, device))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| SegError::InvalidConfig {
                field: "tuned_blocks",
                message: format!("{} blocks are not in the backbone", config.tuned_blocks),
            })?;
        // Left lazy: the record replaces every value, none need drawing.
        Self::build(config, None, tuned, device)
    }

    /// Checks front output shapes (`frozen` = [`FrontFeatures::tensor`]'s,
    /// `tuned` = [`FrontFeatures::tuned_input`]'s, `context` =
    /// [`FrontFeatures::context`]'s) against this net.
    pub(crate) fn check_shapes(
        &self,
        frozen: [usize; 4],
        tuned: Option<[usize; 4]>,
        context: Option<[usize; 4]>,
    ) -> Result<(), SegError> {
        let c = &self.config;
        check_part(
            context,
            c.context_channels().map(|ch| [1, ch]),
            OptionalPart {
                what: "the stride-32 context",
                unexpected: "features with stride-32 context, the net takes none",
                missing: "the net reads stride-32 context: features from its own front needed",
            },
        )?;
        if frozen[1] != c.frozen_channels() {
            return Err(features_mismatch(format!(
                "features have {} channels, the net takes {}{}",
                frozen[1],
                c.frozen_channels(),
                if c.tuned_blocks > 0 { " (it fine-tunes blocks of the front)" } else { "" }
            )));
        }
        check_part(
            tuned,
            c.tuned_input_channels().map(|ch| [c.branches(), ch]),
            OptionalPart {
                what: "the tuned blocks' input",
                unexpected: "features for fine-tuned blocks, the net tunes none",
                missing: "the net fine-tunes blocks of the front: features from its own front needed",
            },
        )
    }

    /// Checks that `f` came from a front of this config.
    ///
    /// # Errors
    /// [`SegError::ModelMismatch`] for another channel count, or features
    /// of a front that stops elsewhere (fine-tuned blocks or not).
    pub fn check_features(&self, f: &FrontFeatures) -> Result<(), SegError> {
        self.check_shapes(
            f.tensor.dims(),
            f.tuned_input.as_ref().map(|t| t.dims()),
            f.context.as_ref().map(|t| t.dims()),
        )
    }

    /// Logits at the front's stride, `[1, planes, h/s, w/s]`.
    ///
    /// # Errors
    /// As [`SegNet::check_features`].
    pub fn logits(&self, f: &FrontFeatures) -> Result<Tensor<4>, SegError> {
        self.check_features(f)?;
        Ok(self.head.forward(self.head.trunk(f.tensor.clone(), f.tuned_input.clone(), f.context.clone())))
    }

    /// Per-pixel class probabilities at the original image size (undoing
    /// a mirror of the input): softmax at the front's stride, then
    /// resampled ([`crate::config::Upsample`]).
    ///
    /// # Errors
    /// As [`SegNet::check_features`]; tensor read-back failures.
    pub fn segment(&self, f: &FrontFeatures) -> Result<ClassScores, SegError> {
        self.segment_views(std::slice::from_ref(f))
    }

    /// [`SegNet::segment`] over several views of one image (from
    /// [`FrozenFront::extract_views`]: the image and its mirror, test-time
    /// flip): each view's probabilities, a mirrored one's mirrored back,
    /// averaged at the front's stride, then resampled.
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] for no views or views of different image
    /// or input sizes; as [`SegNet::segment`].
    pub fn segment_views(&self, views: &[FrontFeatures]) -> Result<ClassScores, SegError> {
        let Some(first) = views.first() else {
            return Err(SegError::InvalidInput("no views to segment".into()));
        };
        let probs = |f: &FrontFeatures| -> Result<Tensor<4>, SegError> {
            if (f.image_size, f.input_size) != (first.image_size, first.input_size) {
                return Err(SegError::InvalidInput(format!(
                    "views of different images: {:?} (input {:?}) and {:?} (input {:?})",
                    first.image_size, first.input_size, f.image_size, f.input_size
                )));
            }
            let logits = self.logits(f)?;
            let logits = if f.flipped { logits.flip([3]) } else { logits };
            Ok(softmax(logits, 1)) // [1, planes, h/s, w/s]
        };
        let mut sum = probs(first)?;
        for f in &views[1..] {
            sum = sum + probs(f)?;
        }
        let mean = if views.len() > 1 { sum.div_scalar(views.len() as f32) } else { sum };
        let [_, _, fh, fw] = mean.dims();
        let coarse = ClassScores::new(fw as u32, fh as u32, self.config.planes(), to_host(&mean)?)?;
        let (w, h) = first.image_size;
        Ok(coarse.resized(w, h, self.config.upsample))
    }

    /// Writes `config.json` and `head.bpk` into `dir` (created if missing).
    ///
    /// # Errors
    /// I/O and serialisation errors.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), SegError> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|e| SegError::io(dir, e))?;
        let cfg = dir.join(CONFIG_FILE);
        let json = serde_json::to_string_pretty(&self.config)
            .map_err(|e| SegError::Json { path: cfg.clone(), message: e.to_string() })?;
        std::fs::write(&cfg, json).map_err(|e| SegError::io(&cfg, e))?;
        cnn_backbones::weights::record::save_record(&self.head, dir.join(WEIGHTS_FILE))?;
        Ok(())
    }

    /// Reads only the config of a model directory.
    ///
    /// # Errors
    /// A missing or unparsable `config.json`.
    pub fn read_config(dir: impl AsRef<Path>) -> Result<SegNetConfig, SegError> {
        let cfg = dir.as_ref().join(CONFIG_FILE);
        let text = std::fs::read_to_string(&cfg).map_err(|e| SegError::io(&cfg, e))?;
        serde_json::from_str(&text).map_err(|e| SegError::Json { path: cfg, message: e.to_string() })
    }

    /// Loads a model directory. With `expected`, the stored config must be
    /// equal to it (same classes, front, depth input, head and input size).
    /// Loading leaves `device`'s random stream as it was: the trained
    /// layers are not drawn at random first, the record fills them.
    ///
    /// # Errors
    /// [`SegError::ModelMismatch`] naming what differs, or for weights of
    /// another shape than the config says; I/O and parse errors.
    pub fn load(dir: impl AsRef<Path>, expected: Option<&SegNetConfig>, device: &Device) -> Result<Self, SegError> {
        let dir = dir.as_ref();
        let config = Self::read_config(dir)?;
        if let Some(e) = expected {
            let what = [
                (e.classes != config.classes, "class list"),
                (e.front != config.front, "front"),
                (e.depth != config.depth, "depth input"),
                (e.head != config.head, "trained layers"),
                (e.upsample != config.upsample, "upsampling"),
                (e.max_side_px != config.max_side_px, "input size"),
                (e.tuned_blocks != config.tuned_blocks, "tuned blocks"),
                (e.context != config.context, "stride-32 context"),
            ];
            let differ: Vec<&str> = what.iter().filter(|w| w.0).map(|w| w.1).collect();
            if !differ.is_empty() {
                return Err(SegError::ModelMismatch {
                    path: dir.to_owned(),
                    message: format!("the model's {} differ from the ones asked for", differ.join(", ")),
                });
            }
        }
        let mut model = Self::skeleton(config, device)
            .map_err(|e| SegError::ModelMismatch { path: dir.join(CONFIG_FILE), message: e.to_string() })?;
        cnn_backbones::weights::record::load_record(&mut model.head, dir.join(WEIGHTS_FILE)).map_err(|e| match e {
            cnn_backbones::WeightsError::Mismatch(m) => {
                SegError::ModelMismatch { path: dir.join(WEIGHTS_FILE), message: m.to_string() }
            }
            other => SegError::Weights(other),
        })?;
        Ok(model)
    }

    /// An inference copy (no autodiff, dropout off).
    pub fn valid(&self) -> Self {
        Self { config: self.config.clone(), head: self.head.valid() }
    }
}

/// A frozen front and a trained net of the same config: segmentation from images.
#[derive(Debug)]
pub struct Segmenter {
    front: FrozenFront,
    net: SegNet,
    flip_test: bool,
}

impl Segmenter {
    /// Joins `front` and `net` (an inference copy of it is kept).
    ///
    /// # Errors
    /// [`SegError::ModelMismatch`] when their configs differ.
    pub fn new(front: FrozenFront, net: &SegNet) -> Result<Self, SegError> {
        if front.config() != &net.config {
            return Err(SegError::ModelMismatch {
                path: "<segmenter>".into(),
                message: "the front and the net were built for different configs".into(),
            });
        }
        Ok(Self { front, net: net.valid(), flip_test: false })
    }

    /// With `on`, [`Segmenter::segment`] averages the image's and its
    /// mirror's probabilities (test-time flip, [`SegNet::segment_views`]):
    /// twice the time. Off by default; a choice at test time, not part of
    /// the model.
    #[must_use]
    pub fn with_flip_test(self, on: bool) -> Self {
        Self { flip_test: on, ..self }
    }

    /// Whether [`Segmenter::segment`] flips at test time.
    pub fn flip_test(&self) -> bool {
        self.flip_test
    }

    /// The config.
    pub fn config(&self) -> &SegNetConfig {
        &self.net.config
    }

    /// Class probabilities of `rgb` with its 3-channel depth image
    /// ([`crate::front::encode_depth`]; `None` for an RGB-only config).
    ///
    /// # Errors
    /// As [`FrozenFront::extract`].
    pub fn segment(&self, rgb: &RgbImage, depth: Option<&RgbImage>) -> Result<ClassScores, SegError> {
        self.net.segment_views(&self.front.extract_views(rgb, depth, self.flip_test)?)
    }
}

#[cfg(test)]
mod tests {
    use burn::module::{Module, ModuleVisitor, Param};
    use burn::tensor::Tensor;

    use super::*;

    /// Every float parameter of `m`, in visiting order.
    fn parameters(m: &impl Module) -> Vec<f32> {
        struct Collect(Vec<f32>);
        impl ModuleVisitor for Collect {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                self.0.extend(p.val().into_data().iter::<f32>());
            }
        }
        let mut c = Collect(Vec::new());
        m.visit(&mut c);
        c.0
    }

    #[test]
    fn initialisation_follows_the_seed() {
        let device = Device::default();
        let config = || SegNetConfig::fast(vec!["a".into(), "b".into()]);
        let a = SegNet::new(config(), &device).unwrap();
        let b = SegNet::new(config(), &device).unwrap();
        let c = SegNet::new_seeded(config(), INIT_SEED + 1, &device).unwrap();
        let pa = parameters(&a.head);
        assert!(!pa.is_empty());
        assert!(pa == parameters(&b.head));
        assert!(pa != parameters(&c.head));
    }
}
