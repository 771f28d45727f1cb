//! `clutter demo`: the whole picking system on a fresh machine, within a
//! stated time budget, with a report.
//!
//! 1. The stage checks of [`crate::checks`].
//! 2. A synthetic shelf data set (scene-sim, cached in `OUT/data`): a few
//!    scenes, several viewpoints each.
//! 3. Detector and segmenter trained on all but the last viewpoint of each
//!    scene plus frames 0–6 of the shared real APC bin (cached in
//!    `OUT/models`: a second run with the same plan skips training). As at
//!    the APC, the objects are known; the views are new.
//! 4. The paper's figures on the held-out synthetic views and on the real
//!    frames 7–9.
//! 5. Picks: the training scenes from fresh viewpoints through the full
//!    sensor chain (dual SR300 + stereo fusion, TGV, HHA, both nets, grasp,
//!    UR10 motion) and every object of the real bin in frames 7–9.
//! 6. `OUT/report.html`, `OUT/summary.json` and the pictures.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use scene_sim::scene::SceneKind;
use serde::Serialize;

use crate::dataset::DataSet;
use crate::eval::{Figures, Scorer};
use crate::models::{ModelManifest, Models, TrainOptions, TrainStage, load_frames, train_models};
use crate::recording::Recording;
use crate::report::write_report;
use crate::setup::Setup;

mod picks;
use picks::{Picks, real_picks, synthetic_picks};

/// The rerun recording's file name in the report folder (`--rrd`).
pub const RECORDING_FILE: &str = "recording.rrd";

/// The real bin's folder name in the shared data.
pub const REAL_BIN: &str = "apc2016-shelf-bin-b";
/// Real frames used for training; the others are held out.
const REAL_TRAIN_FRAMES: std::ops::Range<usize> = 0..7;

/// What the demo trains and tests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct DemoPlan {
    /// Synthetic frames generated.
    pub synthetic_frames: usize,
    /// Views per synthetic scene.
    pub views_per_scene: usize,
    /// Viewpoints per scene trained on (the rest are held out).
    pub train_views: usize,
    /// Detector epochs.
    pub detector_epochs: usize,
    /// Segmenter epochs.
    pub segmenter_epochs: usize,
    /// Train on mirrored views too.
    pub flips: bool,
    /// Synthetic picks (fresh viewpoints of the data set's scenes).
    pub synthetic_picks: usize,
    /// Seed of the data set's first scene.
    pub scene_seed: u64,
}

impl DemoPlan {
    /// The default plan (≈ 5 min of training on 2 cores) or the `--full` one (≈ 15 min).
    pub fn new(full: bool) -> Self {
        if full {
            Self {
                synthetic_frames: 64,
                views_per_scene: 4,
                train_views: 3,
                detector_epochs: 10,
                segmenter_epochs: 12,
                flips: false,
                synthetic_picks: 6,
                scene_seed: 7,
            }
        } else {
            Self {
                synthetic_frames: 24,
                views_per_scene: 4,
                train_views: 3,
                detector_epochs: 8,
                segmenter_epochs: 10,
                flips: false,
                synthetic_picks: 3,
                scene_seed: 7,
            }
        }
    }
}

/// One pick of the demo.
#[derive(Debug, Clone, Serialize)]
pub struct PickRow {
    /// `synthetic` or `real`.
    pub source: String,
    /// Scene seed or frame name.
    pub frame: String,
    /// Target object.
    pub object: String,
    /// Why it failed (`None` = picked).
    pub error: Option<String>,
    /// Grasp pixel.
    pub pixel: Option<[u32; 2]>,
    /// Whether the grasp pixel is on the object's true region.
    pub on_object: Option<bool>,
    /// Distance of the contact from the object's true surface (synthetic only), m.
    pub contact_error_m: Option<f64>,
    /// Heuristic of the grasp.
    pub heuristic: Option<String>,
    /// Per-frame wall time, ms.
    pub total_ms: Option<f64>,
    /// Stage times, ms.
    pub stages_ms: std::collections::BTreeMap<String, f64>,
    /// The picture of the grasp.
    pub picture: String,
}

/// Everything the demo measured (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    /// The plan.
    pub plan: DemoPlan,
    /// Model folder.
    pub model_dir: String,
    /// Whether this run trained (else the cached model was used).
    pub trained_now: bool,
    /// Training frames: synthetic, real.
    pub train_frames: [usize; 2],
    /// Detector and segmenter epochs.
    pub epochs: [usize; 2],
    /// Training wall time of the model (this run's or the earlier one's), s.
    pub train_s: f64,
    /// Held-out synthetic frames.
    pub synthetic: Figures,
    /// Held-out real frames.
    pub real: Figures,
    /// The picks.
    pub picks: Vec<PickRow>,
    /// Picture galleries: (title, [(file, caption)]).
    pub galleries: Vec<(String, Vec<(String, String)>)>,
    /// The stage checks.
    pub checks: serde_json::Value,
    /// The rerun recording in the report folder, when one was asked for.
    pub recording: Option<String>,
    /// Wall time per demo step, s.
    pub steps_s: std::collections::BTreeMap<String, f64>,
    /// Whole demo wall time, s.
    pub wall_s: f64,
}

/// Options of [`run_demo`].
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Report folder (also caches data and models).
    pub out: PathBuf,
    /// The longer plan.
    pub full: bool,
    /// Backbone weights.
    pub weights: PathBuf,
    /// The shared data folder.
    pub shared_data: PathBuf,
    /// Also write `OUT/recording.rrd`, a rerun recording of every pick's
    /// stages (module [`crate::recording`]; needs the `rerun` feature).
    pub recording: bool,
}

/// Progress of the demo: a step name, then `(done, total)` within it.
pub type DemoProgress<'a> = dyn FnMut(&str, usize, usize) + 'a;

fn synthetic_data(out: &Path, plan: &DemoPlan, progress: &mut DemoProgress<'_>) -> anyhow::Result<PathBuf> {
    let root = out.join("data").join(format!(
        "shelf-{}x{}",
        plan.synthetic_frames / plan.views_per_scene,
        plan.views_per_scene
    ));
    if root.join(scene_sim::reader::MANIFEST_FILE).is_file() {
        return Ok(root);
    }
    let mut opts = scene_sim::dataset::DatasetOptions::new(SceneKind::Shelf, plan.synthetic_frames, plan.scene_seed);
    opts.views_per_scene = plan.views_per_scene;
    let tmp = root.with_extension("partial");
    let _ = std::fs::remove_dir_all(&tmp);
    let done = std::sync::atomic::AtomicUsize::new(0);
    scene_sim::dataset::write_dataset(&tmp, &opts, &|n| done.store(n, std::sync::atomic::Ordering::Relaxed))?;
    progress("synthetic data", plan.synthetic_frames, plan.synthetic_frames);
    std::fs::rename(&tmp, &root).with_context(|| format!("moving the data set to {}", root.display()))?;
    Ok(root)
}

/// Runs the demo (module doc).
///
/// # Errors
/// Missing shared data or weights, and any stage's error; the report is
/// then not written (an older one is removed first).
pub fn run_demo(opts: &DemoOptions, progress: &mut DemoProgress<'_>) -> anyhow::Result<DemoSummary> {
    let start = Instant::now();
    let plan = DemoPlan::new(opts.full);
    let out = &opts.out;
    let img = out.join("img");
    std::fs::create_dir_all(&img).with_context(|| format!("creating {}", img.display()))?;
    for stale in ["report.html", "summary.json", RECORDING_FILE] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let setup = Setup::named("picking")?;
    // Before anything long: a build without the feature fails here.
    let mut rrd =
        if opts.recording { Some(Recording::create(&out.join(RECORDING_FILE), &setup.classes)?) } else { None };
    let real_dir = shared_real_bin(opts)?;
    let mut steps = std::collections::BTreeMap::new();
    let mut step = |name: &str, t: Instant| {
        steps.insert(name.to_owned(), t.elapsed().as_secs_f64());
    };

    let t = Instant::now();
    progress("stage checks", 0, 1);
    let checks = serde_json::json!({
        "reprojection": crate::checks::run_reprojection_demo(&real_dir)?,
        "reach": crate::checks::run_reach_demo()?,
        "sensor_chain_on_ground_truth_mask": crate::checks::run_perception_demo(3)?,
    });
    step("checks", t);

    let t = Instant::now();
    let synth_root = synthetic_data(out, &plan, progress)?;
    step("synthetic data", t);
    let synth = DataSet::open(&synth_root)?;
    let real = DataSet::open(&real_dir)?;
    anyhow::ensure!(
        synth.frames.len() == plan.synthetic_frames,
        "{} synthetic frames, planned {}",
        synth.frames.len(),
        plan.synthetic_frames
    );
    let (train_set, synth_test) = training_set(&setup, &plan, &synth, &real);
    let split = train_set.frames.len() - REAL_TRAIN_FRAMES.len();

    let t = Instant::now();
    let model_dir = out.join("models").join(if opts.full { "full" } else { "quick" });
    let (manifest, trained_now) = cached_or_trained(&setup, &plan, opts, &train_set, &model_dir, progress)?;
    step("training", t);
    let t = Instant::now();
    let models = Models::load(&model_dir, Some(&setup), &opts.weights)?;
    let real_test: Vec<usize> = (REAL_TRAIN_FRAMES.end..real.frames.len()).collect();
    let synthetic = held_out_figures(&models, &setup, &synth, &synth_test, progress)?;
    let real_figures = held_out_figures(&models, &setup, &real, &real_test, progress)?;
    step("scoring", t);

    let t = Instant::now();
    let (mut picks, mut galleries) = synthetic_picks(&models, &plan, &img, rrd.as_mut(), progress)?;
    step("synthetic picks", t);
    let t = Instant::now();
    let (real_picks, real_galleries) = real_picks(&models, &real_dir, &real, &real_test, &img, rrd.as_mut(), progress)?;
    picks.extend(real_picks);
    galleries.extend(real_galleries);
    step("real picks", t);
    let (picks, galleries) = in_img_folder((picks, galleries));
    let recording = match rrd {
        Some(r) => {
            r.finish()?;
            Some(RECORDING_FILE.to_owned())
        }
        None => None,
    };
    let summary = DemoSummary {
        recording,
        plan,
        model_dir: model_dir.display().to_string(),
        trained_now,
        train_frames: [split, REAL_TRAIN_FRAMES.len()],
        epochs: [plan.detector_epochs, plan.segmenter_epochs],
        train_s: manifest.times_s.detector_features
            + manifest.times_s.detector_train
            + manifest.times_s.segmenter_features
            + manifest.times_s.segmenter_train
            + manifest.times_s.load,
        synthetic,
        real: real_figures,
        picks,
        galleries,
        checks,
        steps_s: steps,
        wall_s: start.elapsed().as_secs_f64(),
    };
    write_report(out, &summary)?;
    Ok(summary)
}

/// The shared real APC bin's folder, or an error naming where it was looked
/// for and the variable that moves it.
fn shared_real_bin(opts: &DemoOptions) -> anyhow::Result<PathBuf> {
    let real_dir = opts.shared_data.join(REAL_BIN);
    anyhow::ensure!(
        real_dir.is_dir(),
        "the shared real APC bin is missing at {} (set {} to the shared data folder)",
        real_dir.display(),
        crate::SHARED_DATA_ENV
    );
    Ok(real_dir)
}

/// The training set (the synthetic frames of the plan's training views, then
/// the real bin's training frames) and the held-out synthetic frames.
fn training_set(setup: &Setup, plan: &DemoPlan, synth: &DataSet, real: &DataSet) -> (DataSet, Vec<usize>) {
    // Frames are stored scene by scene.
    let (synth_train, synth_test): (Vec<usize>, Vec<usize>) =
        (0..synth.frames.len()).partition(|i| i % plan.views_per_scene < plan.train_views);
    let mut train_set = DataSet {
        frames: synth_train.iter().map(|&i| synth.frames[i].clone()).collect(),
        classes: Some(setup.classes.clone()),
    };
    train_set.frames.extend(real.frames[REAL_TRAIN_FRAMES].iter().cloned());
    (train_set, synth_test)
}

/// The picks' pictures as the report links them (below `img/`).
fn in_img_folder((picks, galleries): Picks) -> Picks {
    let picks = picks
        .into_iter()
        .map(|mut p| {
            p.picture = format!("img/{}", p.picture);
            p
        })
        .collect();
    let galleries = galleries
        .into_iter()
        .map(|(t, items)| (t, items.into_iter().map(|(f, c)| (format!("img/{f}"), c)).collect()))
        .collect();
    (picks, galleries)
}

/// The paper's figures of `models` on the frames `test` of `data`, scored
/// four at a time.
fn held_out_figures(
    models: &Models,
    setup: &Setup,
    data: &DataSet,
    test: &[usize],
    progress: &mut DemoProgress<'_>,
) -> anyhow::Result<Figures> {
    let mut scorer = Scorer::default();
    for (k, chunk) in test.chunks(4).enumerate() {
        progress("scoring held-out frames", k * 4, test.len());
        scorer.add(models, &load_frames(setup, data, chunk, (k * 4) as u64, |_, _| {})?)?;
    }
    Ok(scorer.figures(&setup.classes))
}

/// The model cached in `model_dir` when it was trained on `train_set` with
/// this plan and a setup that trains like `setup`, else a freshly trained
/// one; `true` when it trained now.
fn cached_or_trained(
    setup: &Setup,
    plan: &DemoPlan,
    opts: &DemoOptions,
    train_set: &DataSet,
    model_dir: &Path,
    progress: &mut DemoProgress<'_>,
) -> anyhow::Result<(ModelManifest, bool)> {
    let expected: Vec<String> = train_set.frames.iter().map(|f| format!("{}/{}", f.dir.display(), f.name)).collect();
    let cached = Models::read_manifest(model_dir).ok().filter(|m| {
        m.trained_on == expected
            && m.detector_epochs == plan.detector_epochs
            && m.segmenter_epochs == plan.segmenter_epochs
            && m.setup.trains_like(setup)
    });
    if let Some(manifest) = cached {
        return Ok((manifest, false));
    }
    let mut topts = TrainOptions::for_setup(setup);
    (topts.detector_epochs, topts.segmenter_epochs, topts.flips) =
        (plan.detector_epochs, plan.segmenter_epochs, plan.flips);
    topts.weights = opts.weights.clone();
    let train_idx: Vec<usize> = (0..train_set.frames.len()).collect();
    let manifest =
        train_models(setup, train_set, &train_idx, &topts, model_dir, |s: TrainStage, d, n| progress(s.label(), d, n))?;
    Ok((manifest, true))
}
