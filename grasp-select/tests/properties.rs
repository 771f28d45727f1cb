//! Property tests: grasp selection on random boxes, masks and missing depth
//! in a tote seen from above never panics and returns finite grasps on the
//! target, or a typed error.

use grasp_select::{Container, GraspCandidate, GraspInput, GraspParams, ObjectSettings, select_grasps};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rgbd_fusion::{CameraIntrinsics, DepthImage, OpenSide};

const W: u32 = 160;
const H: u32 = 120;

#[derive(Debug, Clone)]
struct Case {
    /// Object rectangle in pixels: x0, y0, x1, y1.
    rect: (u32, u32, u32, u32),
    height_m: f32,
    /// Mask value inside the rectangle, and a leak outside it.
    inside: f32,
    leak: f32,
    /// Every `holes`-th pixel has no depth (0 = none missing).
    holes: u32,
    noise_m: f32,
}

fn case() -> impl Strategy<Value = Case> {
    (0u32..W - 4, 0u32..H - 4, 2u32..80, 2u32..60, 0.005f32..0.25, 0.3f32..1.0, 0.0f32..0.3, 0u32..7, 0.0f32..0.004)
        .prop_map(|(x0, y0, w, h, height_m, inside, leak, holes, noise_m)| Case {
            rect: (x0, y0, (x0 + w).min(W), (y0 + h).min(H)),
            height_m,
            inside,
            leak,
            holes,
            noise_m,
        })
}

/// The camera, its pose and the grasps for `c`.
fn select(c: &Case, refine: bool) -> (CameraIntrinsics, Isometry3<f64>, grasp_select::Result<Vec<GraspCandidate>>) {
    let cam = CameraIntrinsics::new(140.0, 140.0, 79.5, 59.5, W, H).unwrap();
    // 1 m above the tote floor, looking straight down.
    let world_from_camera = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    let container = Container {
        world_from_container: Isometry3::identity(),
        // Wider than the view, so every object is inside it.
        size_m: Vector3::new(1.3, 1.0, 0.3),
        open_side: OpenSide::Top,
    };
    let (x0, y0, x1, y1) = c.rect;
    let on = |x: u32, y: u32| x >= x0 && x < x1 && y >= y0 && y < y1;
    let depth = DepthImage::from_fn(W, H, |x, y| {
        let i = x + W * y;
        if c.holes > 0 && i.is_multiple_of(c.holes + 3) {
            return 0.0;
        }
        let wobble = c.noise_m * (((i * 7919) % 13) as f32 / 6.0 - 1.0);
        if on(x, y) { 1.0 - c.height_m + wobble } else { 1.0 + wobble }
    });
    let mask: Vec<f32> = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| if on(x, y) { c.inside } else { c.leak })
        .collect();
    let input = GraspInput { mask: &mask, depth: &depth, intrinsics: &cam, world_from_camera, container: &container };
    let mut params = GraspParams::default();
    params.search.refine_on_plane = refine;
    (cam, world_from_camera, select_grasps(&input, &ObjectSettings::default(), &params))
}

#[test]
fn a_box_in_the_middle_gets_a_grasp_on_its_top() {
    let c = Case { rect: (60, 40, 100, 80), height_m: 0.1, inside: 1.0, leak: 0.0, holes: 0, noise_m: 0.0 };
    let (_, _, grasps) = select(&c, true);
    let best = &grasps.expect("a clear flat top")[0];
    assert!((best.contact_world.z - 0.1).abs() < 0.005, "{}", best.contact_world);
    assert!(best.contact_world.x.abs() < 0.1 && best.contact_world.y.abs() < 0.1, "{}", best.contact_world);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn grasps_are_finite_and_on_the_target(c in case(), refine in any::<bool>()) {
        let (x0, y0, x1, y1) = c.rect;
        let (cam, world_from_camera, grasps) = select(&c, refine);
        if let Ok(grasps) = grasps {
            for g in &grasps {
                let p = g.contact_world;
                prop_assert!(p.coords.iter().all(|v| v.is_finite()) && g.score.is_finite(), "{g:?}");
                prop_assert!((g.approach_world.norm() - 1.0).abs() < 1e-9);
                // Inside the tote, no higher than the box top.
                prop_assert!(p.x.abs() <= 0.66 && p.y.abs() <= 0.51 && p.z >= -0.02, "{p}");
                prop_assert!(p.z <= f64::from(c.height_m) + 0.03, "{p} above a {} m box", c.height_m);
                // Where the mask is clearly the box, the contact lies on it.
                if c.leak < 0.5 * c.inside {
                    let uv = cam.project(&(world_from_camera.inverse() * p)).expect("in front of the camera");
                    let near = |v: f64, lo: u32, hi: u32| v >= f64::from(lo) - 2.0 && v <= f64::from(hi) + 1.0;
                    prop_assert!(near(uv.x, x0, x1) && near(uv.y, y0, y1), "pixel {uv} outside {:?}", c.rect);
                }
            }
        }
    }
}
