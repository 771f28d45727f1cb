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

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Parser;
use scene_sim::reader::{DatasetDir, SceneSelection};

/// The paper's segmentation table on a scene-sim set: trains on some scenes, tests on others.
#[derive(Parser)]
struct Args {
    /// A scene-sim data set (`generate`'s `--out`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Training scenes: `A-B` (inclusive), or such parts and single numbers joined by commas.
    #[arg(long, value_name = "A-B[,C-D]", default_value = "0-39")]
    train_scenes: SceneSelection,
    /// Test scenes: `A-B` (inclusive), or such parts and single numbers joined by commas.
    #[arg(long, value_name = "A-B[,C-D]", default_value = "40-59")]
    test_scenes: SceneSelection,
    /// Sensor unit folder (default `upper`, else `kinect`, else the scene's first).
    #[arg(long)]
    unit: Option<String>,
    #[command(flatten)]
    common: common::Options,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let data = DatasetDir::open(&a.data)?;
    if let Some(s) = a.train_scenes.shared_with(&a.test_scenes) {
        bail!("scene {s} is both a training and a test scene");
    }
    let sources = |scenes: &SceneSelection| -> Result<Vec<common::Source>> {
        scenes.indices().iter().map(|&s| Ok((data.unit_dir(s, a.unit.as_deref())?, None))).collect()
    };
    let train = sources(&a.train_scenes)?;
    let test = sources(&a.test_scenes)?;
    let report = common::run(&a.common, data.classes().to_vec(), &train, &test)?;
    common::print(&a.common, &report)
}
