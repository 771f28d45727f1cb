//! The resolution ceiling of a segmenter on a scene-sim set: the pixel F1
//! a perfect net could reach when its scores live on a grid of the given
//! stride at the given input size (each cell's class shares, resized back
//! bilinearly and arg-maxed, as `Segmenter` resizes its scores) — what the
//! output stride alone costs, before any training.
//!
//! ```text
//! cargo run --release -p scene-sim --example generate -- --kind workbench --frames 300 --views-per-scene 1 --seed 2 --out /tmp/wb1
//! cargo run --release -p seg-net --example resolution_ceiling -- --data /tmp/wb1 --scenes 200-299 \
//!     --max-side 720,1080,1470 --stride 4,8,16 --json
//! ```

use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;
use rgbd_fusion::datasets::apc::ApcScene;
use scene_sim::reader::{DatasetDir, SceneSelection};
use seg_net::config::Upsample;
use seg_net::metrics::PixelEvaluator;
use seg_net::{ClassScores, SegNetConfig};
use serde_json::json;

/// Pixel F1 of a perfect segmenter at each output stride and input size.
#[derive(Parser)]
struct Args {
    /// A scene-sim data set (`generate`'s `--out`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Scenes to score: `A-B` (inclusive), or such parts and single numbers joined by commas.
    #[arg(long, value_name = "A-B[,C-D]", default_value = "0-99")]
    scenes: SceneSelection,
    /// Sensor unit folder (default `upper`, else `kinect`, else the scene's first).
    #[arg(long)]
    unit: Option<String>,
    /// Longest input sides, px (`SegNetConfig::max_side_px`).
    #[arg(long, value_delimiter = ',', default_value = "720")]
    max_side: Vec<u32>,
    /// Output strides (the fast front's is 8, the faithful one's 4).
    #[arg(long, value_delimiter = ',', default_value = "8")]
    stride: Vec<u32>,
    /// Prints one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let data = DatasetDir::open(&a.data)?;
    let classes = data.classes().to_vec();
    let planes = classes.len() + 1;
    let mut labels = Vec::new();
    for &s in a.scenes.indices() {
        let scene = ApcScene::open(data.unit_dir(s, a.unit.as_deref())?)?;
        // Only the label images: colour and depth are not needed here.
        for i in 0..scene.frames().len() {
            if scene.is_labelled(i)? {
                labels.push(scene.class_labels(i, classes.len())?);
            }
        }
    }
    anyhow::ensure!(!labels.is_empty(), "no labelled frame in scenes {:?}", a.scenes.indices());
    let mut rows = Vec::new();
    for &side in &a.max_side {
        let mut config = SegNetConfig::fast(classes.clone());
        config.max_side_px = side;
        config.validate()?;
        for &stride in &a.stride {
            anyhow::ensure!(stride > 0, "--stride 0");
            let mut eval = PixelEvaluator::default();
            for l in &labels {
                let (w, h) = config.input_size(l.width(), l.height());
                let grid = ((w as u32).div_ceil(stride), (h as u32).div_ceil(stride));
                let scores = ClassScores::pooled(l, planes, grid.0, grid.1)?;
                let best = scores.resized(l.width(), l.height(), Upsample::Bilinear).labels(None)?;
                eval.add(&best, l)?;
            }
            let m = eval.finish();
            let per: serde_json::Map<String, serde_json::Value> =
                m.per_class.iter().map(|(&k, s)| (classes[k as usize - 1].clone(), json!(s.f1))).collect();
            rows.push(json!({"max_side_px": side, "stride": stride, "pixel_f1": m.mean_f1, "iou": m.mean_iou, "per_object": per}));
        }
    }
    if a.json {
        println!("{}", json!({"frames": labels.len(), "ceilings": rows}));
    } else {
        println!(
            "{} frames\n\n| input side | stride | pixel F1 ceiling | IoU ceiling |\n|---|---|---|---|",
            labels.len()
        );
        for r in &rows {
            let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            println!("| {} | {} | {:.3} | {:.3} |", r["max_side_px"], r["stride"], f("pixel_f1"), f("iou"));
        }
    }
    Ok(())
}
