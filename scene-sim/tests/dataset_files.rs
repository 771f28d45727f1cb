//! The data set writer: determinism and readability with rgbd-fusion.

use std::path::{Path, PathBuf};

use rgbd_fusion::datasets::apc::ApcScene;
use scene_sim::dataset::{DatasetOptions, coco_rle, write_dataset};
use scene_sim::scene::SceneKind;

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() { stack.push(p) } else { out.push(p.strip_prefix(dir).unwrap().to_owned()) }
        }
    }
    out.sort();
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("scene-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn same_seed_gives_byte_identical_files() {
    let opts = DatasetOptions { views_per_scene: 2, ..DatasetOptions::new(SceneKind::Shelf, 3, 11) };
    let (a, b) = (tmp("a"), tmp("b"));
    write_dataset(&a, &opts, &|_| {}).unwrap();
    write_dataset(&b, &opts, &|_| {}).unwrap();
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa, fb);
    assert!(fa.len() > 20, "{}", fa.len());
    for f in &fa {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{} differs", f.display());
    }
    // A different seed gives different images.
    let c = tmp("c");
    write_dataset(&c, &DatasetOptions { seed: 12, ..opts.clone() }, &|_| {}).unwrap();
    let f = Path::new("scene-0000/upper/frame-000000.color.png");
    assert_ne!(std::fs::read(a.join(f)).unwrap(), std::fs::read(c.join(f)).unwrap());
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn rgbd_fusion_reads_the_scene_folders_back() {
    let dir = tmp("read");
    let opts = DatasetOptions { views_per_scene: 2, ..DatasetOptions::new(SceneKind::Tote, 2, 5) };
    write_dataset(&dir, &opts, &|_| {}).unwrap();
    for unit in ["upper", "lower"] {
        let scene = ApcScene::open(dir.join("scene-0000").join(unit)).unwrap();
        assert_eq!(scene.frames().len(), 2);
        let color = scene.color(1).unwrap();
        assert_eq!((color.width(), color.height()), (960, 540));
        let raw = scene.raw_depth(0).unwrap();
        assert_eq!((raw.width(), raw.height()), (640, 480));
        assert!(raw.valid_count() > 100_000, "{}", raw.valid_count());
        let labels = scene.labels(0).unwrap();
        assert!(labels.data.iter().any(|&v| v > 0 && v % 6 == 0));
        assert_eq!(scene.info().world_from_camera.len(), 2);
        assert!(!scene.info().objects.is_empty());
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(manifest["frames"], 2);
    assert_eq!(manifest["classes"].as_array().unwrap().len(), 39);
    let coco: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("annotations.json")).unwrap()).unwrap();
    assert_eq!(coco["images"].as_array().unwrap().len(), 4);
    let ann = &coco["annotations"].as_array().unwrap()[0];
    let counts: u64 = ann["segmentation"]["counts"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).sum();
    assert_eq!(counts, 960 * 540);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn coco_rle_is_column_major_starting_with_zeros() {
    // 3 × 2 mask, row-major: [1 0 0; 1 1 0] → column-major 1 1 | 0 1 | 0 0.
    let mask = [true, false, false, true, true, false];
    assert_eq!(coco_rle(&mask, 3, 2), vec![0, 2, 1, 1, 2]);
    assert_eq!(coco_rle(&[false; 4], 2, 2), vec![4]);
}
