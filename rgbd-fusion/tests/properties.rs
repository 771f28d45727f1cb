//! Property tests on random valid inputs: reprojection, fusion, normals, HHA
//! and stereo never panic, never return NaN or infinity, and keep their
//! outputs within their documented ranges.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rgbd_fusion::fusion::{DepthSource, FusionRule, LinearCalibration, SourceRole, fuse_depth};
use rgbd_fusion::io::GrayImage;
use rgbd_fusion::stereo::{DisparityMap, ElasParams, match_stereo};
use rgbd_fusion::{CameraIntrinsics, DepthImage, ReprojectOptions, reproject_depth};

/// A camera of `w × h` with a principal point inside the image.
fn camera(w: u32, h: u32) -> impl Strategy<Value = CameraIntrinsics> {
    (20.0..900.0f64, 0.8..1.25f64, 0.2..0.8f64, 0.2..0.8f64).prop_map(move |(f, aspect, px, py)| {
        CameraIntrinsics::new(f, f * aspect, px * w as f64, py * h as f64, w, h).expect("valid camera")
    })
}

/// Depth of `w × h`: missing (0) or 0.1–6 m per pixel.
fn depth(w: u32, h: u32) -> impl Strategy<Value = DepthImage> {
    prop::collection::vec(prop_oneof![1 => Just(0.0f32), 4 => 0.1f32..6.0], (w * h) as usize)
        .prop_map(move |d| DepthImage::from_vec(w, h, d).expect("valid depth"))
}

/// A rigid motion within ±0.5 m and any rotation.
fn pose() -> impl Strategy<Value = Isometry3<f64>> {
    (prop::array::uniform3(-0.5..0.5f64), prop::array::uniform3(-3.2..3.2f64)).prop_map(|(t, r)| {
        Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
    })
}

/// An image size with its camera and depth.
fn frame() -> impl Strategy<Value = (CameraIntrinsics, DepthImage)> {
    (4u32..40, 4u32..32).prop_flat_map(|(w, h)| (camera(w, h), depth(w, h)))
}

fn assert_depth_valid(d: &DepthImage) {
    assert!(d.as_slice().iter().all(|z| z.is_finite() && *z >= 0.0));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn reprojection_gives_valid_depth(
        (source, d) in frame(),
        target in (4u32..40, 4u32..32).prop_flat_map(|(w, h)| camera(w, h)),
        target_from_source in pose(),
        prefill in any::<bool>(),
    ) {
        let options = ReprojectOptions { prefill_cracks: prefill, ..ReprojectOptions::default() };
        let out = reproject_depth(&d, &source, &target, &target_from_source, &options).unwrap();
        prop_assert_eq!((out.width(), out.height()), (target.width(), target.height()));
        assert_depth_valid(&out);
        // Identity keeps every depth it keeps (z-buffering picks the nearest).
        let same = reproject_depth(&d, &source, &source, &Isometry3::identity(), &ReprojectOptions {
            prefill_cracks: false,
            ..ReprojectOptions::default()
        })
        .unwrap();
        for (a, b) in same.as_slice().iter().zip(d.as_slice()) {
            prop_assert!(*a == 0.0 || (a - b).abs() <= 1e-4 * b.max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn fusion_gives_valid_depth_and_weights(
        (cam, upper) in frame(),
        lower_pose in pose(),
        seed in any::<u64>(),
        paper in any::<bool>(),
    ) {
        // The second source: the first with a scrambled subset of pixels.
        let lower = DepthImage::from_fn(cam.width(), cam.height(), |x, y| {
            let h = (x as u64 * 31 + y as u64 * 17) ^ seed;
            if h.is_multiple_of(3) { 0.0 } else { upper.get(x, y).unwrap_or(0.0) * (0.9 + (h % 7) as f32 * 0.03) }
        });
        let source = |depth, reference_from_source, role| DepthSource {
            depth,
            intrinsics: &cam,
            reference_from_source,
            role,
            calibration: LinearCalibration::default(),
            pixel_weight: None,
        };
        let sources = [
            source(&upper, Isometry3::identity(), SourceRole::Upper),
            source(&lower, lower_pose, SourceRole::Lower),
        ];
        let rule = if paper { FusionRule::paper() } else { FusionRule::default() };
        let fused = fuse_depth(&sources, &cam, &rule).unwrap();
        assert_depth_valid(&fused.depth);
        let n = (cam.width() * cam.height()) as usize;
        prop_assert_eq!(fused.weight.len(), n);
        for (i, &w) in fused.weight.iter().enumerate() {
            prop_assert!((0.0..=1.0).contains(&w), "weight {w}");
            prop_assert_eq!(fused.depth.as_slice()[i] == 0.0, w == 0.0 || fused.source_mask[i] == 0);
            prop_assert!(fused.source_mask[i] < 4);
        }
    }

    #[test]
    fn normals_are_unit_and_hha_sized((cam, d) in frame(), world_from_camera in pose()) {
        let normals = rgbd_fusion::normals::normals_least_squares(&d, &cam, 2, None, 3).unwrap();
        for n in normals.normals.iter().flatten() {
            prop_assert!(n.iter().all(|v| v.is_finite()) && (n.norm() - 1.0).abs() < 1e-6, "{n:?}");
        }
        let hha = rgbd_fusion::hha::hha_known_gravity(&d, &cam, &world_from_camera, 0.0).unwrap();
        prop_assert_eq!((hha.width(), hha.height()), (cam.width(), cam.height()));
        for (i, &z) in d.as_slice().iter().enumerate() {
            if z == 0.0 {
                // Missing depth is encoded as zero in every channel.
                prop_assert_eq!(&hha.as_raw()[3 * i..3 * i + 3], &[0u8, 0, 0]);
            }
        }
    }

    #[test]
    fn stereo_disparities_lie_in_the_search_range(
        (w, h) in (16u32..64, 16u32..40),
        seed in any::<u64>(),
        shift in 0u32..12,
        preset in 0usize..3,
    ) {
        let tex = |x: u32, y: u32| {
            let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D) ^ seed;
            v ^= v >> 29;
            (v.wrapping_mul(0xBF58_476D_1CE4_E5B9) >> 56) as u8
        };
        let right: Vec<u8> = (0..h).flat_map(|y| (0..w).map(move |x| tex(x, y))).collect();
        let left: Vec<u8> = (0..h).flat_map(|y| (0..w).map(move |x| tex(x.saturating_sub(shift), y))).collect();
        let params = [ElasParams::middlebury(), ElasParams::robotics(), ElasParams::robot_2016()][preset]
            .clone()
            .with_disp_max(16);
        let disp = match_stereo(
            &GrayImage { width: w, height: h, data: left },
            &GrayImage { width: w, height: h, data: right },
            &params,
        )
        .unwrap();
        prop_assert_eq!((disp.width(), disp.height()), (w, h));
        for &d in disp.as_slice() {
            prop_assert!(
                d == DisparityMap::INVALID || (d.is_finite() && d >= params.disp_min as f32 - 1.0 && d <= 17.0),
                "disparity {d}"
            );
        }
    }
}
