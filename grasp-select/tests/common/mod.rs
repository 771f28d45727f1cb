//! Helpers shared by the integration tests: one object rendered alone in a
//! shelf bin or tote with known geometry.

#![allow(dead_code)]

use std::sync::Arc;

use grasp_select::{Container, GraspInput, OpenSide};
use nalgebra::{Isometry3, Point3, Vector3};
use scene_sim::mesh::Mesh;
use scene_sim::objects::Material;
use scene_sim::render::{Rig, UnitFrame, look_at, render};
use scene_sim::scene::{Scene, SceneKind, SceneObject};
use scene_sim::sensor::SensorParams;

/// A test object (instance 1) with the given mesh, pose and half extents.
pub fn object(mesh: Mesh, pose: Isometry3<f64>, half: Vector3<f64>) -> SceneObject {
    SceneObject {
        instance_id: 1,
        class_id: 1,
        class_name: "test",
        material: Material::Matte,
        color: [0.6, 0.5, 0.4],
        texture_seed: 3,
        world_from_object: pose,
        mesh: Arc::new(mesh),
        half_extents_m: half,
    }
}

/// Renders `obj` alone in a container of `kind`, camera at `eye` looking at
/// `target`, with the ideal sensor.
pub fn setup(kind: SceneKind, obj: SceneObject, eye: Point3<f64>, target: Point3<f64>) -> (UnitFrame, Container, Rig) {
    setup_with(kind, obj, eye, target, SensorParams::ideal(), 0)
}

/// [`setup`] with the given sensor model and noise seed.
pub fn setup_with(
    kind: SceneKind,
    obj: SceneObject,
    eye: Point3<f64>,
    target: Point3<f64>,
    sensor: SensorParams,
    noise_seed: u64,
) -> (UnitFrame, Container, Rig) {
    let mut scene = Scene::generate(kind, 1);
    scene.objects = vec![obj];
    let rig = Rig::dual_sr300(sensor);
    let up = if kind == SceneKind::Tote { Vector3::y() } else { Vector3::z() };
    let frame = render(&scene, &rig, &look_at(eye, target, up), noise_seed);
    let container = Container {
        world_from_container: scene.container.world_from_container,
        size_m: scene.container.size_m,
        open_side: if kind == SceneKind::Shelf { OpenSide::Front } else { OpenSide::Top },
    };
    (frame.units.into_iter().next().unwrap(), container, rig)
}

/// A 12 × 8 × 3 cm box lying flat with its bottom at `floor_z`.
pub fn flat_box(x: f64, y: f64, floor_z: f64) -> SceneObject {
    let half = Vector3::new(0.06, 0.04, 0.015);
    object(Mesh::cuboid(half.cast()), Isometry3::translation(x, y, floor_z + half.z), half)
}

/// The selection input for the upper unit's exact depth.
pub fn exact_input<'a>(mask: &'a [f32], u: &'a UnitFrame, rig: &'a Rig, container: &'a Container) -> GraspInput<'a> {
    GraspInput {
        mask,
        depth: &u.depth_exact_color,
        intrinsics: &rig.units[0].color,
        world_from_camera: u.world_from_color,
        container,
    }
}

pub fn mask_of(u: &UnitFrame) -> Vec<f32> {
    u.instance.iter().map(|&i| (i == 1) as u8 as f32).collect()
}
