//! The demo's stages produce correct results.

#[test]
fn reach_demo_enters_the_bin_without_collision() {
    let r = clutter_pipeline::checks::run_reach_demo().unwrap();
    assert!(r.collision_free);
    // The shipped motion goes 0.35 m past the point 0.10 m before the opening.
    assert!((r.max_depth_in_bin_m - 0.25).abs() < 1e-3, "{}", r.max_depth_in_bin_m);
    assert!(r.duration_s > 1.0 && r.samples > 100);
}

#[test]
fn reprojection_demo_on_shared_scene() {
    let dir = clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b");
    if !dir.is_dir() {
        assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
        eprintln!("SKIPPED: shared data not found at {}", dir.display());
        return;
    }
    let r = clutter_pipeline::checks::run_reprojection_demo(&dir).unwrap();
    assert_eq!(r.frames, 10);
    assert!(r.stats.median_abs_m <= 0.005 && r.stats.coverage >= 0.8, "{:?}", r.stats);
}

#[test]
fn perception_demo_fuses_fills_and_grasps() {
    let r = clutter_pipeline::checks::run_perception_demo(3).unwrap();
    assert!(r.fused_coverage > 0.8, "{r:?}");
    // Stereo between the colour cameras (one rotated 180°) finds the textured
    // parts; the synthetic scene's large untextured surfaces stay invalid.
    assert!(r.stereo_coverage > 0.05 && r.stereo_mean_abs_m < 0.05, "{r:?}");
    assert!(r.filled_mean_abs_m < 0.02, "{r:?}");
    assert!(r.grasp_contact_error_m < 0.005 && r.grasp_support >= 0.9, "{r:?}");
}
