//! The recording on the rerun SDK (feature `rerun`).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use nalgebra::{Isometry3, Point2};
use rgbd_fusion::viz::label_color;
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, RgbImage};
use seg_net::Detection;

use super::{APPROACH_M, POINT_STEP, RecordedView, SensorImage};
use crate::perceive::Perception;
use crate::pick::PickTrace;
use crate::prepare::PreparedDepth;
use crate::report::MIN_DETECTION_SCORE;

/// An open `.rrd` recording. It is written to `PATH.partial` and renamed to
/// its path by [`finish`](Self::finish), so an interrupted run never leaves
/// a recording that looks complete.
pub struct Recording {
    rec: rerun::RecordingStream,
    partial: PathBuf,
    path: PathBuf,
    classes: Vec<String>,
    robot: ur10_kinematics::robot::Ur10Suction,
    step: i64,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording").field("path", &self.path).field("step", &self.step).finish_non_exhaustive()
    }
}

fn entity_part(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect()
}

fn rgba(label: u16) -> rerun::Rgba32 {
    let [r, g, b] = label_color(label);
    rerun::Rgba32::from_rgb(r, g, b)
}

/// A colour image that is logged again at every step, as a PNG blob
/// (lossless; a fraction of the raw bytes). Not for entities under a
/// `Clear`: the rerun 0.36 viewer keeps showing a cleared encoded image.
fn png_image(img: &RgbImage) -> anyhow::Result<rerun::EncodedImage> {
    let png = rgbd_fusion::io::encode_rgb_png(img).context("encoding an image of the recording")?;
    Ok(rerun::EncodedImage::from_file_contents(png).with_media_type(rerun::MediaType::png()))
}

/// A colour image as raw pixels (a sensor's own image, cleared each step).
fn raw_image(img: &RgbImage) -> rerun::Image {
    rerun::Image::from_rgb24(img.as_raw().to_vec(), [img.width(), img.height()])
}

/// Stored depth units per metre: depth images are logged as 16-bit
/// millimetres.
const DEPTH_UNITS_PER_M: f32 = 1000.0;

/// `depth` in whole millimetres (rounded), 0 where it is missing, under
/// half a millimetre, or beyond 16 bits of millimetres (65.535 m); the
/// viewer draws 0 as missing.
fn depth_mm(depth: &DepthImage) -> Vec<u16> {
    let encoding = rgbd_fusion::io::DepthEncoding::MILLIMETRES;
    depth.as_slice().iter().map(|&z| encoding.encode(z).unwrap_or(0)).collect()
}

/// The depth image as 16-bit millimetres (module doc): half the bytes of
/// `f32` metres before the SDK's compression. Raw, not a PNG blob, so that
/// a `Clear` hides it in the viewer.
fn depth_image(depth: &DepthImage) -> rerun::DepthImage {
    let bytes: Vec<u8> = depth_mm(depth).into_iter().flat_map(u16::to_le_bytes).collect();
    rerun::DepthImage::from_data_type_and_bytes(bytes, [depth.width(), depth.height()], rerun::ChannelDatatype::U16)
        .with_meter(DEPTH_UNITS_PER_M)
}

fn segmentation_image(labels: &ClassMap) -> rerun::SegmentationImage {
    let bytes: Vec<u8> = labels.as_slice().iter().flat_map(|v| v.to_le_bytes()).collect();
    rerun::SegmentationImage::new(
        bytes,
        rerun::components::ImageFormat::segmentation([labels.width(), labels.height()], rerun::ChannelDatatype::U16),
    )
}

/// The detections drawn: those scoring at least [`MIN_DETECTION_SCORE`].
fn shown(dets: &[Detection]) -> impl Iterator<Item = &Detection> {
    dets.iter().filter(|d| d.score >= MIN_DETECTION_SCORE)
}

fn f32x3(v: nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn transform(pose: &Isometry3<f64>) -> rerun::Transform3D {
    let q = pose.rotation.quaternion().coords;
    rerun::Transform3D::from_translation_rotation(
        f32x3(pose.translation.vector),
        rerun::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

impl Recording {
    /// Creates `path` (via `path.partial`) for a setup with `classes`
    /// (0-based names; label `k + 1` is `classes[k]`).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(path: &Path, classes: &[String]) -> anyhow::Result<Self> {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let rec = rerun::RecordingStreamBuilder::new("clutter")
            .save(&partial)
            .with_context(|| format!("creating the rerun recording {}", partial.display()))?;
        let recording = Recording {
            rec,
            partial,
            path: path.to_owned(),
            classes: classes.to_vec(),
            robot: ur10_kinematics::robot::Ur10Suction::new(),
            step: 0,
        };
        recording.log_static()?;
        Ok(recording)
    }

    fn log_static(&self) -> anyhow::Result<()> {
        self.rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let mut context = vec![rerun::datatypes::ClassDescriptionMapElem::from((0, "background", rgba(0)))];
        for (k, name) in self.classes.iter().enumerate() {
            let label = u16::try_from(k + 1).context("more than 65 535 classes")?;
            context.push((label, name.as_str(), rgba(label)).into());
        }
        let context = rerun::AnnotationContext::new(context);
        self.rec.log_static("world", &context)?;
        self.rec.log_static("sensors", &context)?;
        Ok(())
    }

    /// Picks and frames logged so far.
    pub fn logged(&self) -> i64 {
        self.step
    }

    /// Logs one pick at the next step of the `pick` timeline (module doc).
    ///
    /// # Errors
    /// Images that disagree with the camera; a failed write.
    pub fn log_pick(&mut self, view: &RecordedView<'_>, trace: &PickTrace) -> anyhow::Result<()> {
        self.rec.set_time_sequence("pick", self.step);
        self.step += 1;
        self.log_perception(view, &trace.depth, &trace.perception)?;
        self.log_result(view, trace)
    }

    /// Logs the perception of one frame (no grasp) at `frame` on the
    /// `frame` timeline, e.g. for `clutter run`.
    ///
    /// # Errors
    /// Images that disagree with the camera; a failed write.
    pub fn log_frame(
        &mut self,
        view: &RecordedView<'_>,
        frame: i64,
        depth: &PreparedDepth,
        perception: &Perception,
    ) -> anyhow::Result<()> {
        self.rec.set_time_sequence("frame", frame);
        self.step += 1;
        self.log_perception(view, depth, perception)?;
        let mut text = format!("# {}\n\n", view.title);
        for d in shown(&perception.detections) {
            text += &format!("- {} {:.2} at {:.0?}\n", self.class_name(d.class), d.score, d.bbox);
        }
        self.rec.log("pick", &rerun::TextDocument::new(text).with_media_type(rerun::MediaType::markdown()))?;
        Ok(())
    }

    fn log_perception(&self, view: &RecordedView<'_>, depth: &PreparedDepth, p: &Perception) -> anyhow::Result<()> {
        let rec = &self.rec;
        let cam = view.cam;
        rec.log("world/camera", &transform(&view.world_from_camera))?;
        rec.log(
            "world/camera/image",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [cam.fx() as f32, cam.fy() as f32],
                [cam.width() as f32, cam.height() as f32],
            )
            .with_principal_point([cam.cx() as f32, cam.cy() as f32]),
        )?;
        rec.log("world/camera/image/colour", &png_image(view.rgb)?)?;
        rec.log("world/camera/image/segmentation", &segmentation_image(&p.segmentation.labels(None)?))?;
        rec.log("world/camera/image/combined", &segmentation_image(&p.labels))?;
        rec.log("world/camera/image/detections", &self.boxes(&p.detections))?;
        rec.log("world/camera/points", &points(&depth.depth, cam, view.rgb)?)?;
        // A sensor of an earlier step that this view lacks must not linger.
        rec.log("sensors", &rerun::Clear::recursive())?;
        rec.log("sensors/filled_depth", &depth_image(&depth.depth))?;
        for (name, img) in &view.sensors {
            let entity = format!("sensors/{}", entity_part(name));
            match img {
                SensorImage::Depth(d) => rec.log(entity, &depth_image(d))?,
                SensorImage::Colour(c) => rec.log(entity, &raw_image(c))?,
            }
        }
        rec.log("sensors/encoded_depth", &png_image(&depth.image)?)?;
        Ok(())
    }

    /// Name of 0-based `class` ("?" for one outside the list).
    fn class_name(&self, class: usize) -> &str {
        self.classes.get(class).map_or("?", String::as_str)
    }

    fn boxes(&self, dets: &[Detection]) -> rerun::Boxes2D {
        let kept: Vec<&Detection> = shown(dets).collect();
        rerun::Boxes2D::from_mins_and_sizes(
            kept.iter().map(|d| [d.bbox[0], d.bbox[1]]),
            kept.iter().map(|d| [d.bbox[2] - d.bbox[0], d.bbox[3] - d.bbox[1]]),
        )
        .with_class_ids(kept.iter().map(|d| u16::try_from(d.class + 1).unwrap_or(u16::MAX)))
        .with_labels(kept.iter().map(|d| format!("{} {:.2}", self.class_name(d.class), d.score)))
    }

    fn log_result(&self, view: &RecordedView<'_>, trace: &PickTrace) -> anyhow::Result<()> {
        let rec = &self.rec;
        let text = match &trace.result {
            Ok(r) => {
                let g = &r.grasp;
                let contact = nalgebra::Vector3::from(g.contact_m);
                let approach = nalgebra::Vector3::from(g.approach);
                let tail = contact - approach * f64::from(APPROACH_M);
                rec.log(
                    "world/grasp",
                    &rerun::Arrows3D::from_vectors([f32x3(approach * f64::from(APPROACH_M))])
                        .with_origins([f32x3(tail)])
                        .with_labels([r.object.as_str()]),
                )?;
                let world_from_base = trace.cell.base_from_world.inverse();
                let links = self.robot.chain().link_poses(&r.joints)?;
                let strip: Vec<[f32; 3]> = std::iter::once(world_from_base)
                    .chain(links.iter().map(|l| world_from_base * l))
                    .map(|pose| f32x3(pose.translation.vector))
                    .collect();
                rec.log("world/robot", &rerun::LineStrips3D::new([strip]))?;
                let stages: Vec<String> = r.stages_ms.iter().map(|(k, v)| format!("{k} {v:.0}")).collect();
                format!(
                    "# {}\n\nobject **{}**: grasp pixel ({}, {}), {:?}, support {:.2}\n\ncontact {:.3?} m, approach {:.2?}\n\njoints {:.3?}\n\nstage ms: {}\n",
                    view.title,
                    r.object,
                    g.pixel[0],
                    g.pixel[1],
                    g.heuristic,
                    g.support,
                    g.contact_m,
                    g.approach,
                    r.joints,
                    stages.join(", ")
                )
            }
            Err(e) => {
                rec.log("world/grasp", &rerun::Clear::recursive())?;
                rec.log("world/robot", &rerun::Clear::recursive())?;
                format!("# {}\n\nno pick: {e:#}\n", view.title)
            }
        };
        rec.log("pick", &rerun::TextDocument::new(text).with_media_type(rerun::MediaType::markdown()))?;
        Ok(())
    }

    /// Flushes the recording and moves it to its path.
    ///
    /// # Errors
    /// A failed flush or rename.
    pub fn finish(self) -> anyhow::Result<PathBuf> {
        self.rec.flush_blocking().context("writing the rerun recording")?;
        drop(self.rec);
        std::fs::rename(&self.partial, &self.path)
            .with_context(|| format!("moving {} to {}", self.partial.display(), self.path.display()))?;
        Ok(self.path)
    }
}

/// Every [`POINT_STEP`]th pixel of `depth` in x and y, back-projected in
/// the camera frame and coloured from `rgb` (same size as `depth`).
fn points(depth: &DepthImage, cam: &CameraIntrinsics, rgb: &RgbImage) -> anyhow::Result<rerun::Points3D> {
    depth.check_size(cam.width(), cam.height(), "depth image vs intrinsics")?;
    depth.check_size(rgb.width(), rgb.height(), "depth image vs colour image")?;
    let (w, h) = (depth.width(), depth.height());
    let mut pts = Vec::new();
    let mut cols = Vec::new();
    for y in (0..h).step_by(POINT_STEP as usize) {
        for x in (0..w).step_by(POINT_STEP as usize) {
            let z = depth.as_slice()[(y * w + x) as usize];
            if z.is_nan() || z <= 0.0 {
                continue;
            }
            let p = cam.back_project(Point2::new(f64::from(x), f64::from(y)), f64::from(z));
            if let (true, Some([r, g, b])) = (p.coords.iter().all(|v| v.is_finite()), rgb.pixel(x, y)) {
                pts.push([p.x as f32, p.y as f32, p.z as f32]);
                cols.push(rerun::Color::from_rgb(r, g, b));
            }
        }
    }
    Ok(rerun::Points3D::new(pts).with_colors(cols).with_radii([0.002]))
}

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, BTreeSet};

    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, RgbImage};
    use seg_net::{ClassScores, Detection};

    use super::{RecordedView, Recording, SensorImage};
    use crate::perceive::Perception;
    use crate::pick::{GraspReport, PickResult, PickTrace};
    use crate::prepare::PreparedDepth;
    use crate::workcell::Workcell;

    const W: u32 = 8;
    const H: u32 = 6;

    /// A hand-made pick on an 8 × 6 frame: depth 0.5 m except one missing
    /// pixel, class 1 on the left half, one detection above the score
    /// threshold and one below it; `Ok` with a grasp or a failure.
    fn trace(ok: bool) -> PickTrace {
        let n = (W * H) as usize;
        let mut depth = vec![0.5f32; n];
        depth[0] = 0.0; // (0, 0): missing, not a point
        let labels: Vec<u16> = (0..n).map(|i| u16::from((i as u32 % W) < W / 2)).collect();
        let planes: Vec<f32> = (0..2).flat_map(|c| labels.iter().map(move |&l| f32::from(u8::from(l == c)))).collect();
        let scores = ClassScores::new(W, H, 2, planes).unwrap();
        let det = |score| Detection { bbox: [0.0, 0.0, 3.0, 5.0], class: 0, score, class_probs: vec![] };
        let result = if ok {
            Ok(PickResult {
                object: "duck".into(),
                frame: 3,
                grasp: GraspReport {
                    pixel: [1, 2],
                    contact_m: [0.1, 0.2, 0.5],
                    approach: [0.0, 0.0, -1.0],
                    heuristic: grasp_select::Heuristic::Top,
                    score: 1.0,
                    support: 0.9,
                    bend_rad: 0.0,
                },
                joints: [0.0, -1.5, 1.5, -1.5, -1.5, 0.0, 0.1, 0.0],
                motion_s: 2.0,
                mask_pixels: 24,
                floor_shift_m: 0.0,
                stages_ms: BTreeMap::from([("total".into(), 10.0)]),
            })
        } else {
            Err(anyhow::anyhow!("no grasp seals"))
        };
        PickTrace {
            depth: PreparedDepth {
                depth: DepthImage::from_vec(W, H, depth).unwrap(),
                image: RgbImage::from_vec(W, H, vec![7; 3 * n]).unwrap(),
                fill_ms: 0.0,
                encode_ms: 0.0,
            },
            perception: Perception {
                detections: vec![det(0.9), det(0.1)],
                segmentation: scores.clone(),
                combined: scores,
                labels: ClassMap::new(W, H, labels).unwrap(),
                detector_ms: 0.0,
                segmenter_ms: 0.0,
                nets_ms: 0.0,
                combine_ms: 0.0,
            },
            cell: Workcell::shelf(Isometry3::identity(), 'E', None).unwrap(),
            result,
        }
    }

    /// Every chunk of the recording at `path`, in the order written.
    fn chunks(path: &std::path::Path) -> Vec<Chunk> {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        DecoderApp::decode_eager(file)
            .unwrap()
            .filter_map(|msg| match msg.unwrap() {
                LogMsg::ArrowMsg(_, arrow) => Some(Chunk::from_arrow_msg(&arrow).unwrap()),
                _ => None,
            })
            .collect()
    }

    /// Entity path → rows of each chunk; timeline → the times logged on it.
    fn read(chunks: &[Chunk]) -> (BTreeMap<String, Vec<usize>>, BTreeMap<String, BTreeSet<i64>>) {
        let mut entities: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        let mut times: BTreeMap<String, BTreeSet<i64>> = BTreeMap::new();
        for chunk in chunks {
            for (name, column) in chunk.timelines() {
                times.entry(name.to_string()).or_default().extend(column.times_raw().iter().copied());
            }
            entities.entry(chunk.entity_path().to_string()).or_default().push(chunk.num_rows());
        }
        (entities, times)
    }

    /// Every value of component `C` (by its identifier) logged at `entity`,
    /// in the order logged.
    fn logged<C: rerun::Component>(chunks: &[Chunk], entity: &str, component: rerun::ComponentIdentifier) -> Vec<C> {
        let mut values = Vec::new();
        for chunk in chunks.iter().filter(|c| c.entity_path().to_string() == entity) {
            for row in chunk.iter_component::<C>(component) {
                values.extend(row.as_slice().iter().cloned());
            }
        }
        values
    }

    #[test]
    fn depth_is_stored_in_whole_millimetres_with_missing_as_zero() {
        let d = DepthImage::from_vec(7, 1, vec![0.5, 1.2344, 0.0, 0.0004, 0.0006, 65.535, 70.0]).unwrap();
        assert_eq!(super::depth_mm(&d), [500, 1234, 0, 0, 1, 65535, 0]);
    }

    #[test]
    fn a_recording_holds_every_stage_of_each_pick_on_the_pick_timeline() {
        let dir = std::env::temp_dir().join(format!("clutter-rrd-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("picks.rrd");
        let cam = CameraIntrinsics::new(10.0, 10.0, 3.5, 2.5, W, H).unwrap();
        let rgb = RgbImage::from_vec(W, H, vec![200; (3 * W * H) as usize]).unwrap();
        let raw = DepthImage::from_vec(4, 3, vec![1.0; 12]).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let mut rec = Recording::create(&path, &["duck".into(), "drill".into()]).unwrap();
        for ok in [true, false] {
            let view = RecordedView {
                title: format!("hand-made, ok {ok}"),
                rgb: &rgb,
                cam: &cam,
                world_from_camera: pose,
                sensors: vec![("raw depth".into(), SensorImage::Depth(&raw))],
            };
            rec.log_pick(&view, &trace(ok)).unwrap();
        }
        let t = trace(true);
        let view =
            RecordedView { title: "a frame".into(), rgb: &rgb, cam: &cam, world_from_camera: pose, sensors: vec![] };
        rec.log_frame(&view, 7, &t.depth, &t.perception).unwrap();
        assert_eq!(rec.logged(), 3);
        assert!(!path.exists(), "only the .partial file until finish");
        assert_eq!(rec.finish().unwrap(), path);
        assert!(!dir.join("picks.rrd.partial").exists());

        let chunks = chunks(&path);
        let (entities, times) = read(&chunks);
        assert_eq!(times.get("pick"), Some(&BTreeSet::from([0, 1])), "{times:?}");
        assert_eq!(times.get("frame"), Some(&BTreeSet::from([7])), "{times:?}");
        for e in [
            "/world/camera",
            "/world/camera/image",
            "/world/camera/image/colour",
            "/world/camera/image/segmentation",
            "/world/camera/image/combined",
            "/world/camera/image/detections",
            "/world/camera/points",
            "/world/grasp",
            "/world/robot",
            "/sensors/raw_depth",
            "/sensors/encoded_depth",
            "/sensors/filled_depth",
            "/pick",
        ] {
            assert!(entities.contains_key(e), "{e} missing from {entities:?}");
        }

        // Colour and HHA are PNG blobs that decode to what was logged; depth
        // is 16-bit millimetres.
        let blob = rerun::EncodedImage::descriptor_blob().component;
        let colour: Vec<rerun::components::Blob> = logged(&chunks, "/world/camera/image/colour", blob);
        assert_eq!(colour.len(), 3, "one colour image per pick and frame");
        for b in &colour {
            assert_eq!(rgbd_fusion::io::decode_rgb(&b.0.0, "colour").unwrap(), rgb);
        }
        let media: Vec<rerun::components::MediaType> =
            logged(&chunks, "/world/camera/image/colour", rerun::EncodedImage::descriptor_media_type().component);
        assert!(!media.is_empty() && media.iter().all(|m| m.as_str() == "image/png"), "{media:?}");
        let buffer = rerun::DepthImage::descriptor_buffer().component;
        let filled: Vec<rerun::components::ImageBuffer> = logged(&chunks, "/sensors/filled_depth", buffer);
        assert_eq!(filled.len(), 3);
        let mm: Vec<u8> = super::depth_mm(&t.depth.depth).into_iter().flat_map(u16::to_le_bytes).collect();
        assert_eq!(&mm[..4], &[0, 0, 0xf4, 0x01], "missing, then 0.5 m = 500 mm");
        for b in &filled {
            assert_eq!(&b.0.0[..], &mm[..], "the filled depth in 16-bit millimetres");
        }
        let meter: Vec<rerun::components::DepthMeter> =
            logged(&chunks, "/sensors/filled_depth", rerun::DepthImage::descriptor_meter().component);
        assert!(!meter.is_empty() && meter.iter().all(|m| m.0.0 == 1000.0), "{meter:?}");
        let raw_depth: Vec<rerun::components::ImageBuffer> = logged(&chunks, "/sensors/raw_depth", buffer);
        assert_eq!(raw_depth.len(), 2, "the raw sensor of the two picks");
        assert!(raw_depth.iter().all(|b| b.0.0.len() == 2 * 12), "4 × 3 pixels of 16 bits");
        let hha: Vec<rerun::components::Blob> = logged(&chunks, "/sensors/encoded_depth", blob);
        assert_eq!(hha.len(), 3);
        assert_eq!(rgbd_fusion::io::decode_rgb(&hha[0].0.0, "hha").unwrap(), t.depth.image);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn points_skip_missing_depth_and_boxes_skip_low_scores() {
        let cam = CameraIntrinsics::new(10.0, 10.0, 3.5, 2.5, W, H).unwrap();
        let rgb = RgbImage::from_vec(W, H, vec![200; (3 * W * H) as usize]).unwrap();
        let t = trace(true);
        let pts = super::points(&t.depth.depth, &cam, &rgb).unwrap();
        // 4 × 3 kept pixels of 8 × 6, less the missing (0, 0).
        assert_eq!(pts.positions.as_ref().map(|p| p.array.len()), Some(11));
        let small = RgbImage::from_vec(4, 3, vec![0; 36]).unwrap();
        assert!(super::points(&t.depth.depth, &cam, &small).is_err());
        // Of the detections at 0.9 and 0.1 only the first is drawn.
        let dir = std::env::temp_dir().join(format!("clutter-rrd-boxes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rec = Recording::create(&dir.join("b.rrd"), &["duck".into()]).unwrap();
        let boxes = rec.boxes(&t.perception.detections);
        assert_eq!(boxes.half_sizes.as_ref().map(|a| a.array.len()), Some(1));
        assert_eq!(boxes.labels.as_ref().map(|a| a.array.len()), Some(1));
        rec.finish().unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }
}
