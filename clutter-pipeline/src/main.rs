//! The `clutter` command-line tool.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "clutter", version, about = "RGB-D perception and suction grasping in clutter")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the demo. So far: register the raw depth of a real APC 2016 shelf
    /// scene into its colour camera and compare with the toolbox's own
    /// registration, then plan a collision-checked UR10 reach into a shelf
    /// bin (the perception stages are added as they land).
    Demo {
        /// APC toolbox scene folder (default: the shared APC 2016 bin B scene).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Print one JSON object instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Train the detector and the segmenter of a setup on a labelled
    /// toolbox-layout folder (real or scene-sim) and write a model folder.
    Train {
        /// A toolbox-layout folder or a scene-sim data set root.
        #[arg(long)]
        data: PathBuf,
        /// Model folder to write (training resumes from its checkpoints).
        #[arg(long)]
        out: PathBuf,
        /// `picking`, `disaster` or a setup JSON file.
        #[arg(long, default_value = "picking")]
        setup: String,
        /// Labelled frames to train on, e.g. `0-6` or `0-2,5` (0-based; default all).
        #[arg(long)]
        frames: Option<String>,
        /// Detector epochs (default: the setup's).
        #[arg(long)]
        detector_epochs: Option<usize>,
        /// Segmenter epochs (default: the setup's).
        #[arg(long)]
        segmenter_epochs: Option<usize>,
        /// Seed of sampling, shuffling and dropout.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Do not train on mirrored views.
        #[arg(long)]
        no_flips: bool,
        /// EfficientNet-Lite0 weights (default: the cache scripts/fetch-weights.sh fills).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Print the manifest as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Pick one object in a recorded frame: perception, suction grasp, UR10 motion.
    Pick {
        /// `picking` or a setup JSON file (the model must have been trained for it).
        #[arg(long, default_value = "picking")]
        setup: String,
        /// The toolbox-layout recording.
        #[arg(long)]
        scene: PathBuf,
        /// Frame number N of `frame-N`.
        #[arg(long)]
        frame: usize,
        /// Object to pick (a class name of the setup).
        #[arg(long)]
        object: String,
        /// Model folder written by `clutter train`.
        #[arg(long)]
        model: PathBuf,
        /// EfficientNet-Lite0 weights (default: the cache scripts/fetch-weights.sh fills).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Cross-validate both nets on iterative stratified folds and print the
    /// paper's tables (detection mAP, localisation F1, pixel F1, per object).
    Eval {
        /// A toolbox-layout folder or a scene-sim data set root.
        #[arg(long)]
        data: PathBuf,
        /// Number of folds.
        #[arg(long, default_value_t = 5)]
        folds: usize,
        /// Per-object pixel F1 in the informed setting (objects in the container known).
        #[arg(long)]
        informed: bool,
        /// `picking`, `disaster` or a setup JSON file.
        #[arg(long, default_value = "picking")]
        setup: String,
        /// Detector epochs per fold (default: the setup's).
        #[arg(long)]
        detector_epochs: Option<usize>,
        /// Segmenter epochs per fold (default: the setup's).
        #[arg(long)]
        segmenter_epochs: Option<usize>,
        /// Seed of the folds and the training.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Folder for the per-fold models (default: a temporary one, removed after).
        #[arg(long)]
        work: Option<PathBuf>,
        /// EfficientNet-Lite0 weights.
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Print the report as one JSON object instead of Markdown.
        #[arg(long)]
        json: bool,
    },
    /// Split a data set into folds by iterative stratification (Sechidis et
    /// al. 2011; each frame's label set = the objects in it).
    Split {
        /// A toolbox-layout folder or a scene-sim data set root.
        #[arg(long)]
        data: PathBuf,
        /// Number of folds.
        #[arg(long, default_value_t = 5)]
        folds: usize,
        /// Seed of the tie-breaking.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print `{"folds", "label_counts", "frame_labels", "frames"}` as one JSON object.
        #[arg(long)]
        json: bool,
    },
}

fn split(data: &std::path::Path, folds: usize, seed: u64, json: bool) -> anyhow::Result<()> {
    let set = clutter_pipeline::dataset::DataSet::open(data)?;
    let labels = set.frame_labels()?;
    let count = set.classes.as_ref().map_or_else(|| labels.iter().flatten().max().map_or(0, |m| m + 1), Vec::len);
    let s = clutter_pipeline::split::iterative_stratification(&labels, count, folds, seed)?;
    if json {
        let names: Vec<String> = set.frames.iter().map(|f| format!("{}/{}", f.dir.display(), f.name)).collect();
        let mut v = serde_json::to_value(&s)?;
        v["frames"] = serde_json::json!(names);
        println!("{v}");
    } else {
        println!("{} frames, {count} classes, {folds} folds (iterative stratification, seed {seed})", labels.len());
        for (j, f) in s.folds.iter().enumerate() {
            let present = s.label_counts[j].iter().filter(|&&c| c > 0).count();
            println!("  fold {j}: {} frames, {present} classes present", f.len());
        }
    }
    Ok(())
}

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

struct TrainArgs {
    data: PathBuf,
    out: PathBuf,
    setup: String,
    frames: Option<String>,
    detector_epochs: Option<usize>,
    segmenter_epochs: Option<usize>,
    seed: u64,
    no_flips: bool,
    weights: Option<PathBuf>,
    json: bool,
}

fn train(a: TrainArgs) -> anyhow::Result<()> {
    use clutter_pipeline::models::{TrainOptions, train_models};
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    let set = clutter_pipeline::dataset::DataSet::open(&a.data)?;
    let frames = match &a.frames {
        Some(f) => clutter_pipeline::dataset::parse_frame_list(f, set.frames.len())?,
        None => (0..set.frames.len()).collect(),
    };
    let mut opts = TrainOptions::for_setup(&setup);
    opts.detector_epochs = a.detector_epochs.unwrap_or(opts.detector_epochs);
    opts.segmenter_epochs = a.segmenter_epochs.unwrap_or(opts.segmenter_epochs);
    opts.seed = a.seed;
    opts.flips = !a.no_flips;
    if let Some(w) = a.weights {
        opts.weights = w;
    }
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

struct EvalArgs {
    data: PathBuf,
    folds: usize,
    informed: bool,
    setup: String,
    detector_epochs: Option<usize>,
    segmenter_epochs: Option<usize>,
    seed: u64,
    work: Option<PathBuf>,
    weights: Option<PathBuf>,
    json: bool,
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    let set = clutter_pipeline::dataset::DataSet::open(&a.data)?;
    let labels = set.frame_labels()?;
    let split = clutter_pipeline::split::iterative_stratification(&labels, setup.classes.len(), a.folds, a.seed)?;
    let mut opts = clutter_pipeline::models::TrainOptions::for_setup(&setup);
    opts.detector_epochs = a.detector_epochs.unwrap_or(opts.detector_epochs);
    opts.segmenter_epochs = a.segmenter_epochs.unwrap_or(opts.segmenter_epochs);
    opts.seed = a.seed;
    if let Some(w) = a.weights {
        opts.weights = w;
    }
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
    let report = report?;
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report.markdown(a.informed));
        println!("\ntraining {:.0} s, scoring {:.0} s (all folds)", report.train_s, report.test_s);
    }
    Ok(())
}

struct PickArgs {
    setup: String,
    scene: PathBuf,
    frame: usize,
    object: String,
    model: PathBuf,
    weights: Option<PathBuf>,
    json: bool,
}

fn pick(a: PickArgs) -> anyhow::Result<()> {
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    let weights = a.weights.unwrap_or_else(clutter_pipeline::models::default_weights);
    let models = clutter_pipeline::models::Models::load(&a.model, Some(&setup), &weights)?;
    let trace = clutter_pipeline::pick::pick(&models, &a.scene, a.frame, &a.object)?;
    let r = &trace.result;
    if a.json {
        println!("{}", serde_json::to_string(r)?);
    } else {
        let g = &r.grasp;
        println!("clutter pick: {} in {}/frame-{:06}", r.object, a.scene.display(), r.frame);
        println!("  mask:      {} pixels", r.mask_pixels);
        println!(
            "  grasp:     pixel ({}, {}), {:?}, support {:.2}, fingertip {:.0}°",
            g.pixel[0],
            g.pixel[1],
            g.heuristic,
            g.support,
            g.bend_rad.to_degrees()
        );
        println!(
            "  contact:   [{:.3}, {:.3}, {:.3}] m, approach [{:.2}, {:.2}, {:.2}]",
            g.contact_m[0], g.contact_m[1], g.contact_m[2], g.approach[0], g.approach[1], g.approach[2]
        );
        let q: Vec<String> = r.joints.iter().map(|v| format!("{v:.3}")).collect();
        println!("  joints:    [{}], motion {:.2} s, collision-checked", q.join(", "), r.motion_s);
        let stages: Vec<String> = r.stages_ms.iter().map(|(k, v)| format!("{k} {v:.0}")).collect();
        println!("  stages ms: {}", stages.join(", "));
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("clutter: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Train {
            data,
            out,
            setup,
            frames,
            detector_epochs,
            segmenter_epochs,
            seed,
            no_flips,
            weights,
            json,
        } => train(TrainArgs {
            data,
            out,
            setup,
            frames,
            detector_epochs,
            segmenter_epochs,
            seed,
            no_flips,
            weights,
            json,
        })?,
        Command::Eval {
            data,
            folds,
            informed,
            setup,
            detector_epochs,
            segmenter_epochs,
            seed,
            work,
            weights,
            json,
        } => eval(EvalArgs {
            data,
            folds,
            informed,
            setup,
            detector_epochs,
            segmenter_epochs,
            seed,
            work,
            weights,
            json,
        })?,
        Command::Pick { setup, scene, frame, object, model, weights, json } => {
            pick(PickArgs { setup, scene, frame, object, model, weights, json })?
        }
        Command::Split { data, folds, seed, json } => split(&data, folds, seed, json)?,
        Command::Demo { scene, json } => {
            let scene = scene.unwrap_or_else(|| clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b"));
            let r = clutter_pipeline::demo::run_reprojection_demo(&scene)?;
            let reach = clutter_pipeline::demo::run_reach_demo()?;
            let perception = clutter_pipeline::demo::run_perception_demo(3)?;
            if json {
                println!("{}", serde_json::json!({"reprojection": r, "reach": reach, "perception": perception}));
            } else {
                let s = &r.stats;
                println!("clutter demo: depth-to-colour reprojection on {}", scene.display());
                println!("  frames:               {}", r.frames);
                println!("  median |error|:       {:.2} mm", s.median_abs_m * 1e3);
                println!("  90th pct |error|:     {:.2} mm", s.p90_abs_m * 1e3);
                println!("  coverage of reference: {:.3}", s.coverage);
                println!("  reprojection time:    {:.2} ms/frame (median)", r.median_reproject_ms);
                println!("clutter demo: UR10 + suction finger reaching into shelf bin E (keyframe motion)");
                println!("  duration:             {:.2} s, {} samples", reach.duration_s, reach.samples);
                println!("  collision free:       {}", reach.collision_free);
                println!("  TCP depth in bin:     {:.3} m", reach.max_depth_in_bin_m);
                let p = &perception;
                println!(
                    "clutter demo: synthetic shelf frame, colour stereo + dual SR300 fusion -> TGV fill -> HHA -> suction grasp"
                );
                println!(
                    "  stereo depth:         coverage {:.3}, mean |error| {:.2} mm, {:.0} ms (upper/lower colour, lower rotated 180°)",
                    p.stereo_coverage,
                    p.stereo_mean_abs_m * 1e3,
                    p.stereo_ms
                );
                println!(
                    "  fused depth:          coverage {:.3}, mean |error| {:.2} mm (without stereo: {:.3}, {:.2} mm)",
                    p.fused_coverage,
                    p.fused_mean_abs_m * 1e3,
                    p.fused_without_stereo_coverage,
                    p.fused_without_stereo_mean_abs_m * 1e3
                );
                println!(
                    "  after TGV fill:       mean |error| {:.2} mm over every pixel ({} iterations, {:.0} ms)",
                    p.filled_mean_abs_m * 1e3,
                    p.tgv_iterations,
                    p.tgv_ms
                );
                println!(
                    "  grasp on {}: contact {:.1} mm from the true surface, cup support {:.2}, fingertip joint {:.0}°",
                    p.target,
                    p.grasp_contact_error_m * 1e3,
                    p.grasp_support,
                    p.grasp_bend_rad.to_degrees()
                );
                println!(
                    "(Detection and segmentation are not in the workspace yet: the grasp uses the ground-truth mask.)"
                );
            }
        }
    }
    Ok(())
}
