//! A trained model folder (detector + segmenter of one setup), training it
//! on labelled toolbox-layout frames, and loading it.
//!
//! Layout of `MODEL_DIR`: `clutter-model.json` (the manifest: setup, class
//! list, what it was trained on and how long it took), `detector/`
//! (densecap-net's model folder), `segmenter/` (seg-net's) and
//! `checkpoints/` (per-epoch state, so an interrupted `clutter train`
//! resumes). The manifest is written last: a folder without one is not a
//! model.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::dataset::{DataSet, FrameRef};
use crate::prepare::{crop_view, prepare_depth};
use crate::setup::Setup;

/// The manifest's file name.
pub const MANIFEST_FILE: &str = "clutter-model.json";
/// Version of the model-folder layout.
pub const MODEL_FORMAT: u32 = 1;

/// What `MODEL_DIR/clutter-model.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelManifest {
    /// [`MODEL_FORMAT`] of the writer.
    pub format: u32,
    /// The setup the nets were trained for (depth encoding, input sizes, classes).
    pub setup: Setup,
    /// Training frames (`folder/frame-N`).
    pub trained_on: Vec<String>,
    /// Detector epochs.
    pub detector_epochs: usize,
    /// Segmenter epochs.
    pub segmenter_epochs: usize,
    /// Wall times, s.
    pub times_s: TrainTimes,
}

/// Wall times of a training run, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrainTimes {
    /// Reading frames and preparing their depth.
    pub load: f64,
    /// Detector: backbone features of the training views.
    pub detector_features: f64,
    /// Detector: training epochs.
    pub detector_train: f64,
    /// Segmenter: frozen-front features of the training views.
    pub segmenter_features: f64,
    /// Segmenter: training epochs.
    pub segmenter_train: f64,
}

/// Options of [`train_models`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// Detector epochs.
    pub detector_epochs: usize,
    /// Segmenter epochs.
    pub segmenter_epochs: usize,
    /// Seed of the nets' initialisation, sampling, shuffling and dropout.
    pub seed: u64,
    /// Train on mirrored views too.
    pub flips: bool,
    /// The EfficientNet-Lite0 ImageNet weights.
    pub weights: PathBuf,
    /// Write per-epoch checkpoints under `out/checkpoints` (an interrupted
    /// run resumes from them; costs a write of the heads and optimizer
    /// state per epoch, ≈ 0.4 GB for the detector).
    pub checkpoints: bool,
}

impl TrainOptions {
    /// The setup's `clutter train` epochs, seed 1, mirroring, the default weight file.
    pub fn for_setup(setup: &Setup) -> Self {
        Self {
            detector_epochs: setup.detector.epochs,
            segmenter_epochs: setup.segmenter.epochs,
            seed: 1,
            flips: true,
            weights: default_weights(),
            checkpoints: true,
        }
    }
}

/// Where `scripts/fetch-weights.sh` puts the backbone weights.
pub fn default_weights() -> PathBuf {
    cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE)
}

/// A training step for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainStage {
    /// Reading frames, filling and encoding depth.
    Load,
    /// Detector backbone features.
    DetectorFeatures,
    /// Detector epochs.
    Detector,
    /// Segmenter front features.
    SegmenterFeatures,
    /// Segmenter epochs.
    Segmenter,
}

impl TrainStage {
    /// A short label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Load => "loading frames",
            Self::DetectorFeatures => "detector features",
            Self::Detector => "detector epochs",
            Self::SegmenterFeatures => "segmenter features",
            Self::Segmenter => "segmenter epochs",
        }
    }
}

fn weights_context(path: &Path) -> String {
    format!("loading the backbone weights {} (run scripts/fetch-weights.sh)", path.display())
}

/// One labelled frame as both nets' trainers (and the evaluation) want it.
pub(crate) struct TrainFrame {
    /// The segmenter's view: colour, labels, known classes.
    pub(crate) seg: seg_net::data::SegFrame,
    /// The detector's view: boxes, prepared depth (and HHA when it reads it).
    pub(crate) det: densecap_net::data::LabelledFrame,
    /// The prepared depth image both nets read.
    pub(crate) depth_image: rgbd_fusion::RgbImage,
}

/// Loads frames `indices` of `set` with image ids from `first_id`; `progress(done, total)`.
pub(crate) fn load_frames(
    setup: &Setup,
    set: &DataSet,
    indices: &[usize],
    first_id: u64,
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<Vec<TrainFrame>> {
    let mut out = Vec::with_capacity(indices.len());
    for (k, &i) in indices.iter().enumerate() {
        let f = set.frames.get(i).with_context(|| format!("frame {i} of {} labelled frames", set.frames.len()))?;
        out.push(load_frame(setup, f, first_id + k as u64)?);
        progress(k + 1, indices.len());
    }
    Ok(out)
}

fn load_frame(setup: &Setup, f: &FrameRef, id: u64) -> anyhow::Result<TrainFrame> {
    let what = || format!("{}/{}", f.dir.display(), f.name);
    let range = Some(f.index..f.index + 1);
    let mut seg = seg_net::data::load_toolbox_frames(&f.dir, &setup.classes, range.clone()).with_context(what)?;
    let mut det =
        densecap_net::data::load_toolbox_frames(&f.dir, &setup.classes, range, false, id).with_context(what)?;
    let (Some(mut seg), Some(mut det)) = (seg.pop(), det.pop()) else { bail!("{}: no labelled frame", what()) };
    if let Some(c) = setup.crop {
        (seg.rgb, seg.depth, seg.cam) = crop_view(setup, seg.rgb, seg.depth, seg.cam).with_context(what)?;
        seg.labels = seg.labels.cropped(c)?;
        (det.rgb, det.cam) = (seg.rgb.clone(), seg.cam);
        let (dx, dy) = (c.x0 as f32, c.y0 as f32);
        det.objects = det
            .objects
            .iter()
            .map(|&(k, b)| {
                (k, densecap_net::BoxXyxy::new(b.x0 - dx, b.y0 - dy, b.x1 - dx, b.y1 - dy).clip(c.width, c.height))
            })
            .filter(|(_, b)| b.is_valid())
            .collect();
    }
    let prepared = prepare_depth(setup, &seg.rgb, &seg.depth, None, &seg.cam).with_context(what)?;
    det.depth = prepared.depth;
    if setup.detector_config().depth.needs_hha() {
        det.hha = Some(prepared.image.clone());
    }
    Ok(TrainFrame { seg, det, depth_image: prepared.image })
}

/// Trains the detector and the segmenter of `setup` on `frames` of `set`
/// and writes the model folder `out` (module doc). `progress(stage, done,
/// total)` is called as work proceeds.
///
/// # Errors
/// Missing backbone weights, unreadable frames, labels naming classes the
/// setup does not list, a set without objects, I/O errors.
pub fn train_models(
    setup: &Setup,
    set: &DataSet,
    frames: &[usize],
    opts: &TrainOptions,
    out: &Path,
    mut progress: impl FnMut(TrainStage, usize, usize),
) -> anyhow::Result<ModelManifest> {
    check_training_set(setup, set, frames)?;
    let mut times = TrainTimes::default();
    let t = Instant::now();
    let loaded = load_frames(setup, set, frames, 0, |d, n| progress(TrainStage::Load, d, n))?;
    times.load = t.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let _ = std::fs::remove_file(out.join(MANIFEST_FILE));
    // One net's cache at a time: the detector's is dropped before the segmenter's is built.
    let (cache, seconds) = detector_cache(setup, &loaded, opts, &mut progress)?;
    times.detector_features = seconds;
    times.detector_train = train_detector(setup, &cache, opts, out, &mut progress)?;
    drop(cache);
    let (cache, seconds) = segmenter_cache(setup, &loaded, opts, &mut progress)?;
    times.segmenter_features = seconds;
    times.segmenter_train = train_segmenter(setup, &cache, opts, out, &mut progress)?;
    write_manifest(setup, set, frames, opts, times, out)
}

/// A data set fit to train `setup` on `frames` of it.
fn check_training_set(setup: &Setup, set: &DataSet, frames: &[usize]) -> anyhow::Result<()> {
    if let Some(classes) = &set.classes
        && classes != &setup.classes
    {
        bail!(
            "the data set's class list ({} classes, dataset.json) differs from setup {:?}'s ({} classes)",
            classes.len(),
            setup.name,
            setup.classes.len()
        );
    }
    if frames.is_empty() {
        bail!("no training frames");
    }
    Ok(())
}

/// What the frozen layers of both nets compute on a set of loaded frames
/// (and their mirror images), kept so that several models can be trained
/// on parts of it: cross-validation runs the backbones once per frame, not
/// once per fold.
pub(crate) struct SharedFeatures {
    /// The detector's backbone features, one item per frame.
    detector: densecap_net::FeatureCache,
    /// The segmenter's front features, one entry per frame.
    segmenter: seg_net::FeatureCache,
    /// Index in the data set of each cached frame.
    set_frames: Vec<usize>,
    /// Wall times of the two caches, s.
    pub(crate) detector_s: f64,
    /// See `detector_s`.
    pub(crate) segmenter_s: f64,
}

impl SharedFeatures {
    /// Runs both frozen parts on `loaded`, which are frames `set_frames` of the data set.
    pub(crate) fn compute(
        setup: &Setup,
        loaded: &[TrainFrame],
        set_frames: &[usize],
        opts: &TrainOptions,
        mut progress: impl FnMut(TrainStage, usize, usize),
    ) -> anyhow::Result<Self> {
        let (detector, detector_s) = detector_cache(setup, loaded, opts, &mut progress)?;
        let (segmenter, segmenter_s) = segmenter_cache(setup, loaded, opts, &mut progress)?;
        anyhow::ensure!(
            loaded.len() == set_frames.len(),
            "{} frames loaded, {} indices",
            loaded.len(),
            set_frames.len()
        );
        Ok(Self { detector, segmenter, set_frames: set_frames.to_vec(), detector_s, segmenter_s })
    }

    /// Trains both nets on `frames` (indices into the loaded frames) of
    /// `set` and writes the model folder `out`; the
    /// manifest's feature times are zero (they were paid once, in
    /// [`SharedFeatures::compute`]).
    pub(crate) fn train(
        &self,
        setup: &Setup,
        set: &DataSet,
        frames: &[usize],
        opts: &TrainOptions,
        out: &Path,
        mut progress: impl FnMut(TrainStage, usize, usize),
    ) -> anyhow::Result<ModelManifest> {
        let of_set: Vec<usize> = frames
            .iter()
            .map(|&i| {
                self.set_frames
                    .get(i)
                    .copied()
                    .with_context(|| format!("frame {i} of {} loaded", self.set_frames.len()))
            })
            .collect::<anyhow::Result<_>>()?;
        check_training_set(setup, set, &of_set)?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let _ = std::fs::remove_file(out.join(MANIFEST_FILE));
        let detector_train = train_detector(setup, &self.detector.subset(frames)?, opts, out, &mut progress)?;
        let segmenter_train = train_segmenter(setup, &self.segmenter.subset(frames)?, opts, out, &mut progress)?;
        let times = TrainTimes { detector_train, segmenter_train, ..TrainTimes::default() };
        write_manifest(setup, set, &of_set, opts, times, out)
    }
}

/// The detector's backbone features of `loaded` and their wall time, s.
fn detector_cache(
    setup: &Setup,
    loaded: &[TrainFrame],
    opts: &TrainOptions,
    progress: &mut impl FnMut(TrainStage, usize, usize),
) -> anyhow::Result<(densecap_net::FeatureCache, f64)> {
    let t = Instant::now();
    let extractor = densecap_net::FeatureExtractor::load(&setup.detector_config(), &opts.weights, &Device::default())
        .with_context(|| weights_context(&opts.weights))?;
    let det_frames: Vec<_> = loaded.iter().map(|f| f.det.clone()).collect();
    let cache = densecap_net::eval::cache_frames(&extractor, &det_frames, opts.flips, |d, n| {
        progress(TrainStage::DetectorFeatures, d, n);
    })?;
    Ok((cache, t.elapsed().as_secs_f64()))
}

/// Trains the detector on `cache`, writes `out/detector`; the wall time, s.
fn train_detector(
    setup: &Setup,
    cache: &densecap_net::FeatureCache,
    opts: &TrainOptions,
    out: &Path,
    progress: &mut impl FnMut(TrainStage, usize, usize),
) -> anyhow::Result<f64> {
    let t = Instant::now();
    let mut tc = densecap_net::TrainConfig::short(opts.detector_epochs);
    tc.seed = opts.seed;
    tc.flips = opts.flips;
    tc.weights.scale_box(setup.detector.box_loss_scale);
    let config = setup.detector_config();
    let device = Device::default().autodiff();
    let mut detector = if config.tuned_blocks == 0 {
        densecap_net::DenseCap::new_seeded(config, opts.seed, &device)?
    } else {
        // The extractor only lends the pretrained blocks a fine-tuned detector starts from.
        let extractor = densecap_net::FeatureExtractor::load(&config, &opts.weights, &Device::default())
            .with_context(|| weights_context(&opts.weights))?;
        densecap_net::DenseCap::from_pretrained(&extractor, opts.seed, &device)?
    };
    let total = opts.detector_epochs;
    densecap_net::train::train(
        &mut detector,
        cache,
        &tc,
        opts.checkpoints.then(|| out.join("checkpoints/detector")).as_deref(),
        |p| {
            if p.step == p.steps {
                progress(TrainStage::Detector, p.epoch + 1, total);
            }
        },
    )?;
    detector.valid().save(out.join("detector"))?;
    Ok(t.elapsed().as_secs_f64())
}

/// The segmenter's front features of `loaded` and their wall time, s.
fn segmenter_cache(
    setup: &Setup,
    loaded: &[TrainFrame],
    opts: &TrainOptions,
    progress: &mut impl FnMut(TrainStage, usize, usize),
) -> anyhow::Result<(seg_net::FeatureCache, f64)> {
    let t = Instant::now();
    let config = setup.seg_config();
    let front = seg_net::FrozenFront::load(&config, &opts.weights, &Device::default())
        .with_context(|| weights_context(&opts.weights))?;
    let mut cache = seg_net::FeatureCache::new(config.planes(), 2);
    for (k, f) in loaded.iter().enumerate() {
        cache.add(&front, &f.seg.rgb, Some(&f.depth_image), &f.seg.labels, opts.flips)?;
        progress(TrainStage::SegmenterFeatures, k + 1, loaded.len());
    }
    Ok((cache, t.elapsed().as_secs_f64()))
}

/// Trains the segmenter on `cache`, writes `out/segmenter`; the wall time, s.
fn train_segmenter(
    setup: &Setup,
    cache: &seg_net::FeatureCache,
    opts: &TrainOptions,
    out: &Path,
    progress: &mut impl FnMut(TrainStage, usize, usize),
) -> anyhow::Result<f64> {
    let t = Instant::now();
    let mut tc = seg_net::TrainConfig::paper(opts.segmenter_epochs);
    tc.seed = opts.seed;
    tc.flips = opts.flips;
    let config = setup.seg_config();
    let device = Device::default().autodiff();
    let mut net = if config.tuned_blocks == 0 {
        seg_net::SegNet::new_seeded(config, opts.seed, &device)?
    } else {
        // The front only lends the pretrained blocks a fine-tuned segmenter starts from.
        let front = seg_net::FrozenFront::load(&config, &opts.weights, &Device::default())
            .with_context(|| weights_context(&opts.weights))?;
        seg_net::SegNet::from_pretrained(&front, opts.seed, &device)?
    };
    let total = opts.segmenter_epochs;
    seg_net::train::train(
        &mut net,
        cache,
        &tc,
        opts.checkpoints.then(|| out.join("checkpoints/segmenter")).as_deref(),
        |p| {
            if p.step == p.steps {
                progress(TrainStage::Segmenter, p.epoch + 1, total);
            }
        },
    )?;
    net.valid().save(out.join("segmenter"))?;
    Ok(t.elapsed().as_secs_f64())
}

/// Writes `out/clutter-model.json` (last: it marks the folder complete).
fn write_manifest(
    setup: &Setup,
    set: &DataSet,
    frames: &[usize],
    opts: &TrainOptions,
    times: TrainTimes,
    out: &Path,
) -> anyhow::Result<ModelManifest> {
    let manifest = ModelManifest {
        format: MODEL_FORMAT,
        setup: setup.clone(),
        trained_on: frames.iter().map(|&i| format!("{}/{}", set.frames[i].dir.display(), set.frames[i].name)).collect(),
        detector_epochs: opts.detector_epochs,
        segmenter_epochs: opts.segmenter_epochs,
        times_s: times,
    };
    let path = out.join(MANIFEST_FILE);
    std::fs::write(&path, serde_json::to_string_pretty(&manifest)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(manifest)
}

/// A loaded model folder: both nets, ready for inference.
#[derive(Debug)]
pub struct Models {
    /// The manifest.
    pub manifest: ModelManifest,
    /// The detector's backbone.
    pub extractor: densecap_net::FeatureExtractor,
    /// The detector's heads.
    pub detector: densecap_net::DenseCap,
    /// The segmenter (front + trained layers).
    pub segmenter: seg_net::Segmenter,
}

impl Models {
    /// Reads only the manifest of `dir`.
    ///
    /// # Errors
    /// A folder without a manifest (not a trained model), an unparsable one,
    /// one of another format version.
    pub fn read_manifest(dir: &Path) -> anyhow::Result<ModelManifest> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{} is not a trained model folder (no {MANIFEST_FILE})", dir.display()))?;
        let m: ModelManifest = serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if m.format != MODEL_FORMAT {
            bail!("{}: model format {} (this build reads {MODEL_FORMAT})", path.display(), m.format);
        }
        Ok(m)
    }

    /// Loads `dir`; with `setup`, the model must have been trained for it
    /// (same classes, depth encoding and input sizes).
    ///
    /// # Errors
    /// As [`Models::read_manifest`]; a model for another setup or class
    /// list; weights that do not fit their configs; missing backbone weights.
    pub fn load(dir: &Path, setup: Option<&Setup>, weights: &Path) -> anyhow::Result<Self> {
        let manifest = Self::read_manifest(dir)?;
        if let Some(s) = setup {
            let m = &manifest.setup;
            let differ: Vec<&str> = [
                (m.classes != s.classes, "class list"),
                (m.depth_encoding != s.depth_encoding, "depth encoding"),
                (m.fill_depth != s.fill_depth, "depth fill"),
                (m.crop != s.crop, "crop"),
                (m.detector.longest_side_px != s.detector.longest_side_px, "detector input size"),
                (m.detector.hha_concat != s.detector.hha_concat, "detector depth input"),
                (m.detector.tuned_blocks != s.detector.tuned_blocks, "detector fine-tuned blocks"),
                (m.detector.feature_stride != s.detector.feature_stride, "detector feature stride"),
                (m.detector.small_anchors != s.detector.small_anchors, "detector anchors"),
                (m.segmenter.preset != s.segmenter.preset, "segmenter preset"),
                (m.segmenter.tuned_blocks != s.segmenter.tuned_blocks, "segmenter fine-tuned blocks"),
                (m.seg_config().max_side_px != s.seg_config().max_side_px, "segmenter input size"),
                (m.seg_config().context != s.seg_config().context, "segmenter context"),
            ]
            .into_iter()
            .filter_map(|(d, what)| d.then_some(what))
            .collect();
            if !differ.is_empty() {
                bail!(
                    "the model in {} was trained for setup {:?}; its {} differ from setup {:?}'s",
                    dir.display(),
                    m.name,
                    differ.join(", "),
                    s.name
                );
            }
        }
        let trained = &manifest.setup;
        let device = Device::default();
        let det_config = trained.detector_config();
        let mut detector = densecap_net::DenseCap::load(dir.join("detector"), Some(&det_config), &device)?;
        let extractor = densecap_net::FeatureExtractor::load(&det_config, weights, &device)
            .with_context(|| weights_context(weights))?;
        let seg_config = trained.seg_config();
        let net = seg_net::SegNet::load(dir.join("segmenter"), Some(&seg_config), &device)?;
        let front =
            seg_net::FrozenFront::load(&seg_config, weights, &device).with_context(|| weights_context(weights))?;
        // Test-time choices, both nets': the caller's setup decides, else the training one.
        let run = setup.unwrap_or(trained);
        let segmenter = seg_net::Segmenter::new(front, &net)?.with_flip_test(run.segmenter.flip_test);
        detector.set_inference(run.detector.test_time(detector.config.inference))?;
        Ok(Self { manifest, extractor, detector, segmenter })
    }

    /// The class list.
    pub fn classes(&self) -> &[String] {
        &self.manifest.setup.classes
    }
}

#[cfg(test)]
mod tests;
