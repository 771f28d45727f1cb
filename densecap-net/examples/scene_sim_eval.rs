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
//! `--difficult-below F` leaves the test objects less than a fraction F
//! visible (scene-sim's `visible_fraction` in `dataset.json`) out of every
//! metric (`GroundTruth::difficult`, VOC's "difficult"); the JSON then
//! counts them in `difficult_objects`.
//! Other options as `apc_real` (`--epochs`, `--all-rows`, `--no-flips`, …).

mod common;

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Parser;
use densecap_net::BoxXyxy;
use densecap_net::data::{LabelledFrame, load_toolbox_frames};
use rgbd_fusion::DepthImage;
use scene_sim::reader::{DatasetDir, SceneSelection, scene_folder_name};
use tgv_upsample::{Plane, TgvParams, fill_missing};

/// The unit's depth filled by guided TGV.
fn tgv_filled(f: &LabelledFrame) -> Result<DepthImage> {
    let (w, h) = (f.depth.width() as usize, f.depth.height() as usize);
    let depth = Plane::new(w, h, f.depth.as_slice().to_vec())?;
    let (filled, _) = fill_missing(&depth, &Plane::new(w, h, f.rgb.luma_unit())?, &TgvParams::default())?;
    Ok(DepthImage::from_vec_sanitized(w as u32, h as u32, filled.into_vec())?.0)
}

/// Marks the objects of `f` (frame `f.name` of `scene`, seen by `unit`)
/// less than `below` visible as difficult: each object is the same-class
/// object of `dataset.json` whose visible box overlaps it most. Returns how
/// many it marked.
fn mark_difficult(f: &mut LabelledFrame, data: &DatasetDir, scene: &str, unit: &str, below: f32) -> Result<usize> {
    let classes = data.classes();
    let frame = data.manifest()["frame_list"]
        .as_array()
        .and_then(|l| l.iter().find(|e| e["scene"] == scene && e["frame"] == f.name.as_str()))
        .with_context(|| format!("dataset.json lists no frame {scene}/{}", f.name))?;
    let views: Vec<(&str, BoxXyxy, f32)> = frame["objects"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|o| o["views"].as_array().into_iter().flatten().map(move |v| (o, v)))
        .filter(|(_, v)| v["unit"] == unit)
        .filter_map(|(o, v)| {
            let b: Vec<u32> =
                v["visible_box"].as_array()?.iter().filter_map(|x| x.as_u64().map(|x| x as u32)).collect();
            let b = BoxXyxy::from_pixel_range(*b.first()?, *b.get(1)?, *b.get(2)?, *b.get(3)?);
            Some((o["class_name"].as_str()?, b, v["visible_fraction"].as_f64()? as f32))
        })
        .collect();
    for (i, (class, bbox)) in f.objects.iter().enumerate() {
        let best = views
            .iter()
            .filter(|(name, _, _)| *name == classes[*class])
            .max_by(|a, b| a.1.iou(bbox).total_cmp(&b.1.iou(bbox)))
            .filter(|(_, b, _)| b.iou(bbox) >= 0.5);
        match best {
            Some(&(_, _, visible)) if visible < below => {
                f.difficult.insert(i);
            }
            Some(_) => {}
            None => bail!("{scene}/{unit}/{}: no object of dataset.json matches the {} box", f.name, classes[*class]),
        }
    }
    Ok(f.difficult.len())
}

fn load(
    data: &DatasetDir,
    scenes: &SceneSelection,
    unit: &str,
    hha: bool,
    first_id: u64,
    difficult_below: Option<f32>,
) -> Result<(Vec<LabelledFrame>, usize)> {
    let (mut out, mut marked) = (Vec::new(), 0);
    for &s in scenes.indices() {
        let dir = data.unit_dir(s, Some(unit))?;
        let mut frames = load_toolbox_frames(&dir, data.classes(), None, false, first_id + out.len() as u64)
            .with_context(|| format!("reading {}", dir.display()))?;
        if let Some(below) = difficult_below {
            for f in &mut frames {
                marked += mark_difficult(f, data, &scene_folder_name(s), unit, below)?;
            }
        }
        if hha {
            for f in &mut frames {
                let filled = tgv_filled(f)?;
                f.hha = Some(rgbd_fusion::hha::hha_gupta(&filled, None, &f.cam)?);
            }
        }
        out.extend(frames);
    }
    Ok((out, marked))
}

/// The paper's architecture table on a scene-sim set: trains on some scenes, tests on others.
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
    /// Sensor unit.
    #[arg(long, default_value = "upper", value_parser = ["upper", "lower"])]
    unit: String,
    /// Leaves test objects less than this fraction visible out of every metric.
    #[arg(long, value_name = "F", value_parser = visible_fraction)]
    difficult_below: Option<f32>,
    #[command(flatten)]
    common: common::Options,
}

/// A visible fraction in [0, 1].
fn visible_fraction(s: &str) -> Result<f32, String> {
    s.parse().ok().filter(|f: &f32| (0.0..=1.0).contains(f)).ok_or_else(|| format!("{s} is not a fraction in [0, 1]"))
}

fn main() -> Result<()> {
    let a = Args::parse();
    let o = &a.common;
    let data = DatasetDir::open(&a.data)?;
    if let Some(s) = a.train_scenes.shared_with(&a.test_scenes) {
        bail!("scene {s} is both a training and a test scene");
    }
    let hha = o.config(data.classes().to_vec()).depth.needs_hha();
    let t = std::time::Instant::now();
    let below = a.difficult_below;
    let (train_set, _) = load(&data, &a.train_scenes, &a.unit, hha, 0, None)?;
    let (test_set, marked) = load(&data, &a.test_scenes, &a.unit, hha, 1_000_000, below)?;
    let load_s = t.elapsed().as_secs_f64();
    let mut report = common::run(o, data.classes().to_vec(), &train_set, &test_set)?;
    report["load_s"] = serde_json::json!(load_s);
    if let Some(b) = below {
        report["difficult_below"] = serde_json::json!(b);
        report["difficult_objects"] = serde_json::json!(marked);
    }
    common::print(o, &report)
}
