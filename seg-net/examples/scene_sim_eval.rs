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

use anyhow::{Context, Result};

fn main() -> Result<()> {
    let (o, rest) = common::Options::parse(&["--data", "--train-scenes", "--test-scenes", "--unit"])?;
    let get = |k: &str| rest.iter().find(|(f, _)| f == k).map(|(_, v)| v.clone());
    let root = std::path::PathBuf::from(get("--data").context("--data DIR (a scene-sim data set) is required")?);
    let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("dataset.json"))?)?;
    let classes: Vec<String> = manifest["classes"]
        .as_array()
        .context("dataset.json has no class list")?
        .iter()
        .filter_map(|c| c.as_str().map(str::to_owned))
        .collect();
    let scenes = |k: &str, default: &str| common::range(&get(k).unwrap_or_else(|| default.into()));
    let unit_dir = |s: usize| -> Result<std::path::PathBuf> {
        let scene = root.join(format!("scene-{s:04}"));
        if let Some(u) = get("--unit") {
            return Ok(scene.join(u));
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
    let sources =
        |r: std::ops::Range<usize>| -> Result<Vec<common::Source>> { r.map(|s| Ok((unit_dir(s)?, None))).collect() };
    let train = sources(scenes("--train-scenes", "0-39")?)?;
    let test = sources(scenes("--test-scenes", "40-59")?)?;
    let report = common::run(&o, classes, &train, &test)?;
    common::print(&o, &report)
}
