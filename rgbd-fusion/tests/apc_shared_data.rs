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

/// Labels of frames 0–4 carried into frames 5 and 9 (the nearest and the
/// farthest unlabelled views) with ICP-refined poses and edge snapping:
/// the mean object IoU against their own labels. `examples/carry_labels.rs`
/// prints the full table.
#[test]
fn labels_carry_across_views_of_the_real_bin() {
    use rgbd_fusion::carry::{CarryParams, SnapParams, SourceView, carry_labels, snap_to_edges};
    use rgbd_fusion::icp::{IcpFrame, IcpParams, align_frames};
    use rgbd_fusion::reproject_depth;

    let Some(dir) = scene_dir() else { return };
    let scene = ApcScene::open(&dir).unwrap();
    let load = |i: usize| {
        let color = scene.color(i).unwrap();
        let cam = scene.color_intrinsics(color.width(), color.height()).unwrap();
        let raw = scene.raw_depth(i).unwrap();
        let depth_cam = scene.depth_intrinsics(raw.width(), raw.height()).unwrap();
        let depth =
            reproject_depth(&raw, &depth_cam, &cam, &scene.info().color_from_depth, &ReprojectOptions::default())
                .unwrap();
        let pose = *scene.info().camera_pose(&scene.frames()[i]).unwrap();
        (color, cam, depth, scene.class_labels(i, 42).unwrap(), pose)
    };
    let sources: Vec<_> = (0..5).map(load).collect();
    let icp = IcpParams::default();
    let (mut inter, mut union) = ([0usize; 43], [0usize; 43]);
    for t in [5, 9] {
        let (color, cam, depth, truth, world_from_target) = load(t);
        let target_frame = IcpFrame::new(&depth, &cam, icp.normal_radius).unwrap();
        let poses: Vec<_> = sources
            .iter()
            .map(|(_, c, d, _, world_from_source)| {
                let initial = world_from_target.inverse() * world_from_source;
                let frame = IcpFrame::new(d, c, icp.normal_radius).unwrap();
                align_frames(&frame, &target_frame, &initial, &icp).unwrap().target_from_source
            })
            .collect();
        let views: Vec<SourceView> = sources
            .iter()
            .zip(&poses)
            .map(|((_, c, d, l, _), p)| SourceView { labels: l, depth: d, cam: c, target_from_source: *p })
            .collect();
        let carried = carry_labels(&views, &depth, &cam, &CarryParams::default()).unwrap();
        let snapped = snap_to_edges(&carried, &color, &depth, &SnapParams::default()).unwrap();
        for (&p, &g) in snapped.as_slice().iter().zip(truth.as_slice()) {
            if p == g {
                inter[p as usize] += 1;
            }
            union[p as usize] += 1;
            if p != g {
                union[g as usize] += 1;
            }
        }
    }
    let ious: Vec<f64> = (1..43).filter(|&k| union[k] > 0).map(|k| inter[k] as f64 / union[k] as f64).collect();
    assert_eq!(ious.len(), 4, "{ious:?}");
    let mean = ious.iter().sum::<f64>() / 4.0;
    // Measured 0.77 over frames 5–9 (examples/carry_labels.rs); with the
    // recorded poses and no snapping it is 0.58.
    assert!(mean >= 0.70 && ious.iter().all(|&v| v > 0.5), "IoU {ious:?}");
}

/// The APC 2016 object list the labels index (first column of the shared table).
fn apc_classes(dir: &std::path::Path) -> Vec<String> {
    let table = std::fs::read_to_string(dir.join("../apc2016-objects.tsv")).unwrap();
    table.lines().skip(1).filter_map(|l| l.split('\t').next()).filter(|s| !s.is_empty()).map(String::from).collect()
}

/// Frame 0 of the real bin copied into a fresh folder, to write a
/// `.difficult.txt` beside its labels without touching the shared data.
fn copy_of_frame_0(dir: &std::path::Path, tag: &str) -> PathBuf {
    let out = std::env::temp_dir().join(format!("rgbd-fusion-difficult-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(out.join("segm")).unwrap();
    for f in ["cam.info.txt", "frame-000000.color.png", "frame-000000.depth.png", "segm/frame-000000.segm.png"] {
        std::fs::copy(dir.join(f), out.join(f)).unwrap();
    }
    out
}

#[test]
fn difficult_classes_are_read_beside_the_labels() {
    let Some(dir) = scene_dir() else { return };
    let classes = apc_classes(&dir);
    let kleenex = classes.iter().position(|c| c == "kleenex_tissue_box").unwrap();
    let copy = copy_of_frame_0(&dir, "ok");
    let scene = ApcScene::open(&copy).unwrap();
    // No file: nothing difficult.
    assert_eq!(scene.labelled_frame(0, &classes).unwrap().unwrap().difficult, Vec::<usize>::new());
    let path = scene.difficult_path(0).unwrap();
    assert_eq!(path, copy.join("segm/frame-000000.difficult.txt"));
    std::fs::write(&path, "# slivers\nkleenex_tissue_box\n\n  kleenex_tissue_box  \n").unwrap();
    assert_eq!(scene.labelled_frame(0, &classes).unwrap().unwrap().difficult, vec![kleenex]);
    // What difficult_text writes reads back.
    std::fs::write(&path, ApcScene::difficult_text(&classes, &[kleenex, 0]).unwrap()).unwrap();
    assert_eq!(scene.difficult_classes(0, &classes).unwrap(), vec![0, kleenex]);
    assert!(ApcScene::difficult_text(&classes, &[classes.len()]).is_err());
    // A name outside the class list names the file and the line.
    std::fs::write(&path, "kleenex_tissue_box\n\nkleenex\n").unwrap();
    let e = scene.labelled_frame(0, &classes).unwrap_err();
    assert!(matches!(e, rgbd_fusion::RgbdError::Parse { line: 3, .. }), "{e}");
    assert!(e.to_string().contains("frame-000000.difficult.txt") && e.to_string().contains("kleenex"), "{e}");
    std::fs::remove_dir_all(copy).unwrap();
}
