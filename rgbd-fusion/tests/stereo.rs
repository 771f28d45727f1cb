//! Stereo: rectification of synthetic rigs (one with the second unit
//! rotated 180° about its optical axis), matching of synthetic planes with
//! known disparity, textureless input, bad input, and the shared Middlebury
//! scenes against LIBELAS's measured scores.

mod support;

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rgbd_fusion::datasets::middlebury_stereo::{evaluate_disparity, load_stereo_scene};
use rgbd_fusion::io::GrayImage;
use rgbd_fusion::stereo::{ElasParams, StereoRig, match_stereo, rectify};
use rgbd_fusion::{BrownConrady, CameraIntrinsics, RgbdError};

/// Smooth, well-textured intensity at a continuous position (two octaves of
/// bilinear value noise).
fn texture(x: f64, y: f64) -> f64 {
    fn hash(i: i64, j: i64) -> f64 {
        let mut h = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
        h ^= h >> 29;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 32;
        (h % 1000) as f64 / 1000.0
    }
    let octave = |x: f64, y: f64| {
        let (i, j) = (x.floor(), y.floor());
        let (fx, fy) = (x - i, y - j);
        let (i, j) = (i as i64, j as i64);
        let top = hash(i, j) * (1.0 - fx) + hash(i + 1, j) * fx;
        let bottom = hash(i, j + 1) * (1.0 - fx) + hash(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    40.0 + 140.0 * octave(x / 2.5, y / 2.5) + 60.0 * octave(x / 7.0 + 100.0, y / 7.0)
}

fn image(w: u32, h: u32, f: impl Fn(f64, f64) -> f64) -> GrayImage {
    let data = (0..w * h).map(|i| f((i % w) as f64, (i / w) as f64).round().clamp(0.0, 255.0) as u8).collect();
    GrayImage { width: w, height: h, data }
}

/// Left/right images of a plane with disparity `d(x_l, y) = a·x_l + b·y + c`.
fn plane_pair(w: u32, h: u32, a: f64, b: f64, c: f64) -> (GrayImage, GrayImage) {
    let left = image(w, h, texture);
    // Right pixel x_r sees the left point x_l with x_l − x_r = a·x_l + b·y + c.
    let right = image(w, h, |xr, y| texture((xr + b * y + c) / (1.0 - a), y));
    (left, right)
}

fn errors_inside(
    disp: &rgbd_fusion::stereo::DisparityMap,
    truth: impl Fn(f64, f64) -> f64,
    margin: u32,
    min_x: u32,
) -> (Vec<f64>, usize) {
    let (mut errs, mut total) = (Vec::new(), 0);
    for y in margin..disp.height() - margin {
        for x in min_x..disp.width() - margin {
            total += 1;
            if let Some(d) = disp.get(x, y) {
                errs.push((d as f64 - truth(x as f64, y as f64)).abs());
            }
        }
    }
    errs.sort_by(f64::total_cmp);
    (errs, total)
}

#[test]
fn fronto_parallel_and_slanted_planes_are_recovered_to_sub_pixel_accuracy() {
    let (w, h) = (160, 120);
    for (name, a, b, c) in [
        ("fronto-parallel", 0.0, 0.0, 9.0),
        ("fronto-parallel, fractional", 0.0, 0.0, 12.5),
        ("slanted", 0.04, 0.03, 6.0),
    ] {
        let (left, right) = plane_pair(w, h, a, b, c);
        let truth = |x: f64, y: f64| a * x + b * y + c;
        for params in [ElasParams::middlebury().with_disp_max(40), ElasParams::robotics().with_disp_max(40)] {
            let disp = match_stereo(&left, &right, &params).unwrap();
            // Skip the left strip that is not visible in the right image.
            let (errs, total) = errors_inside(&disp, truth, 4, 24);
            let valid = errs.len() as f64 / total as f64;
            let p50 = errs[errs.len() / 2];
            let mean = errs.iter().sum::<f64>() / errs.len() as f64;
            assert!(valid > 0.9, "{name}: only {:.1} % valid", 100.0 * valid);
            // Integer disparities alone would leave 0.5 px everywhere on the
            // half-pixel plane.
            assert!(p50 < 0.25 && mean < 0.2, "{name}: median error {p50:.3} px, mean {mean:.3} px");
        }
    }
}

/// A textured background at disparity 6 with a textured rectangle at
/// disparity 14 in front of it (both integer), and its ground truth.
fn two_layer_pair(w: u32, h: u32) -> (GrayImage, GrayImage, Vec<f32>) {
    let inside = |x: f64, y: f64| (60.0..130.0).contains(&x) && (30.0..90.0).contains(&y);
    let front = |x: f64, y: f64| texture(x + 500.0, y + 300.0);
    let left = image(w, h, |x, y| if inside(x, y) { front(x, y) } else { texture(x, y) });
    let right = image(w, h, |xr, y| if inside(xr + 14.0, y) { front(xr + 14.0, y) } else { texture(xr + 6.0, y) });
    let truth = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            if x < 24.0 || y < 4.0 || y >= h as f64 - 4.0 {
                -1.0 // outside the right image's view or the descriptor border
            } else if inside(x, y) {
                14.0
            } else {
                6.0
            }
        })
        .collect();
    (left, right, truth)
}

#[test]
fn subpixel_refinement_keeps_integer_disparities_exact() {
    // One plane at disparity 9: the integer matches are all right, and
    // refinement keeps every one within a pixel (bad1 = 0).
    let (left, right) = plane_pair(160, 120, 0.0, 0.0, 9.0);
    let truth: Vec<f32> =
        (0..160 * 120).map(|i| if i % 160 < 24 || !(4..116).contains(&(i / 160)) { -1.0 } else { 9.0 }).collect();
    let m =
        evaluate_disparity(&match_stereo(&left, &right, &ElasParams::middlebury().with_disp_max(32)).unwrap(), &truth)
            .unwrap();
    assert_eq!(m.bad1_percent, 0.0, "{m:?}");
    let (errs, _) = errors_inside(
        &match_stereo(&left, &right, &ElasParams::robotics().with_disp_max(32)).unwrap(),
        |_, _| 9.0,
        4,
        24,
    );
    assert!(errs.last().is_some_and(|e| *e <= 1.0));
}

#[test]
fn subpixel_refinement_does_not_lose_against_integer_ground_truth() {
    let (left, right, truth) = two_layer_pair(192, 120);
    for (name, preset, slack_percent) in [
        ("MIDDLEBURY", ElasParams::middlebury(), 0.0),
        // The adaptive mean runs after refinement and spreads refined values
        // across the layer edges: two pixels of 18816 change class.
        ("ROBOTICS", ElasParams::robotics(), 0.02),
    ] {
        let mut p = preset.with_disp_max(32);
        let refined = evaluate_disparity(&match_stereo(&left, &right, &p).unwrap(), &truth).unwrap();
        p.subpixel = false;
        let integer = evaluate_disparity(&match_stereo(&left, &right, &p).unwrap(), &truth).unwrap();
        assert!(
            refined.bad1_percent <= integer.bad1_percent + slack_percent
                && refined.bad2_percent <= integer.bad2_percent + slack_percent,
            "{name}: refined {refined:?} vs integer {integer:?}"
        );
    }
    // Inside the layers, sub-pixel on: no pixel more than one off.
    let disp = match_stereo(&left, &right, &ElasParams::middlebury().with_disp_max(32)).unwrap();
    for (xs, ys, d) in [(30u32..50u32, 10u32..110u32, 6.0f32), (80..120, 40..80, 14.0), (150..185, 10..110, 6.0)] {
        for y in ys {
            for x in xs.clone() {
                let got = disp.get(x, y);
                assert!(got.is_some_and(|g| (g - d).abs() <= 1.0), "({x}, {y}): {got:?}, truth {d}");
            }
        }
    }
}

#[test]
fn subpixel_refinement_gains_on_a_slanted_plane() {
    let (a, b, c) = (0.045, 0.025, 6.3);
    let (left, right) = plane_pair(200, 140, a, b, c);
    let truth = |x: f64, y: f64| a * x + b * y + c;
    let mut p = ElasParams::middlebury().with_disp_max(40);
    let mean = |errs: Vec<f64>| errs.iter().sum::<f64>() / errs.len() as f64;
    let refined = mean(errors_inside(&match_stereo(&left, &right, &p).unwrap(), truth, 4, 24).0);
    p.subpixel = false;
    let integer = mean(errors_inside(&match_stereo(&left, &right, &p).unwrap(), truth, 4, 24).0);
    assert!(refined < 0.8 * integer, "mean error: refined {refined:.3} px, integer {integer:.3} px");
}

#[test]
fn disparities_beyond_512_are_searched() {
    // A wide pair with disparity 540 and a 600-level search.
    let (left, right) = plane_pair(720, 40, 0.0, 0.0, 540.0);
    let disp = match_stereo(&left, &right, &ElasParams::robotics().with_disp_max(600)).unwrap();
    let near: Vec<f32> =
        (10..30).flat_map(|y| (600..700).map(move |x| (x, y))).filter_map(|(x, y)| disp.get(x, y)).collect();
    assert!(near.len() > 1000, "only {} valid", near.len());
    let good = near.iter().filter(|d| (**d - 540.0).abs() < 0.5).count();
    assert!(good as f64 > 0.95 * near.len() as f64, "{good} of {} within 0.5 px of 540", near.len());
}

#[test]
fn textureless_images_give_invalid_disparities_not_noise() {
    let flat = image(120, 90, |_, _| 128.0);
    for params in [ElasParams::middlebury(), ElasParams::robotics(), ElasParams::robot_2016()] {
        let disp = match_stereo(&flat, &flat, &params.with_disp_max(32)).unwrap();
        assert_eq!(disp.valid_count(), 0);
        assert_eq!(disp.get(60, 45), None);
    }
    // A textured left half and a flat right half: the flat half stays invalid
    // with the ROBOTICS preset (no filling across).
    let (left, right) = plane_pair(160, 120, 0.0, 0.0, 8.0);
    let half = |img: &GrayImage| {
        image(160, 120, |x, y| if x < 80.0 { img.data[(y as u32 * 160 + x as u32) as usize] as f64 } else { 128.0 })
    };
    let disp = match_stereo(&half(&left), &half(&right), &ElasParams::robotics().with_disp_max(32)).unwrap();
    let flat_valid =
        (10..110).flat_map(|y| (100..150).map(move |x| (x, y))).filter(|&(x, y)| disp.get(x, y).is_some()).count();
    assert_eq!(flat_valid, 0);
    assert!(disp.get(50, 60).is_some_and(|d| (d - 8.0).abs() < 0.5));
}

#[test]
fn bad_input_is_a_typed_error() {
    let a = image(64, 48, texture);
    let b = image(64, 40, texture);
    assert!(matches!(match_stereo(&a, &b, &ElasParams::middlebury()), Err(RgbdError::SizeMismatch { .. })));
    let short = GrayImage { width: 64, height: 48, data: vec![0; 10] };
    assert!(matches!(match_stereo(&a, &short, &ElasParams::middlebury()), Err(RgbdError::BufferLength { .. })));
    let tiny = image(8, 8, texture);
    assert!(matches!(match_stereo(&tiny, &tiny, &ElasParams::middlebury()), Err(RgbdError::InvalidArgument(_))));
    let mut p = ElasParams::middlebury();
    p.disp_max = 0;
    assert!(matches!(match_stereo(&a, &a, &p), Err(RgbdError::InvalidArgument(_))));
    // Odd but legal parameters (a search radius wider than the range) work.
    let (l, r) = plane_pair(96, 64, 0.0, 0.0, 5.0);
    let mut p = ElasParams::middlebury().with_disp_max(8);
    p.sradius = 40;
    let d = match_stereo(&l, &r, &p).unwrap();
    assert!(d.get(60, 32).is_some_and(|x| (x - 5.0).abs() < 0.5));
}

fn rig_with(roll_right: f64, distorted: bool, baseline: Vector3<f64>) -> StereoRig {
    let left = CameraIntrinsics::new(610.0, 605.0, 318.0, 243.0, 640, 480).unwrap();
    let mut right = CameraIntrinsics::new(590.0, 596.0, 330.0, 236.0, 640, 480).unwrap();
    if distorted {
        right = right.with_distortion(BrownConrady { k1: 0.08, k2: -0.02, p1: 0.001, p2: -0.0005, k3: 0.0 }).unwrap();
    }
    // Right camera 12 cm to the right, slightly toed in and tilted, optionally rolled by `roll_right`.
    let left_from_right = Isometry3::from_parts(
        Translation3::from(baseline),
        UnitQuaternion::from_euler_angles(0.01, -0.03, 0.0)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll_right),
    );
    StereoRig { left, right, right_from_left: left_from_right.inverse() }
}

fn rig(roll_right: f64, distorted: bool) -> StereoRig {
    rig_with(roll_right, distorted, Vector3::new(0.12, 0.004, -0.006))
}

#[test]
fn rectified_epipolar_lines_are_horizontal_including_a_unit_rotated_180_degrees() {
    let pi = std::f64::consts::PI;
    let right = Vector3::new(0.12, 0.004, -0.006);
    // The robot's layout: the 180°-rolled unit 2.8 cm to the left; and a unit below.
    let left_side = Vector3::new(-0.028, 0.0, -0.002);
    let below = Vector3::new(0.003, 0.09, 0.004);
    for (roll, distorted, baseline, size) in [
        (0.0, false, right, (640, 480)),
        (pi, false, right, (640, 480)),
        (0.02, true, right, (640, 480)),
        (pi, true, right, (640, 480)),
        (pi, false, left_side, (640, 480)),
        (0.0, true, below, (480, 640)),
    ] {
        let rig = rig_with(roll, distorted, baseline);
        let rect = rectify(&rig, size.0, size.1).unwrap();
        let mut worst = 0f64;
        let mut n = 0;
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let p_left = Point3::new(rnd() * 2.0 - 1.0, rnd() * 1.5 - 0.75, 1.0 + 3.0 * rnd());
            let p_right = rig.right_from_left * p_left;
            let (Some(ql), Some(qr)) = (rig.left.project(&p_left), rig.right.project(&p_right)) else { continue };
            let inside = |q: &Point2<f64>| q.x >= 0.0 && q.y >= 0.0 && q.x < 640.0 && q.y < 480.0;
            if !inside(&ql) || !inside(&qr) {
                continue;
            }
            let (Some(l), Some(r)) = (rect.rectify_point_left(ql), rect.rectify_point_right(qr)) else { continue };
            worst = worst.max((l.y - r.y).abs());
            // Disparity = f·B / Z in the rectified frame, positive.
            let z_rect = (rect.rect_left_from_left * p_left.coords).z;
            let d = rect.intrinsics.fx() * rect.baseline_m / z_rect;
            assert!((l.x - r.x - d).abs() < 0.1, "disparity {} vs {d}", l.x - r.x);
            n += 1;
        }
        assert!(n > 200, "only {n} points visible in both cameras");
        assert!(
            worst <= 0.1,
            "roll {roll}, distorted {distorted}, baseline {baseline:?}: epipolar error {worst:.4} px"
        );
    }
    // A baseline along the optical axis is refused with a clear error.
    let mut forward = rig(0.0, false);
    forward.right_from_left = Isometry3::translation(0.0, 0.0, -0.1);
    assert!(matches!(rectify(&forward, 640, 480), Err(RgbdError::InvalidArgument(_))));
}

#[test]
fn rotated_rig_end_to_end_depth_of_a_plane() {
    // Render a textured plane (left frame z = const) in both cameras, rectify,
    // match and convert back to left-camera depth: a 12 cm rig with the second
    // unit rolled 180°, and the robot's layout (rolled unit 2.8 cm to the left).
    let pi = std::f64::consts::PI;
    for (rig, z_plane) in [(rig(pi, false), 1.5), (rig_with(pi, false, Vector3::new(-0.028, 0.0, -0.002)), 0.8)] {
        let render = |cam: &CameraIntrinsics, left_from_cam: &Isometry3<f64>| {
            image(cam.width(), cam.height(), |x, y| {
                let ray = left_from_cam.rotation * cam.ray(Point2::new(x, y)).unwrap();
                let origin = left_from_cam.translation.vector;
                let t = (z_plane - origin.z) / ray.z;
                let p = origin + ray * t;
                texture(p.x * 600.0 / z_plane, p.y * 600.0 / z_plane)
            })
        };
        let left = render(&rig.left, &Isometry3::identity());
        let right = render(&rig.right, &rig.right_from_left.inverse());
        let rect = rectify(&rig, 640, 480).unwrap();
        let (rl, rr) = (rect.rectify_left(&left).unwrap(), rect.rectify_right(&right).unwrap());
        let disp = match_stereo(&rl, &rr, &ElasParams::robotics().with_disp_max(96)).unwrap();
        let depth = rect.disparity_to_depth(&disp).unwrap();
        let mut errs: Vec<f64> = Vec::new();
        for y in (60..420).step_by(4) {
            for x in (100..540).step_by(4) {
                if let Some(z) = depth.get(x, y).filter(|z| *z > 0.0) {
                    errs.push((z as f64 - z_plane).abs());
                }
            }
        }
        assert!(errs.len() > 6000, "baseline {:.3} m: only {} depth samples", rect.baseline_m, errs.len());
        errs.sort_by(f64::total_cmp);
        let median = errs[errs.len() / 2];
        assert!(median < 0.01, "baseline {:.3} m: median depth error {median:.4} m", rect.baseline_m);
    }
}

#[test]
fn middlebury_scenes_beat_libelas_bad2() {
    // LIBELAS MIDDLEBURY preset on this machine: teddy bad2 13.99 %, art 20.23 %.
    for (scene, probe, libelas_bad2) in [("stereo/teddy", "im2.png", 13.99), ("stereo/art", "im0.png", 20.23)] {
        let Some(dir) = support::shared_data(scene, probe) else { continue };
        let s = load_stereo_scene(&dir, 4.0).unwrap();
        let mut p = ElasParams::middlebury();
        if let Some(n) = s.ndisp {
            p.disp_max = n as i32;
        }
        let refined = match_stereo(&s.left, &s.right, &p).unwrap();
        let m = evaluate_disparity(&refined, &s.ground_truth).unwrap();
        assert!(m.bad2_percent < libelas_bad2, "{scene}: bad2 {:.2} % vs LIBELAS {libelas_bad2} %", m.bad2_percent);
        assert!(m.invalid_percent < 1.0 && m.mae_px.is_some_and(|e| e < 4.0), "{scene}: {m:?}");
        // Against ground truth rounded to whole pixels any sub-pixel change
        // can only lose; it must lose (next to) nothing against the integer
        // result it refines.
        p.subpixel = false;
        let integer = match_stereo(&s.left, &s.right, &p).unwrap();
        let rounded = s.clone().with_rounded_ground_truth().ground_truth;
        let (r, i) = (evaluate_disparity(&refined, &rounded).unwrap(), evaluate_disparity(&integer, &rounded).unwrap());
        assert!(
            r.bad1_percent <= i.bad1_percent + 0.05 && r.bad2_percent <= i.bad2_percent + 0.05,
            "{scene}, rounded ground truth: refined {r:?} vs integer {i:?}"
        );
        // On the real-valued truth refinement gains precision.
        let mi = evaluate_disparity(&integer, &s.ground_truth).unwrap();
        assert!(m.mae_px < mi.mae_px, "{scene}: refined {m:?} vs integer {mi:?}");
    }
}

#[test]
fn upscaled_teddy_beats_libelas_at_900_px() {
    // Large images were where the matcher trailed LIBELAS. LIBELAS MIDDLEBURY
    // (ndisp 128, one thread) on teddy upscaled 2 ×: bad2 16.65 %, bad1 21.72 %.
    let Some(dir) = support::shared_data("stereo/teddy", "im2.png") else { return };
    let s = load_stereo_scene(&dir, 4.0).unwrap().upscaled(2).unwrap();
    let m = evaluate_disparity(
        &match_stereo(&s.left, &s.right, &ElasParams::middlebury().with_disp_max(128)).unwrap(),
        &s.ground_truth,
    )
    .unwrap();
    assert!(m.bad2_percent < 16.65 && m.bad1_percent < 21.72, "{m:?}");
}
