//! Scores a COCO results file against a COCO ground-truth file with this
//! crate's metrics (no network involved): COCO AP50 (as pycocotools), VOC
//! mAP in both readings, localisation F1.
//!
//! ```text
//! cargo run --release -p densecap-net --example coco_eval -- gt.json dets.json
//! ```

use anyhow::{Context, Result};
use densecap_net::coco::{read_detections, read_ground_truth};
use densecap_net::metrics::{ApReading, F1Precision, coco_ap50, localization_f1, mean_average_precision};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let gt_path = args.first().context("usage: coco_eval GT.json DETS.json")?;
    let det_path = args.get(1).context("usage: coco_eval GT.json DETS.json")?;
    let (gts, names) = read_ground_truth(gt_path)?;
    let dets = read_detections(det_path, gt_path)?;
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
