//! Generates a synthetic RGB-D data set.
//!
//! ```sh
//! cargo run --release -p scene-sim --example generate -- --kind shelf --frames 200 --seed 1 --out /tmp/shelf
//! ```
//!
//! Kinds `shelf`, `tote`, `workbench`; the rig defaults to the kind's
//! (`--rig dual-sr300|kinect` overrides), `--ideal` turns the sensor effects
//! off. A progress bar goes to stderr; `--json` prints
//! `{"frames": N, "seconds": t, "out": "..."}` on stdout. `--preview` also
//! writes colour-mapped depth and label images of the first frame of every
//! unit to `OUT/preview/` for looking at.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use scene_sim::dataset::{DatasetOptions, write_dataset};
use scene_sim::render::{Rig, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    Shelf,
    Tote,
    Workbench,
}

#[derive(Clone, Copy, ValueEnum)]
enum RigKind {
    DualSr300,
    Kinect,
}

#[derive(Parser)]
#[command(about = "Generate synthetic cluttered RGB-D scenes with ground truth")]
struct Args {
    /// Scene kind.
    #[arg(long, value_enum)]
    kind: Kind,
    /// Number of frames.
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Base seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Viewpoints per generated scene.
    #[arg(long, default_value_t = 5)]
    views_per_scene: usize,
    /// Sensor rig (default: dual SR300 for shelf/tote, Kinect v2 for the workbench).
    #[arg(long, value_enum)]
    rig: Option<RigKind>,
    /// Exact depth (no sensor noise, holes or artefacts).
    #[arg(long)]
    ideal: bool,
    /// Write preview images of the first frame.
    #[arg(long)]
    preview: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let kind = match args.kind {
        Kind::Shelf => SceneKind::Shelf,
        Kind::Tote => SceneKind::Tote,
        Kind::Workbench => SceneKind::Workbench,
    };
    let sensor = if args.ideal { SensorParams::ideal() } else { SensorParams::default() };
    let rig = match args.rig {
        None => Rig::default_for(kind, sensor),
        Some(RigKind::DualSr300) => Rig::dual_sr300(sensor),
        Some(RigKind::Kinect) => Rig::kinect_v2(sensor),
    };
    let opts =
        DatasetOptions { kind, frames: args.frames, views_per_scene: args.views_per_scene, seed: args.seed, rig };
    let bar = ProgressBar::new(args.frames as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed_precise} eta {eta}").expect("template"),
    );
    let t = Instant::now();
    let summary = write_dataset(&args.out, &opts, &|n| bar.set_position(n as u64))?;
    bar.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();
    if args.preview {
        let dir = args.out.join("preview");
        std::fs::create_dir_all(&dir)?;
        let scene = Scene::generate(kind, args.seed);
        let frame = render(&scene, &opts.rig, &sample_view(&scene, args.seed.wrapping_mul(1_000_003)), args.seed);
        for u in &frame.units {
            use rgbd_fusion::io::write_rgb_png;
            use rgbd_fusion::viz::{colorize_depth, ramp_color};
            write_rgb_png(dir.join(format!("{}_color.png", u.name)), &u.color)?;
            write_rgb_png(
                dir.join(format!("{}_depth_sensor.png", u.name)),
                &colorize_depth(&u.depth_sensor, 0.2, 1.2),
            )?;
            write_rgb_png(dir.join(format!("{}_depth_exact.png", u.name)), &colorize_depth(&u.depth_exact, 0.2, 1.2))?;
            let (w, h) = (u.color.width(), u.color.height());
            let labels: Vec<u8> = u
                .instance
                .iter()
                .flat_map(|&i| if i == 0 { [0, 0, 0] } else { ramp_color((i as f32 * 0.37).fract()) })
                .collect();
            write_rgb_png(
                dir.join(format!("{}_instances.png", u.name)),
                &rgbd_fusion::RgbImage::from_vec(w, h, labels)?,
            )?;
        }
    }
    if args.json {
        println!("{}", serde_json::json!({"frames": summary.frames, "seconds": seconds, "out": summary.out}));
    } else {
        eprintln!(
            "wrote {} frames ({} scenes) to {} in {seconds:.1} s",
            summary.frames,
            summary.scenes,
            summary.out.display()
        );
    }
    Ok(())
}
