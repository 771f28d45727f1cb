//! The selection's parameters, grouped: tool geometry, seal model,
//! clearance, search budget and the robot's heuristics.

use crate::error::{GraspError, Result};

/// Every threshold of the selection, by concern.
///
/// ```
/// use grasp_select::GraspParams;
/// let mut p = GraspParams::default();
/// p.search.refine_on_plane = false;
/// p.tool.max_bend_rad = 0.0; // a rigid, straight finger
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GraspParams {
    /// Mask threshold for probabilistic masks.
    pub mask_threshold: f32,
    /// Score the candidates and reject those that do not seal or are
    /// blocked (`false` = the plain robot heuristics: first candidate wins).
    pub use_seal_score: bool,
    /// The suction end effector as the clearance and seal tests see it.
    pub tool: ToolGeometry,
    /// When the cup disc seals on the observed surface.
    pub seal: SealModel,
    /// When the swept end effector is blocked by other objects and walls.
    pub clearance: ClearanceParams,
    /// How many candidates the search proposes, refines and returns.
    pub search: SearchBudget,
    /// The robot's 2016 heuristics (top and centre grasps) and their order.
    pub heuristics: HeuristicParams,
}

impl Default for GraspParams {
    fn default() -> Self {
        GraspParams {
            mask_threshold: 0.5,
            use_seal_score: true,
            tool: ToolGeometry::default(),
            seal: SealModel::default(),
            clearance: ClearanceParams::default(),
            search: SearchBudget::default(),
            heuristics: HeuristicParams::default(),
        }
    }
}

/// The suction end effector as the clearance and seal tests see it. The
/// defaults are the shipped end effector (`ur10_kinematics::robot`: a 3 cm
/// cup, fingertip link and finger of 2 and 1.5 cm radius, 4 cm of cup beyond
/// the rotary fingertip joint of range π/2); a test in `clutter-pipeline`
/// checks them against its URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct ToolGeometry {
    /// Suction cup radius, m (3 cm cup).
    pub cup_radius_m: f64,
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
}

impl Default for ToolGeometry {
    fn default() -> Self {
        ToolGeometry {
            cup_radius_m: 0.015,
            sweep_radius_m: 0.02,
            finger_radius_m: 0.015,
            sweep_length_m: 0.3,
            cup_length_m: 0.04,
            max_bend_rad: std::f64::consts::FRAC_PI_2,
        }
    }
}

/// When the cup disc seals on the observed surface.
#[derive(Debug, Clone, PartialEq)]
pub struct SealModel {
    /// Minimum fraction of the cup disc supported by the object.
    pub min_support: f64,
    /// Maximum RMS distance of the disc points from their plane, m.
    pub max_plane_rms_m: f64,
    /// A disc sample is supported when the observed surface crosses its
    /// approach line within this distance of the disc plane, m (4 mm:
    /// about what a bellows cup's lip bridges).
    pub support_band_m: f64,
    /// The seal estimate sees the whole mask as the object's surface; the
    /// erosion ([`ObjectSettings::erode_px`](crate::ObjectSettings::erode_px)) only keeps candidate contacts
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
}

impl Default for SealModel {
    fn default() -> Self {
        SealModel {
            min_support: 0.9,
            max_plane_rms_m: 0.003,
            support_band_m: 0.004,
            seal_on_full_mask: true,
            floor_margin_m: 0.003,
            depth_tolerance_m: 0.002,
            recentre_steps: 4,
            max_unmeasured_support: 1.0,
            missing_depth_supports: true,
        }
    }
}

/// When the swept end effector is blocked by other objects and walls.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceParams {
    /// Points of other objects inside the sweep that block it.
    pub max_blocking_points: usize,
    /// The bent finger may also enter this far off the container's entry
    /// axis (yawed / pitched into a shelf bin, tilted towards a tote's
    /// walls), rad; 0 = only along the axis.
    pub max_entry_tilt_rad: f64,
    /// Points of the scene closer than this to the container's walls, floor,
    /// shelf ceiling or (tote) front are the container, not other objects, m
    /// (the capsule-against-wall test covers the walls themselves).
    pub wall_margin_m: f64,
}

impl Default for ClearanceParams {
    fn default() -> Self {
        ClearanceParams { max_blocking_points: 10, max_entry_tilt_rad: 0.5, wall_margin_m: 0.01 }
    }
}

/// How many candidates the search proposes, refines and returns.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchBudget {
    /// Surface points sampled by [`Heuristic::SealSearch`](crate::Heuristic::SealSearch).
    pub seal_search_samples: usize,
    /// Extra [`Heuristic::SealSearch`](crate::Heuristic::SealSearch) candidates at the target's most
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
    /// Interior candidates are at least this far apart on the surface (at
    /// the target's median depth), m.
    pub interior_spacing_m: f64,
}

impl Default for SearchBudget {
    fn default() -> Self {
        SearchBudget {
            seal_search_samples: 32,
            interior_samples: 16,
            fallback_samples: 512,
            depth_step_m: 0.01,
            refine_on_plane: true,
            max_candidates: 5,
            max_axis_tilt_rad: 0.0,
            interior_spacing_m: 0.01,
        }
    }
}

/// The robot's 2016 heuristics (top and centre grasps) and their order.
#[derive(Debug, Clone, PartialEq)]
pub struct HeuristicParams {
    /// Objects lower than this try top first in the shelf, m.
    pub low_object_m: f64,
    /// The high top grasp aims at the centroid of the target points above
    /// this fraction of the object's height.
    pub top_height_fraction: f64,
    /// The top grasp snaps to the nearest target point, then takes the mean
    /// of the points within this horizontal radius of it, m …
    pub top_snap_radius_m: f64,
    /// … that lie within this height of their 90th height percentile, m.
    pub top_band_m: f64,
    /// The centre grasp averages the points and normals within this many
    /// pixels of the mask centre (a square of twice this side).
    pub center_window_px: usize,
}

impl Default for HeuristicParams {
    fn default() -> Self {
        HeuristicParams {
            low_object_m: 0.08,
            top_height_fraction: 0.7,
            top_snap_radius_m: 0.03,
            top_band_m: 0.002,
            center_window_px: 5,
        }
    }
}

impl GraspParams {
    /// Checks every value: a mask threshold in `(0, 1]`, positive radii,
    /// finite non-negative lengths, bands, tolerances, fractions and angles,
    /// a finite floor margin (negative keeps floor points), `min_support`
    /// and `top_height_fraction` in `[0, 1]`.
    ///
    /// # Errors
    /// [`GraspError::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str| Err(GraspError::InvalidParameter(name.into()));
        if !(self.mask_threshold > 0.0 && self.mask_threshold <= 1.0) {
            return bad("mask_threshold must be in (0, 1]");
        }
        let (t, s, c, q, h) = (&self.tool, &self.seal, &self.clearance, &self.search, &self.heuristics);
        for (name, v) in [("tool.cup_radius_m", t.cup_radius_m), ("tool.sweep_radius_m", t.sweep_radius_m)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(&format!("{name} must be positive"));
            }
        }
        let non_negative = [
            ("tool.finger_radius_m", t.finger_radius_m),
            ("tool.sweep_length_m", t.sweep_length_m),
            ("tool.cup_length_m", t.cup_length_m),
            ("tool.max_bend_rad", t.max_bend_rad),
            ("seal.max_plane_rms_m", s.max_plane_rms_m),
            ("seal.support_band_m", s.support_band_m),
            ("seal.depth_tolerance_m", s.depth_tolerance_m),
            ("seal.max_unmeasured_support", s.max_unmeasured_support),
            ("clearance.max_entry_tilt_rad", c.max_entry_tilt_rad),
            ("clearance.wall_margin_m", c.wall_margin_m),
            ("search.depth_step_m", q.depth_step_m),
            ("search.max_axis_tilt_rad", q.max_axis_tilt_rad),
            ("search.interior_spacing_m", q.interior_spacing_m),
            ("heuristics.low_object_m", h.low_object_m),
            ("heuristics.top_snap_radius_m", h.top_snap_radius_m),
            ("heuristics.top_band_m", h.top_band_m),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(&format!("{name} must be finite and non-negative"));
            }
        }
        if !s.floor_margin_m.is_finite() {
            return bad("seal.floor_margin_m must be finite");
        }
        for (name, v) in
            [("seal.min_support", s.min_support), ("heuristics.top_height_fraction", h.top_height_fraction)]
        {
            if !(0.0..=1.0).contains(&v) {
                return bad(&format!("{name} must be in [0, 1]"));
            }
        }
        Ok(())
    }
}
