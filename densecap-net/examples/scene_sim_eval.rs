//! The paper's architecture table on a scene-sim shelf set: trains on some
//! scenes, tests on other scenes, prints every figure as JSON.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p scene-sim --example generate -- --kind shelf --frames 300 --seed 1 --out /tmp/shelf
//! cargo run --release -p densecap-net --example scene_sim_eval -- \
//!     --data /tmp/shelf --train-scenes 0-39 --test-scenes 40-59 --epochs 6 --all-rows --json
//! ```
//! Each scene folder holds 5 views; `--unit upper|lower` picks the sensor
//! unit (upper). With `--hha-concat` / `--hha-cnn` the HHA comes from the
//! unit's realistic SR300 depth registered to colour and filled by
//! guided TGV (`tgv-upsample`, weight 1 where measured, colour as guide).
//! Other options as `apc_real` (`--epochs`, `--all-rows`, `--no-flips`, …).

mod common;

use std::path::Path;

use anyhow::{Context, Result};
use densecap_net::data::{LabelledFrame, load_toolbox_frames};
use rgbd_fusion::DepthImage;
use tgv_upsample::{Plane, TgvParams, fill_missing};

/// The unit's depth filled by guided TGV.
fn tgv_filled(f: &LabelledFrame) -> Result<DepthImage> {
    let (w, h) = (f.depth.width() as usize, f.depth.height() as usize);
    let depth = Plane::new(w, h, f.depth.as_slice().to_vec())?;
    let (filled, _) = fill_missing(&depth, &Plane::new(w, h, f.rgb.luma_unit())?, &TgvParams::default())?;
    Ok(DepthImage::from_vec_sanitized(w as u32, h as u32, filled.into_vec())?.0)
}

fn load(
    root: &Path,
    scenes: std::ops::Range<usize>,
    unit: &str,
    classes: &[String],
    hha: bool,
    first_id: u64,
) -> Result<Vec<LabelledFrame>> {
    let mut out = Vec::new();
    for s in scenes {
        let dir = root.join(format!("scene-{s:04}")).join(unit);
        let mut frames = load_toolbox_frames(&dir, classes, None, false, first_id + out.len() as u64)
            .with_context(|| format!("reading {}", dir.display()))?;
        if hha {
            for f in &mut frames {
                let filled = tgv_filled(f)?;
                f.hha = Some(rgbd_fusion::hha::hha_gupta(&filled, None, &f.cam)?);
            }
        }
        out.extend(frames);
    }
    Ok(out)
}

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
    let unit = get("--unit").unwrap_or_else(|| "upper".into());
    let train = common::range(&get("--train-scenes").unwrap_or_else(|| "0-39".into()))?;
    let test = common::range(&get("--test-scenes").unwrap_or_else(|| "40-59".into()))?;
    let hha = o.config(classes.clone()).depth.needs_hha();
    let t = std::time::Instant::now();
    let train_set = load(&root, train, &unit, &classes, hha, 0)?;
    let test_set = load(&root, test, &unit, &classes, hha, 1_000_000)?;
    let load_s = t.elapsed().as_secs_f64();
    let mut report = common::run(&o, classes, &train_set, &test_set)?;
    report["load_s"] = serde_json::json!(load_s);
    common::print(&o, &report)
}
