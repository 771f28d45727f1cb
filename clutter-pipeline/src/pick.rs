//! The picking setup on one recorded frame (toolbox layout, real or
//! scene-sim): depth fill → encoding → detector ∥ segmenter → combination →
//! the requested object's mask → suction grasp (grasp-select, per-object
//! hints) → UR10 IK for the grasp and a collision-checked keyframe motion
//! into the container and back out ([`crate::workcell`]; the recording's
//! container is placed through its `cam.info.txt` bin-to-world pose).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context as _, bail};
use nalgebra::{Isometry3, Vector3};
use rgbd_fusion::datasets::apc::ApcScene;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};
use serde::Serialize;
use ur10_kinematics::robot::Joints;

use crate::models::Models;
use crate::perceive::Perception;
use crate::prepare::{PreparedDepth, prepare_depth};
use crate::setup::{ContainerSetup, Setup};
use crate::workcell::{Workcell, reach};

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
    let world_from_camera = *info
        .camera_pose(&name)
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

/// The recording's container in the robot's workcell, as recorded (see
/// [`Workcell::with_floor_under_objects`]): `Environment` shelf (bin of
/// `Bin ID`, or the setup's bin size without one) or tote.
///
/// # Errors
/// A setup without a container, a recording without a bin-to-world pose,
/// an environment other than shelf or tote, an unknown bin letter.
pub fn workcell(setup: &Setup, frame: &RecordedFrame) -> anyhow::Result<Workcell> {
    let ContainerSetup::FromScene { shelf_bin_size_m, tote_size_m } = setup.container else {
        bail!("setup {:?} has no container (container.kind = \"none\")", setup.name);
    };
    let recorded = frame.world_from_bin.context("the recording's cam.info.txt has no bin-to-world pose")?;
    match frame.environment.as_deref().unwrap_or("shelf") {
        "shelf" => Workcell::shelf(
            recorded,
            frame.bin_id.unwrap_or('E'),
            frame.bin_id.is_none().then(|| Vector3::from(shelf_bin_size_m)),
        ),
        "tote" => Workcell::tote(recorded, Vector3::from(tote_size_m)),
        other => bail!("environment {other:?}: the picking setup handles shelf bins and totes"),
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

/// Everything a pick computed, for reports and pictures.
#[derive(Debug)]
pub struct PickTrace {
    /// The prepared depth.
    pub depth: PreparedDepth,
    /// Perception output.
    pub perception: Perception,
    /// The workcell (container floor fitted).
    pub cell: Workcell,
    /// The grasp and motion, or why there is none.
    pub result: anyhow::Result<PickResult>,
}

/// One view to pick in.
#[derive(Debug, Clone, Copy)]
pub struct PickView<'a> {
    /// Frame name for messages.
    pub name: &'a str,
    /// Frame number for the result.
    pub frame: usize,
    /// Colour.
    pub rgb: &'a RgbImage,
    /// Depth in the colour camera (0 = missing), before the fill.
    pub depth: &'a DepthImage,
    /// Per-pixel confidence of `depth` for the TGV fill (e.g. the fusion's;
    /// `None` = 1 where measured).
    pub weight: Option<&'a [f32]>,
    /// Colour camera.
    pub cam: &'a CameraIntrinsics,
    /// Colour camera pose.
    pub world_from_camera: Isometry3<f64>,
    /// 0-based classes in the container (used when the setup is informed).
    pub known: &'a [usize],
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
    let class = object_class(setup, object)?;
    let t = Instant::now();
    let rec = read_frame(dir, frame, &setup.classes)?;
    let load_ms = ms(t);
    if setup.informed && !rec.known.contains(&class) {
        bail!("{object:?} is not in this container's object list ({}/cam.info.txt)", dir.display());
    }
    let cell = workcell(setup, &rec)?;
    let view = PickView {
        name: &rec.name,
        frame,
        rgb: &rec.rgb,
        depth: &rec.depth,
        weight: None,
        cam: &rec.cam,
        world_from_camera: rec.world_from_camera,
        known: &rec.known,
    };
    let mut trace = pick_view(models, &view, cell, object)?;
    if let Ok(r) = &mut trace.result {
        r.stages_ms.insert("load".to_owned(), load_ms);
        *r.stages_ms.entry("total".to_owned()).or_default() += load_ms;
    }
    Ok(trace)
}

/// The class id of `object` in the setup.
///
/// # Errors
/// A setup that plans no grasps; an object it does not list.
pub fn object_class(setup: &Setup, object: &str) -> anyhow::Result<usize> {
    if !setup.grasp {
        bail!("setup {:?} plans no grasps (grasp = false)", setup.name);
    }
    setup.classes.iter().position(|c| c == object).with_context(|| {
        let hint = match closest_names(object, &setup.classes).as_slice() {
            [] => String::new(),
            names => {
                format!(" (did you mean {}?)", names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(" or "))
            }
        };
        format!(
            "unknown object {object:?}{hint}: the model's setup {:?} lists {} classes",
            setup.name,
            setup.classes.len()
        )
    })
}

/// Similarity (normalised Levenshtein, 1 = equal) from which a class name
/// is offered for a mistyped one.
const SUGGEST_SIMILARITY: f64 = 0.6;

/// Up to three of `names` at least [`SUGGEST_SIMILARITY`] like `name`
/// (case ignored), the most similar first.
fn closest_names<'a>(name: &str, names: &'a [String]) -> Vec<&'a str> {
    let name = name.to_lowercase();
    let mut scored: Vec<(f64, &str)> = names
        .iter()
        .map(|n| (strsim::normalized_levenshtein(&name, &n.to_lowercase()), n.as_str()))
        .filter(|&(s, _)| s >= SUGGEST_SIMILARITY)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.into_iter().take(3).map(|(_, n)| n).collect()
}

/// Picks `object` in `view` with the container `cell`: depth fill and
/// encoding, perception, the container floor fitted under the perceived
/// objects, grasp selection on the object's mask, reach and motion.
///
/// # Errors
/// Errors before perception ends (bad images, an unknown object) are
/// returned; later ones (object not found, no grasp, unreachable) are in
/// [`PickTrace::result`], with the perception kept for pictures.
pub fn pick_view(models: &Models, view: &PickView<'_>, cell: Workcell, object: &str) -> anyhow::Result<PickTrace> {
    let setup = &models.manifest.setup;
    let class = object_class(setup, object)?;
    let mut stages = BTreeMap::new();
    let total = Instant::now();
    let depth = prepare_depth(setup, view.rgb, view.depth, view.weight, view.cam)?;
    stages.insert("fill".to_owned(), depth.fill_ms);
    stages.insert("encode".to_owned(), depth.encode_ms);
    let perception = models.perceive(view.rgb, &depth, view.cam, setup.informed.then_some(view.known))?;
    stages.insert("detector".to_owned(), perception.detector_ms);
    stages.insert("segmenter".to_owned(), perception.segmenter_ms);
    stages.insert("nets_parallel".to_owned(), perception.nets_ms);
    stages.insert("combine".to_owned(), perception.combine_ms);
    let objects: Vec<f32> = perception.labels.as_slice().iter().map(|&v| f32::from(u8::from(v > 0))).collect();
    let cell = cell.with_floor_under_objects(view.depth, &objects, view.cam, &view.world_from_camera)?;
    let result = grasp_and_reach(view, &depth, &perception, &cell, object, class, stages, total);
    Ok(PickTrace { depth, perception, cell, result })
}

/// Candidates the wider grasp search returns (the default returns
/// [`grasp_select::SearchBudget::max_candidates`], 5).
pub const WIDE_SEARCH_CANDIDATES: usize = 20;
/// How many times more surface points the wider grasp search samples.
pub const WIDE_SEARCH_SAMPLES: usize = 4;

/// Grasp selection with the default budget, then reach; when the robot
/// reaches none of those candidates, one wider search
/// ([`WIDE_SEARCH_CANDIDATES`] candidates from [`WIDE_SEARCH_SAMPLES`] × the
/// surface samples) and reach on the candidates it adds. Fills the
/// `grasp` and `ik_motion` stages.
///
/// # Errors
/// No grasp at all (the default search's error), or none reached after
/// both searches (naming how many were tried).
fn select_and_reach<R>(
    select: impl Fn(&grasp_select::GraspParams) -> anyhow::Result<Vec<grasp_select::GraspCandidate>>,
    reach: impl Fn(&[grasp_select::GraspCandidate]) -> anyhow::Result<R>,
    stages: &mut BTreeMap<String, f64>,
) -> anyhow::Result<R> {
    let (mut grasp_ms, mut reach_ms) = (0.0, 0.0);
    let mut params = grasp_select::GraspParams::default();
    let t = Instant::now();
    let first = select(&params);
    grasp_ms += ms(t);
    let outcome = (|| {
        let first = first?;
        let t = Instant::now();
        let tried = reach(&first);
        reach_ms += ms(t);
        let Err(narrow) = tried else { return tried };
        params.search.max_candidates = WIDE_SEARCH_CANDIDATES;
        params.search.seal_search_samples *= WIDE_SEARCH_SAMPLES;
        let t = Instant::now();
        let wide = select(&params);
        grasp_ms += ms(t);
        let fresh: Vec<_> = wide.unwrap_or_default().into_iter().filter(|c| !first.contains(c)).collect();
        if fresh.is_empty() {
            return Err(narrow.context(format!("a wider search ({WIDE_SEARCH_CANDIDATES} candidates) found no others")));
        }
        let t = Instant::now();
        let tried = reach(&fresh);
        reach_ms += ms(t);
        tried.map_err(|e| {
            e.context(format!(
                "neither the {} best candidates nor {} more from a wider search are reached",
                first.len(),
                fresh.len()
            ))
        })
    })();
    stages.insert("grasp".to_owned(), grasp_ms);
    stages.insert("ik_motion".to_owned(), reach_ms);
    outcome
}

#[allow(clippy::too_many_arguments)]
fn grasp_and_reach(
    view: &PickView<'_>,
    depth: &PreparedDepth,
    perception: &Perception,
    cell: &Workcell,
    object: &str,
    class: usize,
    mut stages: BTreeMap<String, f64>,
    total: Instant,
) -> anyhow::Result<PickResult> {
    let mask = perception.mask(class);
    let mask_pixels = mask.iter().filter(|&&m| m > 0.0).count();
    if mask_pixels == 0 {
        bail!("{object:?} was not found in {} (no pixel labelled as it)", view.name);
    }
    let input = grasp_select::GraspInput {
        mask: &mask,
        depth: &depth.depth,
        intrinsics: view.cam,
        world_from_camera: view.world_from_camera,
        container: &cell.container,
    };
    let settings = grasp_select::ObjectSettings::apc2016(object);
    let select = |params: &grasp_select::GraspParams| {
        grasp_select::select_grasps(&input, &settings, params)
            .with_context(|| format!("no grasp for {object:?} in {}", view.name))
    };
    let (reached, motion_s) = select_and_reach(select, |c| reach(c, cell), &mut stages)?;
    stages.insert("total".to_owned(), ms(total));
    let c = reached.candidate;
    let p = view.world_from_camera.inverse() * c.contact_world;
    let px = view.cam.project(&p).context("the grasp contact is behind the camera")?;
    let clamp = |v: f64, n: u32| (v.round().max(0.0) as u32).min(n - 1);
    Ok(PickResult {
        object: object.to_owned(),
        frame: view.frame,
        grasp: GraspReport {
            pixel: [clamp(px.x, view.rgb.width()), clamp(px.y, view.rgb.height())],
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Unit};

    fn candidate(x: f64) -> grasp_select::GraspCandidate {
        grasp_select::GraspCandidate {
            contact_world: Point3::new(x, 0.0, 0.0),
            approach_world: Unit::new_normalize(Vector3::z()),
            finger_axis_world: Unit::new_normalize(Vector3::z()),
            heuristic: grasp_select::Heuristic::SealSearch,
            score: 1.0 - x,
            parts: grasp_select::ScoreParts {
                support: 1.0,
                plane_rms_m: 0.0,
                blocking_points: 0,
                hits_container: false,
                bend_rad: 0.0,
                heuristic_rank: 0,
            },
            seals: true,
            clear: true,
        }
    }

    /// Candidates at x = 0, 0.1, …: the default budget returns
    /// `max_candidates` of them, the wider one more.
    fn search(p: &grasp_select::GraspParams) -> anyhow::Result<Vec<grasp_select::GraspCandidate>> {
        Ok((0..p.search.max_candidates).map(|k| candidate(k as f64 * 0.1)).collect())
    }

    /// Reaches only candidates at x ≥ `from`, returning the first one's x.
    fn reach_from(from: f64) -> impl Fn(&[grasp_select::GraspCandidate]) -> anyhow::Result<f64> {
        move |cs| {
            cs.iter()
                .map(|c| c.contact_world.x)
                .find(|&x| x >= from - 1e-9)
                .ok_or_else(|| anyhow::anyhow!("none of {} reached", cs.len()))
        }
    }

    #[test]
    fn a_mistyped_object_name_is_refused_with_the_closest_classes() {
        let setup = Setup::named("picking").unwrap();
        assert_eq!(
            object_class(&setup, "kleenex_tissue_box").ok(),
            setup.classes.iter().position(|c| c == "kleenex_tissue_box")
        );
        // One letter dropped, and capitals: the intended class first.
        let e = object_class(&setup, "Kleenex_tisue_box").unwrap_err().to_string();
        assert!(e.starts_with("unknown object \"Kleenex_tisue_box\" (did you mean \"kleenex_tissue_box\""), "{e}");
        assert!(e.ends_with("the model's setup \"picking\" lists 39 classes"), "{e}");
        // Nothing like any class: no suggestion.
        let e = object_class(&setup, "rubber_duck").unwrap_err().to_string();
        assert_eq!(e, "unknown object \"rubber_duck\": the model's setup \"picking\" lists 39 classes");
        let names = ["abc".to_owned(), "abd".to_owned(), "xyz".to_owned()];
        assert_eq!(closest_names("abc", &names), ["abc", "abd"]);
    }

    #[test]
    fn a_reachable_best_candidate_needs_no_wider_search() {
        let mut stages = BTreeMap::new();
        let calls = std::cell::Cell::new(0);
        let counted = |p: &grasp_select::GraspParams| {
            calls.set(calls.get() + 1);
            search(p)
        };
        assert_eq!(select_and_reach(counted, reach_from(0.2), &mut stages).unwrap(), 0.2);
        assert_eq!(calls.get(), 1);
        assert!(stages.contains_key("grasp") && stages.contains_key("ik_motion"));
    }

    #[test]
    fn unreached_best_candidates_widen_the_search_to_new_ones() {
        let mut stages = BTreeMap::new();
        // The default five (x ≤ 0.4) are out of reach; the wider search's
        // sixth is reached, and only the fifteen new ones are tried.
        let got = select_and_reach(search, reach_from(0.5), &mut stages).unwrap();
        assert!((got - 0.5).abs() < 1e-12);
        let tried = std::cell::Cell::new(0);
        let counting = |cs: &[grasp_select::GraspCandidate]| {
            tried.set(cs.len());
            reach_from(0.5)(cs)
        };
        select_and_reach(search, counting, &mut stages).unwrap();
        assert_eq!(tried.get(), WIDE_SEARCH_CANDIDATES - grasp_select::SearchBudget::default().max_candidates);
    }

    #[test]
    fn nothing_reached_after_both_searches_says_how_many_were_tried() {
        let mut stages = BTreeMap::new();
        let err = select_and_reach(search, reach_from(9.0), &mut stages).unwrap_err();
        let text = format!("{err:#}");
        assert!(text.contains("neither the 5 best candidates nor 15 more"), "{text}");
        assert!(text.contains("none of 15 reached"), "{text}");
    }

    #[test]
    fn a_failed_default_search_is_the_error_without_widening() {
        let mut stages = BTreeMap::new();
        let calls = std::cell::Cell::new(0);
        let failing = |_: &grasp_select::GraspParams| -> anyhow::Result<Vec<grasp_select::GraspCandidate>> {
            calls.set(calls.get() + 1);
            anyhow::bail!("no seal")
        };
        let err = select_and_reach(failing, reach_from(0.0), &mut stages).unwrap_err();
        assert_eq!(format!("{err:#}"), "no seal");
        assert_eq!(calls.get(), 1);
    }
}
