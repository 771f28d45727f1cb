//! `clutter train` + `clutter pick` on the shared real APC 2016 bin: a model
//! trained on frames 0–6 picks each of the four objects in frames 7–9 with
//! the grasp pixel on the object's labelled region; bad input gives one
//! error line and a non-zero exit.
//!
//! Needs `scripts/fetch-weights.sh` and `../shared/data` (or
//! `$CLUTTER_SHARED_DATA`); says SKIPPED without them (and fails under CI).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rgbd_fusion::datasets::apc::ApcScene;

const OBJECTS: [&str; 4] =
    ["creativity_chenille_stems", "i_am_a_bunny_book", "kleenex_tissue_box", "laugh_out_loud_joke_book"];

fn clutter(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clutter")).args(args).env("RAYON_NUM_THREADS", "2").output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fails_with(args: &[String], needle: &str) {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = clutter(&args);
    let e = stderr(&o);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(e.contains(needle), "{args:?}: expected {needle:?} in {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim().lines().filter(|l| l.starts_with("clutter: error")).count(), 1, "{e}");
}

fn inputs() -> Option<PathBuf> {
    let weights = clutter_pipeline::models::default_weights();
    let bin = clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b");
    if weights.is_file() && bin.is_dir() {
        return Some(bin);
    }
    let missing = format!("{} or {}", weights.display(), bin.display());
    assert!(std::env::var_os("CI").is_none(), "missing under CI: {missing}");
    eprintln!("SKIPPED: {missing} missing (run scripts/fetch-weights.sh; put the shared data beside the checkout)");
    None
}

/// A copy of the recording with only `frames` (colour, depth, labels).
fn copy_frames(bin: &Path, to: &Path, frames: &[usize]) {
    std::fs::create_dir_all(to.join("segm")).unwrap();
    std::fs::copy(bin.join("cam.info.txt"), to.join("cam.info.txt")).unwrap();
    for f in frames {
        for file in [
            format!("frame-{f:06}.color.png"),
            format!("frame-{f:06}.depth.png"),
            format!("segm/frame-{f:06}.segm.png"),
        ] {
            std::fs::copy(bin.join(&file), to.join(&file)).unwrap();
        }
    }
}

/// `grasp.pixel` of a `clutter pick --json` answer.
fn grasp_pixel(v: &serde_json::Value) -> (u32, u32) {
    let px = v["grasp"]["pixel"].as_array().unwrap();
    (px[0].as_u64().unwrap() as u32, px[1].as_u64().unwrap() as u32)
}

#[test]
fn a_model_trained_on_seven_real_frames_picks_every_object_in_the_other_three() {
    let Some(bin) = inputs() else { return };
    let tmp = std::env::temp_dir().join(format!("clutter-pick-test-{}", std::process::id()));
    let model = tmp.join("model");
    let (b, m) = (bin.to_str().unwrap(), model.to_str().unwrap());
    // Short training (the CI budget); `clutter train`'s defaults are 30 / 40 epochs.
    let o = clutter(&[
        "train",
        "--data",
        b,
        "--frames",
        "0-6",
        "--out",
        m,
        "--detector-epochs",
        "8",
        "--segmenter-epochs",
        "12",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(manifest["trained_on"].as_array().unwrap().len(), 7);

    let scene = ApcScene::open(&bin).unwrap();
    let classes = clutter_pipeline::setup::Setup::named("picking").unwrap().classes;
    for frame in 7..10 {
        let truth = scene.class_labels(frame, classes.len()).unwrap();
        for object in OBJECTS {
            let f = frame.to_string();
            let o = clutter(&["pick", "--scene", b, "--frame", &f, "--object", object, "--model", m, "--json"]);
            assert!(o.status.success(), "frame {frame} {object}: {}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["object"], object);
            let (u, w) = grasp_pixel(&v);
            let class = classes.iter().position(|c| c == object).unwrap() + 1;
            assert_eq!(
                truth.get(u, w),
                Some(class as u16),
                "frame {frame} {object}: grasp pixel ({u}, {w}) off the object"
            );
            assert_eq!(v["joints"].as_array().unwrap().len(), 8);
            for stage in ["detector", "segmenter", "nets_parallel", "grasp", "ik_motion", "total"] {
                assert!(v["stages_ms"][stage].as_f64().unwrap() >= 0.0, "{stage}");
            }
        }
    }

    // The same model under a setup file with both nets' test-time flip (a
    // test-time choice, so no retraining): still on the object.
    let mut flip: serde_json::Value = serde_json::from_str(clutter_pipeline::setup::PICKING_JSON).unwrap();
    flip["detector"]["flip_test"] = true.into();
    flip["segmenter"]["flip_test"] = true.into();
    let flip_setup = tmp.join("picking-flip.json");
    std::fs::write(&flip_setup, flip.to_string()).unwrap();
    let truth = scene.class_labels(7, classes.len()).unwrap();
    for object in OBJECTS {
        let args = ["pick", "--setup", flip_setup.to_str().unwrap(), "--scene", b, "--frame", "7"];
        let o = clutter(&[&args[..], &["--object", object, "--model", m, "--json"]].concat());
        assert!(o.status.success(), "flip test {object}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let (u, w) = grasp_pixel(&v);
        let class = classes.iter().position(|c| c == object).unwrap() + 1;
        assert_eq!(truth.get(u, w), Some(class as u16), "flip test {object}: grasp pixel ({u}, {w}) off the object");
    }

    // Bad input: one error line, non-zero exit, no panic.
    let pick = |frame: &str, object: &str, scene: &str, model: &str, setup: &str| {
        ["pick", "--setup", setup, "--scene", scene, "--frame", frame, "--object", object, "--model", model]
            .map(str::to_owned)
    };
    let chenille = OBJECTS[0];
    fails_with(&pick("42", chenille, b, m, "picking"), "no frame-000042");
    fails_with(&pick("7", "rubber_duck", b, m, "picking"), "unknown object \"rubber_duck\"");
    fails_with(&pick("7", "rawlings_baseball", b, m, "picking"), "not in this container's object list");
    fails_with(&pick("7", chenille, b, m, "kitchen"), "unknown setup");
    fails_with(&pick("7", chenille, b, m, "disaster"), "trained for setup \"picking\"");
    fails_with(&pick("7", chenille, b, b, "picking"), "not a trained model folder");
    let broken = tmp.join("corrupt");
    copy_frames(&bin, &broken, &[7]);
    let color = broken.join("frame-000007.color.png");
    let bytes = std::fs::read(&color).unwrap();
    std::fs::write(&color, &bytes[..bytes.len() / 3]).unwrap();
    fails_with(&pick("7", chenille, broken.to_str().unwrap(), m, "picking"), "frame-000007");

    // `--rrd`: a rerun recording of the pick's stages, or (a build without
    // the `rerun` feature) one error line before the nets load.
    let rrd = tmp.join("pick.rrd");
    let mut with_rrd = pick("8", chenille, b, m, "picking").to_vec();
    with_rrd.extend(["--rrd".to_owned(), rrd.display().to_string()]);
    if cfg!(feature = "rerun") {
        let args: Vec<&str> = with_rrd.iter().map(String::as_str).collect();
        let o = clutter(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(std::fs::metadata(&rrd).unwrap().len() > 100_000, "an image, a depth map and a point cloud");
        assert!(!tmp.join("pick.rrd.partial").exists());
    } else {
        fails_with(&with_rrd, "built without the `rerun` feature");
        assert!(!rrd.exists());
    }

    // `clutter run` over a recording of the three held-out frames: labels, overlays, detections, figures.
    let held_out = tmp.join("held-out");
    copy_frames(&bin, &held_out, &[7, 8, 9]);
    let run_out = tmp.join("run");
    let (h, r) = (held_out.to_str().unwrap(), run_out.to_str().unwrap());
    let mut run_args = vec!["run", "--setup", "picking", "--scene", h, "--model", m, "--out", r, "--json"];
    if cfg!(feature = "rerun") {
        run_args.push("--rrd");
    }
    let o = clutter(&run_args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(run_out.join("recording.rrd").is_file(), cfg!(feature = "rerun"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 3);
    // Informed on its own training bin's other views: every object found.
    assert!(v["figures"]["pixel_f1_combined"][0].as_f64().unwrap() > 0.6, "{v}");
    for f in 7..10 {
        let labels = run_out.join(format!("segm/frame-{f:06}.segm.png"));
        let l = rgbd_fusion::io::read_gray8_png(&labels).unwrap();
        assert!(l.data.iter().all(|&v| v % 6 == 0) && l.data.contains(&(6 * 22)), "{}", labels.display());
        assert!(run_out.join(format!("overlay/frame-{f:06}.png")).is_file());
    }
    let dets: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_out.join("detections.json")).unwrap()).unwrap();
    assert!(dets.as_array().unwrap().iter().any(|d| d["class"] == "kleenex_tissue_box"));
    std::fs::remove_dir_all(&tmp).ok();
}
