//! Criterion benchmark of suction grasp selection for one object of a
//! rendered scene-sim shelf (640 × 480 colour camera, exact depth).
//!
//! `cargo bench -p grasp-select`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use grasp_select::{Container, GraspInput, GraspParams, ObjectSettings, select_grasps};
use rgbd_fusion::CameraIntrinsics;
use scene_sim::render::{Rig, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

fn benches(c: &mut Criterion) {
    let mut rig = Rig::dual_sr300(SensorParams::default());
    let fx = rig.units[0].color.fx() * 640.0 / rig.units[0].color.width() as f64;
    rig.units[0].color = CameraIntrinsics::new(fx, fx, 319.5, 239.5, 640, 480).expect("valid");
    let scene = Scene::generate(SceneKind::Shelf, 1000);
    let frame = render(&scene, &rig, &sample_view(&scene, 0), 0);
    let u = &frame.units[0];
    let container = Container {
        world_from_container: scene.container.world_from_container,
        size_m: scene.container.size_m,
        open_side: scene.container.open_side,
    };
    // The most visible object of the scene.
    let (object, _) = scene
        .objects
        .iter()
        .zip(&u.objects)
        .max_by(|a, b| a.1.visible_fraction.total_cmp(&b.1.visible_fraction))
        .expect("a scene has objects");
    let mask: Vec<f32> = u.instance.iter().map(|&i| (i == object.instance_id) as u8 as f32).collect();
    let input = GraspInput {
        mask: &mask,
        depth: &u.depth_exact_color,
        intrinsics: &rig.units[0].color,
        world_from_camera: u.world_from_color,
        container: &container,
    };
    let settings = ObjectSettings::apc2016(object.class_name);
    let params = GraspParams::default();
    c.bench_function("select_grasps_shelf_640x480", |b| {
        b.iter(|| black_box(select_grasps(black_box(&input), &settings, &params).ok()))
    });
}

criterion_group!(select, benches);
criterion_main!(select);
