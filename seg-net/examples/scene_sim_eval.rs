//! The paper's segmentation table on a scene-sim set (shelf, tote or
//! workbench): trains on some scenes, tests on other scenes, prints every
//! figure as JSON.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p scene-sim --example generate -- --kind shelf --frames 300 --seed 1 --out /tmp/shelf
//! cargo run --release -p seg-net --example scene_sim_eval -- \
//!     --data /tmp/shelf --train-scenes 0-39 --test-scenes 40-59 [--depth raw] [--with-detector] --json
//! ```
//! Each scene folder holds 5 views; `--unit upper|lower` picks the sensor
//! unit (upper; a workbench set has one `kinect` unit, found by itself).
//! The depth is the unit's realistic sensor depth registered to colour,
//! filled by guided TGV (`--no-fill`: not filled). Other options as
//! `apc_real` (`--epochs`, `--preset`, `--depth`, `--with-detector`, …).

mod common;

use std::ops::Range;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;

/// The paper's segmentation table on a scene-sim set: trains on some scenes, tests on others.
#[derive(Parser)]
struct Args {
    /// A scene-sim data set (`generate`'s `--out`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Training scenes `A-B` (inclusive).
    #[arg(long, value_name = "A-B", value_parser = common::range, default_value = "0-39")]
    train_scenes: Range<usize>,
    /// Test scenes `A-B` (inclusive).
    #[arg(long, value_name = "A-B", value_parser = common::range, default_value = "40-59")]
    test_scenes: Range<usize>,
    /// Sensor unit folder (default `upper`, or `kinect` on a workbench set).
    #[arg(long)]
    unit: Option<String>,
    #[command(flatten)]
    common: common::Options,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let root = &a.data;
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("dataset.json"))
            .with_context(|| format!("reading {}/dataset.json", root.display()))?,
    )?;
    let classes: Vec<String> = manifest["classes"]
        .as_array()
        .context("dataset.json has no class list")?
        .iter()
        .filter_map(|c| c.as_str().map(str::to_owned))
        .collect();
    let unit_dir = |s: usize| -> Result<PathBuf> {
        let scene = root.join(format!("scene-{s:04}"));
        if let Some(u) = &a.unit {
            let dir = scene.join(u);
            anyhow::ensure!(dir.is_dir(), "{} has no unit folder {u}", scene.display());
            return Ok(dir);
        }
        for u in ["upper", "kinect"] {
            if scene.join(u).is_dir() {
                return Ok(scene.join(u));
            }
        }
        // The first unit folder of the scene.
        let first = std::fs::read_dir(&scene)?.filter_map(|e| e.ok()).map(|e| e.path()).find(|p| p.is_dir());
        first.with_context(|| format!("{} has no sensor unit folder", scene.display()))
    };
    let sources = |r: Range<usize>| -> Result<Vec<common::Source>> { r.map(|s| Ok((unit_dir(s)?, None))).collect() };
    let train = sources(a.train_scenes.clone())?;
    let test = sources(a.test_scenes.clone())?;
    let report = common::run(&a.common, classes, &train, &test)?;
    common::print(&a.common, &report)
}
