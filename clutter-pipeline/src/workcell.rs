//! The robot's workcell: the UR10 with the linear + rotary suction finger
//! in front of the Kiva shelf at [`KivaShelf::default_placement`], a
//! recording's (or a simulated scene's) container placed in it, and
//! reaching a grasp: IK for the grasp pose and a collision-checked
//! keyframe motion from outside the container to the grasp and back.
//!
//! A shelf bin is placed onto the Kiva bin of its letter (`E`, the centre
//! bin, when none is named) through its bin frame (centre of the opening's
//! bottom edge, x into the bin, z up); a tote's floor centre at
//! [`BASE_FROM_TOTE`].

use anyhow::{Context as _, bail};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use ur10_kinematics::collision::{CollisionScene, KivaShelf, RobotCollisionModel, tote};
use ur10_kinematics::motion::{Keyframe, Motion, check_trajectory, plan_motion};
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::{Joints, Ur10Suction};

use rgbd_fusion::{CameraIntrinsics, DepthImage};

/// Where a tote's floor centre sits in the robot base frame (m): in front
/// of the robot, below its base.
pub const BASE_FROM_TOTE: [f64; 3] = [0.85, 0.0, -0.45];
/// Largest correction of a recorded container floor, m.
pub const MAX_FLOOR_SHIFT_M: f64 = 0.05;
/// Index of the rotary fingertip joint.
const FINGERTIP: usize = 7;
/// How far beyond the container's opening the motion starts and ends, m.
const CLEAR_OF_OPENING_M: f64 = 0.08;
/// Pre-grasp distance back along the approach, m.
pub const PRE_GRASP_M: f64 = 0.04;
/// Reachable candidates tried for a collision-free motion.
const MOTION_TRIES: usize = 5;

/// A container as grasp selection and the robot see it.
#[derive(Debug, Clone)]
pub struct Workcell {
    /// For grasp selection (the recording's world frame).
    pub container: grasp_select::Container,
    /// The robot's obstacles (base frame).
    pub obstacles: CollisionScene,
    /// The recording's world in the robot base frame.
    pub base_from_world: Isometry3<f64>,
    /// How far the recorded container floor was lowered under the objects, m.
    pub floor_shift_m: f64,
}

impl Workcell {
    /// A shelf bin whose bin frame is at `world_from_bin`, placed onto Kiva
    /// bin `letter`; `size_m` (depth, width, height) defaults to that bin's.
    ///
    /// # Errors
    /// A letter outside A–L, a non-positive size.
    pub fn shelf(world_from_bin: Isometry3<f64>, letter: char, size_m: Option<Vector3<f64>>) -> anyhow::Result<Self> {
        let shelf = KivaShelf::new(&KivaShelf::default_placement())?;
        let bin = shelf.bin(letter).with_context(|| format!("no Kiva shelf bin {letter:?} (A–L)"))?;
        let size = size_m.unwrap_or(bin.size_m);
        anyhow::ensure!(size.iter().all(|v| v.is_finite() && *v > 0.0), "shelf bin size {size:?}");
        Ok(Workcell {
            container: grasp_select::Container {
                world_from_container: world_from_bin * Translation3::new(0.5 * size.x, 0.0, 0.0),
                size_m: size,
                open_side: grasp_select::OpenSide::Front,
            },
            base_from_world: bin.base_from_bin * world_from_bin.inverse(),
            obstacles: shelf.scene,
            floor_shift_m: 0.0,
        })
    }

    /// A tote whose floor centre is at `world_from_tote`, placed at [`BASE_FROM_TOTE`].
    ///
    /// # Errors
    /// A non-positive size.
    pub fn tote(world_from_tote: Isometry3<f64>, size_m: Vector3<f64>) -> anyhow::Result<Self> {
        let base_from_tote = Isometry3::from(Translation3::from(Vector3::from(BASE_FROM_TOTE)));
        Ok(Workcell {
            container: grasp_select::Container {
                world_from_container: world_from_tote,
                size_m,
                open_side: grasp_select::OpenSide::Top,
            },
            base_from_world: base_from_tote * world_from_tote.inverse(),
            obstacles: tote(&base_from_tote, size_m, 0.01)?,
            floor_shift_m: 0.0,
        })
    }

    /// The workcell with the container floor lowered under the objects
    /// (`objects`: pixels of any object in the depth image, e.g. the
    /// perception's non-background labels; at most [`MAX_FLOOR_SHIFT_M`]):
    /// recorded bin poses are centimetres off (see `grasp_select::fit`).
    /// The robot's view of the world moves with it, so the objects sit on
    /// its bin floor.
    ///
    /// # Errors
    /// A mask or intrinsics of another size than the depth image.
    pub fn with_floor_under_objects(
        self,
        depth: &DepthImage,
        objects: &[f32],
        cam: &CameraIntrinsics,
        world_from_camera: &Isometry3<f64>,
    ) -> anyhow::Result<Self> {
        let (container, shift) = grasp_select::fit::floor_under_objects(
            &self.container,
            depth,
            objects,
            cam,
            world_from_camera,
            MAX_FLOOR_SHIFT_M,
        )?;
        let moved = container.world_from_container.rotation * Vector3::new(0.0, 0.0, shift);
        Ok(Workcell {
            container,
            base_from_world: self.base_from_world * Translation3::from(-moved),
            floor_shift_m: self.floor_shift_m + shift,
            ..self
        })
    }
}

/// The first of the best candidates with a reachable grasp pose and a
/// collision-free motion from outside the container to it and back.
pub(crate) fn reach(
    candidates: &[grasp_select::GraspCandidate],
    cell: &Workcell,
) -> anyhow::Result<(grasp_select::reach::ReachableGrasp, f64)> {
    let robot = Ur10Suction::new();
    let model = RobotCollisionModel::new(&robot, 0.005)?;
    let ik = RedundantIkParams::default();
    let filter = grasp_select::reach::ReachFilter {
        robot: &robot,
        collision: &model,
        scene: &cell.obstacles,
        base_from_world: cell.base_from_world,
        seed: ik.q_convenient,
        ik: ik.clone(),
        follow_sweep: true,
    };
    let usable: Vec<_> = candidates.iter().filter(|c| c.seals && c.clear).copied().collect();
    let pool = if usable.is_empty() { candidates } else { &usable };
    let reachable = grasp_select::reach::filter_reachable(&pool[..pool.len().min(4 * MOTION_TRIES)], &filter)
        .context("the robot reaches none of the grasp candidates without collision")?;
    let mut last_err = None;
    for g in reachable.iter().take(MOTION_TRIES) {
        match motion_for(&robot, &model, cell, g.q, &g.candidate) {
            Ok(duration) => return Ok((*g, duration)),
            Err(e) => last_err = Some(e),
        }
    }
    Err(last_err.unwrap_or_else(|| anyhow::anyhow!("no candidate")))
        .context("no collision-free motion into the container reaches a grasp")
}

/// Plans and checks out-of-container → pre-grasp → grasp → pre-grasp →
/// out again; returns its duration, s. The pre-grasp pose stands
/// [`PRE_GRASP_M`] back along the approach (so a cup bent down onto a low
/// object enters above the bin's front lip); when that motion is not free,
/// the finger goes straight to the grasp along its axis.
fn motion_for(
    robot: &Ur10Suction,
    model: &RobotCollisionModel,
    cell: &Workcell,
    q_grasp: Joints,
    c: &grasp_select::GraspCandidate,
) -> anyhow::Result<f64> {
    let at_grasp = robot.fk(&q_grasp);
    let finger_base = cell.base_from_world.rotation * c.finger_axis_world.into_inner();
    let approach = c.approach_world.into_inner();
    let mut ik = RedundantIkParams::default();
    ik.fixed_joints[FINGERTIP] = true;
    let shift = |v: Vector3<f64>, pose: &Isometry3<f64>| Isometry3::from(Translation3::from(v)) * pose;
    let mut last = None;
    for pre_m in [PRE_GRASP_M, 0.0] {
        let pre = shift(cell.base_from_world.rotation * (-approach * pre_m), &at_grasp);
        let back = retreat_m(&cell.container, &(c.contact_world - approach * pre_m), &c.finger_axis_world.into_inner());
        let outside = shift(-finger_base * back, &pre);
        let attempt = || -> anyhow::Result<f64> {
            let start = solve_redundant(robot, &IkTarget::Pose(outside), &q_grasp, &ik)
                .context("no IK solution outside the container")?
                .q;
            let mut keyframes = vec![Keyframe::cartesian("approach", &pre)];
            if pre_m > 0.0 {
                keyframes.extend([Keyframe::cartesian("contact", &at_grasp), Keyframe::cartesian("lift", &pre)]);
            }
            keyframes.push(Keyframe::cartesian("retreat", &outside));
            let traj = plan_motion(robot, &Motion { name: "pick".into(), keyframes }, &start, 100.0, &ik)?;
            if let Some(hit) = check_trajectory(robot, model, &cell.obstacles, &traj)? {
                bail!("the motion collides at {:.2} s: {:?}", hit.time, hit.collisions.first());
            }
            Ok(traj.duration())
        };
        match attempt() {
            Ok(d) => return Ok(d),
            Err(e) => last = Some(e),
        }
    }
    Err(last.expect("two attempts"))
}

/// Distance along −`finger` (world) from `contact` to beyond the
/// container's opening, plus a margin.
fn retreat_m(container: &grasp_select::Container, contact: &Point3<f64>, finger: &Vector3<f64>) -> f64 {
    let local = container.world_from_container.inverse() * contact;
    let out = container.world_from_container.inverse_transform_vector(&-finger);
    let s = container.size_m;
    let t = match container.open_side {
        // Opening at x = −d/2.
        grasp_select::OpenSide::Front if out.x < -1e-3 => (-0.5 * s.x - local.x) / out.x,
        // Opening at the top, z = h.
        grasp_select::OpenSide::Top if out.z > 1e-3 => (s.z - local.z) / out.z,
        _ => s.norm(),
    };
    t.max(0.0) + CLEAR_OF_OPENING_M
}
