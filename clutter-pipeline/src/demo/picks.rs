//! The demo's picks: fresh viewpoints of the synthetic scenes and every
//! object of the real bin's held-out frames, each with its row, its grasp
//! picture and (for the first) a gallery of every stage.

use std::path::Path;

use anyhow::Context as _;
use nalgebra::Translation3;
use rgbd_fusion::datasets::apc::ApcScene;
use scene_sim::scene::SceneKind;

use super::{DemoPlan, DemoProgress, PickRow};
use crate::dataset::DataSet;
use crate::models::Models;
use crate::pick::{PickTrace, PickView, pick, pick_view};
use crate::recording::{RecordedView, Recording, SensorImage};
use crate::report::{MIN_DETECTION_SCORE, depth_picture, detections_picture, grasp_picture, labels_picture, save};
use crate::synthetic::render_fused;
use crate::workcell::Workcell;

/// Picks rows and their galleries.
pub(super) type Picks = (Vec<PickRow>, Vec<(String, Vec<(String, String)>)>);

/// The plan's synthetic picks: fresh viewpoints of the data set's scenes.
pub(super) fn synthetic_picks(
    models: &Models,
    plan: &DemoPlan,
    img: &Path,
    mut rrd: Option<&mut Recording>,
    progress: &mut DemoProgress<'_>,
) -> anyhow::Result<Picks> {
    let (mut picks, mut galleries) = (Vec::new(), Vec::new());
    let scenes = (plan.synthetic_frames / plan.views_per_scene) as u64;
    for k in 0..plan.synthetic_picks {
        progress("synthetic picks", k, plan.synthetic_picks);
        let scene_seed = plan.scene_seed + k as u64 % scenes;
        let (row, gallery) = synthetic_pick(models, img, scene_seed, 5000 + k as u64, k == 0, rrd.as_deref_mut())?;
        picks.push(row);
        galleries.extend(gallery);
    }
    Ok((picks, galleries))
}

/// Every object of the real bin picked in each held-out frame.
pub(super) fn real_picks(
    models: &Models,
    real_dir: &Path,
    real: &DataSet,
    real_test: &[usize],
    img: &Path,
    mut rrd: Option<&mut Recording>,
    progress: &mut DemoProgress<'_>,
) -> anyhow::Result<Picks> {
    let (mut picks, mut galleries) = (Vec::new(), Vec::new());
    let scene = ApcScene::open(real_dir)?;
    for (k, &i) in real_test.iter().enumerate() {
        progress("real picks", k, real_test.len());
        let frame: usize = real.frames[i].name.trim_start_matches("frame-").parse()?;
        for (j, object) in scene.info().objects.iter().enumerate() {
            let (row, gallery) = real_pick(models, &scene, img, frame, object, k == 0 && j == 0, rrd.as_deref_mut())?;
            picks.push(row);
            galleries.extend(gallery);
        }
    }
    Ok((picks, galleries))
}

type Gallery = Option<(String, Vec<(String, String)>)>;

/// Pictures of every stage of one pick.
fn stage_gallery(
    img: &Path,
    prefix: &str,
    rgb: &rgbd_fusion::RgbImage,
    trace: &PickTrace,
    extra: Vec<(String, rgbd_fusion::RgbImage)>,
) -> anyhow::Result<Vec<(String, String)>> {
    let p = &trace.perception;
    let mut items = vec![(save(img, &format!("{prefix}-colour.png"), rgb)?, "colour (upper camera)".to_owned())];
    for (caption, picture) in extra {
        let name = format!("{prefix}-{}.png", caption.split(' ').next().unwrap_or("x").replace(['(', ')', ','], ""));
        items.push((save(img, &name, &picture)?, caption));
    }
    items.push((
        save(img, &format!("{prefix}-filled.png"), &depth_picture(&trace.depth.depth))?,
        "depth after the TGV fill".into(),
    ));
    items.push((save(img, &format!("{prefix}-hha.png"), &trace.depth.image)?, "HHA of the filled depth".into()));
    items.push((
        save(img, &format!("{prefix}-detections.png"), &detections_picture(rgb, &p.detections, MIN_DETECTION_SCORE))?,
        format!(
            "detections (score ≥ {MIN_DETECTION_SCORE}): {} boxes",
            p.detections.iter().filter(|d| d.score >= MIN_DETECTION_SCORE).count()
        ),
    ));
    let known: Option<Vec<usize>> = None;
    items.push((
        save(
            img,
            &format!("{prefix}-segmentation.png"),
            &labels_picture(rgb, &p.segmentation.labels(known.as_deref())?),
        )?,
        "segmentation alone (uninformed arg-max)".into(),
    ));
    items.push((
        save(img, &format!("{prefix}-combined.png"), &labels_picture(rgb, &p.labels))?,
        "detection + segmentation (informed)".into(),
    ));
    Ok(items)
}

fn synthetic_pick(
    models: &Models,
    img: &Path,
    scene_seed: u64,
    seed: u64,
    gallery: bool,
    rrd: Option<&mut Recording>,
) -> anyhow::Result<(PickRow, Gallery)> {
    let v = render_fused(SceneKind::Shelf, scene_seed, seed)?;
    let up = &v.frame.units[0];
    let (obj, _) = v
        .scene
        .objects
        .iter()
        .zip(&up.objects)
        .filter(|(o, _)| o.class_id > 0)
        .max_by_key(|(_, t)| t.visible_pixels)
        .context("empty scene")?;
    let c = &v.scene.container;
    let cell =
        Workcell::shelf(c.world_from_container * Translation3::new(-0.5 * c.size_m.x, 0.0, 0.0), 'E', Some(c.size_m))?;
    let known = v.known_classes();
    let name = format!("scene {scene_seed}, view {seed}");
    let view = PickView {
        name: &name,
        frame: seed as usize,
        rgb: &up.color,
        depth: &v.fused,
        weight: Some(&v.weight),
        cam: v.camera(),
        world_from_camera: v.world_from_camera(),
        known: &known,
    };
    let trace = pick_view(models, &view, cell, obj.class_name)?;
    let truth: Vec<f32> = up.instance.iter().map(|&i| f32::from(u8::from(i == obj.instance_id))).collect();
    let mut row = row_of("synthetic", name.clone(), obj.class_name, &trace, format!("synthetic-{seed}-grasp.png"));
    // The sensor front end ran before the pick: stereo and fusion of the two units.
    if row.error.is_none() {
        row.stages_ms.insert("stereo".into(), v.stereo_ms);
        row.stages_ms.insert("fusion".into(), v.fusion_ms);
        row.total_ms = row.total_ms.map(|t| t + v.stereo_ms + v.fusion_ms);
        row.stages_ms.insert("total".into(), row.total_ms.unwrap_or_default());
    }
    if let Ok(r) = &trace.result {
        let contact = nalgebra::Point3::from(nalgebra::Vector3::from(r.grasp.contact_m));
        row.contact_error_m = Some(obj.mesh.distance_to(&obj.world_from_object, contact));
        let [u, w] = r.grasp.pixel;
        row.on_object = Some(truth[(w * up.color.width() + u) as usize] > 0.5);
    }
    let class = models.classes().iter().position(|n| n == obj.class_name).unwrap_or(0);
    let picture =
        grasp_picture(&up.color, &trace.perception.mask(class), v.camera(), &v.world_from_camera(), grasp_of(&trace));
    save(img, &row.picture, &picture)?;
    if let Some(rrd) = rrd {
        let mut sensors: Vec<(String, SensorImage<'_>)> = v
            .frame
            .units
            .iter()
            .enumerate()
            .map(|(k, u)| (format!("sr300_{k}_raw_depth"), SensorImage::Depth(&u.depth_sensor)))
            .collect();
        sensors.push(("stereo_depth".into(), SensorImage::Depth(&v.stereo)));
        sensors.push(("fused_depth".into(), SensorImage::Depth(&v.fused)));
        let view = RecordedView {
            title: format!("synthetic {name}, {}", obj.class_name),
            rgb: &up.color,
            cam: v.camera(),
            world_from_camera: v.world_from_camera(),
            sensors,
        };
        rrd.log_pick(&view, &trace)?;
    }
    let gallery = if gallery {
        let mut extra = Vec::new();
        for (k, u) in v.frame.units.iter().enumerate() {
            let which = if k == 0 { "upper" } else { "lower (rotated 180°)" };
            extra.push((format!("raw{k} SR300 depth, {which} unit, its depth camera"), depth_picture(&u.depth_sensor)));
        }
        extra.push(("stereo depth between the colour cameras".to_owned(), depth_picture(&v.stereo)));
        extra.push(("fused depth (two SR300 + stereo)".to_owned(), depth_picture(&v.fused)));
        extra.push(("truth depth (scene-sim ground truth)".to_owned(), depth_picture(&up.depth_exact_color)));
        let mut items = stage_gallery(img, &format!("synthetic-{seed}"), &up.color, &trace, extra)?;
        items.push((row.picture.clone(), format!("target {} and the chosen grasp", obj.class_name)));
        Some((format!("Synthetic shelf scene {scene_seed}, new viewpoint {seed}: every stage"), items))
    } else {
        None
    };
    Ok((row, gallery))
}

fn real_pick(
    models: &Models,
    scene: &ApcScene,
    img: &Path,
    frame: usize,
    object: &str,
    gallery: bool,
    rrd: Option<&mut Recording>,
) -> anyhow::Result<(PickRow, Gallery)> {
    let trace = pick(models, scene.dir(), frame, object)?;
    let index = scene.frames().iter().position(|f| *f == format!("frame-{frame:06}")).context("frame")?;
    let rgb = scene.color(index)?;
    let cam = scene.color_intrinsics(rgb.width(), rgb.height())?;
    let name = format!("frame-{frame:06}");
    let pose = *scene.info().camera_pose(&name).context("camera pose")?;
    let class = models.classes().iter().position(|n| n == object).context("object")?;
    let truth = scene.class_labels(index, models.classes().len())?;
    let mut row = row_of("real", format!("frame-{frame:06}"), object, &trace, format!("real-{frame}-{object}.png"));
    if let Ok(r) = &trace.result {
        row.on_object = Some(truth.get(r.grasp.pixel[0], r.grasp.pixel[1]) == Some((class + 1) as u16));
    }
    save(img, &row.picture, &grasp_picture(&rgb, &trace.perception.mask(class), &cam, &pose, grasp_of(&trace)))?;
    if let Some(rrd) = rrd {
        let raw = scene.raw_depth(index)?;
        let view = RecordedView {
            title: format!("real {name}, {object}"),
            rgb: &rgb,
            cam: &cam,
            world_from_camera: pose,
            sensors: vec![("sr300_raw_depth".into(), SensorImage::Depth(&raw))],
        };
        rrd.log_pick(&view, &trace)?;
    }
    let gallery = if gallery {
        let raw = scene.raw_depth(index)?;
        let extra = vec![
            ("raw SR300 depth (depth camera)".to_owned(), depth_picture(&raw)),
            ("registered depth (colour camera)".to_owned(), depth_picture(&scene.registered_depth(index)?)),
            ("truth labels".to_owned(), labels_picture(&rgb, &truth)),
        ];
        let mut items = stage_gallery(img, &format!("real-{frame}"), &rgb, &trace, extra)?;
        items.push((row.picture.clone(), format!("target {object} and the chosen grasp")));
        Some((format!("Real APC bin, frame {frame}: every stage"), items))
    } else {
        None
    };
    Ok((row, gallery))
}

fn grasp_of(trace: &PickTrace) -> Option<(nalgebra::Point3<f64>, nalgebra::Vector3<f64>)> {
    trace.result.as_ref().ok().map(|r| {
        (nalgebra::Point3::from(nalgebra::Vector3::from(r.grasp.contact_m)), nalgebra::Vector3::from(r.grasp.approach))
    })
}

fn row_of(source: &str, frame: String, object: &str, trace: &PickTrace, picture: String) -> PickRow {
    let r = trace.result.as_ref();
    PickRow {
        source: source.into(),
        frame,
        object: object.into(),
        error: r.err().map(|e| format!("{e:#}")),
        pixel: r.ok().map(|r| r.grasp.pixel),
        on_object: None,
        contact_error_m: None,
        heuristic: r.ok().map(|r| format!("{:?}", r.grasp.heuristic).to_lowercase()),
        total_ms: r.ok().and_then(|r| r.stages_ms.get("total").copied()),
        stages_ms: r.ok().map(|r| r.stages_ms.clone()).unwrap_or_default(),
        picture,
    }
}
