//! Evaluation on the noisy Middlebury upsampling benchmark (Park et al.
//! 2011) as used by Ferstl et al. 2013.
//!
//! ```sh
//! cargo run --release -p tgv-upsample --example middlebury -- \
//!     --data ../shared/data/ferstl-middlebury --json
//! ```
//!
//! For every scene folder (`gt.png`, `view1.png`, `depth_K_n.png`) and
//! every factor present, runs TGV, bicubic and colorization and prints one
//! JSON row per run: `{"scene", "factor", "method", "rmse", "ms",
//! "iterations"}` (RMSE in disparity units over all pixels of `gt.png`).
//!
//! TGV is guided by the R, G, B planes of `view1.png`
//! ([`tgv_upsample_multichannel`]; `--grey-guide` for the grey image) with
//! [`TgvParams::for_grid_factor`] (`--default-params` for the released
//! code's defaults at every factor).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::bail;
use clap::Parser;
use tgv_upsample::baselines::{GridPlacement, bicubic_upsample};
use tgv_upsample::{Plane, TgvParams, rmse, tgv_upsample, tgv_upsample_multichannel};

#[path = "../tests/support/middlebury.rs"]
mod middlebury;

#[derive(Parser)]
struct Args {
    /// Folder with one sub-folder per scene.
    #[arg(long)]
    data: PathBuf,
    /// One JSON object per line.
    #[arg(long)]
    json: bool,
    /// Only these methods (comma separated: tgv,bicubic,colorization).
    #[arg(long, default_value = "tgv,bicubic,colorization")]
    methods: String,
    /// TGV full-resolution iteration limit (default: the preset's).
    #[arg(long)]
    iterations: Option<usize>,
    /// TGV iterations per coarse pyramid level.
    #[arg(long, default_value_t = 100)]
    coarse_iterations: usize,
    /// Write every result as an 8-bit PNG (`SCENE_xF_METHOD.png`) here.
    #[arg(long)]
    save: Option<PathBuf>,
    /// Disable the released code's step update (plain preconditioned PDHG).
    #[arg(long)]
    no_step_update: bool,
    /// TGV data weight λ (default: the preset's).
    #[arg(long)]
    lambda: Option<f32>,
    /// Scale of the guide intensity (1 = grey in [0, 1], 255 = 8-bit values).
    #[arg(long, default_value_t = 1.0)]
    guide_scale: f32,
    /// Start TGV from the sparse data like the released code.
    #[arg(long)]
    sparse_start: bool,
    /// Coarse-to-fine levels (default: the preset's).
    #[arg(long)]
    pyramid_levels: Option<usize>,
    /// TGV α0 (default: the preset's).
    #[arg(long)]
    alpha0: Option<f32>,
    /// TGV α1 (default: the preset's).
    #[arg(long)]
    alpha1: Option<f32>,
    /// TGV edge weight β (default: the preset's).
    #[arg(long)]
    beta: Option<f32>,
    /// Guide TGV with the grey image instead of the R, G, B planes.
    #[arg(long)]
    grey_guide: bool,
    /// Use `TgvParams::default()` at every factor instead of
    /// `TgvParams::for_grid_factor`.
    #[arg(long)]
    default_params: bool,
}

fn save_png(path: &Path, p: &Plane) -> anyhow::Result<()> {
    std::fs::create_dir_all(path.parent().unwrap_or(Path::new(".")))?;
    let data = p.as_slice().iter().map(|v| v.round().clamp(0.0, 255.0) as u8).collect();
    let image = rgbd_fusion::io::GrayImage { width: p.width() as u32, height: p.height() as u32, data };
    Ok(rgbd_fusion::io::write_gray8_png(path, &image)?)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    const METHODS: [&str; 3] = ["tgv", "bicubic", "colorization"];
    let methods: Vec<&str> = args.methods.split(',').map(str::trim).filter(|m| !m.is_empty()).collect();
    if methods.is_empty() {
        bail!("--methods names no method (choose from {})", METHODS.join(", "));
    }
    if let Some(bad) = methods.iter().find(|m| !METHODS.contains(m)) {
        bail!("unknown method {bad:?} in --methods (choose from {})", METHODS.join(", "));
    }
    let scenes = middlebury::scene_dirs(&args.data).map_err(anyhow::Error::msg)?;
    if scenes.is_empty() {
        bail!("no scene folders with gt.png under {}", args.data.display());
    }
    for dir in scenes {
        let scene = middlebury::load_scene(&dir, args.guide_scale).map_err(anyhow::Error::msg)?;
        let (name, gt, guide) = (&scene.name, &scene.gt, &scene.guide);
        let (w, h) = gt.size();
        for (factor, low) in &scene.inputs {
            let (factor, low) = (*factor, low);
            let placement = GridPlacement::ferstl(factor)?;
            let emit = |method: &str, out: &Plane, ms: f64, iterations: usize| -> anyhow::Result<()> {
                let row = serde_json::json!({"scene": name, "factor": factor, "method": method,
                    "rmse": rmse(out, gt)?, "ms": ms, "iterations": iterations});
                if let Some(dir) = &args.save {
                    save_png(&dir.join(format!("{name}_x{factor}_{method}.png")), out)?;
                }
                if args.json {
                    println!("{row}")
                } else {
                    println!(
                        "{name:8} x{factor:<2} {method:12} rmse {:.3}  {ms:9.1} ms  {iterations} it",
                        row["rmse"].as_f64().unwrap_or(f64::NAN)
                    )
                }
                Ok(())
            };
            if methods.contains(&"bicubic") {
                // The README's reference bicubic uses pixel-area alignment
                // (MATLAB imresize), not Ferstl's sample placement.
                let t = Instant::now();
                let out = bicubic_upsample(low, GridPlacement::pixel_centres(factor)?, w, h)?;
                emit("bicubic", &out, t.elapsed().as_secs_f64() * 1e3, 0)?;
            }
            if methods.contains(&"colorization") {
                let (d, wt) = placement.scatter(low, w, h);
                let t = Instant::now();
                let out = tgv_upsample::colorization::colorization_fill(&d, &wt, guide)?;
                emit("colorization", &out, t.elapsed().as_secs_f64() * 1e3, 0)?;
            }
            if methods.contains(&"tgv") {
                let (d, wt) = placement.scatter(low, w, h);
                let preset =
                    if args.default_params { TgvParams::default() } else { TgvParams::for_grid_factor(factor) };
                let params = TgvParams {
                    max_iterations: args.iterations.unwrap_or(preset.max_iterations),
                    coarse_iterations: args.coarse_iterations,
                    sparse_start: args.sparse_start,
                    lambda: args.lambda.unwrap_or(preset.lambda),
                    alpha0: args.alpha0.unwrap_or(preset.alpha0),
                    alpha1: args.alpha1.unwrap_or(preset.alpha1),
                    beta: args.beta.unwrap_or(preset.beta),
                    pyramid_levels: args.pyramid_levels.unwrap_or(preset.pyramid_levels),
                    step_update: !args.no_step_update,
                    ..preset
                };
                let t = Instant::now();
                let (out, rep) = if args.grey_guide {
                    tgv_upsample(&d, &wt, guide, &params)?
                } else {
                    tgv_upsample_multichannel(&d, &wt, &scene.guide_rgb, &params)?
                };
                emit("tgv", &out, t.elapsed().as_secs_f64() * 1e3, rep.iterations)?;
                if !args.json {
                    println!(
                        "    energy {:.2}  last change {:.2e}  coarse its {}",
                        rep.energy, rep.last_change, rep.coarse_iterations
                    );
                }
            }
        }
    }
    Ok(())
}
