//! Per-object settings and selection parameters.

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
