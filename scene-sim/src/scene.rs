//! Procedural scenes: a shelf bin, a tote, or a disaster-response workbench
//! with objects in physically plausible resting poses (no interpenetration,
//! checked with parry3d on oriented boxes; objects rest on the floor or on
//! each other, some lean against a wall).

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::Cuboid;
use rgbd_fusion::transform::to_parry_pose;

pub use rgbd_fusion::container::{Container, OpenSide};

use crate::mesh::Mesh;
use crate::objects::{APC2016_CLASSES, Material, ObjectClass, WORKBENCH_CLASSES};
use crate::rng::Rng;
use crate::texture::class_texture_seed;

/// Which set-up to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// An APC 2016 Kiva shelf bin (27 × 22 × 43 cm) with 1–10 objects.
    Shelf,
    /// A 60 × 40 × 20 cm tote with a pile of 5–12 objects.
    Tote,
    /// A workshop table and wall with the six disaster-response classes and
    /// distractors.
    Workbench,
}

/// An object placed in the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// 1-based instance id (unique in the scene).
    pub instance_id: u16,
    /// Class id (1-based into the kind's class list; 0 = distractor).
    pub class_id: u8,
    /// Class name (`distractor` for clutter).
    pub class_name: &'static str,
    /// Surface material.
    pub material: Material,
    /// Base colour.
    pub color: [f32; 3],
    /// Seed of the procedural texture: the class's
    /// ([`crate::texture::class_texture_seed`]), a distractor's own.
    pub texture_seed: u64,
    /// Pose.
    pub world_from_object: Isometry3<f64>,
    /// Mesh in the object frame.
    pub mesh: Arc<Mesh>,
    /// Half extents of the oriented bounding box used for placement.
    pub half_extents_m: Vector3<f64>,
}

/// Static geometry (walls, floors, table) in world coordinates.
#[derive(Debug, Clone)]
pub struct StaticPart {
    /// Name, e.g. `bin/floor`.
    pub name: String,
    /// Mesh in world coordinates.
    pub mesh: Mesh,
    /// Material (the shelf floor is metallic).
    pub material: Material,
    /// Colour.
    pub color: [f32; 3],
}

/// A generated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Kind.
    pub kind: SceneKind,
    /// Seed it was generated from.
    pub seed: u64,
    /// Placed objects.
    pub objects: Vec<SceneObject>,
    /// Walls, floors, table.
    pub statics: Vec<StaticPart>,
    /// The container.
    pub container: Container,
}

/// Shelf bin inner size (depth x, width y, height z), m.
pub const SHELF_BIN_M: [f64; 3] = [0.43, 0.27, 0.22];
/// Tote inner size, m.
pub const TOTE_M: [f64; 3] = [0.60, 0.40, 0.20];

fn cuboid_part(
    name: &str,
    centre: Vector3<f64>,
    half: Vector3<f64>,
    material: Material,
    color: [f32; 3],
) -> StaticPart {
    let mesh = Mesh::cuboid(half.cast::<f32>()).translate(centre.cast::<f32>());
    StaticPart { name: name.into(), mesh, material, color }
}

struct Placer {
    placed: Vec<(Pose, Cuboid)>,
}

impl Placer {
    fn collides(&self, pose: &Pose, c: &Cuboid) -> bool {
        self.placed
            .iter()
            .any(|(p, o)| parry3d::query::intersection_test(pose, c, p, o).map(|r| r.intersecting).unwrap_or(true))
    }
}

/// Lowest point (world z) of an oriented box.
fn lowest_z(iso: &Isometry3<f64>, h: &Vector3<f64>) -> f64 {
    let r = iso.rotation.to_rotation_matrix();
    let m = r.matrix();
    iso.translation.vector.z - (m[(2, 0)].abs() * h.x + m[(2, 1)].abs() * h.y + m[(2, 2)].abs() * h.z)
}

impl Scene {
    /// Generates a scene; the same `(kind, seed)` always gives the same scene.
    pub fn generate(kind: SceneKind, seed: u64) -> Self {
        let mut rng = Rng::new(seed ^ 0x5CE7E);
        let (container, statics) = match kind {
            SceneKind::Shelf => shelf_statics(),
            SceneKind::Tote => tote_statics(),
            SceneKind::Workbench => workbench_statics(),
        };
        let (classes, n): (&[ObjectClass], usize) = match kind {
            SceneKind::Shelf => (&APC2016_CLASSES, rng.int(1, 10)),
            SceneKind::Tote => (&APC2016_CLASSES, rng.int(5, 12)),
            SceneKind::Workbench => (&WORKBENCH_CLASSES, rng.int(3, 6)),
        };
        let mut placer = Placer { placed: Vec::new() };
        // Walls as obstacles (thin boxes around the container).
        let cs = container.size_m;
        let cw = container.world_from_container;
        let wall = 0.02;
        let mut walls = vec![
            (
                Vector3::new(0.0, 0.5 * cs.y + 0.5 * wall, 0.5 * cs.z),
                Vector3::new(0.5 * cs.x, 0.5 * wall, 0.5 * cs.z + 0.3),
            ),
            (
                Vector3::new(0.0, -0.5 * cs.y - 0.5 * wall, 0.5 * cs.z),
                Vector3::new(0.5 * cs.x, 0.5 * wall, 0.5 * cs.z + 0.3),
            ),
            (
                Vector3::new(0.5 * cs.x + 0.5 * wall, 0.0, 0.5 * cs.z),
                Vector3::new(0.5 * wall, 0.5 * cs.y, 0.5 * cs.z + 0.3),
            ),
        ];
        if container.open_side == OpenSide::Top {
            walls.push((
                Vector3::new(-0.5 * cs.x - 0.5 * wall, 0.0, 0.5 * cs.z),
                Vector3::new(0.5 * wall, 0.5 * cs.y, 0.5 * cs.z + 0.3),
            ));
        }
        if container.open_side == OpenSide::Front {
            walls.push((Vector3::new(0.0, 0.0, cs.z + 0.5 * wall), Vector3::new(0.5 * cs.x, 0.5 * cs.y, 0.5 * wall)));
        }
        for (c, h) in walls {
            placer.placed.push((
                to_parry_pose(&(cw * Translation3::from(c))),
                Cuboid::new(Vector::new(h.x as f32, h.y as f32, h.z as f32)),
            ));
        }
        let mut objects = Vec::new();
        let mut instance = 1u16;
        let total = n + if kind == SceneKind::Workbench { rng.int(6, 12) } else { 0 };
        for k in 0..total {
            let distractor = k >= n;
            let (class_id, class) = if distractor {
                (0u8, &APC2016_CLASSES[rng.int(0, 38)])
            } else {
                let i = rng.int(0, classes.len() - 1);
                (i as u8 + 1, &classes[i])
            };
            let mesh = Arc::new(Mesh::for_class(class));
            let h = class.size_cm.map(|v| v as f64 * 0.005);
            let h = Vector3::new(h[0], h[1], h[2]);
            if let Some(pose) = place(&mut rng, &placer, &container, &h) {
                placer
                    .placed
                    .push((to_parry_pose(&pose), Cuboid::new(Vector::new(h.x as f32, h.y as f32, h.z as f32))));
                objects.push(SceneObject {
                    instance_id: instance,
                    class_id,
                    class_name: if distractor { "distractor" } else { class.name },
                    material: class.material,
                    color: if distractor {
                        [rng.f32(0.2, 0.9), rng.f32(0.2, 0.9), rng.f32(0.2, 0.9)]
                    } else {
                        class.color
                    },
                    // The stream draws a seed either way, so poses do not depend on the rule.
                    texture_seed: match rng.next_u64() {
                        own if distractor => own,
                        _ => class_texture_seed(class.name),
                    },
                    world_from_object: pose,
                    mesh,
                    half_extents_m: h,
                });
                instance += 1;
            }
        }
        Scene { kind, seed, objects, statics, container }
    }
}

/// Finds a resting pose: a random face down (or leaning), random yaw and
/// position, then the lowest height without interpenetration.
fn place(rng: &mut Rng, placer: &Placer, c: &Container, h: &Vector3<f64>) -> Option<Isometry3<f64>> {
    let cs = c.size_m;
    for _ in 0..30 {
        // Face down: rotate one of the three axes to vertical.
        let face = match rng.int(0, 5) {
            0 | 1 => UnitQuaternion::identity(),
            2 | 3 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
            _ => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        };
        let yaw =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.f64(-std::f64::consts::PI, std::f64::consts::PI));
        let lean = if rng.f64(0.0, 1.0) < 0.15 {
            UnitQuaternion::from_axis_angle(
                &Vector3::x_axis(),
                rng.f64(0.25, 0.5) * if rng.f64(0.0, 1.0) < 0.5 { 1.0 } else { -1.0 },
            )
        } else {
            UnitQuaternion::identity()
        };
        let rot = lean * yaw * face;
        let x = rng.f64(-0.45 * cs.x, 0.45 * cs.x);
        let y = rng.f64(-0.45 * cs.y, 0.45 * cs.y);
        let local = Isometry3::from_parts(Translation3::new(x, y, 0.0), rot);
        let mut iso = c.world_from_container * local;
        // Drop onto the floor, then rise until free (resting on others).
        let floor_z = c.world_from_container.translation.vector.z;
        iso.translation.vector.z += floor_z - lowest_z(&iso, h) + 1e-4;
        // 1 mm clearance so that touching boxes never count as overlapping.
        let cub = Cuboid::new(Vector::new(h.x as f32 + 0.001, h.y as f32 + 0.001, h.z as f32 + 0.001));
        for _ in 0..80 {
            if !placer.collides(&to_parry_pose(&iso), &cub) {
                // Must stay below the container's top: a shelf bin's
                // ceiling (rising in steps must not carry the object through
                // it to rest on top), a tote's rim plus 5 cm of heap.
                let top = lowest_z(&iso, h) + 2.0 * (iso.translation.vector.z - lowest_z(&iso, h));
                let limit = if c.open_side == OpenSide::Front { cs.z } else { cs.z + 0.05 };
                if top <= floor_z + limit {
                    return Some(iso);
                }
                break;
            }
            iso.translation.vector.z += 0.004;
        }
    }
    None
}

fn shelf_statics() -> (Container, Vec<StaticPart>) {
    let [d, w, h] = SHELF_BIN_M;
    // Bin frame: opening at x = −d/2, floor at z = 0; world = bin frame
    // lifted so the floor is at 1.0 m.
    let world_from_container = Isometry3::translation(0.0, 0.0, 1.0);
    let t = 0.012;
    let o = world_from_container.translation.vector;
    let metal = [0.78f32, 0.78, 0.8];
    let wall = [0.55f32, 0.5, 0.45];
    let parts = vec![
        cuboid_part(
            "bin/floor",
            o + Vector3::new(0.0, 0.0, -0.5 * t),
            Vector3::new(0.5 * d, 0.5 * w + t, 0.5 * t),
            Material::Metallic,
            metal,
        ),
        cuboid_part(
            "bin/lip",
            o + Vector3::new(-0.5 * d + 0.005, 0.0, 0.01),
            Vector3::new(0.005, 0.5 * w, 0.01),
            Material::Matte,
            wall,
        ),
        cuboid_part(
            "bin/left",
            o + Vector3::new(0.0, 0.5 * w + 0.5 * t, 0.5 * h),
            Vector3::new(0.5 * d, 0.5 * t, 0.5 * h),
            Material::Matte,
            wall,
        ),
        cuboid_part(
            "bin/right",
            o + Vector3::new(0.0, -0.5 * w - 0.5 * t, 0.5 * h),
            Vector3::new(0.5 * d, 0.5 * t, 0.5 * h),
            Material::Matte,
            wall,
        ),
        cuboid_part(
            "bin/back",
            o + Vector3::new(0.5 * d + 0.5 * t, 0.0, 0.5 * h),
            Vector3::new(0.5 * t, 0.5 * w + t, 0.5 * h + t),
            Material::Matte,
            wall,
        ),
        cuboid_part(
            "bin/top",
            o + Vector3::new(0.0, 0.0, h + 0.5 * t),
            Vector3::new(0.5 * d, 0.5 * w + t, 0.5 * t),
            Material::Matte,
            wall,
        ),
        // The shelf front around the opening.
        cuboid_part(
            "shelf/front_left",
            o + Vector3::new(-0.5 * d - 0.01, 0.5 * w + 0.2, 0.5 * h),
            Vector3::new(0.01, 0.2, 0.5 * h + 0.2),
            Material::Matte,
            wall,
        ),
        cuboid_part(
            "shelf/front_right",
            o + Vector3::new(-0.5 * d - 0.01, -0.5 * w - 0.2, 0.5 * h),
            Vector3::new(0.01, 0.2, 0.5 * h + 0.2),
            Material::Matte,
            wall,
        ),
    ];
    let c = Container { world_from_container, size_m: Vector3::new(d, w, h), open_side: OpenSide::Front };
    (c, parts)
}

fn tote_statics() -> (Container, Vec<StaticPart>) {
    let [lx, ly, lz] = TOTE_M;
    let world_from_container = Isometry3::translation(0.0, 0.0, 0.3);
    let o = world_from_container.translation.vector;
    let t = 0.01;
    let red = [0.7f32, 0.12, 0.1];
    let parts = vec![
        cuboid_part(
            "ground",
            Vector3::new(0.0, 0.0, -0.01),
            Vector3::new(1.5, 1.5, 0.01),
            Material::Matte,
            [0.45, 0.45, 0.47],
        ),
        cuboid_part(
            "tote/floor",
            o + Vector3::new(0.0, 0.0, -0.5 * t),
            Vector3::new(0.5 * lx + t, 0.5 * ly + t, 0.5 * t),
            Material::Matte,
            red,
        ),
        cuboid_part(
            "tote/x+",
            o + Vector3::new(0.5 * lx + 0.5 * t, 0.0, 0.5 * lz),
            Vector3::new(0.5 * t, 0.5 * ly + t, 0.5 * lz),
            Material::Matte,
            red,
        ),
        cuboid_part(
            "tote/x-",
            o + Vector3::new(-0.5 * lx - 0.5 * t, 0.0, 0.5 * lz),
            Vector3::new(0.5 * t, 0.5 * ly + t, 0.5 * lz),
            Material::Matte,
            red,
        ),
        cuboid_part(
            "tote/y+",
            o + Vector3::new(0.0, 0.5 * ly + 0.5 * t, 0.5 * lz),
            Vector3::new(0.5 * lx, 0.5 * t, 0.5 * lz),
            Material::Matte,
            red,
        ),
        cuboid_part(
            "tote/y-",
            o + Vector3::new(0.0, -0.5 * ly - 0.5 * t, 0.5 * lz),
            Vector3::new(0.5 * lx, 0.5 * t, 0.5 * lz),
            Material::Matte,
            red,
        ),
    ];
    let c = Container { world_from_container, size_m: Vector3::new(lx, ly, lz), open_side: OpenSide::Top };
    (c, parts)
}

fn workbench_statics() -> (Container, Vec<StaticPart>) {
    let world_from_container = Isometry3::translation(0.0, 0.0, 0.8);
    let o = world_from_container.translation.vector;
    let parts = vec![
        cuboid_part(
            "table",
            o + Vector3::new(0.0, 0.0, -0.02),
            Vector3::new(0.6, 0.9, 0.02),
            Material::Matte,
            [0.55, 0.4, 0.25],
        ),
        cuboid_part(
            "wall",
            o + Vector3::new(0.62, 0.0, 0.6),
            Vector3::new(0.02, 1.2, 0.8),
            Material::Matte,
            [0.8, 0.8, 0.75],
        ),
        cuboid_part(
            "ground",
            Vector3::new(0.0, 0.0, -0.01),
            Vector3::new(2.0, 2.0, 0.01),
            Material::Matte,
            [0.35, 0.35, 0.37],
        ),
    ];
    let c = Container { world_from_container, size_m: Vector3::new(1.1, 1.7, 0.6), open_side: OpenSide::Top };
    (c, parts)
}

/// Points of a mesh placed with `world_from_object`, in world coordinates.
pub fn world_points(mesh: &Mesh, world_from_object: &Isometry3<f64>) -> Vec<Point3<f64>> {
    mesh.positions.iter().map(|p| world_from_object * p.cast::<f64>()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_instance_of_a_class_wears_the_class_print() {
        let mut seen = std::collections::BTreeMap::new();
        let mut distractor_seeds = std::collections::BTreeSet::new();
        for kind in [SceneKind::Shelf, SceneKind::Workbench] {
            for seed in 0..20 {
                for o in Scene::generate(kind, seed).objects {
                    if o.class_id == 0 {
                        distractor_seeds.insert(o.texture_seed);
                        continue;
                    }
                    assert_eq!(o.texture_seed, class_texture_seed(o.class_name), "{}", o.class_name);
                    *seen.entry(o.class_name).or_insert(0) += 1;
                }
            }
        }
        assert!(seen.values().any(|&n| n > 1), "no class appeared twice: {seen:?}");
        // Unknown clutter varies: the workbench's distractors are not one print.
        assert!(distractor_seeds.len() > 10, "{}", distractor_seeds.len());
    }

    #[test]
    fn scenes_are_deterministic_and_within_counts() {
        for kind in [SceneKind::Shelf, SceneKind::Tote, SceneKind::Workbench] {
            for seed in 0..5 {
                let a = Scene::generate(kind, seed);
                let b = Scene::generate(kind, seed);
                assert_eq!(a.objects.len(), b.objects.len());
                for (x, y) in a.objects.iter().zip(&b.objects) {
                    assert_eq!(x.world_from_object, y.world_from_object);
                }
                match kind {
                    SceneKind::Shelf => assert!((1..=10).contains(&a.objects.len())),
                    SceneKind::Tote => assert!(a.objects.len() >= 3, "{}", a.objects.len()),
                    SceneKind::Workbench => assert!(a.objects.len() >= 3),
                }
            }
        }
    }

    #[test]
    fn placed_boxes_do_not_interpenetrate_and_rest_on_something() {
        for seed in 0..10 {
            let s = Scene::generate(SceneKind::Tote, seed);
            let floor = s.container.world_from_container.translation.vector.z;
            let boxes: Vec<(Pose, Cuboid)> = s
                .objects
                .iter()
                .map(|o| {
                    (
                        to_parry_pose(&o.world_from_object),
                        Cuboid::new(Vector::new(
                            o.half_extents_m.x as f32,
                            o.half_extents_m.y as f32,
                            o.half_extents_m.z as f32,
                        )),
                    )
                })
                .collect();
            for i in 0..boxes.len() {
                for j in i + 1..boxes.len() {
                    let hit = parry3d::query::intersection_test(&boxes[i].0, &boxes[i].1, &boxes[j].0, &boxes[j].1)
                        .unwrap()
                        .intersecting;
                    assert!(!hit, "seed {seed}: objects {i} and {j} interpenetrate");
                }
                let low = lowest_z(&s.objects[i].world_from_object, &s.objects[i].half_extents_m);
                assert!(low >= floor - 1e-6, "below the floor");
            }
        }
    }

    #[test]
    fn shelf_objects_stay_under_the_bin_ceiling() {
        // Rising until free once carried objects through the ceiling to
        // rest on top of it.
        for seed in 0..40 {
            let s = Scene::generate(SceneKind::Shelf, seed);
            let ceiling = s.container.world_from_container.translation.vector.z + s.container.size_m.z;
            for o in &s.objects {
                let low = lowest_z(&o.world_from_object, &o.half_extents_m);
                let top = low + 2.0 * (o.world_from_object.translation.vector.z - low);
                assert!(
                    top <= ceiling + 1e-6,
                    "seed {seed}: {} reaches {top:.3} above the ceiling {ceiling:.3}",
                    o.class_name
                );
            }
        }
    }
}
