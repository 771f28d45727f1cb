//! Compares this crate's HHA encoding with a reference HHA image.
//!
//! ```sh
//! cargo run --release -p rgbd-fusion --example hha_golden -- \
//!     --depth ../shared/data/hha-nyu/0.png --raw ../shared/data/hha-nyu/0.png --scale 10000 \
//!     --fx 518.8579 --fy 519.4696 --cx 325.5824 --cy 253.7362 --one-based \
//!     --reference ../shared/data/hha-nyu/matlab_hha.png --json
//! ```
//!
//! Prints `{"mae": [r, g, b], "within1": [r, g, b], "ms": t}`: mean
//! absolute difference per channel, the fraction of pixels within ±1, and
//! the encoding time (median of 5 runs, PNG decoding excluded).

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use rgbd_fusion::io::{DepthEncoding, read_depth_png, read_rgb};
use rgbd_fusion::{CameraIntrinsics, hha::hha_gupta};

#[derive(Parser)]
struct Args {
    /// Depth PNG (16-bit).
    #[arg(long)]
    depth: PathBuf,
    /// Raw depth PNG for the missing-data mask (optional).
    #[arg(long)]
    raw: Option<PathBuf>,
    /// Units per metre of the PNGs (10000 = 0.1 mm).
    #[arg(long, default_value_t = 1000.0)]
    scale: f64,
    /// Focal length x, px.
    #[arg(long)]
    fx: f64,
    /// Focal length y, px.
    #[arg(long)]
    fy: f64,
    /// Principal point x, px.
    #[arg(long)]
    cx: f64,
    /// Principal point y, px.
    #[arg(long)]
    cy: f64,
    /// The principal point is given on a 1-based pixel grid (MATLAB).
    #[arg(long)]
    one_based: bool,
    /// Reference HHA PNG (RGB = disparity, height, angle).
    #[arg(long)]
    reference: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let enc = DepthEncoding::Scaled { metres_per_unit: 1.0 / a.scale };
    let depth = read_depth_png(&a.depth, enc)?;
    let raw = a.raw.as_ref().map(|p| read_depth_png(p, enc)).transpose()?;
    let shift = if a.one_based { 1.0 } else { 0.0 };
    let cam = CameraIntrinsics::new(a.fx, a.fy, a.cx - shift, a.cy - shift, depth.width(), depth.height())?;
    let reference = read_rgb(&a.reference)?;
    let mut times = Vec::new();
    let mut hha = None;
    for _ in 0..5 {
        let t = Instant::now();
        hha = Some(hha_gupta(&depth, raw.as_ref(), &cam)?);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let hha = hha.expect("ran");
    anyhow::ensure!(hha.width() == reference.width() && hha.height() == reference.height(), "reference size differs");
    let n = (hha.width() * hha.height()) as f64;
    let mut sum = [0u64; 3];
    let mut ok = [0u64; 3];
    for (p, q) in hha.as_raw().chunks_exact(3).zip(reference.as_raw().chunks_exact(3)) {
        for c in 0..3 {
            let d = p[c].abs_diff(q[c]) as u64;
            sum[c] += d;
            ok[c] += (d <= 1) as u64;
        }
    }
    let mae = sum.map(|s| s as f64 / n);
    let within = ok.map(|k| k as f64 / n);
    let json = serde_json::json!({"mae": mae, "within1": within, "ms": times[2]});
    if a.json {
        println!("{json}")
    } else {
        println!("{}", serde_json::to_string_pretty(&json)?)
    }
    Ok(())
}
