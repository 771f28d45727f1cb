//! COCO JSON at the file boundary: ground truth (`gt.json`) and results
//! (`dets.json`) that pycocotools' `COCO` / `loadRes` read, written with
//! category id = class id + 1, and read back (any category ids: class id =
//! rank of the id) to score another detector's files with
//! [`crate::metrics`]. Boxes as `[x, y, w, h]`
//! ([`crate::boxes::BoxXyxy::to_coco_xywh`]); `iscrowd` 1 is a
//! [`GroundTruth::difficult`] object (the metrics ignore it as pycocotools
//! ignores crowds), both ways.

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

/// Reads a COCO ground-truth file: the boxes (crowd annotations as
/// [`GroundTruth::difficult`]) and the category names; class id = rank of
/// the category id.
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
        let image_id = a["image_id"].as_u64().ok_or_else(|| bad(path, format!("annotation without image_id: {a}")))?;
        let cat = a["category_id"].as_u64().ok_or_else(|| bad(path, format!("annotation without category_id: {a}")))?;
        let class = ids.binary_search(&cat).map_err(|_| bad(path, format!("unknown category {cat}")))?;
        let difficult = a["iscrowd"].as_u64().unwrap_or(0) != 0;
        gts.push(GroundTruth { image_id, class, bbox: coco_box(&a["bbox"], path)?, difficult });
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

/// Writes a COCO ground-truth file (boxes only, area = box area, `iscrowd`
/// 1 for a [`GroundTruth::difficult`] object, else 0).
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
                   "bbox": g.bbox.to_coco_xywh(), "area": g.bbox.area(), "iscrowd": u8::from(g.difficult)})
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

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("densecap-coco-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn ground_truth_and_detections_round_trip_with_crowds_as_difficult() {
        let d = dir("round-trip");
        let b = BoxXyxy::new(10.0, 20.0, 40.0, 60.0);
        let gts = vec![
            GroundTruth::new(7, 0, b),
            GroundTruth { image_id: 7, class: 1, bbox: BoxXyxy::new(0.0, 0.0, 5.0, 5.0), difficult: true },
        ];
        let classes = vec!["a".to_owned(), "b".to_owned()];
        write_ground_truth(d.join("gt.json"), &[(7, 64, 80, "f.png".into())], &gts, &classes).unwrap();
        let text = std::fs::read_to_string(d.join("gt.json")).unwrap();
        assert!(text.contains(r#""iscrowd":1"#) && text.contains(r#""iscrowd":0"#), "{text}");
        let (back, names) = read_ground_truth(d.join("gt.json")).unwrap();
        assert_eq!((back, names), (gts, classes));
        let dets = vec![Detection { image_id: 7, class: 1, score: 0.5, bbox: b, class_probs: vec![] }];
        write_detections(d.join("dets.json"), &dets).unwrap();
        assert_eq!(read_detections(d.join("dets.json"), d.join("gt.json")).unwrap(), dets);
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn foreign_category_ids_map_by_rank_and_bad_entries_are_named() {
        let d = dir("foreign");
        let gt = r#"{"images": [{"id": 1}], "categories": [{"id": 9, "name": "late"}, {"id": 3, "name": "early"}],
            "annotations": [{"id": 1, "image_id": 1, "category_id": 9, "bbox": [0, 0, 2, 4]}]}"#;
        std::fs::write(d.join("gt.json"), gt).unwrap();
        let (gts, names) = read_ground_truth(d.join("gt.json")).unwrap();
        assert_eq!(names, ["early", "late"]);
        assert_eq!(gts, [GroundTruth::new(1, 1, BoxXyxy::from_coco_xywh([0.0, 0.0, 2.0, 4.0]))]);
        std::fs::write(d.join("dets.json"), r#"[{"image_id": 1, "category_id": 5, "bbox": [0, 0, 1, 1], "score": 1}]"#)
            .unwrap();
        let e = read_detections(d.join("dets.json"), d.join("gt.json")).unwrap_err();
        assert!(e.to_string().contains("unknown category 5"), "{e}");
        std::fs::write(d.join("bad.json"), gt.replace("[0, 0, 2, 4]", "[0, 0, -2, 4]")).unwrap();
        let e = read_ground_truth(d.join("bad.json")).unwrap_err();
        assert!(e.to_string().contains("w, h ≥ 0"), "{e}");
        std::fs::remove_dir_all(d).unwrap();
    }
}
