#![allow(dead_code)] // each example uses part of this module
//! What the evaluation examples share: options, loading toolbox-layout
//! frames with their depth encoding, training on cached features, scoring
//! (segmentation alone and combined with densecap-net's detections).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use burn::tensor::Device;
use rgbd_fusion::{DepthImage, RgbImage};
use seg_net::combine::{CombineParams, CombineRule, Detection, combine};
use seg_net::data::{SegFrame, load_toolbox_frames};
use seg_net::metrics::{PixelEvaluator, PixelMetrics};
use seg_net::{DepthInput, FeatureCache, FrozenFront, SegNet, SegNetConfig, TrainConfig, encode_depth};
use serde_json::{Value, json};
use tgv_upsample::{Plane, TgvParams, fill_missing};

/// Options common to the examples (`--help` lists them).
#[derive(clap::Args, Debug)]
pub struct Options {
    /// Training epochs of the segmenter.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub epochs: usize,
    /// Training epochs of the detector (with `--with-detector`).
    #[arg(long, value_name = "N", default_value_t = 30)]
    pub detector_epochs: usize,
    /// Seed of the training order and dropout.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Trains without mirroring.
    #[arg(long = "no-flips", action = clap::ArgAction::SetFalse)]
    pub flips: bool,
    /// Network configuration.
    #[arg(long, default_value = "fast", value_parser = ["fast", "faithful", "disaster"])]
    pub preset: String,
    /// Depth encoding (overrides the preset's).
    #[arg(long, value_parser = ["hha", "raw", "none"])]
    pub depth: Option<String>,
    /// The last N front blocks fine-tuned with the head, 0–6 (`SegNetConfig::tuned_blocks`).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub tune_blocks: usize,
    /// Width of the stride-32 context projection, 0 for none (`SegNetConfig::context`;
    /// the preset's when absent).
    #[arg(long, value_name = "N")]
    pub context: Option<usize>,
    /// Longest image side the segmenter sees, px (`SegNetConfig::max_side_px`; the preset's 720 when absent).
    #[arg(long, value_name = "PX")]
    pub max_side: Option<u32>,
    /// Trains densecap-net on the same frames and combines its detections (paper rule).
    #[arg(long)]
    pub with_detector: bool,
    /// HHA of the unfilled depth (no guided TGV).
    #[arg(long)]
    pub no_fill: bool,
    /// SGD learning rate (`TrainConfig`'s 1e-3 when absent).
    #[arg(long, value_name = "RATE")]
    pub lr: Option<f64>,
    /// EfficientNet-Lite0 weights (default: where `scripts/fetch-weights.sh` puts them).
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Saves the trained segmenter to this directory.
    #[arg(long, value_name = "DIR")]
    pub model_out: Option<PathBuf>,
    /// A trained segmenter to evaluate instead of training one (its config must equal the flags').
    #[arg(long, value_name = "DIR")]
    pub load_model: Option<PathBuf>,
    /// A saved densecap-net model (colour only, this data set's classes, e.g. from its
    /// `scene_sim_eval --model-out`) to combine with instead of training one (implies `--with-detector`).
    #[arg(long, value_name = "DIR")]
    pub detector_model: Option<PathBuf>,
    /// The detector's box refinements at test time, 1–4 (densecap-net's `InferenceParams::refine_passes`;
    /// the loaded or trained model's own setting when absent).
    #[arg(long, value_name = "N")]
    pub detector_refine_passes: Option<usize>,
    /// The detector's box voting at test time (densecap-net's `InferenceParams::box_voting`).
    #[arg(long)]
    pub detector_box_voting: bool,
    /// The detector's test-time flip (densecap-net's `InferenceParams::flip_test`).
    #[arg(long)]
    pub detector_flip_test: bool,
    /// Test-time flip of the segmenter: each test image's and its mirror's probabilities averaged
    /// (`SegNet::segment_views`).
    #[arg(long)]
    pub flip_test: bool,
    /// Writes the first test frames' segmentations drawn here.
    #[arg(long, value_name = "DIR")]
    pub draw: Option<PathBuf>,
    /// Prints one JSON object.
    #[arg(long)]
    pub json: bool,
}

impl Options {
    /// The training settings the flags ask for, checked by
    /// [`TrainConfig::validate`] before any frame is loaded.
    pub fn train_config(&self) -> Result<TrainConfig> {
        let mut tc = TrainConfig::paper(self.epochs);
        tc.seed = self.seed;
        tc.flips = self.flips;
        if let Some(lr) = self.lr {
            tc.lr = lr;
        }
        tc.validate()?;
        Ok(tc)
    }

    /// The detector's training settings (`--detector-epochs`, the seed and
    /// flips), checked by `densecap_net::TrainConfig::validate`.
    pub fn detector_train_config(&self) -> Result<densecap_net::TrainConfig> {
        let mut tc = densecap_net::TrainConfig::short(self.detector_epochs);
        tc.seed = self.seed;
        tc.flips = self.flips;
        tc.validate()?;
        Ok(tc)
    }

    /// Whether detections are combined (`--with-detector` or `--detector-model`).
    pub fn with_detector(&self) -> bool {
        self.with_detector || self.detector_model.is_some()
    }

    /// The segmenter config for `classes`.
    pub fn config(&self, classes: Vec<String>) -> Result<SegNetConfig> {
        let mut c = match self.preset.as_str() {
            "fast" => SegNetConfig::fast(classes),
            "faithful" => SegNetConfig::faithful(classes),
            "disaster" => SegNetConfig::disaster(classes),
            p => bail!("--preset {p}: expected fast, faithful or disaster"),
        };
        if let Some(d) = &self.depth {
            c.depth = match d.as_str() {
                "hha" => DepthInput::Hha,
                "raw" => SegNetConfig::disaster(vec![]).depth,
                "none" => DepthInput::None,
                d => bail!("--depth {d}: expected hha, raw or none"),
            };
        }
        c.tuned_blocks = self.tune_blocks;
        if let Some(n) = self.context {
            c.context = n;
        }
        if let Some(px) = self.max_side {
            c.max_side_px = px;
        }
        c.validate()?;
        Ok(c)
    }

    fn weights(&self) -> PathBuf {
        self.weights
            .clone()
            .unwrap_or_else(|| cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE))
    }
}

/// `A-B` (inclusive) as a range (a clap value parser).
pub fn range(s: &str) -> Result<std::ops::Range<usize>, String> {
    let (a, b) = s.split_once('-').ok_or_else(|| format!("{s}: expected A-B"))?;
    let number = |x: &str| x.parse::<usize>().map_err(|e| format!("{s}: {e}"));
    let (a, b) = (number(a)?, number(b)?);
    if b < a {
        return Err(format!("{s} is empty"));
    }
    Ok(a..b + 1)
}

/// `../shared/data` or `$CLUTTER_SHARED_DATA`.
pub fn shared_data() -> PathBuf {
    std::env::var_os("CLUTTER_SHARED_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared/data"))
}

/// A folder and the frame range of it to use.
pub type Source = (PathBuf, Option<std::ops::Range<usize>>);

/// A labelled frame with its depth encoding.
pub struct Frame {
    pub seg: SegFrame,
    pub depth_image: Option<RgbImage>,
}

/// The depth filled by guided TGV (weight 1 where measured, colour as guide), as the pipeline does.
fn tgv_filled(f: &SegFrame) -> Result<DepthImage> {
    let (w, h) = (f.depth.width() as usize, f.depth.height() as usize);
    let depth = Plane::new(w, h, f.depth.as_slice().to_vec())?;
    let (filled, _) = fill_missing(&depth, &Plane::new(w, h, f.rgb.luma_unit())?, &TgvParams::default())?;
    Ok(DepthImage::from_vec_sanitized(w as u32, h as u32, filled.into_vec())?.0)
}

/// Loads the labelled frames of `sources` with the depth encoding of `config`.
pub fn load(o: &Options, sources: &[Source], classes: &[String], config: &SegNetConfig) -> Result<Vec<Frame>> {
    let mut out = Vec::new();
    for (dir, range) in sources {
        for seg in
            load_toolbox_frames(dir, classes, range.clone()).with_context(|| format!("reading {}", dir.display()))?
        {
            let depth = if config.depth.is_used() && !o.no_fill { tgv_filled(&seg)? } else { seg.depth.clone() };
            let depth_image = encode_depth(config.depth, &depth, &seg.cam)?;
            out.push(Frame { seg, depth_image });
        }
    }
    Ok(out)
}

/// Per test frame: informed and uninformed detections; the detector's figures.
struct FrameDetections {
    informed: Vec<Vec<Detection>>,
    uninformed: Vec<Vec<Detection>>,
    summary: Value,
}

/// densecap-net's informed and uninformed detections per test frame, from
/// the model of `--detector-model` or trained on the training sources (the
/// detector's own loader and defaults).
fn detections(o: &Options, classes: &[String], train: &[Source], test: &[Source]) -> Result<FrameDetections> {
    use densecap_net::eval::{Classifier, evaluate, external_proposals};
    let load = |sources: &[Source]| -> Result<Vec<densecap_net::data::LabelledFrame>> {
        let mut out = Vec::new();
        for (dir, range) in sources {
            out.extend(densecap_net::data::load_toolbox_frames(dir, classes, range.clone(), false, out.len() as u64)?);
        }
        Ok(out)
    };
    let test_set = load(test)?;
    let start = Instant::now();
    let device = Device::default();
    let (extractor, mut model, epochs) = match &o.detector_model {
        Some(dir) => {
            let model = densecap_net::DenseCap::load(dir, None, &device)
                .with_context(|| format!("loading the detector model {}", dir.display()))?;
            if model.config.classes != classes {
                bail!("the detector model {} was trained for other classes than this data set's", dir.display());
            }
            if model.config.depth.needs_hha() {
                bail!("the detector model {} takes HHA; this example feeds it colour only", dir.display());
            }
            let extractor = densecap_net::FeatureExtractor::load(&model.config, &o.weights(), &device)?;
            (extractor, model, None)
        }
        None => {
            let config = densecap_net::DenseCapConfig::fast(classes.to_vec());
            let extractor = densecap_net::FeatureExtractor::load(&config, &o.weights(), &device)?;
            let cache = densecap_net::eval::cache_frames(&extractor, &load(train)?, o.flips, |_, _| {})?;
            let tc = o.detector_train_config()?;
            let mut model = densecap_net::DenseCap::new(config, &device.clone().autodiff())?;
            densecap_net::train::train(&mut model, &cache, &tc, None, |p| {
                if !o.json && p.step == p.steps {
                    eprintln!("detector epoch {} loss {:.4}", p.epoch, p.loss);
                }
            })?;
            (extractor, model.valid(), Some(o.detector_epochs))
        }
    };
    let own = model.config.inference;
    let run = densecap_net::InferenceParams {
        refine_passes: o.detector_refine_passes.unwrap_or(own.refine_passes),
        box_voting: o.detector_box_voting || own.box_voting,
        flip_test: o.detector_flip_test || own.flip_test,
        ..own
    };
    model.set_inference(run)?;
    let train_s = start.elapsed().as_secs_f64();
    let r = evaluate(&extractor, &model, &test_set, Classifier::Softmax, external_proposals)?;
    let convert = |dets: &[densecap_net::Detection]| -> Vec<Vec<Detection>> {
        let mut per = vec![Vec::new(); test_set.len()];
        for d in dets {
            per[d.image_id as usize].push(Detection {
                bbox: d.bbox.to_array(),
                class: d.class,
                score: d.score.clamp(0.0, 1.0),
                class_probs: d.class_probs.clone(),
            });
        }
        per
    };
    let summary = json!({"informed_map": r.informed_map, "uninformed_map": r.uninformed_map, "f1": r.f1,
                         "train_s": train_s, "epochs": epochs, "model": o.detector_model,
                         "tuned_blocks": model.config.tuned_blocks,
                         "inference": model.config.inference});
    Ok(FrameDetections { informed: convert(&r.informed_detections), uninformed: convert(&r.detections), summary })
}

/// The metrics as JSON; `frames_per_object`: the test frames behind each
/// object's F1 (a class in a handful of frames moves the mean by a large
/// step per frame).
fn metrics_json(m: &PixelMetrics, classes: &[String]) -> Value {
    let name = |k: u16| classes[k as usize - 1].as_str();
    let per: BTreeMap<&str, f64> = m.per_class.iter().map(|(&k, c)| (name(k), c.f1)).collect();
    let frames: BTreeMap<&str, usize> = m.per_class.iter().map(|(&k, c)| (name(k), c.frames)).collect();
    json!({"pixel_f1": m.mean_f1, "per_object": per, "frames_per_object": frames, "iou": m.mean_iou,
           "dataset_f1": m.mean_dataset_f1, "background_f1": m.background.map(|b| b.f1)})
}

/// What training took.
struct Trained {
    report: seg_net::train::TrainReport,
    train_s: f64,
    cache_s: f64,
}

/// Caches the frozen front's features of `train_set`, drops the frames
/// (≈ 25 MB each for a 1920 × 1080 workbench view) and trains a segmenter
/// on the cache.
fn train_net(
    o: &Options,
    front: &FrozenFront,
    config: &SegNetConfig,
    train_set: Vec<Frame>,
) -> Result<(SegNet, Trained)> {
    let device = Device::default();
    let start = Instant::now();
    let mut cache = FeatureCache::new(config.planes(), 2);
    for (i, f) in train_set.iter().enumerate() {
        cache.add(front, &f.seg.rgb, f.depth_image.as_ref(), &f.seg.labels, o.flips)?;
        if !o.json && i % 50 == 0 {
            eprintln!("features {i}/{}", train_set.len());
        }
    }
    drop(train_set);
    let cache_s = start.elapsed().as_secs_f64();
    let tc = o.train_config()?;
    let mut net = SegNet::from_pretrained(front, seg_net::model::INIT_SEED, &device.clone().autodiff())?;
    let report = seg_net::train::train(&mut net, &cache, &tc, None, |p| {
        if !o.json && p.step == p.steps {
            eprintln!("epoch {} loss {:.4}", p.epoch, p.loss);
        }
    })?;
    let train_s = start.elapsed().as_secs_f64();
    Ok((net.valid(), Trained { report, train_s, cache_s }))
}

/// Trains on `train`, scores on `test`, returns the JSON report.
pub fn run(o: &Options, classes: Vec<String>, train: &[Source], test: &[Source]) -> Result<Value> {
    let config = o.config(classes.clone())?;
    // Bad training flags fail here, before minutes of loading.
    if o.load_model.is_none() {
        o.train_config()?;
    }
    if o.with_detector() && o.detector_model.is_none() {
        o.detector_train_config()?;
    }
    let device = Device::default();
    let start = Instant::now();
    let front = FrozenFront::load(&config, &o.weights(), &device)
        .with_context(|| format!("loading {} (run scripts/fetch-weights.sh)", o.weights().display()))?;
    // A loaded model needs no training frames.
    let train_set = if o.load_model.is_none() { load(o, train, &classes, &config)? } else { Vec::new() };
    let test_set = load(o, test, &classes, &config)?;
    if (o.load_model.is_none() && train_set.is_empty()) || test_set.is_empty() {
        bail!("need labelled frames in both sets (train {}, test {})", train_set.len(), test_set.len());
    }
    let load_s = start.elapsed().as_secs_f64();
    let train_frames = train_set.len();
    let (net, trained) = match &o.load_model {
        Some(dir) => {
            let net = SegNet::load(dir, Some(&config), &device)
                .with_context(|| format!("loading the segmenter model {}", dir.display()))?;
            (net, None)
        }
        None => {
            let (net, trained) = train_net(o, &front, &config, train_set)?;
            (net, Some(trained))
        }
    };
    if let Some(dir) = &o.model_out {
        net.save(dir)?;
    }
    let dets = if o.with_detector() { Some(detections(o, &classes, train, test)?) } else { None };
    let rules =
        [("paper", CombineRule::PAPER), ("released", CombineRule::Released), ("competition", CombineRule::COMPETITION)];
    let mut informed = PixelEvaluator::default();
    let mut uninformed = PixelEvaluator::default();
    let mut combined: Vec<(PixelEvaluator, PixelEvaluator)> = vec![Default::default(); rules.len()];
    let mut times = Vec::new();
    for (i, f) in test_set.iter().enumerate() {
        let t = Instant::now();
        let views = front.extract_views(&f.seg.rgb, f.depth_image.as_ref(), o.flip_test)?;
        let scores = net.segment_views(&views)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let known_labels = scores.labels(Some(&f.seg.known))?;
        informed.add(&known_labels, &f.seg.labels)?;
        uninformed.add(&scores.labels(None)?, &f.seg.labels)?;
        if let Some(d) = &dets {
            for (k, (_, rule)) in rules.iter().enumerate() {
                let p = CombineParams { rule: *rule, ..Default::default() };
                combined[k].0.add(&combine(&scores, &d.informed[i], &p)?.labels(Some(&f.seg.known))?, &f.seg.labels)?;
                combined[k].1.add(&combine(&scores, &d.uninformed[i], &p)?.labels(None)?, &f.seg.labels)?;
            }
        }
        if let Some(dir) = &o.draw
            && i < 8
        {
            draw(dir, f, &known_labels)?;
        }
    }
    times.sort_by(f64::total_cmp);
    let seg_informed = informed.finish();
    let mut out = metrics_json(&seg_informed, &classes);
    out["train_frames"] = if trained.is_some() { json!(train_frames) } else { Value::Null };
    out["test_frames"] = json!(test_set.len());
    out["ms_per_image"] = json!(times[times.len() / 2]);
    out["flip_test"] = json!(o.flip_test);
    out["uninformed"] = metrics_json(&uninformed.finish(), &classes);
    match &trained {
        Some(t) => {
            out["train_s"] = json!(t.train_s);
            out["epochs"] = json!(o.epochs);
            out["epoch_s"] =
                json!(t.report.epoch_seconds.iter().sum::<f64>() / t.report.epoch_seconds.len().max(1) as f64);
            out["final_loss"] = json!(t.report.epoch_loss.last());
            out["feature_cache_s"] = json!(t.cache_s);
        }
        None => out["model"] = json!(o.load_model),
    }
    out["load_s"] = json!(load_s);
    out["config"] = serde_json::to_value(&config)?;
    out["config"]["classes"] = json!(config.classes.len());
    if let Some(d) = &dets {
        let mut rows = serde_json::Map::new();
        for (k, (name, _)) in rules.iter().enumerate() {
            let mut r = metrics_json(&combined[k].0.finish(), &classes);
            r["uninformed"] = metrics_json(&combined[k].1.finish(), &classes);
            rows.insert((*name).into(), r);
        }
        // The top-level figures are the paper rule's; segmentation alone keeps them as `*_seg_only`.
        for key in ["pixel_f1", "per_object", "iou", "dataset_f1", "uninformed"] {
            out[format!("{key}_seg_only")] = out[key].clone();
            out[key] = rows["paper"][key].clone();
        }
        out["combined"] = Value::Object(rows);
        out["detector"] = d.summary.clone();
    }
    Ok(out)
}

/// Colour with the label overlay (a colour per class) beside the ground truth.
fn draw(dir: &Path, f: &Frame, labels: &rgbd_fusion::ClassMap) -> Result<()> {
    use rgbd_fusion::viz::overlay_labels;
    std::fs::create_dir_all(dir)?;
    let (w, h) = (f.seg.rgb.width(), f.seg.rgb.height());
    let mut img = RgbImage::new_black(2 * w, h);
    for (half, map) in [labels, &f.seg.labels].into_iter().enumerate() {
        let o = overlay_labels(&f.seg.rgb, map);
        for y in 0..h {
            for x in 0..w {
                img.put_pixel(half as u32 * w + x, y, o.pixel(x, y).unwrap_or([0; 3]));
            }
        }
    }
    rgbd_fusion::io::write_rgb_png(dir.join(format!("{}.png", f.seg.name)), &img)?;
    Ok(())
}

/// Prints the report.
pub fn print(o: &Options, v: &Value) -> Result<()> {
    if o.json {
        println!("{v}");
    } else {
        println!("{}", serde_json::to_string_pretty(v)?);
    }
    Ok(())
}
