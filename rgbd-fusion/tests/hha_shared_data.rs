//! The HHA golden vector of `../shared/data/hha-nyu` (MATLAB reference).

mod support;

use std::path::PathBuf;

use rgbd_fusion::CameraIntrinsics;
use rgbd_fusion::hha::hha_gupta;
use rgbd_fusion::io::{DepthEncoding, read_depth_png, read_rgb};

fn data_dir() -> Option<PathBuf> {
    support::shared_data("hha-nyu", "matlab_hha.png")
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
    let reference = read_rgb(dir.join("matlab_hha.png")).unwrap();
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
