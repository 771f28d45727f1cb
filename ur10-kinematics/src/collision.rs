//! Collision checking with parry3d: the robot's link shapes (from the URDF
//! `<collision>` elements) against a scene of boxes and triangle meshes, and
//! against themselves.
//!
//! parry3d ≥ 0.26 works in `f32` glam types; conversion happens only here
//! ([`to_parry_pose`]). Scene and robot poses in the public API are
//! `nalgebra::Isometry3<f64>` in `base_link`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;

use crate::error::{KinematicsError, Result, pose_is_finite};
use crate::robot::{Joints, Ur10Suction};

/// Converts an isometry to parry's pose type (f32; the quaternion
/// renormalised after rounding). The same rule as
/// `rgbd_fusion::transform::to_parry_pose`, which the perception crates use;
/// this crate keeps its own so the arm model needs no perception crate.
pub fn to_parry_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// A static obstacle.
#[derive(Clone)]
pub struct Obstacle {
    /// Name used in collision reports (e.g. `shelf/bin_floor_2`).
    pub name: String,
    shape: SharedShape,
    pose: Pose,
}

impl std::fmt::Debug for Obstacle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Obstacle").field("name", &self.name).finish_non_exhaustive()
    }
}

/// A set of static obstacles in `base_link`.
#[derive(Debug, Clone, Default)]
pub struct CollisionScene {
    obstacles: Vec<Obstacle>,
}

impl CollisionScene {
    /// An empty scene.
    pub fn new() -> Self {
        Self::default()
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Adds a box with the given half extents (m), centred at `base_from_box`.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidArgument`] for non-positive or NaN extents,
    /// [`KinematicsError::NonFinite`] for a NaN pose.
    pub fn add_box(&mut self, name: &str, base_from_box: &Isometry3<f64>, half_extents_m: Vector3<f64>) -> Result<()> {
        if !half_extents_m.iter().all(|h| h.is_finite() && *h > 0.0) {
            return Err(KinematicsError::InvalidArgument(format!("box {name:?} has half extents {half_extents_m:?}")));
        }
        check_pose(base_from_box, name)?;
        self.obstacles.push(Obstacle {
            name: name.to_owned(),
            shape: SharedShape::cuboid(half_extents_m.x as f32, half_extents_m.y as f32, half_extents_m.z as f32),
            pose: to_parry_pose(base_from_box),
        });
        Ok(())
    }

    /// Adds a triangle mesh (vertices in `base_link`, m).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidArgument`] for an empty or degenerate mesh
    /// or out-of-range indices, [`KinematicsError::NonFinite`] for NaN vertices.
    pub fn add_trimesh(&mut self, name: &str, vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Result<()> {
        if vertices.iter().any(|v| !v.coords.iter().all(|c| c.is_finite())) {
            return Err(KinematicsError::NonFinite(format!("vertices of mesh {name:?}")));
        }
        if triangles.iter().flatten().any(|&i| i as usize >= vertices.len()) {
            return Err(KinematicsError::InvalidArgument(format!("mesh {name:?} has an index out of range")));
        }
        let verts = vertices.iter().map(|v| Vector::new(v.x as f32, v.y as f32, v.z as f32)).collect();
        let shape = SharedShape::trimesh(verts, triangles.to_vec())
            .map_err(|e| KinematicsError::InvalidArgument(format!("mesh {name:?}: {e:?}")))?;
        self.obstacles.push(Obstacle { name: name.to_owned(), shape, pose: Pose::IDENTITY });
        Ok(())
    }

    /// Appends all obstacles of another scene.
    pub fn extend(&mut self, other: CollisionScene) {
        self.obstacles.extend(other.obstacles);
    }
}

fn check_pose(p: &Isometry3<f64>, what: &str) -> Result<()> {
    if pose_is_finite(p) { Ok(()) } else { Err(KinematicsError::NonFinite(format!("pose of {what}"))) }
}

/// One bin of a [`KivaShelf`].
#[derive(Debug, Clone, PartialEq)]
pub struct ShelfBin {
    /// APC bin letter, `A` (top left seen from the front) to `L`.
    pub name: char,
    /// Bin frame: origin at the centre of the bin opening's bottom edge, x
    /// into the bin, y to the left (seen from the robot), z up.
    pub base_from_bin: Isometry3<f64>,
    /// Inner size: depth (x), width (y), height (z), m.
    pub size_m: Vector3<f64>,
}

impl ShelfBin {
    /// Centre of the bin's inner volume in `base_link`.
    pub fn center(&self) -> Point3<f64> {
        self.base_from_bin * Point3::new(0.5 * self.size_m.x, 0.0, 0.5 * self.size_m.z)
    }

    /// True when `p` (base_link) lies inside the bin shrunk by `inset_m`.
    pub fn contains(&self, p: &Point3<f64>, inset_m: f64) -> bool {
        let l = self.base_from_bin.inverse() * p;
        l.x >= inset_m
            && l.x <= self.size_m.x - inset_m
            && l.y.abs() <= 0.5 * self.size_m.y - inset_m
            && l.z >= inset_m
            && l.z <= self.size_m.z - inset_m
    }
}

/// The Amazon Kiva pod shelf of APC 2016: 3 columns × 4 rows of bins.
///
/// Dimensions (approximate, from the APC 2016 shelf drawing): bin depth
/// 0.43 m; column widths 0.248 / 0.298 / 0.248 m; row heights (top to
/// bottom) 0.265 / 0.228 / 0.228 / 0.265 m; walls 0.012 m; a 0.02 m lip at
/// the front of every bin floor; a 0.8 m high base below the lowest bin.
#[derive(Debug, Clone)]
pub struct KivaShelf {
    /// Bins `A`–`L`, row by row from the top left.
    pub bins: Vec<ShelfBin>,
    /// The shelf's walls, floors and lips.
    pub scene: CollisionScene,
}

/// Column widths of the Kiva pod, left to right seen from the front, m.
pub const KIVA_COLUMN_WIDTHS_M: [f64; 3] = [0.248, 0.298, 0.248];
/// Row heights, top to bottom, m.
pub const KIVA_ROW_HEIGHTS_M: [f64; 4] = [0.265, 0.228, 0.228, 0.265];
/// Bin depth, m.
pub const KIVA_DEPTH_M: f64 = 0.43;
const WALL_M: f64 = 0.012;
const LIP_M: f64 = 0.02;

impl KivaShelf {
    /// Builds the shelf; `base_from_shelf` places its frame (origin at the
    /// front face, centred horizontally, at the floor of the lowest bin; x
    /// into the shelf, z up).
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] for a NaN pose.
    pub fn new(base_from_shelf: &Isometry3<f64>) -> Result<Self> {
        check_pose(base_from_shelf, "shelf")?;
        let mut scene = CollisionScene::new();
        let total_w: f64 = KIVA_COLUMN_WIDTHS_M.iter().sum::<f64>() + 4.0 * WALL_M;
        let total_h: f64 = KIVA_ROW_HEIGHTS_M.iter().sum::<f64>() + 4.0 * WALL_M;
        let d = KIVA_DEPTH_M;
        let mut add = |name: &str, c: Vector3<f64>, h: Vector3<f64>| {
            scene
                .add_box(&format!("shelf/{name}"), &(base_from_shelf * Translation3::from(c)), h)
                .expect("positive extents")
        };
        add(
            "back",
            Vector3::new(d + 0.5 * WALL_M, 0.0, 0.5 * total_h),
            Vector3::new(0.5 * WALL_M, 0.5 * total_w, 0.5 * total_h),
        );
        add("base", Vector3::new(0.5 * d, 0.0, -0.4 - WALL_M), Vector3::new(0.5 * d, 0.5 * total_w, 0.4));
        // Vertical walls: outer left/right and two separators.
        let mut y = 0.5 * total_w - 0.5 * WALL_M;
        for i in 0..4 {
            add(
                &format!("wall_{i}"),
                Vector3::new(0.5 * d, y, 0.5 * total_h),
                Vector3::new(0.5 * d, 0.5 * WALL_M, 0.5 * total_h),
            );
            if i < 3 {
                y -= KIVA_COLUMN_WIDTHS_M[i] + WALL_M;
            }
        }
        // Horizontal slabs from the bottom: floors of rows 4..1 and the top.
        let mut z = -0.5 * WALL_M;
        let mut floors = Vec::new();
        for i in 0..5 {
            add(
                &format!("slab_{i}"),
                Vector3::new(0.5 * d, 0.0, z),
                Vector3::new(0.5 * d, 0.5 * total_w, 0.5 * WALL_M),
            );
            if i < 4 {
                floors.push(z + 0.5 * WALL_M);
                add(
                    &format!("lip_{i}"),
                    Vector3::new(0.005, 0.0, z + 0.5 * WALL_M + 0.5 * LIP_M),
                    Vector3::new(0.005, 0.5 * total_w, 0.5 * LIP_M),
                );
                z += KIVA_ROW_HEIGHTS_M[3 - i] + WALL_M;
            }
        }
        let mut bins = Vec::new();
        for row in 0..4 {
            let floor = floors[3 - row];
            let mut y_left = 0.5 * total_w - WALL_M;
            for (col, w) in KIVA_COLUMN_WIDTHS_M.iter().enumerate() {
                let name = (b'A' + (row * 3 + col) as u8) as char;
                bins.push(ShelfBin {
                    name,
                    base_from_bin: base_from_shelf * Translation3::new(0.0, y_left - 0.5 * w, floor),
                    size_m: Vector3::new(d, *w, KIVA_ROW_HEIGHTS_M[row]),
                });
                y_left -= w + WALL_M;
            }
        }
        Ok(KivaShelf { bins, scene })
    }

    /// The shelf placed for the default robot set-up: front face 1.6 m in
    /// front of `base_link` (+x), lowest bin floor 0.12 m below it.
    pub fn default_placement() -> Isometry3<f64> {
        Isometry3::translation(1.6, 0.0, -0.12)
    }

    /// A bin by letter.
    pub fn bin(&self, name: char) -> Option<&ShelfBin> {
        self.bins.iter().find(|b| b.name == name.to_ascii_uppercase())
    }
}

/// A tote (open box) as five thin boxes: `base_from_tote` at the centre of
/// its floor, inner size `size_m` (x, y, z), walls `wall_m` thick.
///
/// # Errors
/// [`KinematicsError::InvalidArgument`] for non-positive sizes.
pub fn tote(base_from_tote: &Isometry3<f64>, size_m: Vector3<f64>, wall_m: f64) -> Result<CollisionScene> {
    if !(size_m.iter().all(|v| v.is_finite() && *v > 0.0) && wall_m.is_finite() && wall_m > 0.0) {
        return Err(KinematicsError::InvalidArgument(format!("tote size {size_m:?}, wall {wall_m}")));
    }
    let mut s = CollisionScene::new();
    let (hx, hy, hz, hw) = (0.5 * size_m.x, 0.5 * size_m.y, 0.5 * size_m.z, 0.5 * wall_m);
    let parts = [
        ("floor", Vector3::new(0.0, 0.0, -hw), Vector3::new(hx + wall_m, hy + wall_m, hw)),
        ("wall_x+", Vector3::new(hx + hw, 0.0, hz), Vector3::new(hw, hy + wall_m, hz)),
        ("wall_x-", Vector3::new(-hx - hw, 0.0, hz), Vector3::new(hw, hy + wall_m, hz)),
        ("wall_y+", Vector3::new(0.0, hy + hw, hz), Vector3::new(hx, hw, hz)),
        ("wall_y-", Vector3::new(0.0, -hy - hw, hz), Vector3::new(hx, hw, hz)),
    ];
    for (name, c, h) in parts {
        s.add_box(&format!("tote/{name}"), &(base_from_tote * Translation3::from(c)), h)?;
    }
    Ok(s)
}

struct LinkShape {
    /// Index into `SerialChain::link_poses` (`None` = the root link).
    pose_index: Option<usize>,
    link: String,
    link_from_shape: Isometry3<f64>,
    shape: SharedShape,
    /// Movable joints between the root and this link.
    depth: usize,
}

/// A collision found by [`RobotCollisionModel::check`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Collision {
    /// A robot link touches an obstacle.
    Environment {
        /// Robot link name.
        link: String,
        /// Obstacle name.
        obstacle: String,
    },
    /// Two non-adjacent robot links touch.
    SelfCollision {
        /// First link.
        link_a: String,
        /// Second link.
        link_b: String,
    },
}

/// The robot's collision shapes and the self-collision pairs to check.
pub struct RobotCollisionModel {
    shapes: Vec<LinkShape>,
    self_pairs: Vec<(usize, usize)>,
}

impl std::fmt::Debug for RobotCollisionModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotCollisionModel")
            .field("shapes", &self.shapes.len())
            .field("self_pairs", &self.self_pairs.len())
            .finish()
    }
}

impl RobotCollisionModel {
    /// Builds the model from the URDF `<collision>` elements of the robot's
    /// chain (cylinders, boxes, spheres, capsules; meshes are rejected),
    /// each grown by `padding_m`.
    ///
    /// Self-collision is checked between links separated by at least two
    /// movable joints (links on one rigid body or across a single joint
    /// always touch at their joint).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidArgument`] for mesh geometry or a negative
    /// padding.
    pub fn new(robot: &Ur10Suction, padding_m: f64) -> Result<Self> {
        if !(padding_m.is_finite() && padding_m >= 0.0) {
            return Err(KinematicsError::InvalidArgument(format!("padding {padding_m}")));
        }
        let pad = padding_m as f32;
        let chain = robot.chain();
        let mut link_depth = vec![(chain.root().to_owned(), None, 0usize)];
        let mut depth = 0;
        for (i, (name, joint_after)) in chain.link_names().zip(chain_movable_flags(robot)).enumerate() {
            depth += joint_after as usize;
            link_depth.push((name.to_owned(), Some(i), depth));
        }
        let mut shapes = Vec::new();
        for (name, pose_index, depth) in &link_depth {
            let Some(link) = robot.urdf().links.iter().find(|l| &l.name == name) else { continue };
            for c in &link.collision {
                let origin = crate::chain::urdf_origin(*c.origin.xyz, *c.origin.rpy);
                let (shape, fix) = match &c.geometry {
                    urdf_rs::Geometry::Box { size } => (
                        SharedShape::cuboid(
                            0.5 * size[0] as f32 + pad,
                            0.5 * size[1] as f32 + pad,
                            0.5 * size[2] as f32 + pad,
                        ),
                        Isometry3::identity(),
                    ),
                    urdf_rs::Geometry::Cylinder { radius, length } => (
                        // parry cylinders are along y, URDF cylinders along z.
                        SharedShape::cylinder(0.5 * *length as f32 + pad, *radius as f32 + pad),
                        Isometry3::from_parts(
                            Translation3::identity(),
                            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
                        ),
                    ),
                    urdf_rs::Geometry::Capsule { radius, length } => {
                        (SharedShape::capsule_z(0.5 * *length as f32, *radius as f32 + pad), Isometry3::identity())
                    }
                    urdf_rs::Geometry::Sphere { radius } => {
                        (SharedShape::ball(*radius as f32 + pad), Isometry3::identity())
                    }
                    other => {
                        return Err(KinematicsError::InvalidArgument(format!(
                            "link {name:?}: collision geometry {other:?} is not supported (use primitives)"
                        )));
                    }
                };
                shapes.push(LinkShape {
                    pose_index: *pose_index,
                    link: name.clone(),
                    link_from_shape: origin * fix,
                    shape,
                    depth: *depth,
                });
            }
        }
        let mut self_pairs = Vec::new();
        for a in 0..shapes.len() {
            for b in a + 1..shapes.len() {
                if shapes[a].depth.abs_diff(shapes[b].depth) >= 2 {
                    self_pairs.push((a, b));
                }
            }
        }
        Ok(RobotCollisionModel { shapes, self_pairs })
    }

    /// Number of link shapes.
    pub fn shape_count(&self) -> usize {
        self.shapes.len()
    }

    /// All collisions of configuration `q` with `scene` and with itself
    /// (empty = collision free).
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] for NaN joints.
    pub fn check(&self, robot: &Ur10Suction, q: &Joints, scene: &CollisionScene) -> Result<Vec<Collision>> {
        Ur10Suction::check_joints(q)?;
        let links = robot.chain().link_poses(q)?;
        let poses: Vec<Pose> = self
            .shapes
            .iter()
            .map(|s| {
                let base_from_link = s.pose_index.map_or_else(Isometry3::identity, |i| links[i]);
                to_parry_pose(&(base_from_link * s.link_from_shape))
            })
            .collect();
        let mut out = Vec::new();
        let hit = |p1: &Pose, s1: &SharedShape, p2: &Pose, s2: &SharedShape| {
            parry3d::query::intersection_test(p1, s1.as_ref(), p2, s2.as_ref()).map(|r| r.intersecting).unwrap_or(false)
        };
        for (s, p) in self.shapes.iter().zip(&poses) {
            for o in &scene.obstacles {
                if hit(p, &s.shape, &o.pose, &o.shape) {
                    out.push(Collision::Environment { link: s.link.clone(), obstacle: o.name.clone() });
                }
            }
        }
        for &(a, b) in &self.self_pairs {
            if hit(&poses[a], &self.shapes[a].shape, &poses[b], &self.shapes[b].shape) {
                out.push(Collision::SelfCollision {
                    link_a: self.shapes[a].link.clone(),
                    link_b: self.shapes[b].link.clone(),
                });
            }
        }
        out.dedup();
        Ok(out)
    }
}

/// For each element of the chain: whether its joint is movable.
fn chain_movable_flags(robot: &Ur10Suction) -> Vec<bool> {
    let chain = robot.chain();
    let names: Vec<&str> = chain.link_names().collect();
    names
        .iter()
        .map(|child| {
            robot
                .urdf()
                .joints
                .iter()
                .find(|j| j.child.link == *child)
                .is_some_and(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        })
        .collect()
}
