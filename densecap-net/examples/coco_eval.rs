//! Scores a COCO results file against a COCO ground-truth file with this
//! crate's metrics (no network involved): COCO AP50 (as pycocotools), VOC
//! mAP in both readings, localisation F1.
//!
//! ```text
//! cargo run --release -p densecap-net --example coco_eval -- gt.json dets.json
//! ```

use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;
use densecap_net::coco::{read_detections, read_ground_truth};
use densecap_net::metrics::{ApReading, F1Precision, coco_ap50, localization_f1, mean_average_precision};

/// Scores a COCO results file against a COCO ground-truth file.
#[derive(Parser)]
struct Args {
    /// COCO ground truth (`images`, `annotations`, `categories`).
    gt: PathBuf,
    /// COCO results (a list of `image_id`, `category_id`, `bbox`, `score`).
    dets: PathBuf,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (gts, names) = read_ground_truth(&args.gt)?;
    let dets = read_detections(&args.dets, &args.gt)?;
    let n = names.len();
    let out = serde_json::json!({
        "coco_ap50": coco_ap50(&dets, &gts, n).map,
        "voc_map_paper": mean_average_precision(&dets, &gts, n, ApReading::Paper).map,
        "voc_map_released": mean_average_precision(&dets, &gts, n, ApReading::Released).map,
        "f1": localization_f1(&dets, &gts, n, F1Precision::Iou).f1,
        "ground_truth": gts.len(), "detections": dets.len(),
    });
    println!("{out}");
    Ok(())
}
