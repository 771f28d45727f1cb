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

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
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
