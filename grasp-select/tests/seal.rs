//! The seal estimate against geometry with known answers: full and half
//! discs, narrow faces, eroded masks, and caller-supplied grasps.

mod common;

use common::{exact_input, flat_box, mask_of, object, setup};
use grasp_select::{
    Container, GraspError, GraspParams, Heuristic, ObjectSettings, SealModel, SearchBudget, evaluate_grasps,
    select_grasps,
};
use nalgebra::{Isometry3, Point3, Vector3};
use scene_sim::mesh::Mesh;
use scene_sim::render::{Rig, UnitFrame};
use scene_sim::scene::SceneKind;

#[test]
fn a_disc_centred_on_an_edge_is_half_supported() {
    // The 12 × 8 × 3 cm box flat in the tote (top face at z = 0.33), seen
    // obliquely so that its +x side face is in view below the edge.
    let obj = flat_box(0.0, 0.0, 0.3);
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.35, 0.0, 0.9), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let down = -Vector3::z();
    let grasps = [
        (Point3::new(0.0, 0.0, 0.33), down),
        (Point3::new(0.06, 0.0, 0.33), down),
        (Point3::new(0.06, 0.04, 0.33), down),
        (Point3::new(0.0, 0.0, 0.35), down),
    ];
    let c = evaluate_grasps(&input, &ObjectSettings::default(), &GraspParams::default(), &grasps).unwrap();
    assert!(c.iter().all(|c| c.heuristic == Heuristic::Given));
    let s: Vec<f64> = c.iter().map(|c| c.parts.support).collect();
    // Centre: the whole disc; on the edge: half of it (the side face seen
    // behind the overhanging half does not count); on the corner: a
    // quarter; 2 cm above the face: nothing within the 4 mm band.
    assert!(s[0] > 0.98, "centre {}", s[0]);
    assert!((s[1] - 0.5).abs() < 0.06, "edge {}", s[1]);
    assert!((s[2] - 0.25).abs() < 0.06, "corner {}", s[2]);
    assert!(s[3] < 0.02, "hovering {}", s[3]);
    assert!(c[0].seals && !c[1].seals && !c[3].seals);
}

#[test]
fn given_grasps_must_be_finite() {
    let obj = flat_box(0.0, 0.0, 0.3);
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let (s, p) = (ObjectSettings::default(), GraspParams::default());
    for g in [
        (Point3::new(f64::NAN, 0.0, 0.33), -Vector3::z()),
        (Point3::new(0.0, 0.0, 0.33), Vector3::zeros()),
        (Point3::new(0.0, 0.0, 0.33), Vector3::new(0.0, f64::INFINITY, -1.0)),
    ] {
        assert!(matches!(evaluate_grasps(&input, &s, &p, &[g]), Err(GraspError::NonFinite(_))), "{g:?}");
    }
}

/// A 2 cm high bar of half extents `half` lying on the tote floor (z = 0.3)
/// at `(x, y)`, seen from 0.6 m above.
fn tote_bar(half: Vector3<f64>, x: f64, y: f64) -> (UnitFrame, Container, Rig) {
    let obj = object(Mesh::cuboid(half.cast()), Isometry3::translation(x, y, 0.3 + half.z), half);
    setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 0.9), Point3::new(0.0, 0.0, 0.3))
}

#[test]
fn seal_search_finds_the_centre_line_of_a_narrow_face() {
    // A 20 × 3.4 × 2 cm bar in the tote: a 3 cm cup seals fully only
    // within ±2 mm of its centre line (y = 0.01).
    let (u, container, rig) = tote_bar(Vector3::new(0.1, 0.017, 0.01), 0.0, 0.01);
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let search_only = ObjectSettings { heuristics: Some(vec![]), ..Default::default() };
    let c = select_grasps(&input, &search_only, &GraspParams::default()).unwrap();
    let off = (c[0].contact_world.y - 0.01).abs();
    assert!(off < 0.0025, "best contact {} mm off the centre line", off * 1e3);
    assert!(c[0].parts.support > 0.97 && (c[0].contact_world.z - 0.32).abs() < 0.002, "{:?}", c[0]);
}

#[test]
fn recentring_or_a_dense_second_round_find_a_narrow_face() {
    // A 3.1 cm wide bar (centre line x = 0.01): of four seal-search samples
    // none seals where it lands; sliding each cup to the middle of its
    // supported area makes them seal.
    let (u, container, rig) = tote_bar(Vector3::new(0.0155, 0.1, 0.01), 0.01, 0.0);
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let search_only = ObjectSettings { heuristics: Some(vec![]), ..Default::default() };
    let few = |recentre_steps| GraspParams {
        seal: SealModel { recentre_steps, ..Default::default() },
        search: SearchBudget { seal_search_samples: 4, interior_samples: 0, fallback_samples: 0, ..Default::default() },
        ..Default::default()
    };
    match select_grasps(&input, &search_only, &few(0)) {
        Err(GraspError::NoSeal { best_support, .. }) => assert!(best_support < 0.9),
        other => panic!("without recentring: {other:?}"),
    }
    let c = select_grasps(&input, &search_only, &few(SealModel::default().recentre_steps)).unwrap();
    for c in &c {
        assert!((c.contact_world.x - 0.01).abs() < 0.005 && c.parts.support > 0.95, "{c:?}");
    }
    // Without recentring, the dense second round finds sealing spots.
    let mut dense = few(0);
    dense.search.fallback_samples = 512;
    let c = select_grasps(&input, &search_only, &dense).unwrap();
    assert!((c[0].contact_world.x - 0.01).abs() < 0.005 && c[0].parts.support > 0.95, "{:?}", c[0]);
}

#[test]
fn erosion_moves_contacts_inwards_but_the_seal_sees_the_whole_mask() {
    // The 12 × 8 cm top face eroded until only its middle ~2 cm strip is
    // left: contacts come from that strip, and the cup disc (3 cm) still
    // lies on the face.
    let obj = flat_box(0.0, 0.0, 0.3);
    let (u, container, rig) = setup(SceneKind::Tote, obj, Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.0, 0.3));
    let mask = mask_of(&u);
    let input = exact_input(&mask, &u, &rig, &container);
    let px_per_m = rig.units[0].color.fx() / 0.67;
    let erode_px = (0.03 * px_per_m).round() as usize;
    let settings = ObjectSettings { erode_px, ..Default::default() };
    let c = select_grasps(&input, &settings, &GraspParams::default()).unwrap();
    let l = c[0].contact_world;
    assert!(l.y.abs() < 0.011 && l.x.abs() < 0.031, "contact {l} outside the eroded mask");
    assert!(c[0].parts.support > 0.95, "support {}", c[0].parts.support);
    // Measuring the seal on the eroded mask too, nothing seals.
    let eroded_only =
        GraspParams { seal: SealModel { seal_on_full_mask: false, ..Default::default() }, ..Default::default() };
    assert!(matches!(select_grasps(&input, &settings, &eroded_only), Err(GraspError::NoSeal { .. })));
}
