//! The picking setup on one recorded frame (toolbox layout, real or
//! scene-sim): depth fill → encoding → detector ∥ segmenter → combination →
//! the requested object's mask → suction grasp (grasp-select, per-object
//! hints) → UR10 IK for the grasp and a collision-checked keyframe motion
//! into the container and back out.
//!
//! The robot: the UR10 with the linear + rotary suction finger in front of
//! the Kiva shelf at [`KivaShelf::default_placement`]. A recording's
//! container is placed on it through its `cam.info.txt` bin-to-world pose:
//! a shelf bin onto the Kiva bin of its letter (`E`, the centre bin, when
//! the recording names none), a tote at [`BASE_FROM_TOTE`].

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context as _, bail};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rgbd_fusion::datasets::apc::ApcScene;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};
use serde::Serialize;
use ur10_kinematics::collision::{CollisionScene, KivaShelf, RobotCollisionModel, tote};
use ur10_kinematics::motion::{Keyframe, Motion, check_trajectory, plan_motion};
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::{Joints, Ur10Suction};

use crate::models::Models;
use crate::perceive::Perception;
use crate::prepare::{PreparedDepth, prepare_depth};
use crate::setup::{ContainerSetup, Setup};

/// Where a tote's floor centre sits in the robot base frame (m): in front
/// of the robot, below its base.
pub const BASE_FROM_TOTE: [f64; 3] = [0.85, 0.0, -0.45];
/// Index of the rotary fingertip joint.
const FINGERTIP: usize = 7;
/// How far beyond the container's opening the motion starts and ends, m.
const CLEAR_OF_OPENING_M: f64 = 0.08;
/// Reachable candidates tried for a collision-free motion.
const MOTION_TRIES: usize = 5;

/// One recorded frame with what the pipeline needs of its `cam.info.txt`.
#[derive(Debug, Clone)]
pub struct RecordedFrame {
    /// `frame-N`.
    pub name: String,
    /// Colour.
    pub rgb: RgbImage,
    /// Depth registered to the colour camera (0 = missing).
    pub depth: DepthImage,
    /// Colour camera.
    pub cam: CameraIntrinsics,
    /// Colour camera pose.
    pub world_from_camera: Isometry3<f64>,
    /// 0-based classes of the container's object list.
    pub known: Vec<usize>,
    /// `Environment` (`shelf`, `tote`, …).
    pub environment: Option<String>,
    /// `Bin ID` letter.
    pub bin_id: Option<char>,
    /// The bin frame's pose (module doc of `rgbd_fusion::io::apc_cam_info`).
    pub world_from_bin: Option<Isometry3<f64>>,
}

/// Reads frame `frame-N` (the number in the file name) of a toolbox folder.
///
/// # Errors
/// A missing folder or frame (the error lists the frames there), corrupt
/// files, no camera pose for the frame, an object of the folder's list
/// that is not among `classes`.
pub fn read_frame(dir: &Path, frame: usize, classes: &[String]) -> anyhow::Result<RecordedFrame> {
    let scene = ApcScene::open(dir).with_context(|| format!("opening the recording {}", dir.display()))?;
    let name = format!("frame-{frame:06}");
    let Some(index) = scene.frames().iter().position(|f| *f == name) else {
        let list = scene.frames();
        bail!(
            "{}: no {name} (the folder has {} frames{})",
            dir.display(),
            list.len(),
            match (list.first(), list.last()) {
                (Some(a), Some(b)) => format!(", {a} … {b}"),
                _ => String::new(),
            }
        );
    };
    let what = || format!("{}/{name}", dir.display());
    let rgb = scene.color(index).with_context(what)?;
    let depth = scene.registered_depth(index).with_context(what)?;
    if (rgb.width(), rgb.height()) != (depth.width(), depth.height()) {
        bail!("{}: colour {}×{} but depth {}×{}", what(), rgb.width(), rgb.height(), depth.width(), depth.height());
    }
    let cam = scene.color_intrinsics(rgb.width(), rgb.height())?;
    let info = scene.info();
    let world_from_camera = info
        .world_from_camera
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, p)| *p)
        .with_context(|| format!("{}/cam.info.txt has no camera pose for {name}", dir.display()))?;
    let known = scene.object_class_ids(classes).with_context(what)?;
    Ok(RecordedFrame {
        name,
        rgb,
        depth,
        cam,
        world_from_camera,
        known,
        environment: info.environment.clone(),
        bin_id: info.bin_id.as_deref().and_then(|b| b.trim().chars().next()),
        world_from_bin: info.world_from_bin,
    })
}

/// The container of a recording, as grasp selection and the robot see it.
#[derive(Debug, Clone)]
pub struct Workcell {
    /// For grasp selection (the recording's world frame).
    pub container: grasp_select::Container,
    /// The robot's obstacles (base frame).
    pub obstacles: CollisionScene,
    /// The recording's world in the robot base frame.
    pub base_from_world: Isometry3<f64>,
    /// How far the recorded container floor was moved to the observed one, m.
    pub floor_shift_m: f64,
}

/// Largest correction of a recorded container floor, m.
pub const MAX_FLOOR_SHIFT_M: f64 = 0.05;

/// Places the recording's container in the robot's workcell (module doc)
/// as recorded (see [`Workcell::with_floor_under_objects`]).
///
/// # Errors
/// A setup without a container, a recording without a bin-to-world pose,
/// an environment other than shelf or tote, an unknown bin letter.
pub fn workcell(setup: &Setup, frame: &RecordedFrame) -> anyhow::Result<Workcell> {
    let ContainerSetup::FromScene { shelf_bin_size_m, tote_size_m } = setup.container else {
        bail!("setup {:?} has no container (container.kind = \"none\")", setup.name);
    };
    let recorded = frame.world_from_bin.context("the recording's cam.info.txt has no bin-to-world pose")?;
    let cell = match frame.environment.as_deref().unwrap_or("shelf") {
        "shelf" => {
            let shelf = KivaShelf::new(&KivaShelf::default_placement())?;
            let letter = frame.bin_id.unwrap_or('E');
            let bin = shelf.bin(letter).with_context(|| format!("no Kiva shelf bin {letter:?} (A–L)"))?;
            let size = if frame.bin_id.is_some() { bin.size_m } else { Vector3::from(shelf_bin_size_m) };
            Workcell {
                container: grasp_select::Container {
                    world_from_container: recorded * Translation3::new(0.5 * size.x, 0.0, 0.0),
                    size_m: size,
                    kind: grasp_select::ContainerKind::Shelf,
                },
                base_from_world: bin.base_from_bin,
                obstacles: shelf.scene,
                floor_shift_m: 0.0,
            }
        }
        "tote" => {
            let size = Vector3::from(tote_size_m);
            let base_from_tote = Isometry3::from(Translation3::from(Vector3::from(BASE_FROM_TOTE)));
            Workcell {
                container: grasp_select::Container {
                    world_from_container: recorded,
                    size_m: size,
                    kind: grasp_select::ContainerKind::Tote,
                },
                base_from_world: base_from_tote,
                obstacles: tote(&base_from_tote, size, 0.01)?,
                floor_shift_m: 0.0,
            }
        }
        other => bail!("environment {other:?}: the picking setup handles shelf bins and totes"),
    };
    // Until here `base_from_world` holds base_from_bin.
    Ok(Workcell { base_from_world: cell.base_from_world * recorded.inverse(), ..cell })
}

impl Workcell {
    /// The workcell with the container floor lowered under the objects
    /// (`objects`: pixels of any object in `frame`, e.g. the perception's
    /// non-background labels; at most [`MAX_FLOOR_SHIFT_M`]): recorded bin
    /// poses are centimetres off (see `grasp_select::fit`). The robot's
    /// view of the world moves with it, so the objects sit on its bin floor.
    ///
    /// # Errors
    /// A mask of another size than the frame.
    pub fn with_floor_under_objects(self, frame: &RecordedFrame, objects: &[f32]) -> anyhow::Result<Self> {
        let (container, shift) = self.container.with_floor_under_objects(
            &frame.depth,
            objects,
            &frame.cam,
            &frame.world_from_camera,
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

/// The chosen grasp, as `clutter pick --json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct GraspReport {
    /// Contact pixel `[u, v]` in the colour image.
    pub pixel: [u32; 2],
    /// Contact point in the recording's world frame, m.
    pub contact_m: [f64; 3],
    /// Approach direction (into the surface), world frame.
    pub approach: [f64; 3],
    /// Heuristic that proposed it.
    pub heuristic: grasp_select::Heuristic,
    /// Ranking score.
    pub score: f64,
    /// Cup support fraction.
    pub support: f64,
    /// Rotary fingertip joint angle, rad.
    pub bend_rad: f64,
}

/// The result of [`pick`].
#[derive(Debug, Clone, Serialize)]
pub struct PickResult {
    /// Requested object.
    pub object: String,
    /// Frame number.
    pub frame: usize,
    /// The grasp.
    pub grasp: GraspReport,
    /// Joint values at the grasp (6 arm joints, linear, rotary fingertip).
    pub joints: Joints,
    /// Duration of the checked motion in and out, s.
    pub motion_s: f64,
    /// Pixels of the object's mask.
    pub mask_pixels: usize,
    /// Correction of the recorded container floor to the observed one, m.
    pub floor_shift_m: f64,
    /// Wall time per stage, ms.
    pub stages_ms: BTreeMap<String, f64>,
}

/// Everything [`pick`] computed, for reports and pictures.
#[derive(Debug, Clone)]
pub struct PickTrace {
    /// The frame.
    pub frame: RecordedFrame,
    /// Its prepared depth.
    pub depth: PreparedDepth,
    /// Perception output.
    pub perception: Perception,
    /// The result.
    pub result: PickResult,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs the picking setup for `object` on frame `frame` of the toolbox
/// folder `dir` (module doc).
///
/// # Errors
/// As [`read_frame`] and [`workcell`]; an object the model does not know or
/// (informed setup) the container does not list; the object not found in
/// the frame; no grasp that seals, or none the robot reaches along a
/// collision-free motion.
pub fn pick(models: &Models, dir: &Path, frame: usize, object: &str) -> anyhow::Result<PickTrace> {
    let setup = &models.manifest.setup;
    if !setup.grasp {
        bail!("setup {:?} plans no grasps (grasp = false)", setup.name);
    }
    let class = setup.classes.iter().position(|c| c == object).with_context(|| {
        format!("unknown object {object:?}: the model's setup {:?} lists {} classes", setup.name, setup.classes.len())
    })?;
    let mut stages = BTreeMap::new();
    let total = Instant::now();
    let t = Instant::now();
    let rec = read_frame(dir, frame, &setup.classes)?;
    stages.insert("load".to_owned(), ms(t));
    if setup.informed && !rec.known.contains(&class) {
        bail!("{object:?} is not in this container's object list ({}/cam.info.txt)", dir.display());
    }
    let cell = workcell(setup, &rec)?;
    let depth = prepare_depth(setup, &rec.rgb, &rec.depth, None, &rec.cam)?;
    stages.insert("fill".to_owned(), depth.fill_ms);
    stages.insert("encode".to_owned(), depth.encode_ms);
    let perception = models.perceive(&rec.rgb, &depth, &rec.cam, setup.informed.then_some(rec.known.as_slice()))?;
    stages.insert("detector".to_owned(), perception.detector_ms);
    stages.insert("segmenter".to_owned(), perception.segmenter_ms);
    stages.insert("nets_parallel".to_owned(), perception.nets_ms);
    stages.insert("combine".to_owned(), perception.combine_ms);
    let objects: Vec<f32> = perception.labels.as_slice().iter().map(|&v| f32::from(u8::from(v > 0))).collect();
    let cell = cell.with_floor_under_objects(&rec, &objects)?;
    let mask = perception.mask(class);
    let mask_pixels = mask.iter().filter(|&&m| m > 0.0).count();
    if mask_pixels == 0 {
        bail!("{object:?} was not found in {}/{} (no pixel labelled as it)", dir.display(), rec.name);
    }
    let t = Instant::now();
    let input = grasp_select::GraspInput {
        mask: &mask,
        depth: &depth.depth,
        intrinsics: &rec.cam,
        world_from_camera: rec.world_from_camera,
        container: &cell.container,
    };
    let candidates = grasp_select::select_grasps(
        &input,
        &grasp_select::ObjectSettings::apc2016(object),
        &grasp_select::GraspParams::default(),
    )
    .with_context(|| format!("no grasp for {object:?} in {}", rec.name))?;
    stages.insert("grasp".to_owned(), ms(t));
    let t = Instant::now();
    let (reached, motion_s) = reach(&candidates, &cell)?;
    stages.insert("ik_motion".to_owned(), ms(t));
    stages.insert("total".to_owned(), ms(total));
    let c = reached.candidate;
    let p = rec.world_from_camera.inverse() * c.contact_world;
    let px = rec.cam.project(&p).context("the grasp contact is behind the camera")?;
    let clamp = |v: f64, n: u32| (v.round().max(0.0) as u32).min(n - 1);
    let result = PickResult {
        object: object.to_owned(),
        frame,
        grasp: GraspReport {
            pixel: [clamp(px.x, rec.rgb.width()), clamp(px.y, rec.rgb.height())],
            contact_m: c.contact_world.coords.into(),
            approach: c.approach_world.into_inner().into(),
            heuristic: c.heuristic,
            score: c.score,
            support: c.parts.support,
            bend_rad: c.parts.bend_rad,
        },
        joints: reached.q,
        motion_s,
        mask_pixels,
        floor_shift_m: cell.floor_shift_m,
        stages_ms: stages,
    };
    Ok(PickTrace { frame: rec, depth, perception, result })
}

/// The first of the best candidates with a reachable grasp pose and a
/// collision-free motion from outside the container to it and back.
fn reach(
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

/// Plans and checks out-of-container → grasp → out again; returns its duration, s.
fn motion_for(
    robot: &Ur10Suction,
    model: &RobotCollisionModel,
    cell: &Workcell,
    q_grasp: Joints,
    c: &grasp_select::GraspCandidate,
) -> anyhow::Result<f64> {
    let at_grasp = robot.fk(&q_grasp);
    let finger_base = cell.base_from_world.rotation * c.finger_axis_world.into_inner();
    let back = retreat_m(&cell.container, &c.contact_world, &c.finger_axis_world.into_inner());
    let outside =
        Isometry3::from_parts(Translation3::from(-finger_base * back), nalgebra::UnitQuaternion::identity()) * at_grasp;
    let mut ik = RedundantIkParams::default();
    ik.fixed_joints[FINGERTIP] = true;
    let start = solve_redundant(robot, &IkTarget::Pose(outside), &q_grasp, &ik)
        .context("no IK solution outside the container")?
        .q;
    let motion = Motion {
        name: "pick".into(),
        keyframes: vec![Keyframe::cartesian("approach", &at_grasp), Keyframe::cartesian("retreat", &outside)],
    };
    let traj = plan_motion(robot, &motion, &start, 100.0, &ik)?;
    if let Some(hit) = check_trajectory(robot, model, &cell.obstacles, &traj)? {
        bail!("the motion collides at {:.2} s: {:?}", hit.time, hit.collisions.first());
    }
    Ok(traj.duration())
}

/// Distance along −`finger` (world) from `contact` to beyond the
/// container's opening, plus a margin.
fn retreat_m(container: &grasp_select::Container, contact: &Point3<f64>, finger: &Vector3<f64>) -> f64 {
    let local = container.world_from_container.inverse() * contact;
    let out = container.world_from_container.inverse_transform_vector(&-finger);
    let s = container.size_m;
    let t = match container.kind {
        // Opening at x = −d/2.
        grasp_select::ContainerKind::Shelf if out.x < -1e-3 => (-0.5 * s.x - local.x) / out.x,
        // Opening at the top, z = h.
        grasp_select::ContainerKind::Tote if out.z > 1e-3 => (s.z - local.z) / out.z,
        _ => s.norm(),
    };
    t.max(0.0) + CLEAR_OF_OPENING_M
}
