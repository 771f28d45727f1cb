//! Per-object settings and selection parameters.

use crate::error::{GraspError, Result};

/// A way of proposing a grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Heuristic {
    /// From above, at the highest part near the object's XY centre.
    Top,
    /// At the mask centre, along the surface normal.
    Center,
    /// This crate's addition: the best-sealing point found by sampling the
    /// object's surface.
    SealSearch,
    /// Supplied by the caller and only scored ([`crate::evaluate_grasps`]).
    Given,
}

/// Per-object grasp settings (the robot's per-object YAML hints).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectSettings {
    /// Mask erosion before anything else, pixels.
    pub erode_px: usize,
    /// Heuristics to try, in order; `None` = the container's default order.
    pub heuristics: Option<Vec<Heuristic>>,
    /// Use the height-weighted top grasp (`top_grasp_high`).
    pub top_grasp_high: bool,
}

/// The per-object hints of the APC 2016 objects: `(name, heuristics,
/// top_grasp_high, erode_px)`. Source: `heuristic_grasps`, `top_grasp_high`
/// and `erode` of the NimbRo Picking release's object files (BSD-3), as
/// tabulated in `apc2016-objects.tsv`; objects not listed use the defaults.
pub const APC2016_OBJECT_HINTS: [(&str, &[Heuristic], bool, usize); 12] = [
    ("barkely_hide_bones", &[Heuristic::Top], false, 0),
    ("clorox_utility_brush", &[Heuristic::Top, Heuristic::Center], true, 0),
    ("crayola_24_ct", &[], true, 0),
    ("dasani_water_bottle", &[Heuristic::Center], true, 0),
    ("dove_beauty_bar", &[Heuristic::Center], true, 0),
    ("dr_browns_bottle_brush", &[], false, 20),
    ("easter_turtle_sippy_cup", &[], true, 10),
    ("fitness_gear_3lb_dumbbell", &[Heuristic::Center], false, 20),
    ("folgers_classic_roast_coffee", &[Heuristic::Center], false, 0),
    ("kleenex_paper_towels", &[Heuristic::Top], false, 15),
    ("kyjen_squeakin_eggs_plush_puppies", &[Heuristic::Top, Heuristic::Center], true, 0),
    ("scotch_duct_tape", &[Heuristic::Center], false, 0),
];

impl ObjectSettings {
    /// The shipped settings of an APC 2016 object (defaults if unknown).
    pub fn apc2016(name: &str) -> Self {
        APC2016_OBJECT_HINTS.iter().find(|h| h.0 == name).map_or_else(ObjectSettings::default, |h| ObjectSettings {
            erode_px: h.3,
            heuristics: (!h.1.is_empty()).then(|| h.1.to_vec()),
            top_grasp_high: h.2,
        })
    }
}

/// Every threshold of the selection.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspParams {
    /// Mask threshold for probabilistic masks.
    pub mask_threshold: f32,
    /// Objects lower than this try top first in the shelf, m.
    pub low_object_m: f64,
    /// Suction cup radius, m (3 cm cup).
    pub cup_radius_m: f64,
    /// Minimum fraction of the cup disc supported by the object.
    pub min_support: f64,
    /// Maximum RMS distance of the disc points from their plane, m.
    pub max_plane_rms_m: f64,
    /// A disc sample is supported when the observed surface crosses its
    /// approach line within this distance of the disc plane, m (4 mm:
    /// about what a bellows cup's lip bridges).
    pub support_band_m: f64,
    /// The seal estimate sees the whole mask as the object's surface; the
    /// erosion ([`ObjectSettings::erode_px`]) only keeps candidate contacts
    /// and the heuristics away from the mask boundary. `false`: the eroded
    /// mask everywhere (for segmentations that bleed past the object).
    pub seal_on_full_mask: bool,
    /// Masked points less than this above the container's floor are the
    /// floor (seen through a transparent object, or a mask bleeding onto
    /// it) and are left out, m; a negative value keeps them.
    pub floor_margin_m: f64,
    /// Depth noise the seal's z-buffer test allows, m: a disc sample is
    /// supported when the point `support_band_m` outside the disc is in
    /// front of the observed surface and the point as far inside behind
    /// it, each within this tolerance.
    pub depth_tolerance_m: f64,
    /// Times a seal-search candidate's cup may slide to the mean of the
    /// surface points supporting it while that raises its support (0 =
    /// never).
    pub recentre_steps: usize,
    /// At most this fraction of the disc may be supported by masked pixels
    /// without depth (`missing_depth_supports`; 1 = no cap). A cap keeps a
    /// black or transparent object the sensor barely measures from sealing
    /// wherever its mask is, at the price of grasps on surfaces whose depth
    /// is merely sparse (colour-registered depth has holes): on the
    /// SR300 evaluation (seed 7) 0.5 turned 15 of 44 wrong grasps into
    /// typed failures but lost 17 of 226 good ones.
    pub max_unmeasured_support: f64,
    /// A masked pixel without depth supports the cup disc (the mask says
    /// the object is there; the sensor did not measure it).
    pub missing_depth_supports: bool,
    /// Radius of the swept suction cup (the fingertip link) for clearance, m
    /// (URDF: 2 cm).
    pub sweep_radius_m: f64,
    /// Radius of the swept finger behind the cup, m (URDF: 1.5 cm; capped
    /// at `sweep_radius_m`).
    pub finger_radius_m: f64,
    /// Length of the straight swept cylinder behind the contact, m.
    pub sweep_length_m: f64,
    /// Suction cup length beyond the rotary fingertip joint, m: the part of
    /// a bent sweep along the approach (`ur10_kinematics::robot::CUP_M`).
    pub cup_length_m: f64,
    /// Range of the rotary fingertip joint, rad: the cup may point this far
    /// from the finger's entry axis (0 = a rigid, straight finger).
    pub max_bend_rad: f64,
    /// The bent finger may also enter this far off the container's entry
    /// axis (yawed / pitched into a shelf bin, tilted towards a tote's
    /// walls), rad; 0 = only along the axis.
    pub max_entry_tilt_rad: f64,
    /// Points of other objects inside the sweep that block it.
    pub max_blocking_points: usize,
    /// Surface points sampled by [`Heuristic::SealSearch`].
    pub seal_search_samples: usize,
    /// Extra [`Heuristic::SealSearch`] candidates at the target's most
    /// interior points (farthest from its mask boundary and depth steps).
    pub interior_samples: usize,
    /// When the first round (heuristics, seal search, interior points)
    /// finds no clear, sealing candidate, seal search samples this many
    /// more surface points (narrow faces and crowded objects have few good
    /// spots); 0 = no second round.
    pub fallback_samples: usize,
    /// A depth jump between neighbouring target pixels larger than this is
    /// a boundary for the interior points, m.
    pub depth_step_m: f64,
    /// Re-fit every seal-search candidate to the least-squares plane of the
    /// target points under its cup (approach against the plane's normal,
    /// contact on the plane) before scoring it.
    pub refine_on_plane: bool,
    /// At most this many (clear, sealing) candidates are returned.
    pub max_candidates: usize,
    /// Seal search also tries the end effector's preferred axes (down; into
    /// the shelf) when the surface normal is within this angle of them, rad.
    pub max_axis_tilt_rad: f64,
    /// Score the candidates and reject those that do not seal or are
    /// blocked (`false` = the plain robot heuristics: first candidate wins).
    pub use_seal_score: bool,
}

impl Default for GraspParams {
    fn default() -> Self {
        GraspParams {
            mask_threshold: 0.5,
            low_object_m: 0.08,
            cup_radius_m: 0.015,
            min_support: 0.9,
            max_plane_rms_m: 0.003,
            support_band_m: 0.004,
            seal_on_full_mask: true,
            floor_margin_m: 0.003,
            depth_tolerance_m: 0.002,
            recentre_steps: 4,
            missing_depth_supports: true,
            max_unmeasured_support: 1.0,
            sweep_radius_m: 0.02,
            finger_radius_m: 0.015,
            sweep_length_m: 0.3,
            cup_length_m: 0.04,
            max_bend_rad: std::f64::consts::FRAC_PI_2,
            max_entry_tilt_rad: 0.5,
            max_blocking_points: 10,
            seal_search_samples: 32,
            interior_samples: 16,
            refine_on_plane: true,
            depth_step_m: 0.01,
            fallback_samples: 512,
            max_candidates: 5,
            max_axis_tilt_rad: 0.0,
            use_seal_score: true,
        }
    }
}

impl GraspParams {
    /// Checks every value: a mask threshold in `(0, 1]`, positive radii,
    /// finite non-negative lengths, bands, tolerances and angles, a finite
    /// floor margin (negative keeps floor points), `min_support` in
    /// `[0, 1]`.
    ///
    /// # Errors
    /// [`GraspError::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str| Err(GraspError::InvalidParameter(name.into()));
        if !(self.mask_threshold > 0.0 && self.mask_threshold <= 1.0) {
            return bad("mask_threshold must be in (0, 1]");
        }
        for (name, v) in [("cup_radius_m", self.cup_radius_m), ("sweep_radius_m", self.sweep_radius_m)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(&format!("{name} must be positive"));
            }
        }
        let non_negative = [
            ("low_object_m", self.low_object_m),
            ("max_plane_rms_m", self.max_plane_rms_m),
            ("support_band_m", self.support_band_m),
            ("depth_tolerance_m", self.depth_tolerance_m),
            ("max_unmeasured_support", self.max_unmeasured_support),
            ("finger_radius_m", self.finger_radius_m),
            ("sweep_length_m", self.sweep_length_m),
            ("cup_length_m", self.cup_length_m),
            ("max_bend_rad", self.max_bend_rad),
            ("max_entry_tilt_rad", self.max_entry_tilt_rad),
            ("depth_step_m", self.depth_step_m),
            ("max_axis_tilt_rad", self.max_axis_tilt_rad),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(&format!("{name} must be finite and non-negative"));
            }
        }
        if !self.floor_margin_m.is_finite() {
            return bad("floor_margin_m must be finite");
        }
        if !(0.0..=1.0).contains(&self.min_support) {
            return bad("min_support must be in [0, 1]");
        }
        Ok(())
    }
}
