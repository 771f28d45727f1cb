//! `clutter eval`: the paper's evaluation by k-fold cross-validation on
//! iterative stratified folds ([`crate::split`]). Per fold both nets are
//! trained on the other folds (on features computed once for all folds) and scored
//! on the fold; detections and pixels of all folds are pooled into one set
//! of figures: detection mAP @ 0.5 uninformed and informed, localisation F1,
//! pixel F1 of the segmentation alone and combined with the detections,
//! per object.

use std::borrow::Borrow;
use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context as _;
use densecap_net::metrics::{ApReading, F1Precision, localization_f1, mean_average_precision};
use seg_net::metrics::{PixelEvaluator, PixelMetrics};
use seg_net::{CombineParams, Detection};
use serde::Serialize;

use crate::dataset::{DataSet, FoldGrouping};
use crate::models::{Models, SharedFeatures, TrainFrame, TrainOptions, TrainStage, load_frames};
use crate::setup::Setup;

/// Per-object figures.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectRow {
    /// Class name.
    pub object: String,
    /// Frames holding it.
    pub frames: usize,
    /// Informed detection AP @ 0.5 (paper reading).
    pub informed_ap: Option<f32>,
    /// Localisation F1 (informed).
    pub localization_f1: Option<f32>,
    /// Pixel F1, segmentation alone: informed, uninformed.
    pub pixel_f1_seg: [Option<f64>; 2],
    /// Pixel F1, combined: informed, uninformed.
    pub pixel_f1_combined: [Option<f64>; 2],
}

/// The paper's figures over a set of test frames.
#[derive(Debug, Clone, Serialize)]
pub struct Figures {
    /// Test frames.
    pub frames: usize,
    /// Test objects left out of the detection figures (`.difficult.txt`,
    /// [`densecap_net::GroundTruth::difficult`]).
    pub difficult_objects: usize,
    /// Detection mAP @ 0.5, uninformed (paper reading).
    pub uninformed_map: f32,
    /// Detection mAP @ 0.5, informed.
    pub informed_map: f32,
    /// Localisation F1 (informed detections, precision = IoU).
    pub localization_f1: f32,
    /// Pixel F1 of the segmentation alone: informed, uninformed.
    pub pixel_f1_seg: [f64; 2],
    /// Pixel F1 of detection + segmentation: informed, uninformed.
    pub pixel_f1_combined: [f64; 2],
    /// Per object (classes present in the test frames).
    pub per_object: Vec<ObjectRow>,
}

/// Every figure of a cross-validation.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// Setup.
    pub setup: String,
    /// Folds.
    pub folds: usize,
    /// Frames per fold.
    pub fold_sizes: Vec<usize>,
    /// How the folds were made (set by the caller that made them; `None`: not said).
    pub grouping: Option<FoldGrouping>,
    /// Detector and segmenter epochs per fold.
    pub epochs: [usize; 2],
    /// The figures, all folds pooled.
    #[serde(flatten)]
    pub figures: Figures,
    /// Wall time of reading every frame, filling and encoding its depth and
    /// running both nets' frozen layers on it (once for all folds), s.
    pub prepare_s: f64,
    /// Of `prepare_s`: the detector's and the segmenter's frozen features, s.
    pub features_s: [f64; 2],
    /// Training wall time over all folds (on the shared features), s.
    pub train_s: f64,
    /// Scoring wall time over all folds, s.
    pub test_s: f64,
}

fn convert(d: &densecap_net::Detection) -> Detection {
    Detection { bbox: d.bbox.to_array(), class: d.class, score: d.score.clamp(0.0, 1.0), class_probs: Vec::new() }
}

/// Pixel evaluators: segmentation / combined × informed / uninformed.
#[derive(Default)]
struct PixelScores {
    seg: [PixelEvaluator; 2],
    combined: [PixelEvaluator; 2],
}

/// Pools detections, ground truth and pixel counts over test frames.
#[derive(Default)]
pub(crate) struct Scorer {
    dets: Vec<densecap_net::Detection>,
    informed: Vec<densecap_net::Detection>,
    gts: Vec<densecap_net::GroundTruth>,
    pixels: PixelScores,
    frames: usize,
}

impl Scorer {
    /// Scores `frames` (unique image ids across calls) with `models`.
    pub(crate) fn add<F: Borrow<TrainFrame>>(&mut self, models: &Models, frames: &[F]) -> anyhow::Result<()> {
        let det_frames: Vec<_> = frames.iter().map(|f| f.borrow().det.clone()).collect();
        let r = densecap_net::eval::evaluate(
            &models.extractor,
            &models.detector,
            &det_frames,
            densecap_net::eval::Classifier::Softmax,
            densecap_net::eval::external_proposals,
        )?;
        let params = CombineParams { rule: models.manifest.setup.combine, ..CombineParams::default() };
        for f in frames.iter().map(Borrow::borrow) {
            let id = f.det.image_id;
            let seg = models.segmenter.segment(&f.seg.rgb, Some(&f.depth_image))?;
            let of = |v: &[densecap_net::Detection]| -> Vec<Detection> {
                v.iter().filter(|d| d.image_id == id).map(convert).collect()
            };
            let known = Some(f.seg.known.as_slice());
            for (i, (k, d)) in [(known, of(&r.informed_detections)), (None, of(&r.detections))].into_iter().enumerate()
            {
                self.pixels.seg[i].add(&seg.labels(k)?, &f.seg.labels)?;
                let c = seg_net::combine::combine(&seg, &d, &params)?;
                self.pixels.combined[i].add(&c.labels(k)?, &f.seg.labels)?;
            }
            self.gts.extend(f.det.ground_truth());
        }
        self.dets.extend(r.detections);
        self.informed.extend(r.informed_detections);
        self.frames += frames.len();
        Ok(())
    }

    /// The figures of everything added.
    pub(crate) fn figures(&self, class_names: &[String]) -> Figures {
        let classes = class_names.len();
        let inf = mean_average_precision(&self.informed, &self.gts, classes, ApReading::Paper);
        let f1 = localization_f1(&self.informed, &self.gts, classes, F1Precision::Iou);
        let [seg_i, seg_u] = [0, 1].map(|i| self.pixels.seg[i].finish());
        let [com_i, com_u] = [0, 1].map(|i| self.pixels.combined[i].finish());
        let f1_of = |m: &PixelMetrics, c: usize| m.per_class.get(&((c + 1) as u16)).map(|s| s.f1);
        let mut frames_of: BTreeMap<usize, std::collections::BTreeSet<u64>> = BTreeMap::new();
        for g in &self.gts {
            frames_of.entry(g.class).or_default().insert(g.image_id);
        }
        let per_object = frames_of
            .iter()
            .map(|(&c, f)| ObjectRow {
                object: class_names[c].clone(),
                frames: f.len(),
                informed_ap: inf.per_class[c],
                localization_f1: f1.per_class[c],
                pixel_f1_seg: [f1_of(&seg_i, c), f1_of(&seg_u, c)],
                pixel_f1_combined: [f1_of(&com_i, c), f1_of(&com_u, c)],
            })
            .collect();
        Figures {
            frames: self.frames,
            difficult_objects: self.gts.iter().filter(|g| g.difficult).count(),
            uninformed_map: mean_average_precision(&self.dets, &self.gts, classes, ApReading::Paper).map,
            informed_map: inf.map,
            localization_f1: f1.f1,
            pixel_f1_seg: [seg_i.mean_f1, seg_u.mean_f1],
            pixel_f1_combined: [com_i.mean_f1, com_u.mean_f1],
            per_object,
        }
    }
}

/// Cross-validates `setup` on `set` over `folds` (indices into
/// `set.frames`); each fold's model folder goes to `work/fold-K`.
/// `progress(fold, stage, done, total)`.
///
/// Every frame is read, its depth filled and encoded, and both nets' frozen
/// layers run on it (and its mirror image) once; each fold's nets are then
/// trained on the cached features of the other folds' frames, and scored
/// by full inference on the fold's.
///
/// # Errors
/// As [`crate::models::train_models`]; an empty fold; metric input errors.
pub fn cross_validate(
    setup: &Setup,
    set: &DataSet,
    folds: &[Vec<usize>],
    opts: &TrainOptions,
    work: &Path,
    mut progress: impl FnMut(usize, TrainStage, usize, usize),
) -> anyhow::Result<EvalReport> {
    anyhow::ensure!(folds.len() >= 2, "need at least two folds, got {}", folds.len());
    if let Some(k) = folds.iter().position(Vec::is_empty) {
        anyhow::bail!("fold {k} is empty");
    }
    let t = std::time::Instant::now();
    let mut all: Vec<usize> = folds.concat();
    all.sort_unstable();
    all.dedup();
    let loaded = load_frames(setup, set, &all, 0, |d, n| progress(0, TrainStage::Load, d, n))?;
    let shared = SharedFeatures::compute(setup, &loaded, &all, opts, |s, d, n| progress(0, s, d, n))?;
    let prepare_s = t.elapsed().as_secs_f64();
    // Set frame index → position in `loaded` (`all` is sorted and holds every fold's frames).
    let position =
        |frames: &[usize]| -> Vec<usize> { frames.iter().filter_map(|i| all.binary_search(i).ok()).collect() };
    let mut scorer = Scorer::default();
    let (mut train_s, mut test_s) = (0.0, 0.0);
    for (k, test) in folds.iter().enumerate() {
        let mut train: Vec<usize> =
            folds.iter().enumerate().filter(|(j, _)| *j != k).flat_map(|(_, f)| f.clone()).collect();
        train.retain(|i| !test.contains(i));
        anyhow::ensure!(!train.is_empty(), "fold {k}: every frame is in its test fold, none is left to train on");
        let t = std::time::Instant::now();
        let dir = work.join(format!("fold-{k}"));
        shared
            .train(setup, set, &position(&train), opts, &dir, |s, d, n| progress(k, s, d, n))
            .with_context(|| format!("training fold {k}"))?;
        train_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let models = Models::load(&dir, Some(setup), &opts.weights)?;
        let frames: Vec<&TrainFrame> = position(test).into_iter().map(|p| &loaded[p]).collect();
        scorer.add(&models, &frames)?;
        test_s += t.elapsed().as_secs_f64();
    }
    Ok(EvalReport {
        setup: setup.name.clone(),
        folds: folds.len(),
        fold_sizes: folds.iter().map(Vec::len).collect(),
        grouping: None,
        epochs: [opts.detector_epochs, opts.segmenter_epochs],
        figures: scorer.figures(&setup.classes),
        prepare_s,
        features_s: [shared.detector_s, shared.segmenter_s],
        train_s,
        test_s,
    })
}

fn cell<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(|| "–".to_owned(), |v| v.to_string())
}

impl EvalReport {
    /// The paper's tables as Markdown; the per-object pixel F1 in the
    /// informed setting or not.
    pub fn markdown(&self, informed: bool) -> String {
        let grouping = match self.grouping {
            Some(FoldGrouping::Scene) => ", each scene's frames in one fold",
            Some(FoldGrouping::Frame) => ", frames split one by one",
            None => "",
        };
        format!(
            "{}-fold cross-validation, setup {}, fold sizes {:?}{grouping}, {} detector / {} segmenter epochs\n\n{}",
            self.folds,
            self.setup,
            self.fold_sizes,
            self.epochs[0],
            self.epochs[1],
            self.figures.markdown(informed)
        )
    }
}

impl Figures {
    /// The tables as Markdown; the per-object pixel F1 in the informed setting or not.
    pub fn markdown(&self, informed: bool) -> String {
        let i = usize::from(!informed);
        let mut s = String::new();
        s += "| detection mAP uninformed | detection mAP informed | localisation F1 | pixel F1 seg (informed / uninformed) | pixel F1 combined (informed / uninformed) |\n";
        s += "|---|---|---|---|---|\n";
        s += &format!(
            "| {:.3} | {:.3} | {:.3} | {:.3} / {:.3} | {:.3} / {:.3} |\n\n",
            self.uninformed_map,
            self.informed_map,
            self.localization_f1,
            self.pixel_f1_seg[0],
            self.pixel_f1_seg[1],
            self.pixel_f1_combined[0],
            self.pixel_f1_combined[1]
        );
        if self.difficult_objects > 0 {
            s += &format!(
                "{} difficult test objects (`.difficult.txt`) left out of the detection figures.\n\n",
                self.difficult_objects
            );
        }
        let setting = if informed { "informed" } else { "uninformed" };
        s += &format!(
            "| object | frames | AP (informed) | localisation F1 | pixel F1 seg ({setting}) | pixel F1 combined ({setting}) |\n"
        );
        s += "|---|---|---|---|---|---|\n";
        for r in &self.per_object {
            s += &format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                r.object,
                r.frames,
                cell(r.informed_ap.map(|v| format!("{v:.3}"))),
                cell(r.localization_f1.map(|v| format!("{v:.3}"))),
                cell(r.pixel_f1_seg[i].map(|v| format!("{v:.3}"))),
                cell(r.pixel_f1_combined[i].map(|v| format!("{v:.3}"))),
            );
        }
        s
    }
}
