//! `clutter pick` and `clutter run`: a trained model on a recording.

use std::path::PathBuf;

use anyhow::Context as _;

#[derive(clap::Args)]
pub(crate) struct PickArgs {
    /// `picking`, `picking-accurate` or a setup JSON file (the model must have been trained for it).
    #[arg(long, default_value = "picking")]
    pub(crate) setup: String,
    /// The toolbox-layout recording.
    #[arg(long)]
    pub(crate) scene: PathBuf,
    /// Frame number N of `frame-N`.
    #[arg(long)]
    pub(crate) frame: usize,
    /// Object to pick (a class name of the setup).
    #[arg(long)]
    pub(crate) object: String,
    /// Model folder written by `clutter train`.
    #[arg(long)]
    pub(crate) model: PathBuf,
    /// EfficientNet-Lite0 weights (default: the cache scripts/fetch-weights.sh fills).
    #[arg(long)]
    pub(crate) weights: Option<PathBuf>,
    /// Write a rerun recording of every stage to this `.rrd` file (also
    /// when the pick fails; a build with `--features rerun`).
    #[arg(long)]
    pub(crate) rrd: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Logs `trace` (a pick in frame `frame` of `scene`) to a new rerun recording `path`.
fn record_pick(
    path: &std::path::Path,
    classes: &[String],
    scene: &std::path::Path,
    frame: usize,
    object: &str,
    trace: &clutter_pipeline::pick::PickTrace,
) -> anyhow::Result<()> {
    use clutter_pipeline::recording::{RecordedView, Recording, SensorImage};
    let rec = clutter_pipeline::pick::read_frame(scene, frame, classes)?;
    let mut recording = Recording::create(path, classes)?;
    let view = RecordedView {
        title: format!("{}/{}, {object}", scene.display(), rec.name),
        rgb: &rec.rgb,
        cam: &rec.cam,
        world_from_camera: rec.world_from_camera,
        sensors: vec![("registered_depth".into(), SensorImage::Depth(&rec.depth))],
    };
    recording.log_pick(&view, trace)?;
    recording.finish()?;
    Ok(())
}

pub(crate) fn pick(a: PickArgs) -> anyhow::Result<()> {
    let setup = clutter_pipeline::setup::Setup::named(&a.setup)?;
    if let Some(path) = &a.rrd {
        // A build without the feature says so before the nets load.
        clutter_pipeline::recording::check_available(path)?;
    }
    let weights = a.weights.unwrap_or_else(clutter_pipeline::models::default_weights);
    let models = clutter_pipeline::models::Models::load(&a.model, Some(&setup), &weights)?;
    let trace = clutter_pipeline::pick::pick(&models, &a.scene, a.frame, &a.object)?;
    if let Some(path) = &a.rrd {
        record_pick(path, &setup.classes, &a.scene, a.frame, &a.object, &trace)?;
    }
    let r = trace.result.as_ref().map_err(|e| anyhow::anyhow!("{e:#}"))?;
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

#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// `disaster`, `picking`, `picking-accurate` or a setup JSON file (the model must have been trained for it).
    #[arg(long, default_value = "disaster")]
    pub(crate) setup: String,
    /// The toolbox-layout recording.
    #[arg(long)]
    pub(crate) scene: PathBuf,
    /// Model folder written by `clutter train`.
    #[arg(long)]
    pub(crate) model: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// EfficientNet-Lite0 weights.
    #[arg(long)]
    pub(crate) weights: Option<PathBuf>,
    /// Also write `OUT/recording.rrd`: each frame's perception for the
    /// rerun viewer (a build with `--features rerun`).
    #[arg(long)]
    pub(crate) rrd: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn run_cmd(a: RunArgs) -> anyhow::Result<()> {
    let RunArgs { setup, scene, model, out, weights, rrd, json } = a;
    let (scene, model, out) = (scene.as_path(), model.as_path(), out.as_path());
    let setup = clutter_pipeline::setup::Setup::named(&setup)?;
    let rrd_path = out.join(clutter_pipeline::demo::RECORDING_FILE);
    let mut recording = if rrd {
        clutter_pipeline::recording::check_available(&rrd_path)?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        Some(clutter_pipeline::recording::Recording::create(&rrd_path, &setup.classes)?)
    } else {
        None
    };
    let weights = weights.unwrap_or_else(clutter_pipeline::models::default_weights);
    let models = clutter_pipeline::models::Models::load(model, Some(&setup), &weights)?;
    let bar = indicatif::ProgressBar::new(1);
    let s = clutter_pipeline::run::run_recording(&models, scene, out, recording.as_mut(), |d, n| {
        bar.set_length(n as u64);
        bar.set_position(d as u64);
    });
    bar.finish_and_clear();
    let s = s?;
    if let Some(r) = recording {
        r.finish()?;
    }
    if json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!("clutter run: setup {}, {} frames of {} -> {}", setup.name, s.frames, scene.display(), out.display());
        let t: Vec<String> = s.median_ms.iter().map(|(k, v)| format!("{k} {v:.0}")).collect();
        println!("  median ms: {}", t.join(", "));
        if let Some(f) = &s.figures {
            print!("{}", f.markdown(setup.informed));
        }
    }
    Ok(())
}
