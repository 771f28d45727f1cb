//! `clutter train` and `clutter eval`: both nets on a data set, once or per fold.

use std::path::PathBuf;

use crate::Groups;

/// One progress bar per training stage (hidden when stderr is not a terminal).
struct StageBars {
    current: Option<(clutter_pipeline::models::TrainStage, indicatif::ProgressBar)>,
}

impl StageBars {
    fn update(&mut self, stage: clutter_pipeline::models::TrainStage, done: usize, total: usize) {
        if self.current.as_ref().is_none_or(|(s, _)| *s != stage) {
            if let Some((_, bar)) = self.current.take() {
                bar.finish();
            }
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{msg:>20} {bar:30} {pos}/{len} {elapsed_precise} eta {eta}")
                    .expect("template"),
            );
            bar.set_message(stage.label());
            self.current = Some((stage, bar));
        }
        if let Some((_, bar)) = &self.current {
            bar.set_position(done as u64);
        }
    }
}

impl Drop for StageBars {
    fn drop(&mut self) {
        if let Some((_, bar)) = self.current.take() {
            bar.finish();
        }
    }
}

/// The training options `clutter train` and `clutter eval` share.
#[derive(clap::Args)]
pub(crate) struct TrainingFlags {
    /// Detector epochs (per fold in `eval`; default: the setup's).
    #[arg(long)]
    pub(crate) detector_epochs: Option<usize>,
    /// Segmenter epochs (per fold in `eval`; default: the setup's).
    #[arg(long)]
    pub(crate) segmenter_epochs: Option<usize>,
    /// Seed of sampling, shuffling and dropout (in `eval` also of the folds).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Do not train on mirrored views.
    #[arg(long)]
    pub(crate) no_flips: bool,
    /// EfficientNet-Lite0 weights (default: the cache scripts/fetch-weights.sh fills).
    #[arg(long)]
    pub(crate) weights: Option<PathBuf>,
}

impl TrainingFlags {
    /// The setup's training options with these flags applied.
    fn options(self, setup: &clutter_pipeline::setup::Setup) -> clutter_pipeline::models::TrainOptions {
        let mut opts = clutter_pipeline::models::TrainOptions::for_setup(setup);
        opts.detector_epochs = self.detector_epochs.unwrap_or(opts.detector_epochs);
        opts.segmenter_epochs = self.segmenter_epochs.unwrap_or(opts.segmenter_epochs);
        opts.seed = self.seed;
        opts.flips = !self.no_flips;
        if let Some(w) = self.weights {
            opts.weights = w;
        }
        opts
    }
}

#[derive(clap::Args)]
pub(crate) struct TrainArgs {
    /// A toolbox-layout folder or a scene-sim data set root.
    #[arg(long)]
    pub(crate) data: PathBuf,
    /// Model folder to write (training resumes from its checkpoints).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// `picking`, `picking-accurate`, `disaster` or a setup JSON file (`clutter setup NAME` prints one).
    #[arg(long, default_value = "picking")]
    pub(crate) setup: String,
    /// Labelled frames to train on, e.g. `0-6` or `0-2,5` (0-based; default all).
    #[arg(long)]
    pub(crate) frames: Option<String>,
    #[command(flatten)]
    pub(crate) training: TrainingFlags,
    /// Print the manifest as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn train(a: TrainArgs) -> anyhow::Result<()> {
    use clutter_pipeline::models::train_models;
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    let set = clutter_pipeline::dataset::DataSet::open(&a.data)?;
    let frames = match &a.frames {
        Some(f) => clutter_pipeline::dataset::parse_frame_list(f, set.frames.len())?,
        None => (0..set.frames.len()).collect(),
    };
    let opts = a.training.options(&setup);
    let mut bars = StageBars { current: None };
    let m = train_models(&setup, &set, &frames, &opts, &a.out, |s, d, n| bars.update(s, d, n))?;
    drop(bars);
    if a.json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        let t = &m.times_s;
        println!("clutter train: setup {}, {} frames -> {}", setup.name, frames.len(), a.out.display());
        println!("  loading + depth fill:  {:.1} s", t.load);
        println!(
            "  detector:              {} epochs, {:.1} s features + {:.1} s training",
            m.detector_epochs, t.detector_features, t.detector_train
        );
        println!(
            "  segmenter:             {} epochs, {:.1} s features + {:.1} s training",
            m.segmenter_epochs, t.segmenter_features, t.segmenter_train
        );
    }
    Ok(())
}

#[derive(clap::Args)]
pub(crate) struct EvalArgs {
    /// A toolbox-layout folder or a scene-sim data set root.
    #[arg(long)]
    pub(crate) data: PathBuf,
    /// Number of folds.
    #[arg(long, default_value_t = 5)]
    pub(crate) folds: usize,
    /// Per-object pixel F1 in the informed setting (objects in the container known).
    #[arg(long)]
    pub(crate) informed: bool,
    /// `picking`, `picking-accurate`, `disaster` or a setup JSON file (`clutter setup NAME` prints one).
    #[arg(long, default_value = "picking")]
    pub(crate) setup: String,
    #[command(flatten)]
    pub(crate) training: TrainingFlags,
    /// Keep each scene's frames in one fold (`scene`), or split frames
    /// one by one (`frame`); default: by scene when the set has at least
    /// as many scenes as folds.
    #[arg(long, value_enum)]
    pub(crate) groups: Option<Groups>,
    /// Folder for the per-fold models (default: a temporary one, removed after).
    #[arg(long)]
    pub(crate) work: Option<PathBuf>,
    /// Print the report as one JSON object instead of Markdown.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    let set = clutter_pipeline::dataset::DataSet::open(&a.data)?;
    let labels = set.frame_labels()?;
    let (split, grouping) =
        set.folds(&labels, setup.classes.len(), a.folds, a.training.seed, a.groups.map(Into::into))?;
    let mut opts = a.training.options(&setup);
    opts.checkpoints = false;
    let temp = a.work.is_none();
    let work = a.work.unwrap_or_else(|| std::env::temp_dir().join(format!("clutter-eval-{}", std::process::id())));
    let mut bars = StageBars { current: None };
    let report = clutter_pipeline::eval::cross_validate(&setup, &set, &split.folds, &opts, &work, |k, s, d, n| {
        bars.update(s, d, n);
        if let Some((_, bar)) = &bars.current {
            bar.set_message(format!("fold {k}: {}", s.label()));
        }
    });
    drop(bars);
    if temp {
        std::fs::remove_dir_all(&work).ok();
    }
    let mut report = report?;
    report.grouping = Some(grouping);
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.markdown(a.informed));
        println!(
            "\npreparing {:.0} s (depth, HHA and frozen features of every frame, once), training {:.0} s, scoring {:.0} s (all folds)",
            report.prepare_s, report.train_s, report.test_s
        );
    }
    Ok(())
}
