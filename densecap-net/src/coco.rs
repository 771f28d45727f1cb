//! COCO JSON at the file boundary: ground truth (`gt.json`) and results
//! (`dets.json`) that pycocotools' `COCO` / `loadRes` read. Category id =
//! class id + 1; boxes as `[x, y, w, h]` ([`crate::boxes::BoxXyxy::to_coco_xywh`]).

use std::path::Path;

use serde_json::{Value, json};

use crate::error::DetectError;
use crate::metrics::{Detection, GroundTruth};

/// One image entry: `(id, width, height, file name)`.
pub type CocoImage = (u64, u32, u32, String);

fn write_json(path: &Path, v: &Value) -> Result<(), DetectError> {
    let text =
        serde_json::to_string(v).map_err(|e| DetectError::Json { path: path.to_owned(), message: e.to_string() })?;
    std::fs::write(path, text).map_err(|e| DetectError::io(path, e))
}

/// Writes a COCO ground-truth file (boxes only, `iscrowd` 0, area = box area).
///
/// # Errors
/// I/O errors.
pub fn write_ground_truth(
    path: impl AsRef<Path>,
    images: &[CocoImage],
    gts: &[GroundTruth],
    classes: &[String],
) -> Result<(), DetectError> {
    let images: Vec<Value> =
        images.iter().map(|(id, w, h, f)| json!({"id": id, "width": w, "height": h, "file_name": f})).collect();
    let annotations: Vec<Value> = gts
        .iter()
        .enumerate()
        .map(|(i, g)| {
            json!({"id": i + 1, "image_id": g.image_id, "category_id": g.class + 1,
                   "bbox": g.bbox.to_coco_xywh(), "area": g.bbox.area(), "iscrowd": 0})
        })
        .collect();
    let categories: Vec<Value> = classes.iter().enumerate().map(|(i, n)| json!({"id": i + 1, "name": n})).collect();
    write_json(path.as_ref(), &json!({"images": images, "annotations": annotations, "categories": categories}))
}

/// Writes a COCO results file (`[{"image_id", "category_id", "bbox", "score"}]`).
///
/// # Errors
/// I/O errors.
pub fn write_detections(path: impl AsRef<Path>, dets: &[Detection]) -> Result<(), DetectError> {
    let v: Vec<Value> = dets
        .iter()
        .map(|d| json!({"image_id": d.image_id, "category_id": d.class + 1, "bbox": d.bbox.to_coco_xywh(), "score": d.score}))
        .collect();
    write_json(path.as_ref(), &Value::Array(v))
}
