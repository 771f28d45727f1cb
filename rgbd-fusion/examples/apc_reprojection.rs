//! Reprojects the raw depth of an APC 2016 toolbox scene into its colour
//! camera and compares the result with the toolbox's registered depth.
//!
//! ```sh
//! cargo run --release -p rgbd-fusion --example apc_reprojection -- \
//!     --scene ../shared/data/apc2016-shelf-bin-b --json
//! ```
//!
//! JSON output: `{"frames", "median_abs_err_m", "p90_abs_err_m", "coverage",
//! "ms_per_frame", ...}` where coverage is the fraction of pixels valid in
//! the reference that the reprojection also fills and `ms_per_frame` is the
//! median reprojection time (PNG decoding excluded; `total_ms_per_frame`
//! includes it).

use std::path::PathBuf;

use clap::Parser;
use rgbd_fusion::datasets::apc::{ApcScene, reprojection_check};
use rgbd_fusion::{ReprojectOptions, io, reproject_depth, viz};

#[derive(Parser)]
#[command(about = "Reproject APC toolbox raw depth into the colour camera and compare")]
struct Args {
    /// Scene folder (cam.info.txt, frame-*.color.png, frame-*.depth.png, raw/).
    #[arg(long)]
    scene: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Plain z-buffered splatting, without the one-pixel crack prefill.
    #[arg(long)]
    no_prefill: bool,
    /// Also write colour-mapped depth of frame 0 (reference, reprojection) here.
    #[arg(long)]
    save_png: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let scene = ApcScene::open(&args.scene)?;
    let options = if args.no_prefill { ReprojectOptions::splat_only() } else { ReprojectOptions::default() };
    let report = reprojection_check(&scene, &options)?;
    let s = &report.stats;
    if let Some(dir) = &args.save_png {
        std::fs::create_dir_all(dir)?;
        let raw = scene.raw_depth(0)?;
        let reference = scene.registered_depth(0)?;
        let out = reproject_depth(
            &raw,
            &scene.depth_intrinsics(raw.width(), raw.height())?,
            &scene.color_intrinsics(reference.width(), reference.height())?,
            &scene.info().color_from_depth,
            &options,
        )?;
        io::write_rgb_png(dir.join("reference.png"), &viz::colorize_depth(&reference, 0.3, 1.0))?;
        io::write_rgb_png(dir.join("reprojected.png"), &viz::colorize_depth(&out, 0.3, 1.0))?;
        io::write_rgb_png(dir.join("color.png"), &scene.color(0)?)?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": report.frames,
                "median_abs_err_m": s.median_abs_m,
                "p90_abs_err_m": s.p90_abs_m,
                "mean_abs_err_m": s.mean_abs_m,
                "coverage": s.coverage,
                "ms_per_frame": report.median_reproject_ms,
                "total_ms_per_frame": report.median_total_ms,
                "prefill": !args.no_prefill,
            })
        );
    } else {
        println!(
            "frames {}  median {:.2} mm  p90 {:.2} mm  coverage {:.3}  {:.2} ms/frame",
            report.frames,
            s.median_abs_m * 1e3,
            s.p90_abs_m * 1e3,
            s.coverage,
            report.median_reproject_ms
        );
    }
    Ok(())
}
