//! `clutter bench`: the paper's runtime table (training and test time per
//! module) measured on this machine. Training: both nets for a few epochs
//! on the real APC bin's frames 0–6 (feature caching and seconds per
//! epoch). Test: a picking setup's stages (`picking` unless asked),
//! median over the real bin's frames 7–9 and over simulated shelf frames
//! (which add stereo and fusion of the two SR300 units).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::dataset::DataSet;
use crate::models::{Models, TrainOptions, train_models};
use crate::setup::Setup;

/// One row of the runtime table.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// Module.
    pub module: String,
    /// Training time (what it covers is in the text), s; `None` when not trained.
    pub train: Option<String>,
    /// Median test time per frame, ms.
    pub test_ms: Option<f64>,
}

/// The runtime table.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// The setup measured.
    pub setup: String,
    /// Rows.
    pub rows: Vec<BenchRow>,
    /// Threads rayon used.
    pub threads: usize,
}

fn median(v: &mut [f64]) -> Option<f64> {
    (!v.is_empty()).then(|| rgbd_fusion::metrics::percentile(v, 0.5))
}

/// Measures the table for `setup` (a picking setup: one that plans grasps;
/// the shipped `picking` or `picking-accurate`); `work` holds the
/// short-trained model; `epochs` per net.
///
/// # Errors
/// A setup without grasp planning; missing shared data or weights; any
/// stage's error.
pub fn bench(
    setup: &Setup,
    real_dir: &Path,
    work: &Path,
    weights: &Path,
    epochs: usize,
    synthetic_frames: usize,
) -> anyhow::Result<BenchReport> {
    if !setup.grasp {
        anyhow::bail!("clutter bench times the picking frame: setup {:?} plans no grasp", setup.name);
    }
    let set = DataSet::open(real_dir)?;
    let mut opts = TrainOptions::for_setup(setup);
    (opts.detector_epochs, opts.segmenter_epochs, opts.weights, opts.checkpoints) =
        (epochs.max(1), epochs.max(1), weights.to_owned(), false);
    opts.flips = true;
    let train: Vec<usize> = (0..7.min(set.frames.len())).collect();
    let m = train_models(setup, &set, &train, &opts, work, |_, _, _| {})?;
    let models = Models::load(work, Some(setup), weights)?;
    let mut stages: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut add = |k: &str, v: f64| stages.entry(k.to_owned()).or_default().push(v);
    let frames: Vec<usize> =
        set.frames.iter().skip(7).map(|f| f.name.trim_start_matches("frame-").parse().unwrap_or(0)).collect();
    for &f in &frames {
        let object = crate::pick::read_frame(real_dir, f, &setup.classes)?.known.first().copied().unwrap_or(0);
        let t = crate::pick::pick(&models, real_dir, f, &setup.classes[object])?;
        let r = t.result?;
        for (k, v) in &r.stages_ms {
            add(k, *v);
        }
    }
    for k in 0..synthetic_frames {
        let v = crate::synthetic::render_fused(scene_sim::scene::SceneKind::Shelf, 9000 + k as u64, 9000 + k as u64)?;
        add("stereo", v.stereo_ms);
        add("fusion", v.fusion_ms);
    }
    let views = 2.0 * train.len() as f64;
    let t = &m.times_s;
    let per_epoch = |s: f64, e: usize| format!("{:.1} s / epoch of {views} views", s / e.max(1) as f64);
    let mut row = |module: &str, train: Option<String>, key: &str| BenchRow {
        module: module.to_owned(),
        train,
        test_ms: stages.get_mut(key).and_then(|v| median(v)),
    };
    let rows = vec![
        row("stereo (ELAS-class, robot 2016 settings; simulated pairs)", None, "stereo"),
        row("depth fusion (two SR300 + stereo; simulated)", None, "fusion"),
        row("TGV depth fill", None, "fill"),
        row("HHA encoding", None, "encode"),
        row(
            &detector_label(setup),
            Some(format!("{:.1} s features + {}", t.detector_features, per_epoch(t.detector_train, m.detector_epochs))),
            "detector",
        ),
        row(
            &segmenter_label(setup),
            Some(format!(
                "{:.1} s features + {}",
                t.segmenter_features,
                per_epoch(t.segmenter_train, m.segmenter_epochs)
            )),
            "segmenter",
        ),
        row("detector ∥ segmenter (wall time of both)", None, "nets_parallel"),
        row("combination", None, "combine"),
        row("grasp selection", None, "grasp"),
        row("UR10 IK + checked motion", None, "ik_motion"),
        row("whole picking frame (real bin)", None, "total"),
    ];
    Ok(BenchReport { setup: setup.name.clone(), rows, threads: rayon::current_num_threads() })
}

/// The detector's row label: what the setup runs.
fn detector_label(setup: &Setup) -> String {
    let d = &setup.detector;
    let tuned = match d.tuned_blocks {
        0 => "frozen".to_owned(),
        n => format!("last {n} blocks fine-tuned"),
    };
    let flip = if d.flip_test { ", test-time flip" } else { "" };
    format!("detector (EfficientNet-Lite0 backbone at stride {}, {tuned}, RPN, RoI head{flip})", d.feature_stride)
}

/// The segmenter's row label: what the setup runs.
fn segmenter_label(setup: &Setup) -> String {
    let s = &setup.segmenter;
    let front = match (s.preset.as_str(), s.tuned_blocks) {
        ("faithful", _) => "OverFeat-shaped front, random filters".to_owned(),
        (_, 0) => "EfficientNet-Lite0 front, frozen".to_owned(),
        (_, n) => format!("EfficientNet-Lite0 front, {n} blocks fine-tuned"),
    };
    let flip = if s.flip_test { ", test-time flip" } else { "" };
    format!("segmenter ({front}, three trained layers{flip})")
}

impl BenchReport {
    /// The table as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "setup {}, {} threads\n\n| module | training | test (median per frame) |\n|---|---|---|\n",
            self.setup, self.threads
        );
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} |\n",
                r.module,
                r.train.as_deref().unwrap_or("–"),
                r.test_ms.map_or_else(|| "–".into(), |v| format!("{v:.0} ms"))
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_labels_name_what_the_setup_runs() {
        let plain = Setup::named("picking").unwrap();
        let accurate = Setup::named("picking-accurate").unwrap();
        assert_eq!(
            detector_label(&plain),
            "detector (EfficientNet-Lite0 backbone at stride 16, frozen, RPN, RoI head)"
        );
        assert_eq!(
            detector_label(&accurate),
            "detector (EfficientNet-Lite0 backbone at stride 8, last 5 blocks fine-tuned, RPN, RoI head, test-time flip)"
        );
        assert_eq!(segmenter_label(&plain), "segmenter (EfficientNet-Lite0 front, frozen, three trained layers)");
        assert_eq!(
            segmenter_label(&accurate),
            "segmenter (EfficientNet-Lite0 front, 3 blocks fine-tuned, three trained layers, test-time flip)"
        );
        let mut faithful = plain;
        faithful.segmenter.preset = "faithful".into();
        assert!(segmenter_label(&faithful).starts_with("segmenter (OverFeat-shaped front"));
    }
}
