//! Behaviour of the selection on rendered scenes with known geometry.

mod common;

use common::{exact_input, flat_box, mask_of, object, setup, setup_with};
use grasp_select::{
    ClearanceParams, Container, GraspError, GraspInput, GraspParams, Heuristic, HeuristicParams, ObjectSettings,
    OpenSide, SealModel, ToolGeometry, select_grasps,
};
use nalgebra::{Isometry3, Point3, Vector3};
use rgbd_fusion::DepthImage;
use scene_sim::mesh::Mesh;
use scene_sim::scene::SceneKind;
use scene_sim::sensor::SensorParams;

#[test]
fn flat_box_gets_a_top_grasp_at_its_top_face_centre() {
    // Tote floor at z = 0.3; a 12 × 8 × 3 cm box lying flat.
    let centre = Point3::new(0.05, -0.03, 0.3 + 0.015);
    let obj = flat_box(centre.x, centre.y, 0.3);
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let settings = ObjectSettings { heuristics: Some(vec![Heuristic::Top]), ..Default::default() };
    let c = select_grasps(&input, &settings, &GraspParams { use_seal_score: false, ..Default::default() }).unwrap();
    assert_eq!(c[0].heuristic, Heuristic::Top);
    let top_centre = Point3::new(centre.x, centre.y, centre.z + 0.015);
    assert!((c[0].contact_world - top_centre).norm() < 0.005, "{} vs {top_centre}", c[0].contact_world);
    assert!((c[0].approach_world.into_inner() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
    // With the seal score it is also accepted as sealing and clear.
    let best = select_grasps(&input, &settings, &GraspParams::default()).unwrap();
    assert!(best[0].seals && best[0].clear && best[0].parts.support > 0.95);
}

#[test]
fn tall_cylinder_in_the_shelf_gets_a_centre_grasp_from_the_open_side() {
    // Shelf bin floor at z = 1.0, opening at x = −0.215; a 14 cm tall can.
    let pose = Isometry3::translation(0.0, 0.0, 1.0 + 0.07);
    let obj = object(Mesh::cylinder(0.05, 0.14, 32), pose, Vector3::new(0.05, 0.05, 0.07));
    let (u, container, rig) = setup(SceneKind::Shelf, obj, Point3::new(-0.5, 0.0, 1.12), Point3::new(0.0, 0.0, 1.07));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let plain =
        select_grasps(&input, &ObjectSettings::default(), &GraspParams { use_seal_score: false, ..Default::default() })
            .unwrap();
    assert_eq!(plain[0].heuristic, Heuristic::Center, "objects ≥ 8 cm try the centre first in the shelf");
    let c = select_grasps(&input, &ObjectSettings::default(), &GraspParams::default()).unwrap();
    let a = c[0].approach_world.into_inner();
    assert!(a.x > 0.8, "approach {a} should point into the shelf");
    let l = container.world_from_container.inverse() * c[0].contact_world;
    assert!((l.coords.xy().norm() - 0.05).abs() < 0.005, "contact {l} should be on the can's side");
}

#[test]
fn object_narrower_than_the_cup_is_no_seal() {
    // A 1 cm wide, 20 cm long stick lying in the tote.
    let obj = object(
        Mesh::cuboid(Vector3::new(0.1, 0.005, 0.005)),
        Isometry3::translation(0.0, 0.0, 0.305),
        Vector3::new(0.1, 0.005, 0.005),
    );
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 0.9), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    match select_grasps(&input, &ObjectSettings::default(), &GraspParams::default()) {
        Err(GraspError::NoSeal { best_support, .. }) => assert!(best_support < 0.9),
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_inputs_are_errors() {
    let cam = rgbd_fusion::CameraIntrinsics::new(500.0, 500.0, 31.5, 23.5, 64, 48).unwrap();
    let depth = DepthImage::from_fn(64, 48, |_, _| 0.5);
    let container = Container {
        world_from_container: Isometry3::identity(),
        size_m: Vector3::new(0.6, 0.4, 0.2),
        open_side: OpenSide::Top,
    };
    let p = GraspParams::default();
    let s = ObjectSettings::default();
    let empty = vec![0.0f32; 64 * 48];
    let input = GraspInput {
        mask: &empty,
        depth: &depth,
        intrinsics: &cam,
        world_from_camera: Isometry3::identity(),
        container: &container,
    };
    assert_eq!(select_grasps(&input, &s, &p).unwrap_err(), GraspError::EmptyMask);
    let full = vec![1.0f32; 64 * 48];
    let no_depth = DepthImage::zeros(64, 48);
    let input = GraspInput { mask: &full, depth: &no_depth, ..input };
    assert_eq!(select_grasps(&input, &s, &p).unwrap_err(), GraspError::NoValidDepth);
    let short = vec![1.0f32; 10];
    let input = GraspInput { mask: &short, depth: &depth, ..input };
    assert!(matches!(select_grasps(&input, &s, &p), Err(GraspError::SizeMismatch(_))));
    let mut nan = full.clone();
    nan[5] = f32::NAN;
    let input = GraspInput { mask: &nan, ..input };
    assert!(matches!(select_grasps(&input, &s, &p), Err(GraspError::NonFinite(_))));
    // Parameters: NaN, negative or out-of-range values are named.
    let input = GraspInput { mask: &full, ..input };
    for bad in [
        GraspParams { seal: SealModel { depth_tolerance_m: f64::NAN, ..Default::default() }, ..Default::default() },
        GraspParams { seal: SealModel { support_band_m: -0.001, ..Default::default() }, ..Default::default() },
        GraspParams { tool: ToolGeometry { cup_radius_m: 0.0, ..Default::default() }, ..Default::default() },
        GraspParams { seal: SealModel { min_support: 1.5, ..Default::default() }, ..Default::default() },
        GraspParams { mask_threshold: 0.0, ..Default::default() },
        GraspParams { seal: SealModel { floor_margin_m: f64::INFINITY, ..Default::default() }, ..Default::default() },
        GraspParams {
            heuristics: HeuristicParams { top_height_fraction: 1.5, ..Default::default() },
            ..Default::default()
        },
        GraspParams { clearance: ClearanceParams { wall_margin_m: -0.01, ..Default::default() }, ..Default::default() },
    ] {
        assert!(matches!(select_grasps(&input, &s, &bad), Err(GraspError::InvalidParameter(_))), "{bad:?}");
    }
    assert!(GraspParams::default().validate().is_ok());
}

#[test]
fn shipped_object_hints_follow_the_release() {
    assert_eq!(ObjectSettings::apc2016("kleenex_paper_towels").heuristics, Some(vec![Heuristic::Top]));
    assert_eq!(ObjectSettings::apc2016("kleenex_paper_towels").erode_px, 15);
    assert!(ObjectSettings::apc2016("crayola_24_ct").top_grasp_high);
    assert_eq!(ObjectSettings::apc2016("unknown"), ObjectSettings::default());
}

#[test]
fn top_grasp_in_the_shelf_needs_the_bent_finger() {
    // A 12 × 8 × 3 cm box lying flat in a shelf bin (floor at z = 1.0): the
    // cup approaches straight down, so the finger must come in horizontally
    // through the opening with the rotary joint at 90°. A rigid finger
    // sweeping straight back up hits the bin's ceiling.
    let obj = flat_box(0.0, 0.0, 1.0);
    let (u, container, rig) = setup(SceneKind::Shelf, obj, Point3::new(-0.5, 0.0, 1.35), Point3::new(0.0, 0.0, 1.0));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let settings = ObjectSettings { heuristics: Some(vec![Heuristic::Top]), ..Default::default() };
    let c = select_grasps(&input, &settings, &GraspParams::default()).unwrap();
    let best = &c[0];
    assert!(best.approach_world.z < -0.95, "approach {:?}", best.approach_world);
    assert!((best.parts.bend_rad - std::f64::consts::FRAC_PI_2).abs() < 0.2, "bend {}", best.parts.bend_rad);
    let into_shelf = container.world_from_container.rotation * Vector3::x();
    assert!(best.finger_axis_world.dot(&into_shelf) > 0.99, "finger axis {:?}", best.finger_axis_world);
    // A rigid finger (no rotary joint) cannot reach any of these top-face
    // contacts: whatever it returns is not a downward grasp.
    let rigid = GraspParams { tool: ToolGeometry { max_bend_rad: 0.0, ..Default::default() }, ..Default::default() };
    match select_grasps(&input, &settings, &rigid) {
        Ok(c) => assert!(c.iter().all(|c| c.approach_world.z > -0.9 && c.parts.bend_rad == 0.0), "{c:?}"),
        Err(e) => assert!(matches!(e, GraspError::AllBlocked { .. } | GraspError::NoSeal { .. }), "{e:?}"),
    }
}

#[test]
fn missing_depth_inside_the_mask_still_supports_the_cup() {
    // The flat box of the tote case with a 2 cm hole in its measured depth
    // at the top-face centre (a specular spot): the mask still covers it.
    let obj = flat_box(0.0, 0.0, 0.3);
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let cam = &rig.units[0].color;
    let hole_centre = cam.project(&(u.world_from_color.inverse() * Point3::new(0.0, 0.0, 0.33))).unwrap();
    let hole_px = 0.01 * cam.fx() / 0.67;
    let depth = DepthImage::from_fn(cam.width(), cam.height(), |x, y| {
        let d = (x as f64 - hole_centre.x).hypot(y as f64 - hole_centre.y);
        if d < hole_px { 0.0 } else { u.depth_exact_color.get(x, y).unwrap_or(0.0) }
    });
    let input = GraspInput {
        mask: &mask,
        depth: &depth,
        intrinsics: cam,
        world_from_camera: u.world_from_color,
        container: &container,
    };
    let settings = ObjectSettings { heuristics: Some(vec![Heuristic::Top]), ..Default::default() };
    let with = select_grasps(&input, &settings, &GraspParams::default()).unwrap();
    let top = with.iter().find(|c| c.heuristic == Heuristic::Top).expect("the top grasp is kept");
    assert!(top.parts.support > 0.95, "support {}", top.parts.support);
    // Without counting masked holes, the disc loses the part over the hole:
    // the fraction of the 3 cm disc at the top grasp's contact that lies
    // within the 2 cm hole (the top grasp snaps next to the hole).
    let strict = GraspParams {
        seal: SealModel { missing_depth_supports: false, ..Default::default() },
        use_seal_score: false,
        ..Default::default()
    };
    let without = select_grasps(&input, &settings, &strict).unwrap();
    let top = without.iter().find(|c| c.heuristic == Heuristic::Top).unwrap();
    let c = top.contact_world;
    let (mut n, mut in_hole) = (0, 0);
    for i in -100..=100 {
        for j in -100..=100 {
            let (dx, dy) = (i as f64 * 0.00015, j as f64 * 0.00015);
            if dx.hypot(dy) <= 0.015 {
                n += 1;
                in_hole += ((c.x + dx).hypot(c.y + dy) < 0.01) as usize;
            }
        }
    }
    let f = in_hole as f64 / n as f64;
    assert!(f > 0.2, "the disc covers {f} of the hole");
    assert!(
        (top.parts.support - (1.0 - f)).abs() < 0.04,
        "support without hole filling {} vs {}",
        top.parts.support,
        1.0 - f
    );
    // With the unmeasured part capped at 15 % of the disc.
    let mut capped = strict.clone();
    capped.seal.max_unmeasured_support = 0.15;
    capped.seal.missing_depth_supports = true;
    let c = select_grasps(&input, &settings, &capped).unwrap();
    let top = c.iter().find(|c| c.heuristic == Heuristic::Top).unwrap();
    let expected = 1.0 - f + f.min(0.15);
    assert!((top.parts.support - expected).abs() < 0.04, "capped support {} vs {expected}", top.parts.support);
}

#[test]
fn plane_refit_aligns_seal_search_with_a_noisy_surface() {
    // The flat box in the tote, seen by the SR300 model with its depth
    // noise: per-pixel normals scatter, the plane under the cup does not.
    let obj = flat_box(0.0, 0.0, 0.3);
    let eye = Point3::new(0.0, 0.0, 1.0);
    let (u, container, rig) =
        setup_with(SceneKind::Tote, obj, eye, Point3::new(0.0, 0.0, 0.3), SensorParams::default(), 5);
    let unit = &rig.units[0];
    let registered = rgbd_fusion::reproject_depth(
        &u.depth_sensor,
        &unit.depth,
        &unit.color,
        &unit.color_from_depth,
        &rgbd_fusion::ReprojectOptions::default(),
    )
    .unwrap();
    let mask = mask_of(&u);
    let input = GraspInput {
        mask: &mask,
        depth: &registered,
        intrinsics: &unit.color,
        world_from_camera: u.world_from_color,
        container: &container,
    };
    // Seal search only (no heuristics), every candidate kept.
    let settings = ObjectSettings { heuristics: Some(vec![]), ..Default::default() };
    let tilt = |refine: bool| {
        let mut p = GraspParams::default();
        p.search.refine_on_plane = refine;
        p.seal.min_support = 0.0;
        p.seal.max_plane_rms_m = 1.0;
        p.clearance.max_blocking_points = usize::MAX;
        p.search.max_candidates = 1000;
        let c = select_grasps(&input, &settings, &p).unwrap();
        let mut t: Vec<f64> =
            c.iter().map(|c| c.approach_world.z.clamp(-1.0, 1.0).acos().to_degrees() - 180.0).map(f64::abs).collect();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let (refit, raw) = (tilt(true), tilt(false));
    eprintln!("median tilt from vertical: refit {refit:.2}°, per-pixel normals {raw:.2}°");
    // Measured: 1.3° against 37° (SR300 noise at 0.7 m).
    assert!(refit < 3.0, "refit tilt {refit}°");
    assert!(refit < 0.25 * raw, "refit {refit}° vs per-pixel {raw}°");
}
