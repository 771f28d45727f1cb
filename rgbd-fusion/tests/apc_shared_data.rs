//! End-to-end checks on the real APC 2016 scene in `../shared/data`.
//!
//! The data folder is found through `$CLUTTER_SHARED_DATA`, else
//! `<workspace>/../shared/data`. When it is missing the tests say so and
//! pass, except under CI (`CI` set), where missing data is a failure.

mod support;

use std::path::PathBuf;

use rgbd_fusion::ReprojectOptions;
use rgbd_fusion::datasets::apc::{ApcScene, reprojection_check};

fn scene_dir() -> Option<PathBuf> {
    support::shared_data("apc2016-shelf-bin-b", "cam.info.txt")
}

#[test]
fn raw_depth_reprojects_onto_toolbox_registration() {
    let Some(dir) = scene_dir() else { return };
    let scene = ApcScene::open(&dir).unwrap();
    assert_eq!(scene.frames().len(), 10);
    assert_eq!(scene.info().objects.len(), 4);

    let plain = reprojection_check(&scene, &ReprojectOptions::splat_only()).unwrap();
    assert!(plain.stats.median_abs_m <= 0.005, "{:?}", plain.stats);
    assert!(plain.stats.p90_abs_m <= 0.008, "{:?}", plain.stats);
    assert!(plain.stats.coverage >= 0.55, "{:?}", plain.stats);

    let filled = reprojection_check(&scene, &ReprojectOptions::default()).unwrap();
    assert!(filled.stats.median_abs_m <= 0.005, "{:?}", filled.stats);
    assert!(filled.stats.p90_abs_m <= 0.008, "{:?}", filled.stats);
    // The crack prefill must add coverage without adding error.
    assert!(filled.stats.coverage >= plain.stats.coverage + 0.2, "{:?} vs {:?}", filled.stats, plain.stats);
}

#[test]
fn inverting_the_extrinsics_is_measurably_wrong() {
    // Guards the direction convention: the file's "depth-to-color" matrix
    // must be used as color_from_depth.
    let Some(dir) = scene_dir() else { return };
    let scene = ApcScene::open(&dir).unwrap();
    let raw = scene.raw_depth(0).unwrap();
    let reference = scene.registered_depth(0).unwrap();
    let dc = scene.depth_intrinsics(raw.width(), raw.height()).unwrap();
    let cc = scene.color_intrinsics(reference.width(), reference.height()).unwrap();
    let err = |t: &nalgebra::Isometry3<f64>| {
        let out = rgbd_fusion::reproject_depth(&raw, &dc, &cc, t, &ReprojectOptions::splat_only()).unwrap();
        let mut acc = rgbd_fusion::metrics::DepthErrorAccumulator::default();
        acc.add(&out, &reference).unwrap();
        acc.finish().mean_abs_m
    };
    let right = err(&scene.info().color_from_depth);
    let wrong = err(&scene.info().color_from_depth.inverse());
    assert!(wrong > 1.5 * right, "right {right}, inverted {wrong}");
}

#[test]
fn labels_hold_the_listed_objects() {
    let Some(dir) = scene_dir() else { return };
    let scene = ApcScene::open(&dir).unwrap();
    let labels = scene.labels(0).unwrap();
    assert_eq!((labels.width, labels.height), (640, 480));
    let mut ids: Vec<u8> = labels.data.iter().map(|v| v / 6).filter(|&v| v > 0).collect();
    ids.sort_unstable();
    ids.dedup();
    // 8 creativity_chenille_stems, 19 i_am_a_bunny_book, 22 kleenex_tissue_box,
    // 24 laugh_out_loud_joke_book (README of the data set).
    assert!(ids.iter().all(|id| [8, 19, 22, 24].contains(id)), "{ids:?}");
    assert!(ids.len() >= 2, "{ids:?}");
}
