#![allow(dead_code)] // each example uses part of this module
//! What the evaluation examples share: options, training on cached
//! features, and the table rows (softmax, plain SVM, tailored SVM,
//! external RGB-D proposals) from one trained network.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use burn::tensor::Device;
use densecap_net::data::LabelledFrame;
use densecap_net::eval::{Classifier, EvalResult, cache_frames, evaluate, external_proposals, svm_samples};
use densecap_net::svm::{SvmClassifier, SvmParams};
use densecap_net::{DenseCap, DenseCapConfig, FeatureExtractor, TrainConfig, coco, train};
use serde_json::{Value, json};

/// Options common to the examples (`--help` lists them).
#[derive(clap::Args, Debug)]
pub struct Options {
    /// Training epochs.
    #[arg(long, value_name = "N", default_value_t = 30)]
    pub epochs: usize,
    /// Seed of the training order, the sampler and dropout.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Adam's base learning rate (`TrainConfig::short`'s 1e-4 when absent).
    #[arg(long, value_name = "RATE")]
    pub lr: Option<f64>,
    /// Multiplies both box-regression loss weights (`LossWeights::mid_box`, `end_box`; the paper's 0.05 and 0.1).
    #[arg(long, value_name = "F", default_value_t = 1.0)]
    pub box_loss_scale: f32,
    /// Regions sampled per image for the recognition head (`TrainConfig::head_samples`; 128 when absent).
    #[arg(long, value_name = "N")]
    pub head_samples: Option<usize>,
    /// Largest positive share of the head's regions, in (0, 1] (`TrainConfig::head_positive_fraction`; 0.5 when absent).
    #[arg(long, value_name = "F")]
    pub head_positive_fraction: Option<f32>,
    /// Width of a separate box-refinement branch in the recognition head, 0 for none (`DenseCapConfig::box_branch`).
    #[arg(long, value_name = "N", default_value_t = densecap_net::config::DEFAULT_BOX_BRANCH)]
    pub box_branch: usize,
    /// Trains without horizontal flips.
    #[arg(long = "no-flips", action = clap::ArgAction::SetFalse)]
    pub flips: bool,
    /// HHA downsampled and concatenated to the RGB features.
    #[arg(long)]
    pub hha_concat: bool,
    /// A second backbone on HHA (initialised from the RGB one).
    #[arg(long)]
    pub hha_cnn: bool,
    /// The last N stride-16 backbone blocks fine-tuned with the heads, 0–5 (`DenseCapConfig::tuned_blocks`).
    #[arg(long = "tune-blocks", value_name = "N", default_value_t = 0)]
    pub tuned_blocks: usize,
    /// Also score with plain and tailored SVMs and with external proposals.
    #[arg(long)]
    pub all_rows: bool,
    /// Anchors by k-means on the training boxes instead of DenseCap's.
    #[arg(long)]
    pub kmeans_anchors: bool,
    /// Every anchor tied with a box's best one is positive (`TrainConfig::rpn_tied_positives`).
    #[arg(long)]
    pub tied_positives: bool,
    /// RPN and RoI sampling on stride-8 or stride-16 features (`DenseCapConfig::feature_stride`).
    #[arg(long = "stride", value_name = "8|16", default_value_t = densecap_net::config::FEATURE_STRIDE)]
    pub feature_stride: usize,
    /// Box refinements by the recognition head at test time, 1–4 (`InferenceParams::refine_passes`; also for `--load-model`).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub refine_passes: usize,
    /// Box voting at test time (`InferenceParams::box_voting`; also for `--load-model`).
    #[arg(long)]
    pub box_voting: bool,
    /// Test-time flip: each test image and its mirror, merged (`InferenceParams::flip_test`; also for `--load-model`).
    #[arg(long)]
    pub flip_test: bool,
    /// One anchor octave below DenseCap's (15 anchors).
    #[arg(long)]
    pub small_anchors: bool,
    /// Longest side of the network input, px (`DenseCapConfig::with_input_side`: the anchors scale with it; 720 when absent).
    #[arg(long, value_name = "PX")]
    pub longest_side: Option<usize>,
    /// External RGB-D proposals added to the RPN's.
    #[arg(long = "external-proposals")]
    pub external: bool,
    /// Distils the HHA CNN from the RGB backbone for this many epochs (implies `--hha-cnn`).
    #[arg(long = "distill-epochs", value_name = "N")]
    pub distill_epochs: Option<usize>,
    /// EfficientNet-Lite0 weights (default: where `scripts/fetch-weights.sh` puts them).
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Writes `gt.json` and `dets.json` (COCO format, every test detection) here.
    #[arg(long, value_name = "DIR")]
    pub coco_out: Option<PathBuf>,
    /// Saves the trained model to this directory.
    #[arg(long, value_name = "DIR")]
    pub model_out: Option<PathBuf>,
    /// Evaluates this trained model directory instead of training (the flags must ask for its configuration).
    #[arg(long, value_name = "DIR")]
    pub load_model: Option<PathBuf>,
    /// Writes the first test frames with ground truth (white) and informed detections drawn.
    #[arg(long, value_name = "DIR")]
    pub draw: Option<PathBuf>,
    /// Prints one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

impl Options {
    /// The distillation settings when `--distill-epochs` asks for it.
    pub fn distill(&self) -> Option<densecap_net::distill::DistillConfig> {
        self.distill_epochs.map(|epochs| densecap_net::distill::DistillConfig { epochs, ..Default::default() })
    }

    /// The training settings the flags ask for, checked by
    /// [`TrainConfig::validate`] (so a bad flag fails before minutes of
    /// loading and feature caching, naming the field).
    pub fn train_config(&self) -> Result<TrainConfig> {
        let mut tc = TrainConfig::short(self.epochs);
        tc.flips = self.flips;
        tc.rpn_tied_positives = self.tied_positives;
        tc.seed = self.seed;
        tc.weights.scale_box(self.box_loss_scale);
        tc.head_samples = self.head_samples.unwrap_or(tc.head_samples);
        tc.head_positive_fraction = self.head_positive_fraction.unwrap_or(tc.head_positive_fraction);
        if let Some(lr) = self.lr {
            tc.lr.base = lr;
        }
        tc.validate()?;
        Ok(tc)
    }

    /// The detector config for `classes`.
    pub fn config(&self, classes: Vec<String>) -> DenseCapConfig {
        let mut c = DenseCapConfig::fast(classes);
        c.depth.hha_concat = self.hha_concat;
        c.depth.hha_cnn = self.hha_cnn || self.distill_epochs.is_some();
        c.depth.external_proposals = self.external;
        c.tuned_blocks = self.tuned_blocks;
        c.feature_stride = self.feature_stride;
        c.box_branch = self.box_branch;
        c.inference.refine_passes = self.refine_passes;
        c.inference.box_voting = self.box_voting;
        c.inference.flip_test = self.flip_test;
        let c = match self.longest_side {
            Some(px) => c.with_input_side(px),
            None => c,
        };
        if self.small_anchors { c.with_small_anchors() } else { c }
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

fn row(name: &str, r: &EvalResult) -> Value {
    json!({"variant": name, "uninformed_map": r.uninformed_map, "informed_map": r.informed_map, "f1": r.f1,
           "coco_ap50": r.coco_ap50, "informed_map_released": r.informed_map_released,
           "uninformed_map_released": r.uninformed_map_released, "f1_coverage": r.f1_coverage,
           "ms_per_image": r.ms_per_image})
}

/// The feature extractor of `config`: the backbone(s) from `weights`, or
/// with `--distill-epochs` an RGB teacher and an HHA student distilled on
/// the training pairs first (with the distillation's report).
fn load_extractor(
    o: &Options,
    config: &DenseCapConfig,
    train_set: &[LabelledFrame],
    weights: &Path,
    device: &Device,
) -> Result<(FeatureExtractor, Option<densecap_net::distill::DistillReport>)> {
    let loaded = match &o.distill() {
        None => (
            FeatureExtractor::load(config, weights, device)
                .with_context(|| format!("loading {} (run scripts/fetch-weights.sh)", weights.display()))?,
            None,
        ),
        Some(dc) => {
            use cnn_backbones::{EfficientNetConfig, EfficientNetLite0};
            use densecap_net::features::BackboneNet;
            let cfg = EfficientNetConfig { classifier: false, ..EfficientNetConfig::default() };
            let teacher = EfficientNetLite0::load(weights, cfg, device)?;
            let student = EfficientNetLite0::load(weights, cfg, &device.clone().autodiff())?;
            let pairs: Vec<_> = train_set.iter().filter_map(|f| f.hha.as_ref().map(|h| (&f.rgb, h))).collect();
            let (psi, rep) = densecap_net::distill::distill(&teacher, student, &pairs, dc, |e, k, l| {
                if !o.json && k % 50 == 0 {
                    eprintln!("distill epoch {e} pair {k} loss {l:.4}");
                }
            })?;
            let extractor = FeatureExtractor::from_backbones(
                config,
                BackboneNet::EfficientNet(Box::new(teacher)),
                Some(BackboneNet::EfficientNet(Box::new(psi))),
                device,
            )?;
            (extractor, Some(rep))
        }
    };
    Ok(loaded)
}

/// Trains on `train_set`, evaluates on `test_set`, returns the JSON report.
pub fn run(
    o: &Options,
    classes: Vec<String>,
    train_set: &[LabelledFrame],
    test_set: &[LabelledFrame],
) -> Result<Value> {
    if train_set.is_empty() || test_set.is_empty() {
        bail!("need labelled frames in both sets (train {}, test {})", train_set.len(), test_set.len());
    }
    // Bad flags fail here, before minutes of loading and caching.
    let tc = o.train_config()?;
    let mut config = o.config(classes.clone());
    config.validate()?;
    if o.kmeans_anchors {
        let boxes: Vec<densecap_net::BoxXyxy> = train_set
            .iter()
            .flat_map(|f| {
                let (w, h) = config.input_size(f.rgb.width(), f.rgb.height());
                let (sx, sy) = (w as f32 / f.rgb.width() as f32, h as f32 / f.rgb.height() as f32);
                f.objects.iter().map(move |(_, b)| b.scaled(sx, sy))
            })
            .collect();
        config.anchors = densecap_net::anchors::kmeans_anchors(&boxes, config.anchors.len(), 100);
    }
    let device = Device::default();
    let weights = o
        .weights
        .clone()
        .unwrap_or_else(|| cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE));
    let start = Instant::now();
    let (extractor, distill_report) = load_extractor(o, &config, train_set, &weights, &device)?;
    // A loaded model only needs the unflipped views (for the SVM samples).
    let flips = o.flips && o.load_model.is_none();
    let cache = if o.load_model.is_none() || o.all_rows {
        cache_frames(&extractor, train_set, flips, |i, n| {
            if !o.json && i % 50 == 0 {
                eprintln!("features {i}/{n}");
            }
        })?
    } else {
        Default::default()
    };
    let cache_s = start.elapsed().as_secs_f64();
    let (model, report) = match &o.load_model {
        Some(dir) => {
            let mut model = DenseCap::load(dir, Some(&config), &device)?;
            model.set_inference(model.config.inference.with_test_time_of(&config.inference))?;
            (model, None)
        }
        None => {
            let mut model =
                DenseCap::from_pretrained(&extractor, densecap_net::detector::INIT_SEED, &device.clone().autodiff())?;
            let report = train::train(&mut model, &cache, &tc, None, |p| {
                if !o.json && p.step == p.steps {
                    eprintln!("epoch {} loss {:.4} lr {:.2e}", p.epoch, p.loss, p.lr);
                }
            })?;
            (model.valid(), Some(report))
        }
    };
    let train_s = start.elapsed().as_secs_f64();
    if let Some(dir) = &o.model_out {
        model.save(dir)?;
    }
    let softmax = evaluate(&extractor, &model, test_set, Classifier::Softmax, external_proposals)?;
    if let Some(dir) = &o.coco_out {
        write_coco(dir, test_set, &classes, &softmax)?;
    }
    if let Some(dir) = &o.draw {
        draw(dir, test_set, &softmax)?;
    }
    let epoch_s = report.as_ref().map(|r| r.epoch_seconds.iter().sum::<f64>() / r.epoch_seconds.len().max(1) as f64);
    if !o.json {
        eprintln!("softmax: {}", row("softmax", &softmax));
    }
    let mut out = json!({
        "train_frames": train_set.len(), "test_frames": test_set.len(),
        "informed_map": softmax.informed_map, "uninformed_map": softmax.uninformed_map,
        "f1": softmax.f1, "coco_ap50": softmax.coco_ap50, "train_s": report.as_ref().map(|_| train_s), "ms_per_image": softmax.ms_per_image,
        "informed_map_released": softmax.informed_map_released,
        "uninformed_map_released": softmax.uninformed_map_released, "f1_coverage": softmax.f1_coverage,
        "feature_cache_s": cache_s, "tuned_blocks": config.tuned_blocks, "epoch_s": epoch_s, "epochs": o.epochs, "lr": tc.lr.base, "box_loss_scale": o.box_loss_scale, "box_branch": config.box_branch, "head_samples": tc.head_samples, "head_positive_fraction": tc.head_positive_fraction, "flips": o.flips, "tied_positives": o.tied_positives, "feature_stride": config.feature_stride,
        "final_loss": report.as_ref().and_then(|r| r.epoch_loss.last()), "loaded_model": o.load_model, "depth": config.depth, "distill": distill_report, "anchors": config.anchors,
        "inference": model.config.inference,
    });
    out["diagnosis"] = diagnose(test_set, &softmax, &classes);
    if o.all_rows {
        let (rows, samples) =
            classifier_rows(&extractor, &model, &config, train_set, test_set, &cache, row("softmax", &softmax))?;
        out["rows"] = Value::Array(rows);
        out["svm_samples"] = json!(samples);
    }
    Ok(out)
}

/// `--all-rows`: after the softmax row, the SVM (plain, then tailored to
/// each test frame's container) and, unless the model has them already,
/// the softmax with external RGB-D proposals; with the number of SVM
/// training regions.
fn classifier_rows(
    extractor: &FeatureExtractor,
    model: &DenseCap,
    config: &DenseCapConfig,
    train_set: &[LabelledFrame],
    test_set: &[LabelledFrame],
    cache: &densecap_net::FeatureCache,
    softmax_row: Value,
) -> Result<(Vec<Value>, usize)> {
    let mut rows = vec![softmax_row];
    let params = SvmParams::default();
    let t = Instant::now();
    let samples = svm_samples(model, train_set, cache, &params)?;
    let svm = SvmClassifier::train(&samples, config.classes.len(), &params)?;
    let svm_train_s = t.elapsed().as_secs_f64();
    let mut r = row("svm", &evaluate(extractor, model, test_set, Classifier::Svm(&svm), external_proposals)?);
    r["svm_train_s"] = json!(svm_train_s);
    rows.push(r);
    let tailor = evaluate(extractor, model, test_set, Classifier::SvmTailor(&samples, params), external_proposals)?;
    rows.push(row("svm_tailor", &tailor));
    if !config.depth.external_proposals {
        let mut with_ext = model.valid();
        with_ext.config.depth.external_proposals = true;
        rows.push(row(
            "softmax_external_proposals",
            &evaluate(extractor, &with_ext, test_set, Classifier::Softmax, external_proposals)?,
        ));
    }
    Ok((rows, samples.len()))
}

/// Where the uninformed detections go wrong: of the test objects (difficult ones left out), the share
/// that some box the head saw overlaps at IoU >= 0.5 / 0.7
/// (`proposal_recall_50` / `_70`), the share
/// that some detection of any class covers at IoU >= 0.5 (`found_any_class`),
/// and of those, the share whose best-scoring covering detection has the
/// right class (`right_class_of_found`); plus the informed AP per class and
/// the test objects behind each (a class with a handful of them moves the
/// mean by a large step per object).
fn diagnose(test_set: &[LabelledFrame], r: &EvalResult, classes: &[String]) -> Value {
    let (mut objects, mut found, mut right) = (0usize, 0usize, 0usize);
    let mut per_class_objects = vec![0usize; classes.len()];
    for f in test_set {
        let dets: Vec<_> = r.detections.iter().filter(|d| d.image_id == f.image_id).collect();
        for g in f.ground_truth().into_iter().filter(|g| !g.difficult) {
            objects += 1;
            if let Some(n) = per_class_objects.get_mut(g.class) {
                *n += 1;
            }
            let best = dets.iter().filter(|d| d.bbox.iou(&g.bbox) >= 0.5).max_by(|a, b| a.score.total_cmp(&b.score));
            if let Some(d) = best {
                found += 1;
                right += usize::from(d.class == g.class);
            }
        }
    }
    let share = |a: usize, b: usize| if b == 0 { None } else { Some(a as f64 / b as f64) };
    let per_class: serde_json::Map<String, Value> = r
        .informed_ap_per_class
        .iter()
        .enumerate()
        .filter_map(|(k, ap)| ap.map(|ap| (classes[k].clone(), json!(ap))))
        .collect();
    let objects_per_class: serde_json::Map<String, Value> = classes
        .iter()
        .zip(&per_class_objects)
        .filter(|&(_, &n)| n > 0)
        .map(|(name, &n)| (name.clone(), json!(n)))
        .collect();
    let recall = |i: usize| r.proposal_recall.map(|p| p[i]);
    json!({"test_objects": objects, "proposal_recall_50": recall(0), "proposal_recall_70": recall(1),
           "found_any_class": share(found, objects),
           "right_class_of_found": share(right, found), "informed_ap_per_class": per_class,
           "test_objects_per_class": objects_per_class})
}

fn write_coco(dir: &Path, test_set: &[LabelledFrame], classes: &[String], r: &EvalResult) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let images: Vec<coco::CocoImage> =
        test_set.iter().map(|f| (f.image_id, f.rgb.width(), f.rgb.height(), format!("{}.color.png", f.name))).collect();
    let gts: Vec<_> = test_set.iter().flat_map(|f| f.ground_truth()).collect();
    coco::write_ground_truth(dir.join("gt.json"), &images, &gts, classes)?;
    coco::write_detections(dir.join("dets.json"), &r.detections)?;
    Ok(())
}

/// Draws ground truth (white) and informed detections scoring ≥ 0.3 (a colour per class) on the first 8 test frames.
fn draw(dir: &Path, test_set: &[LabelledFrame], r: &EvalResult) -> Result<()> {
    use rgbd_fusion::viz::{draw_box_outline, ramp_color};
    std::fs::create_dir_all(dir)?;
    let px = |b: &densecap_net::BoxXyxy| {
        [
            (b.x0 + 0.5).round() as i64,
            (b.y0 + 0.5).round() as i64,
            (b.x1 - 0.5).round() as i64,
            (b.y1 - 0.5).round() as i64,
        ]
    };
    for f in test_set.iter().take(8) {
        let mut img = f.rgb.clone();
        for (_, b) in &f.objects {
            draw_box_outline(&mut img, px(b), 1, [255, 255, 255]);
        }
        for d in r.informed_detections.iter().filter(|d| d.image_id == f.image_id && d.score >= 0.3) {
            let colour = ramp_color((d.class * 7 % 39) as f32 / 38.0);
            draw_box_outline(&mut img, px(&d.bbox), 3, colour);
        }
        rgbd_fusion::io::write_rgb_png(dir.join(format!("{}-{}.png", f.image_id, f.name)), &img)?;
    }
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
