//! Ground-truth consistency and sensor-model behaviour.

use std::sync::Arc;

use nalgebra::{Isometry3, Point2, Point3, Vector3};
use scene_sim::mesh::Mesh;
use scene_sim::objects::Material;
use scene_sim::render::{Rig, look_at, render, sample_view};
use scene_sim::scene::{Scene, SceneKind, SceneObject};
use scene_sim::sensor::SensorParams;

#[test]
fn exact_depth_back_projects_onto_the_meshes() {
    let rig = Rig::dual_sr300(SensorParams::ideal());
    for (kind, seed) in [(SceneKind::Shelf, 3), (SceneKind::Tote, 4)] {
        let scene = Scene::generate(kind, seed);
        let frame = render(&scene, &rig, &sample_view(&scene, seed), 0);
        let u = &frame.units[0];
        let cam = rig.units[0].color;
        let mut checked = 0;
        for (i, &id) in u.instance.iter().enumerate().step_by(97) {
            if id == 0 {
                continue;
            }
            let (x, y) = ((i % cam.width() as usize) as u32, (i / cam.width() as usize) as u32);
            let z = u.depth_exact_color.get(x, y).expect("objects have depth");
            let p = u.world_from_color * cam.back_project(Point2::new(x as f64, y as f64), z as f64);
            let o = scene.objects.iter().find(|o| o.instance_id == id).unwrap();
            let d = o.mesh.distance_to(&o.world_from_object, p);
            assert!(d <= 1e-3, "{kind:?}: pixel ({x},{y}) is {d} m from instance {id}");
            checked += 1;
        }
        assert!(checked > 50, "{checked}");
    }
}

#[test]
fn instance_masks_agree_with_visible_boxes() {
    let scene = Scene::generate(SceneKind::Tote, 8);
    let rig = Rig::dual_sr300(SensorParams::ideal());
    let frame = render(&scene, &rig, &sample_view(&scene, 1), 0);
    for u in &frame.units {
        let w = u.color.width() as usize;
        for t in &u.objects {
            let pixels: Vec<(u32, u32)> = u
                .instance
                .iter()
                .enumerate()
                .filter(|(_, i)| **i == t.instance_id)
                .map(|(i, _)| ((i % w) as u32, (i / w) as u32))
                .collect();
            assert_eq!(pixels.len(), t.visible_pixels);
            match t.visible_box {
                None => assert!(pixels.is_empty()),
                Some([x0, y0, x1, y1]) => {
                    assert!(pixels.iter().all(|&(x, y)| x >= x0 && x <= x1 && y >= y0 && y <= y1));
                    // Tight: each edge of the box touches the mask.
                    assert!(pixels.iter().any(|p| p.0 == x0) && pixels.iter().any(|p| p.0 == x1));
                    assert!(pixels.iter().any(|p| p.1 == y0) && pixels.iter().any(|p| p.1 == y1));
                    assert!(t.visible_fraction > 0.0 && t.visible_fraction <= 1.0);
                }
            }
        }
    }
}

fn box_object(id: u16, material: Material, centre: Point3<f64>, half: Vector3<f64>) -> SceneObject {
    SceneObject {
        instance_id: id,
        class_id: id as u8,
        class_name: "test",
        material,
        color: [0.5, 0.5, 0.5],
        texture_seed: 1,
        world_from_object: Isometry3::translation(centre.x, centre.y, centre.z),
        mesh: Arc::new(Mesh::cuboid(half.cast::<f32>())),
        half_extents_m: half,
    }
}

#[test]
fn fully_hidden_object_has_visible_fraction_zero() {
    let mut scene = Scene::generate(SceneKind::Tote, 1);
    scene.objects.clear();
    // Camera at the origin looking along +x; a big box in front of a small one.
    scene.objects.push(box_object(1, Material::Matte, Point3::new(0.6, 0.0, 0.0), Vector3::new(0.05, 0.2, 0.2)));
    scene.objects.push(box_object(2, Material::Matte, Point3::new(0.9, 0.0, 0.0), Vector3::new(0.03, 0.03, 0.03)));
    scene.statics.clear();
    let rig = Rig::dual_sr300(SensorParams::ideal());
    let view = look_at(Point3::origin(), Point3::new(1.0, 0.0, 0.0), Vector3::z());
    let frame = render(&scene, &rig, &view, 0);
    let t = &frame.units[0].objects;
    assert!(t[0].visible_fraction > 0.99, "{:?}", t[0]);
    assert_eq!((t[1].visible_fraction, t[1].visible_box, t[1].visible_pixels), (0.0, None, 0));
    // Move the small box beside the big one: now visible.
    scene.objects[1].world_from_object = Isometry3::translation(0.9, 0.55, 0.0);
    let t = render(&scene, &rig, &view, 0).units[0].objects.clone();
    assert!(t[1].visible_fraction > 0.99, "{:?}", t[1]);
}

#[test]
fn black_objects_leave_holes_in_sr300_depth() {
    let rig = Rig::dual_sr300(SensorParams::default());
    let view = look_at(Point3::origin(), Point3::new(1.0, 0.0, 0.0), Vector3::z());
    // Fraction of the front face (0.55 m from the camera) without depth.
    let hole_fraction = |material: Material| {
        let mut scene = Scene::generate(SceneKind::Tote, 1);
        scene.objects.clear();
        scene.statics.clear();
        scene.objects.push(box_object(1, material, Point3::new(0.6, 0.0, 0.0), Vector3::new(0.05, 0.08, 0.08)));
        let u = &render(&scene, &rig, &view, 5).units[0];
        let (mut n, mut holes) = (0usize, 0usize);
        // The front face is the nearest surface.
        let front = u.depth_exact.as_slice().iter().copied().filter(|&z| z > 0.0).fold(f32::INFINITY, f32::min);
        for (&e, &s) in u.depth_exact.as_slice().iter().zip(u.depth_sensor.as_slice()) {
            if e > 0.0 && e - front < 0.003 {
                n += 1;
                holes += (s == 0.0) as usize;
            }
        }
        assert!(n > 5000, "{n}");
        holes as f64 / n as f64
    };
    let black = hole_fraction(Material::Black);
    let matte = hole_fraction(Material::Matte);
    assert!(black > 0.8, "black {black}");
    assert!(matte < 0.01, "matte {matte}");
}

#[test]
fn wall_artifact_is_on_the_left_of_each_units_own_image() {
    // A corridor of two walls seen at a steep angle on both image sides.
    let mut scene = Scene::generate(SceneKind::Tote, 1);
    scene.objects.clear();
    scene.statics.clear();
    scene.objects.push(box_object(1, Material::Matte, Point3::new(0.8, 0.25, 0.0), Vector3::new(0.6, 0.01, 0.4)));
    scene.objects.push(box_object(2, Material::Matte, Point3::new(0.8, -0.25, 0.0), Vector3::new(0.6, 0.01, 0.4)));
    let mut sensor = SensorParams::default();
    sensor.sr300.noise_base_m = 0.0;
    sensor.sr300.noise_quadratic_per_m = 0.0;
    let rig = Rig::dual_sr300(sensor);
    let view = look_at(Point3::origin(), Point3::new(1.0, 0.0, 0.0), Vector3::z());
    let frame = render(&scene, &rig, &view, 3);
    for (k, u) in frame.units.iter().enumerate() {
        let (mut left, mut right) = ((0.0, 0usize), (0.0, 0usize));
        for (i, (&e, &s)) in u.depth_exact.as_slice().iter().zip(u.depth_sensor.as_slice()).enumerate() {
            if e <= 0.0 || s <= 0.0 {
                continue;
            }
            let acc = if i % 640 < 160 {
                &mut left
            } else if i % 640 >= 480 {
                &mut right
            } else {
                continue;
            };
            acc.0 += (s - e).abs() as f64;
            acc.1 += 1;
        }
        let (l, r) = (left.0 / left.1.max(1) as f64, right.0 / right.1.max(1) as f64);
        assert!(left.1 > 500 && right.1 > 500, "unit {k}: {left:?} {right:?}");
        assert!(l > 0.005 && r < 1e-4, "unit {k}: left {l} right {r}");
        // The wall each unit corrupts: unit 0 sees the +y wall on its left,
        // the rotated unit 1 the −y wall.
        let wall_id = u.instance[u.instance.len() / 2 - u.color.width() as usize / 2 + 50];
        let _ = wall_id;
    }
}

#[test]
fn kinect_has_no_depth_in_the_colour_margins() {
    let scene = Scene::generate(SceneKind::Workbench, 2);
    let rig = Rig::kinect_v2(SensorParams::default());
    let frame = render(&scene, &rig, &sample_view(&scene, 2), 9);
    let u = &frame.units[0];
    let spec = &rig.units[0];
    let reg = rgbd_fusion::reproject_depth(
        &u.depth_sensor,
        &spec.depth,
        &spec.color,
        &spec.color_from_depth,
        &rgbd_fusion::ReprojectOptions::default(),
    )
    .unwrap();
    let (w, h) = (reg.width(), reg.height());
    let margin = (0..h).all(|y| (0..120).all(|x| reg.get(x, y).is_none() && reg.get(w - 1 - x, y).is_none()));
    let cols: Vec<u32> = (0..w).filter(|&x| (0..h).any(|y| reg.get(x, y).is_some())).collect();
    assert!(margin, "depth found in the outer 120 columns: first {:?} last {:?}", cols.first(), cols.last());
    // The centre has depth: a sparse grid, since 512 × 424 depth pixels
    // spread over 1920 × 1080 colour pixels (the paper fills it with TGV).
    let centre = (h / 4..3 * h / 4)
        .flat_map(|y| (w / 4..3 * w / 4).map(move |x| (x, y)))
        .filter(|&(x, y)| reg.get(x, y).is_some())
        .count();
    assert!(centre as f64 > 0.1 * (w as f64 / 2.0) * (h as f64 / 2.0), "{centre}");
}

#[test]
fn ideal_depth_registered_into_colour_matches_exact_colour_depth() {
    // Guards the depth-camera pose: reprojecting the depth camera's exact
    // depth with color_from_depth must land on the colour camera's depth.
    let scene = Scene::generate(SceneKind::Shelf, 6);
    let rig = Rig::dual_sr300(SensorParams::ideal());
    let frame = render(&scene, &rig, &sample_view(&scene, 6), 0);
    for (u, spec) in frame.units.iter().zip(&rig.units) {
        let reg = rgbd_fusion::reproject_depth(
            &u.depth_sensor,
            &spec.depth,
            &spec.color,
            &spec.color_from_depth,
            &rgbd_fusion::ReprojectOptions::splat_only(),
        )
        .unwrap();
        let mut acc = rgbd_fusion::metrics::DepthErrorAccumulator::default();
        acc.add(&reg, &u.depth_exact_color).unwrap();
        let s = acc.finish();
        assert!(s.median_abs_m < 5e-4 && s.compared > 100_000, "{}: {s:?}", u.name);
    }
}
