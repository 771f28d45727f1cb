//! COCO JSON at the file boundary: ground truth (`gt.json`) and results
//! (`dets.json`) that pycocotools' `COCO` / `loadRes` read, written with
//! category id = class id + 1, and read back (any category ids: class id =
//! rank of the id) to score another detector's files with
//! [`crate::metrics`]. Boxes as `[x, y, w, h]`
//! ([`crate::boxes::BoxXyxy::to_coco_xywh`]).

use std::path::Path;

use serde_json::{Value, json};

use crate::boxes::BoxXyxy;
use crate::error::DetectError;
use crate::metrics::{Detection, GroundTruth};

/// One image entry: `(id, width, height, file name)`.
pub type CocoImage = (u64, u32, u32, String);

fn read_json(path: &Path) -> Result<Value, DetectError> {
    let text = std::fs::read_to_string(path).map_err(|e| DetectError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| DetectError::Json { path: path.to_owned(), message: e.to_string() })
}

fn bad(path: &Path, message: String) -> DetectError {
    DetectError::Json { path: path.to_owned(), message }
}

fn coco_box(v: &Value, path: &Path) -> Result<BoxXyxy, DetectError> {
    let b: Vec<f32> = v
        .as_array()
        .filter(|a| a.len() == 4)
        .and_then(|a| a.iter().map(|x| x.as_f64().map(|f| f as f32)).collect())
        .ok_or_else(|| bad(path, format!("bbox {v} is not [x, y, w, h]")))?;
    if b.iter().any(|x| !x.is_finite()) || b[2] < 0.0 || b[3] < 0.0 {
        return Err(bad(path, format!("bbox {v} is not finite with w, h ≥ 0")));
    }
    Ok(BoxXyxy::from_coco_xywh([b[0], b[1], b[2], b[3]]))
}

/// Category ids of a COCO file in order, and the class id of each (its index).
fn category_index(cats: &[Value]) -> Vec<u64> {
    let mut ids: Vec<u64> = cats.iter().filter_map(|c| c["id"].as_u64()).collect();
    ids.sort_unstable();
    ids
}

/// Reads a COCO ground-truth file: the boxes (crowd annotations skipped)
/// and the category names; class id = rank of the category id.
///
/// # Errors
/// I/O, JSON or a malformed entry (named).
pub fn read_ground_truth(path: impl AsRef<Path>) -> Result<(Vec<GroundTruth>, Vec<String>), DetectError> {
    let path = path.as_ref();
    let v = read_json(path)?;
    let cats = v["categories"].as_array().ok_or_else(|| bad(path, "no categories".into()))?;
    let ids = category_index(cats);
    let mut names = vec![String::new(); ids.len()];
    for c in cats {
        if let (Some(id), Some(n)) = (c["id"].as_u64(), c["name"].as_str()) {
            names[ids.binary_search(&id).expect("id collected above")] = n.to_owned();
        }
    }
    let anns = v["annotations"].as_array().ok_or_else(|| bad(path, "no annotations".into()))?;
    let mut gts = Vec::new();
    for a in anns {
        if a["iscrowd"].as_u64().unwrap_or(0) != 0 {
            continue;
        }
        let image_id = a["image_id"].as_u64().ok_or_else(|| bad(path, format!("annotation without image_id: {a}")))?;
        let cat = a["category_id"].as_u64().ok_or_else(|| bad(path, format!("annotation without category_id: {a}")))?;
        let class = ids.binary_search(&cat).map_err(|_| bad(path, format!("unknown category {cat}")))?;
        gts.push(GroundTruth { image_id, class, bbox: coco_box(&a["bbox"], path)? });
    }
    Ok((gts, names))
}

/// Reads a COCO results file against the categories of `gt_path`.
///
/// # Errors
/// I/O, JSON or a malformed entry (named).
pub fn read_detections(path: impl AsRef<Path>, gt_path: impl AsRef<Path>) -> Result<Vec<Detection>, DetectError> {
    let path = path.as_ref();
    let gt = read_json(gt_path.as_ref())?;
    let ids = category_index(gt["categories"].as_array().ok_or_else(|| bad(gt_path.as_ref(), "no categories".into()))?);
    let v = read_json(path)?;
    let arr = v.as_array().ok_or_else(|| bad(path, "results must be a JSON array".into()))?;
    arr.iter()
        .map(|d| {
            let cat = d["category_id"].as_u64().ok_or_else(|| bad(path, format!("result without category_id: {d}")))?;
            Ok(Detection {
                image_id: d["image_id"].as_u64().ok_or_else(|| bad(path, format!("result without image_id: {d}")))?,
                class: ids.binary_search(&cat).map_err(|_| bad(path, format!("unknown category {cat}")))?,
                score: d["score"].as_f64().ok_or_else(|| bad(path, format!("result without score: {d}")))? as f32,
                bbox: coco_box(&d["bbox"], path)?,
                class_probs: vec![],
            })
        })
        .collect()
}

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
