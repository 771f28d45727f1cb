//! `clutter split` on the shared real APC bin: JSON shape and balance.

use std::process::Command;

#[test]
fn split_cli_gives_five_balanced_non_empty_folds_of_the_shared_bin() {
    let dir = clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b");
    if !dir.is_dir() {
        assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
        eprintln!("SKIPPED: shared data not found at {}", dir.display());
        return;
    }
    let out = Command::new(env!("CARGO_BIN_EXE_clutter"))
        .args(["split", "--data", dir.to_str().unwrap(), "--folds", "5", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let folds = v["folds"].as_array().unwrap();
    assert_eq!(folds.len(), 5);
    // 10 frames, all holding the same four objects: two frames per fold.
    assert!(folds.iter().all(|f| f.as_array().unwrap().len() == 2), "{folds:?}");
    let mut all: Vec<u64> =
        folds.iter().flat_map(|f| f.as_array().unwrap().iter().map(|i| i.as_u64().unwrap())).collect();
    all.sort();
    assert_eq!(all, (0..10).collect::<Vec<u64>>());
    assert_eq!(v["frame_labels"].as_array().unwrap().len(), 10);

    let bad = Command::new(env!("CARGO_BIN_EXE_clutter"))
        .args(["split", "--data", dir.to_str().unwrap(), "--folds", "11"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("cannot split 10 frames into 11"));

    // One recording is one scene: it cannot be split by scene.
    let by_scene = Command::new(env!("CARGO_BIN_EXE_clutter"))
        .args(["split", "--data", dir.to_str().unwrap(), "--folds", "5", "--groups", "scene"])
        .output()
        .unwrap();
    assert!(!by_scene.status.success());
    assert!(String::from_utf8_lossy(&by_scene.stderr).contains("cannot split 1 scene(s) into 5"));
}
