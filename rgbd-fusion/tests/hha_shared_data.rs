//! The HHA golden vector of `../shared/data/hha-nyu` (MATLAB reference).

use std::path::PathBuf;

use rgbd_fusion::CameraIntrinsics;
use rgbd_fusion::hha::hha_gupta;
use rgbd_fusion::io::{DepthEncoding, read_depth_png, read_rgb_png};

fn data_dir() -> Option<PathBuf> {
    let base = std::env::var_os("CLUTTER_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let dir = base.join("hha-nyu");
    if dir.join("matlab_hha.png").is_file() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
    eprintln!("SKIPPED: shared data not found at {} (set CLUTTER_SHARED_DATA)", dir.display());
    None
}

#[test]
fn hha_matches_the_matlab_reference() {
    let Some(dir) = data_dir() else { return };
    let enc = DepthEncoding::TENTH_MILLIMETRES;
    let depth = read_depth_png(dir.join("0.png"), enc).unwrap();
    // The reference used 0.png as both depth and raw depth; camera on a
    // 1-based pixel grid.
    let cam = CameraIntrinsics::new(518.8579, 519.4696, 325.5824 - 1.0, 253.7362 - 1.0, depth.width(), depth.height())
        .unwrap();
    let hha = hha_gupta(&depth, Some(&depth), &cam).unwrap();
    let reference = read_rgb_png(dir.join("matlab_hha.png")).unwrap();
    let n = (hha.width() * hha.height()) as f64;
    for c in 0..3 {
        let within = hha
            .as_raw()
            .chunks_exact(3)
            .zip(reference.as_raw().chunks_exact(3))
            .filter(|(p, q)| p[c].abs_diff(q[c]) <= 1)
            .count() as f64
            / n;
        assert!(within >= 0.99, "channel {c}: {within}");
    }
}
