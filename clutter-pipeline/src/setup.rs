//! The shipped setups of the paper's system (`setups/picking.json`, its
//! slower `picking-accurate` variant, `setups/disaster.json`) and reading a
//! user's own: which sensor, how depth
//! enters the nets, the detector's input size, the training budgets, the
//! combination rule, the container and whether a grasp is planned.
//!
//! Unknown or missing fields are errors that name the field and the file.

use std::path::Path;

use anyhow::{Context as _, bail};
use serde::{Deserialize, Serialize};

/// The shipped picking setup (APC 2016 shelf and tote).
pub const PICKING_JSON: &str = include_str!("../setups/picking.json");
/// The shipped disaster-response setup (CENTAURO workbench).
pub const DISASTER_JSON: &str = include_str!("../setups/disaster.json");

/// The names [`Setup::named`] knows: `picking` (`setups/picking.json`),
/// `picking-accurate` (the same with both nets in their best measured
/// configuration, [`Setup::accurate`]) and `disaster`
/// (`setups/disaster.json`).
pub const SHIPPED_SETUPS: [&str; SHIPPED.len()] = {
    let mut names = [""; SHIPPED.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = SHIPPED[i].0;
        i += 1;
    }
    names
};

/// How a shipped setup is built.
type BuildSetup = fn() -> anyhow::Result<Setup>;

/// The shipped setups, name and how it is built: the one list
/// [`SHIPPED_SETUPS`] and [`Setup::named`] both read.
const SHIPPED: [(&str, BuildSetup); 3] = [
    ("picking", || Setup::parse(PICKING_JSON, "setups/picking.json (shipped)")),
    ("picking-accurate", || Ok(Setup::parse(PICKING_JSON, "setups/picking.json (shipped)")?.accurate())),
    ("disaster", || Setup::parse(DISASTER_JSON, "setups/disaster.json (shipped)")),
];

/// The sensor rig the setup was built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Two SR300 units (the lower rotated 180°) and stereo between their colour cameras.
    DualSr300,
    /// One Kinect v2.
    KinectV2,
}

/// How depth enters both networks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthEncoding {
    /// HHA (Gupta et al. 2014).
    Hha,
    /// Raw depth replicated to three channels, `min_m..max_m` → 1..255.
    Raw {
        /// Depth mapped to 1, m.
        min_m: f32,
        /// Depth mapped to 255, m.
        max_m: f32,
    },
}

impl DepthEncoding {
    /// The segmenter's depth input for this encoding.
    pub fn seg_input(self) -> seg_net::DepthInput {
        match self {
            Self::Hha => seg_net::DepthInput::Hha,
            Self::Raw { min_m, max_m } => seg_net::DepthInput::RawDepth { min_m, max_m },
        }
    }
}

/// The detector's part of a setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSetup {
    /// Input longest side, px (paper: 720; the disaster setup 720, 1080 or 1470).
    pub longest_side_px: usize,
    /// Concatenate the depth image, pooled to the feature grid, to the features.
    pub hha_concat: bool,
    /// Add the RGB-D segment proposals of `rgbd-fusion` to the RPN's.
    pub rgbd_proposals: bool,
    /// Backbone blocks fine-tuned with the detector's heads
    /// (`densecap_net::DenseCapConfig::tuned_blocks`; 0 = frozen backbone,
    /// the default when the field is absent).
    #[serde(default)]
    pub tuned_blocks: usize,
    /// Stride of the RPN's and RoI sampler's features, 16 or 8
    /// (`densecap_net::DenseCapConfig::feature_stride`; 16 when absent).
    #[serde(default = "default_feature_stride")]
    pub feature_stride: usize,
    /// One anchor octave below DenseCap's 12
    /// (`densecap_net::anchors::scaled_anchors_with_small`; off when absent).
    #[serde(default)]
    pub small_anchors: bool,
    /// Width of a separate box-refinement branch in the recognition head
    /// (`densecap_net::DenseCapConfig::box_branch`, 0 for none;
    /// `densecap_net::config::DEFAULT_BOX_BRANCH`, `DenseCapConfig::fast`'s,
    /// when absent).
    #[serde(default = "default_box_branch")]
    pub box_branch: usize,
    /// Multiplies the detector's two box-regression loss weights
    /// (`densecap_net::train::LossWeights::mid_box`, `end_box`; 1 when
    /// absent). The densecap-net README measured a 256-wide box branch as
    /// good at 1 as at 10.
    #[serde(default = "default_box_loss_scale")]
    pub box_loss_scale: f32,
    /// Passes of the recognition head's box refinement at test time
    /// (`densecap_net::InferenceParams::refine_passes`, 1–4; DenseCap's 1
    /// when absent). Test time only: a model trained under one count runs
    /// under another. The densecap-net README measured 2 passes at
    /// +0.008 to +0.022 mAP for about +95 ms per 720 × 405 image with
    /// long-trained models; the demo's short-trained model lost
    /// localisation F1 with them (this crate's README).
    #[serde(default = "default_refine_passes")]
    pub refine_passes: usize,
    /// Box voting after the detector's final NMS
    /// (`densecap_net::InferenceParams::box_voting`; off, DenseCap's, when
    /// absent). Test time only, like `refine_passes`. The densecap-net
    /// README measured +0.006 to +0.016 mAP with its best model (two
    /// seeds), AP75 slightly down.
    #[serde(default)]
    pub box_voting: bool,
    /// Test-time flip (`densecap_net::InferenceParams::flip_test`; off,
    /// DenseCap's, when absent): the detector also runs on the mirrored
    /// image and the two views' boxes meet in one NMS. Test time only. The
    /// densecap-net README measured its gain and its cost (twice the
    /// detector's time, which the segmenter's no longer hides).
    #[serde(default)]
    pub flip_test: bool,
    /// Training epochs of `clutter train`.
    pub epochs: usize,
    /// Training epochs of `clutter demo` (its time budget).
    pub demo_epochs: usize,
}

impl DetectorSetup {
    /// `base` with this setup's test-time choices (refinement passes, box
    /// voting, test-time flip): what a model trained under any setup runs
    /// with under this one.
    pub fn test_time(&self, base: densecap_net::InferenceParams) -> densecap_net::InferenceParams {
        densecap_net::InferenceParams {
            refine_passes: self.refine_passes,
            box_voting: self.box_voting,
            flip_test: self.flip_test,
            ..base
        }
    }

    /// This setup with its test-time choices at their defaults (what
    /// training sees).
    fn without_test_time(&self) -> Self {
        let defaults = densecap_net::InferenceParams::default();
        Self {
            refine_passes: defaults.refine_passes,
            box_voting: defaults.box_voting,
            flip_test: defaults.flip_test,
            ..self.clone()
        }
    }
}

fn default_feature_stride() -> usize {
    densecap_net::config::FEATURE_STRIDE
}

fn default_box_branch() -> usize {
    densecap_net::config::DEFAULT_BOX_BRANCH
}

fn default_box_loss_scale() -> f32 {
    1.0
}

fn default_refine_passes() -> usize {
    densecap_net::InferenceParams::default().refine_passes
}

/// The segmenter's part of a setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmenterSetup {
    /// `fast` (frozen EfficientNet-Lite0 front) or `faithful` (the published one).
    pub preset: String,
    /// Front blocks fine-tuned with the segmenter's three layers
    /// (`seg_net::SegNetConfig::tuned_blocks`; 0 = frozen front, the
    /// default when the field is absent; the fast preset only).
    #[serde(default)]
    pub tuned_blocks: usize,
    /// Longest image side the segmenter sees, px
    /// (`seg_net::SegNetConfig::max_side_px`; the preset's 720 when
    /// absent). Larger inputs give thin objects more pixels at the
    /// segmenter's stride, at about the square of the side in time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_side_px: Option<u32>,
    /// Width of the segmenter's stride-32 context projection, 0 for none
    /// (`seg_net::SegNetConfig::context`; the preset's when absent; the
    /// fast preset only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub context: Option<usize>,
    /// Test-time flip (`seg_net::Segmenter::with_flip_test`; off when
    /// absent): the image's and its mirror's class probabilities averaged,
    /// for twice the segmenter's time. Test time only.
    #[serde(default)]
    pub flip_test: bool,
    /// Training epochs of `clutter train`.
    pub epochs: usize,
    /// Training epochs of `clutter demo`.
    pub demo_epochs: usize,
}

/// Where the objects are.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ContainerSetup {
    /// From each recording's `cam.info.txt`: `Environment` (shelf or tote),
    /// `Bin ID` (a Kiva pod bin's size) and the bin-to-world pose.
    FromScene {
        /// Inner size (depth, width, height) of a shelf bin without a Kiva bin letter, m.
        shelf_bin_size_m: [f64; 3],
        /// Inner size (length, width, height) of a tote, m.
        tote_size_m: [f64; 3],
    },
    /// No container (a workbench): no grasp planning.
    None,
}

/// One setup of the system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// Name (`picking`, `picking-accurate`, `disaster` or a user's).
    pub name: String,
    /// One line on what it is.
    pub description: String,
    /// Object classes (class id = index; label files store 6 × (id + 1)).
    pub classes: Vec<String>,
    /// Sensor rig.
    pub sensor: SensorKind,
    /// Crop of the colour image and its registered depth applied before
    /// everything else (the disaster setup's 1470 × 1035 centre of the
    /// Kinect v2 image); `null` = the whole image. Label images written by
    /// `clutter run` have the cropped size.
    #[serde(default)]
    pub crop: Option<rgbd_fusion::Crop>,
    /// Depth for both nets.
    pub depth_encoding: DepthEncoding,
    /// Fill missing depth by guided TGV before encoding it.
    pub fill_depth: bool,
    /// Detector.
    pub detector: DetectorSetup,
    /// Segmenter.
    pub segmenter: SegmenterSetup,
    /// How detection and segmentation are joined.
    pub combine: seg_net::CombineRule,
    /// Restrict both nets to the objects known to be in the container.
    pub informed: bool,
    /// The container.
    pub container: ContainerSetup,
    /// Plan a suction grasp and the arm motion to it.
    pub grasp: bool,
}

impl Setup {
    /// A shipped setup by name (one of [`SHIPPED_SETUPS`]), or a JSON file
    /// when `name` is a path that exists.
    ///
    /// # Errors
    /// An unknown name, an unreadable file, a field that is missing, unknown
    /// or of the wrong type (the error names it and the file), values out of range.
    pub fn named(name: &str) -> anyhow::Result<Self> {
        if let Some((_, build)) = SHIPPED.iter().find(|(shipped, _)| *shipped == name) {
            // The accurate variant is built in code: checked like a file.
            let setup = build()?;
            setup.validate().with_context(|| format!("shipped setup {name}"))?;
            return Ok(setup);
        }
        if Path::new(name).is_file() {
            return Self::from_file(Path::new(name));
        }
        bail!("unknown setup {name:?}: expected {} or a setup JSON file", SHIPPED_SETUPS.join(", "))
    }

    /// This setup with both nets in the configuration that measured best on
    /// the scene-sim shelf (the densecap-net and seg-net READMEs): the
    /// detector on stride-8 features with its backbone's last five blocks
    /// fine-tuned, two box-refinement passes, box voting and test-time
    /// flip; the segmenter with stage 4 of both branches fine-tuned and
    /// test-time flip. Everything else (classes, sensor, epochs, the
    /// combination) is kept; the name gains `-accurate`.
    ///
    /// It trains several times longer than the shipped `picking` setup and
    /// a frame takes about twice as long (the crate's README gives both on
    /// the real bin); models trained under one are refused under the other.
    #[must_use]
    pub fn accurate(mut self) -> Self {
        self.name = format!("{}-accurate", self.name);
        self.description = format!(
            "{}; both nets in their best measured configuration (detector: stride-8 features, last 5 backbone \
             blocks fine-tuned, 2 refinement passes, box voting, test-time flip; segmenter: stage 4 fine-tuned, \
             test-time flip)",
            self.description
        );
        let d = &mut self.detector;
        (d.feature_stride, d.tuned_blocks, d.refine_passes, d.box_voting, d.flip_test) = (8, 5, 2, true, true);
        (self.segmenter.tuned_blocks, self.segmenter.flip_test) = (3, true);
        self
    }

    /// Reads a setup file.
    ///
    /// # Errors
    /// As [`Setup::named`].
    pub fn from_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading setup {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses setup JSON; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`Setup::named`].
    pub fn parse(text: &str, origin: &str) -> anyhow::Result<Self> {
        let s: Self = serde_json::from_str(text).with_context(|| format!("setup {origin}"))?;
        s.validate().with_context(|| format!("setup {origin}"))?;
        Ok(s)
    }

    /// Checks the values.
    ///
    /// # Errors
    /// The first bad field, by name.
    pub fn validate(&self) -> anyhow::Result<()> {
        if self.classes.is_empty() {
            bail!("classes: the list is empty");
        }
        if let Some(dup) = self.classes.iter().enumerate().find(|(i, c)| self.classes[..*i].contains(c)) {
            bail!("classes: {:?} is listed twice", dup.1);
        }
        if !(64..=4096).contains(&self.detector.longest_side_px) {
            bail!("detector.longest_side_px = {}: expected 64..=4096", self.detector.longest_side_px);
        }
        let scale = self.detector.box_loss_scale;
        if !(scale.is_finite() && scale >= 0.0) {
            bail!("detector.box_loss_scale = {scale}: expected a finite factor ≥ 0");
        }
        // The detector's own checks (tuned_blocks among them), its field named as the setup's.
        match self.detector_config().validate() {
            Err(densecap_net::DetectError::InvalidConfig { field, message }) => bail!("detector.{field}: {message}"),
            other => other?,
        }
        if !["fast", "faithful"].contains(&self.segmenter.preset.as_str()) {
            bail!("segmenter.preset = {:?}: expected \"fast\" or \"faithful\"", self.segmenter.preset);
        }
        // The segmenter's own checks, its field named as the setup's.
        match self.seg_config().validate() {
            Err(seg_net::SegError::InvalidConfig { field, message }) => bail!("segmenter.{field}: {message}"),
            other => other?,
        }
        if let DepthEncoding::Raw { min_m, max_m } = self.depth_encoding
            && !(min_m.is_finite() && max_m.is_finite() && 0.0 <= min_m && min_m < max_m)
        {
            bail!("depth_encoding.raw: need 0 <= min_m < max_m, got {min_m} and {max_m}");
        }
        if let ContainerSetup::FromScene { shelf_bin_size_m, tote_size_m } = self.container {
            for (name, s) in [("shelf_bin_size_m", shelf_bin_size_m), ("tote_size_m", tote_size_m)] {
                if !s.iter().all(|v| v.is_finite() && *v > 0.0) {
                    bail!("container.{name} = {s:?}: expected three positive sizes in metres");
                }
            }
        }
        if let Some(c) = self.crop
            && (c.width == 0 || c.height == 0)
        {
            bail!("crop: {}x{} is empty", c.width, c.height);
        }
        if self.grasp && self.crop.is_some() {
            bail!("crop: grasp planning works on the whole image (set crop to null or grasp to false)");
        }
        if self.grasp && self.container == ContainerSetup::None {
            bail!("grasp = true needs a container (container.kind = \"from_scene\")");
        }
        Ok(())
    }

    /// The segmenter config of this setup.
    pub fn seg_config(&self) -> seg_net::SegNetConfig {
        let classes = self.classes.clone();
        let mut c = match self.segmenter.preset.as_str() {
            "faithful" => seg_net::SegNetConfig::faithful(classes),
            _ => seg_net::SegNetConfig::fast(classes),
        };
        c.depth = self.depth_encoding.seg_input();
        c.tuned_blocks = self.segmenter.tuned_blocks;
        c.max_side_px = self.segmenter.max_side_px.unwrap_or(c.max_side_px);
        c.context = self.segmenter.context.unwrap_or(c.context);
        c
    }

    /// The detector config of this setup.
    pub fn detector_config(&self) -> densecap_net::DenseCapConfig {
        let mut c =
            densecap_net::DenseCapConfig::fast(self.classes.clone()).with_input_side(self.detector.longest_side_px);
        c.depth.hha_concat = self.detector.hha_concat;
        c.depth.external_proposals = self.detector.rgbd_proposals;
        c.tuned_blocks = self.detector.tuned_blocks;
        c.feature_stride = self.detector.feature_stride;
        c.box_branch = self.detector.box_branch;
        c.inference = self.detector.test_time(c.inference);
        if self.detector.small_anchors { c.with_small_anchors() } else { c }
    }

    /// Whether models trained under `self` are the models `other` would
    /// train: equal but for the fields only test time reads (the head's
    /// refinement passes, box voting, both nets' test-time flip, the combination rule, informed
    /// perception and grasp planning), so changing those never calls for
    /// retraining.
    pub fn trains_like(&self, other: &Setup) -> bool {
        let training = |s: &Setup| {
            let mut s = s.clone();
            s.detector = s.detector.without_test_time();
            s.segmenter.flip_test = false;
            (s.combine, s.informed, s.grasp) = (seg_net::CombineRule::Released, false, false);
            s
        };
        training(self) == training(other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped picking setup with `fields` (JSON members) added to its detector.
    fn with_detector(fields: &str) -> String {
        PICKING_JSON.replace("\"longest_side_px\": 720", &format!("\"longest_side_px\": 720, {fields}"))
    }

    /// The shipped picking setup with its segmenter's preset set to `preset` and `fields` added.
    fn with_segmenter(preset: &str, fields: &str) -> String {
        PICKING_JSON.replace("\"preset\": \"fast\"", &format!("\"preset\": \"{preset}\", {fields}"))
    }

    #[test]
    fn shipped_setups_parse() {
        let p = Setup::named("picking").unwrap();
        assert_eq!(p.depth_encoding, DepthEncoding::Hha);
        assert!(p.grasp && p.informed);
        let apc: Vec<&str> = scene_sim::objects::APC2016_CLASSES.iter().map(|c| c.name).collect();
        assert_eq!(p.classes, apc);
        let d = Setup::named("disaster").unwrap();
        assert_eq!(d.depth_encoding, DepthEncoding::Raw { min_m: 0.3, max_m: 3.0 });
        assert_eq!(d.detector.longest_side_px, 1470);
        assert_eq!(d.crop, Some(rgbd_fusion::Crop { x0: 225, y0: 22, width: 1470, height: 1035 }));
        assert_eq!(p.crop, None);
        let tools: Vec<&str> = scene_sim::objects::WORKBENCH_CLASSES.iter().map(|c| c.name).collect();
        assert_eq!(d.classes, tools);
        assert_eq!(d.seg_config().depth, seg_net::DepthInput::RawDepth { min_m: 0.3, max_m: 3.0 });
    }

    #[test]
    fn the_accurate_variant_changes_only_the_nets_configuration() {
        let plain = Setup::named("picking").unwrap();
        let accurate = Setup::named("picking-accurate").unwrap();
        accurate.validate().unwrap();
        assert_eq!(accurate.name, "picking-accurate");
        let d = accurate.detector_config();
        assert_eq!((d.feature_stride, d.tuned_blocks), (8, 5));
        let i = d.inference;
        assert_eq!((i.refine_passes, i.box_voting, i.flip_test), (2, true, true));
        assert_eq!(accurate.seg_config().tuned_blocks, 3);
        assert!(accurate.segmenter.flip_test);
        // Training differs (models are not interchangeable); the rest is the picking setup's.
        assert!(!accurate.trains_like(&plain));
        let mut back = accurate.clone();
        (back.name, back.description) = (plain.name.clone(), plain.description.clone());
        back.detector = plain.detector.clone();
        (back.segmenter.tuned_blocks, back.segmenter.flip_test) = (0, false);
        assert_eq!(back, plain);
    }

    #[test]
    fn shipped_setups_round_trip_through_json() {
        // `clutter setup NAME` prints this JSON as the start of a user's own file.
        for name in SHIPPED_SETUPS {
            let s = Setup::named(name).unwrap();
            assert_eq!(s.name, name, "a shipped setup carries its own name");
            let text = serde_json::to_string_pretty(&s).unwrap();
            assert_eq!(Setup::parse(&text, name).unwrap(), s, "{name}");
        }
    }

    #[test]
    fn bad_fields_are_named() {
        let e = Setup::named("kitchen").unwrap_err().to_string();
        assert!(e.contains("unknown setup") && e.contains("picking-accurate"), "{e}");
        let missing = PICKING_JSON.replace("\"fill_depth\": true,", "");
        let e = format!("{:#}", Setup::parse(&missing, "x.json").unwrap_err());
        assert!(e.contains("x.json") && e.contains("fill_depth"), "{e}");
        let unknown = PICKING_JSON.replace("\"fill_depth\": true,", "\"fill_depth\": true, \"colour\": 1,");
        let e = format!("{:#}", Setup::parse(&unknown, "x.json").unwrap_err());
        assert!(e.contains("colour"), "{e}");
        let bad = PICKING_JSON.replace("\"longest_side_px\": 720", "\"longest_side_px\": 7");
        let e = format!("{:#}", Setup::parse(&bad, "x.json").unwrap_err());
        assert!(e.contains("detector.longest_side_px"), "{e}");
    }

    #[test]
    fn feature_stride_and_small_anchors_are_optional_and_checked() {
        let plain = Setup::named("picking").unwrap().detector_config();
        assert_eq!((plain.feature_stride, plain.anchors.len()), (16, 12));
        let fine = Setup::parse(&with_detector("\"feature_stride\": 8, \"small_anchors\": true"), "x.json")
            .unwrap()
            .detector_config();
        assert_eq!((fine.feature_stride, fine.anchors.len()), (8, 15));
        assert_eq!(fine.anchors[2], (32.0, 32.0));
        let e = format!("{:#}", Setup::parse(&with_detector("\"feature_stride\": 4"), "x.json").unwrap_err());
        assert!(e.contains("detector.feature_stride") && e.contains("x.json"), "{e}");
    }

    #[test]
    fn a_box_branch_and_box_loss_scale_are_optional_and_checked() {
        let plain = Setup::named("picking").unwrap();
        assert_eq!(
            (plain.detector_config().box_branch, plain.detector.box_loss_scale),
            (densecap_net::config::DEFAULT_BOX_BRANCH, 1.0)
        );
        let s = Setup::parse(&with_detector("\"box_branch\": 0, \"box_loss_scale\": 10"), "x.json").unwrap();
        assert_eq!((s.detector_config().box_branch, s.detector.box_loss_scale), (0, 10.0));
        let e = format!("{:#}", Setup::parse(&with_detector("\"box_branch\": 5000"), "x.json").unwrap_err());
        assert!(e.contains("detector.box_branch") && e.contains("x.json"), "{e}");
        let e = format!("{:#}", Setup::parse(&with_detector("\"box_loss_scale\": -1"), "x.json").unwrap_err());
        assert!(e.contains("detector.box_loss_scale") && e.contains("x.json"), "{e}");
    }

    #[test]
    fn refinement_passes_are_optional_and_checked() {
        let plain = Setup::named("picking").unwrap();
        assert_eq!((plain.detector.refine_passes, plain.detector_config().inference.refine_passes), (1, 1));
        let with = |n: &str| with_detector(&format!("\"refine_passes\": {n}"));
        assert_eq!(Setup::parse(&with("2"), "x.json").unwrap().detector_config().inference.refine_passes, 2);
        for bad in ["0", "5"] {
            let e = format!("{:#}", Setup::parse(&with(bad), "x.json").unwrap_err());
            assert!(e.contains("detector.inference.refine_passes") && e.contains("x.json"), "{e}");
        }
        // Box voting likewise: off when absent, on when asked for.
        assert!(!plain.detector.box_voting && !plain.detector_config().inference.box_voting);
        let voting = Setup::parse(&with_detector("\"box_voting\": true"), "x.json").unwrap();
        assert!(voting.detector_config().inference.box_voting);
        let e = format!("{:#}", Setup::parse(&with_detector("\"box_voting\": 1"), "x.json").unwrap_err());
        assert!(e.contains("expected a boolean") && e.contains("x.json"), "{e}");
        // And test-time flip.
        assert!(!plain.detector.flip_test && !plain.detector_config().inference.flip_test);
        let flip = Setup::parse(&with_detector("\"flip_test\": true"), "x.json").unwrap();
        assert!(flip.detector_config().inference.flip_test && !flip.detector_config().inference.box_voting);
        assert!(!plain.segmenter.flip_test && !flip.segmenter.flip_test, "the segmenter's is its own");
    }

    #[test]
    fn test_time_fields_do_not_change_what_a_setup_trains() {
        let picking = Setup::named("picking").unwrap();
        let mut other = picking.clone();
        (other.detector.refine_passes, other.informed, other.grasp) = (2, !picking.informed, !picking.grasp);
        other.detector.box_voting = !picking.detector.box_voting;
        other.detector.flip_test = !picking.detector.flip_test;
        other.segmenter.flip_test = !picking.segmenter.flip_test;
        assert!(other.trains_like(&picking) && picking.trains_like(&other));
        other.detector.box_branch += 1;
        assert!(!other.trains_like(&picking));
        let mut epochs = picking.clone();
        epochs.detector.demo_epochs += 1;
        assert!(!epochs.trains_like(&picking));
    }

    #[test]
    fn fine_tuned_blocks_are_optional_and_checked() {
        assert_eq!(Setup::named("picking").unwrap().detector_config().tuned_blocks, 0);
        let with = |n: &str| with_detector(&format!("\"tuned_blocks\": {n}"));
        assert_eq!(Setup::parse(&with("3"), "x.json").unwrap().detector_config().tuned_blocks, 3);
        let e = format!("{:#}", Setup::parse(&with("9"), "x.json").unwrap_err());
        assert!(e.contains("detector.tuned_blocks") && e.contains("x.json"), "{e}");
        // The segmenter's, likewise.
        assert_eq!(Setup::named("picking").unwrap().seg_config().tuned_blocks, 0);
        let seg = |preset: &str, n: &str| with_segmenter(preset, &format!("\"tuned_blocks\": {n}"));
        assert_eq!(Setup::parse(&seg("fast", "3"), "x.json").unwrap().seg_config().tuned_blocks, 3);
        for bad in [seg("fast", "7"), seg("faithful", "1")] {
            let e = format!("{:#}", Setup::parse(&bad, "x.json").unwrap_err());
            assert!(e.contains("segmenter.tuned_blocks") && e.contains("x.json"), "{e}");
        }
    }

    #[test]
    fn the_segmenters_input_size_is_optional_and_checked() {
        assert_eq!(Setup::named("picking").unwrap().seg_config().max_side_px, 720);
        assert_eq!(Setup::named("disaster").unwrap().seg_config().max_side_px, 1080);
        let with = |px: &str| with_segmenter("fast", &format!("\"max_side_px\": {px}"));
        assert_eq!(Setup::parse(&with("1080"), "x.json").unwrap().seg_config().max_side_px, 1080);
        let e = format!("{:#}", Setup::parse(&with("8"), "x.json").unwrap_err());
        assert!(e.contains("segmenter.max_side_px") && e.contains("x.json"), "{e}");
    }

    #[test]
    fn the_segmenters_context_is_optional_and_checked() {
        let preset = seg_net::SegNetConfig::fast(vec![]).context;
        assert_eq!(Setup::named("picking").unwrap().seg_config().context, preset);
        let with = |preset: &str, n: &str| with_segmenter(preset, &format!("\"context\": {n}"));
        assert_eq!(Setup::parse(&with("fast", "32"), "x.json").unwrap().seg_config().context, 32);
        assert_eq!(Setup::parse(&with("fast", "0"), "x.json").unwrap().seg_config().context, 0);
        for (p, n) in [("fast", "100000"), ("faithful", "16")] {
            let e = format!("{:#}", Setup::parse(&with(p, n), "x.json").unwrap_err());
            assert!(e.contains("segmenter.context") && e.contains("x.json"), "{e}");
        }
    }
}
