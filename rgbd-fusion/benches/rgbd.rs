//! Criterion benchmarks of the hot paths: ELAS stereo matching, depth fusion
//! of two RGB-D units, least-squares normals and HHA, on deterministic
//! synthetic inputs (no data set needed).
//!
//! `cargo bench -p rgbd-fusion`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rgbd_fusion::fusion::{DepthSource, FusionRule, LinearCalibration, SourceRole, fuse_depth};
use rgbd_fusion::io::GrayImage;
use rgbd_fusion::stereo::{ElasParams, match_stereo};
use rgbd_fusion::{CameraIntrinsics, DepthImage};

/// A deterministic texture value in 0–255 (integer hash of the pixel).
fn texture(x: i64, y: i64) -> u8 {
    let mut h = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) as u64;
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    (h >> 24) as u8
}

/// A Middlebury-sized (450 × 375) pair of a slanted textured plane:
/// disparity 20 + x / 50 px.
fn stereo_pair() -> (GrayImage, GrayImage) {
    let (w, h) = (450u32, 375u32);
    // Blur the hash a little so the Sobel descriptors see structure.
    let tex = |x: i64, y: i64| -> u8 {
        let s: u32 = (0..2).flat_map(|dy| (0..2).map(move |dx| texture((x + dx) / 2, (y + dy) / 2) as u32)).sum();
        (s / 4) as u8
    };
    let right = (0..h).flat_map(|y| (0..w).map(move |x| tex(x as i64, y as i64))).collect();
    let left = (0..h).flat_map(|y| (0..w).map(move |x| tex(x as i64 - (20 + x as i64 / 50), y as i64))).collect();
    (GrayImage { width: w, height: h, data: left }, GrayImage { width: w, height: h, data: right })
}

/// A 640 × 480 view of a floor with a box on it, missing pixels in a grid.
fn depth_scene() -> (DepthImage, CameraIntrinsics) {
    let cam = CameraIntrinsics::new(615.0, 615.0, 319.5, 239.5, 640, 480).expect("valid");
    let depth = DepthImage::from_fn(640, 480, |x, y| {
        if x.is_multiple_of(37) && y.is_multiple_of(29) {
            0.0
        } else if (250..400).contains(&x) && (180..330).contains(&y) {
            0.62
        } else {
            0.7 + 0.0004 * y as f32
        }
    });
    (depth, cam)
}

fn benches(c: &mut Criterion) {
    let (left, right) = stereo_pair();
    let params = ElasParams::middlebury().with_disp_max(64);
    let mut g = c.benchmark_group("stereo");
    g.sample_size(10);
    g.bench_function("elas_middlebury_450x375", |b| {
        b.iter(|| black_box(match_stereo(black_box(&left), black_box(&right), &params).expect("valid pair")))
    });
    g.finish();

    let (depth, cam) = depth_scene();
    let lower = DepthImage::from_fn(640, 480, |x, y| depth.get(639 - x, 479 - y).unwrap_or(0.0) + 0.002);
    let flipped = Isometry3::from_parts(
        Translation3::new(0.0, 0.05, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    );
    let sources = [
        DepthSource {
            depth: &depth,
            intrinsics: &cam,
            reference_from_source: Isometry3::identity(),
            role: SourceRole::Upper,
            calibration: LinearCalibration::default(),
            pixel_weight: None,
        },
        DepthSource {
            depth: &lower,
            intrinsics: &cam,
            reference_from_source: flipped,
            role: SourceRole::Lower,
            calibration: LinearCalibration::default(),
            pixel_weight: None,
        },
    ];
    let rule = FusionRule::paper();
    c.bench_function("fuse_two_rgbd_640x480", |b| {
        b.iter(|| black_box(fuse_depth(black_box(&sources), &cam, &rule).expect("valid sources")))
    });
    c.bench_function("normals_least_squares_640x480", |b| {
        b.iter(|| black_box(rgbd_fusion::normals::normals_least_squares(black_box(&depth), &cam, 3, None, 5)))
    });
    c.bench_function("hha_gupta_640x480", |b| {
        b.iter(|| black_box(rgbd_fusion::hha::hha_gupta(black_box(&depth), None, &cam).expect("valid")))
    });
    let world_from_camera = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.2),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI * 0.8),
    );
    c.bench_function("hha_known_gravity_640x480", |b| {
        b.iter(|| {
            black_box(
                rgbd_fusion::hha::hha_known_gravity(black_box(&depth), &cam, &world_from_camera, 0.0).expect("valid"),
            )
        })
    });
}

criterion_group!(rgbd, benches);
criterion_main!(rgbd);
