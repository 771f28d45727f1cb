//! Dense stereo on a Middlebury scene, scored against its ground truth.
//!
//! ```sh
//! cargo run --release -p rgbd-fusion --example stereo_middlebury -- \
//!     --scene ../shared/data/stereo/teddy --json
//! ```
//!
//! DIR is Middlebury 2014 style (`im0.png`, `im1.png`, `disp0GT.pfm`,
//! `calib.txt` with ndisp) or 2003 style (`im2.png`, `im6.png`, `disp2.png`;
//! `--gt-scale S` for its encoding, default 4 = quarter size). Prints
//! `{"bad1": %, "bad2": %, "mae_px": x, "invalid": %, "ms": t}` over all
//! pixels with ground truth, missing output counted as bad; `ms` is the
//! median matching time over `--runs` (images already decoded); `mae_px`
//! is `null` when nothing was estimated. `--round-gt` scores against the
//! ground truth rounded to whole pixels (as full-size Middlebury 2006 scenes
//! have it), `--upscale K` resamples the scene K times larger first (large
//! images, wide disparity ranges), `--no-subpixel` gives LIBELAS's integer
//! output.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Parser, ValueEnum};
use rgbd_fusion::datasets::middlebury_stereo::{StereoMetrics, evaluate_disparity, load_stereo_scene};
use rgbd_fusion::stereo::{ElasParams, match_stereo};
use rgbd_fusion::{DepthImage, io, viz};

#[derive(Clone, Copy, ValueEnum)]
enum Preset {
    Middlebury,
    Robotics,
    Robot2016,
}

#[derive(Parser)]
#[command(about = "ELAS-class stereo on a Middlebury scene")]
struct Args {
    /// Scene folder.
    #[arg(long)]
    scene: PathBuf,
    /// Parameter preset.
    #[arg(long, value_enum, default_value = "middlebury")]
    preset: Preset,
    /// Disparity levels (default: calib.txt's ndisp, else the preset's disp_max).
    #[arg(long)]
    ndisp: Option<i32>,
    /// Divisor of the 2003-style PNG ground truth.
    #[arg(long, default_value_t = 4.0)]
    gt_scale: f32,
    /// Timing runs (median reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Disable sub-pixel refinement (LIBELAS behaviour).
    #[arg(long)]
    no_subpixel: bool,
    /// Round the ground truth to whole pixels first (the integer ground
    /// truth of the full-size Middlebury 2006 scenes, reproduced).
    #[arg(long)]
    round_gt: bool,
    /// Resample the scene this many times larger first (images bilinear,
    /// ground truth and ndisp scaled): large images and wide disparity
    /// ranges from the shared scenes.
    #[arg(long, default_value_t = 1)]
    upscale: u32,
    /// Write the (resampled) grey images as raw 8-bit files `left.u8` and
    /// `right.u8` into this folder, print `WIDTH HEIGHT` and stop: the input
    /// for another matcher (scripts/libelas-compare.sh).
    #[arg(long)]
    export_raw: Option<PathBuf>,
    /// Score this disparity map (raw little-endian f32, the scene's size,
    /// negative = invalid) instead of matching.
    #[arg(long)]
    score_raw: Option<PathBuf>,
    /// Write a false-colour disparity PNG here.
    #[arg(long)]
    save_png: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// One JSON line: the metrics (rounded as printed before), and the median time when measured.
fn metrics_json(m: &StereoMetrics, median_ms: Option<f64>) -> serde_json::Value {
    let r = |v: f64, digits: i32| (v * 10f64.powi(digits)).round() / 10f64.powi(digits);
    let mut j = serde_json::json!({
        "bad1": r(m.bad1_percent, 2),
        "bad2": r(m.bad2_percent, 2),
        "mae_px": m.mae_px.map(|e| r(e, 3)),
        "invalid": r(m.invalid_percent, 2),
    });
    if let Some(ms) = median_ms {
        j["ms"] = serde_json::json!(r(ms, 1));
    }
    j
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut scene = load_stereo_scene(&args.scene, args.gt_scale)?;
    if args.upscale != 1 {
        scene = scene.upscaled(args.upscale)?;
    }
    if args.round_gt {
        scene = scene.with_rounded_ground_truth();
    }
    if let Some(dir) = &args.export_raw {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("left.u8"), &scene.left.data)?;
        std::fs::write(dir.join("right.u8"), &scene.right.data)?;
        println!("{} {}", scene.left.width, scene.left.height);
        return Ok(());
    }
    if let Some(path) = &args.score_raw {
        let bytes = std::fs::read(path)?;
        let values = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        let disp = rgbd_fusion::stereo::DisparityMap::from_vec(scene.left.width, scene.left.height, values)?;
        println!("{}", metrics_json(&evaluate_disparity(&disp, &scene.ground_truth)?, None));
        return Ok(());
    }
    let mut params = match args.preset {
        Preset::Middlebury => ElasParams::middlebury(),
        Preset::Robotics => ElasParams::robotics(),
        Preset::Robot2016 => ElasParams::robot_2016(),
    };
    if let Some(n) = args.ndisp.or(scene.ndisp.map(|n| n as i32)) {
        params.disp_max = n;
    }
    params.subpixel = !args.no_subpixel;
    let mut disp = match_stereo(&scene.left, &scene.right, &params)?;
    let mut ms = Vec::new();
    for _ in 0..args.runs.max(1) {
        let t = Instant::now();
        disp = match_stereo(&scene.left, &scene.right, &params)?;
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    let m = evaluate_disparity(&disp, &scene.ground_truth)?;
    if let Some(path) = &args.save_png {
        let max = scene.ground_truth.iter().fold(1f32, |a, &b| a.max(b));
        let as_depth = DepthImage::from_fn(disp.width(), disp.height(), |x, y| {
            disp.get(x, y).map(|d| max - d + 1.0).unwrap_or(0.0)
        });
        io::write_rgb_png(path, &viz::colorize_depth(&as_depth, 1.0, max + 1.0))?;
    }
    if args.json {
        println!("{}", metrics_json(&m, Some(median)));
    } else {
        let mae = m.mae_px.map_or("n/a".to_string(), |e| format!("{e:.3}"));
        println!(
            "{}: bad1 {:.2} %, bad2 {:.2} %, MAE {mae} px, invalid {:.2} %, {:.1} ms (median of {}; disp_max {})",
            args.scene.display(),
            m.bad1_percent,
            m.bad2_percent,
            m.invalid_percent,
            median,
            ms.len(),
            params.disp_max
        );
    }
    Ok(())
}
