//! # grasp-select
//!
//! Suction grasp selection for picking from shelf bins and totes: from the
//! target's (possibly probabilistic) mask, a registered depth image, the
//! camera's intrinsics and pose, and the container's box, it proposes and
//! ranks suction grasps — contact point, approach direction, score and its
//! parts, and the heuristic that made each — or says why there is none
//! ([`GraspError`]).
//!
//! - The APC 2016 robot's heuristics (Schwarz et al., IJRR 2017): mask
//!   erosion per object, object height as the 90th percentile of heights
//!   above the container floor, **top** (highest part near the XY centre,
//!   straight down; `top_grasp_high` variant) and **center** (mean point and
//!   normal in a 10 × 10 px window at the mask centre, approach along the
//!   inverted normal, upward component clamped in the shelf), in the
//!   robot's order (shelf: objects below 8 cm top first; tote: centre
//!   first) or a per-object list ([`ObjectSettings::apc2016`] ships the
//!   release's hints).
//! - Beyond the heuristics: a **suction-seal score** for every candidate —
//!   the fraction of the 3 cm cup disc under which the observed target
//!   surface crosses the approach line within a band (a z-buffer test
//!   against the depth image, so a disc hanging over an edge or hidden
//!   behind another object is not supported), and the plane-fit residual
//!   of the surface under it; extra candidates found by sampling the
//!   surface ([`Heuristic::SealSearch`]: refit to the plane under the cup,
//!   slid to the middle of the area supporting it, with a dense second
//!   round when nothing clear seals); [`evaluate_grasps`] scores grasps from
//!   elsewhere the same way; and a **clearance check** of the
//!   end effector's swept volume against the container's walls and lip
//!   (parry3d) and the other objects' points. The swept volume follows the
//!   linear + rotary suction finger: straight along the approach, or bent
//!   (the cup along the approach, the finger entering through the shelf
//!   bin's opening or from above into the tote, the rotary joint at most
//!   [`crate::ToolGeometry::max_bend_rad`] off); see
//!   [`GraspCandidate::finger_axis_world`]. Every threshold is in
//!   [`GraspParams`]; `use_seal_score: false` gives the plain heuristics.
//! - Optional (feature `ur10`): `reach::filter_reachable` keeps the
//!   candidates the UR10 with the suction finger reaches without collision
//!   (redundant IK on position + approach axis, `ur10-kinematics`' collision
//!   model) and returns their joint solutions; none reachable is
//!   [`GraspError::Unreachable`].
//!
//! ## Example
//! ```
//! use grasp_select::{select_grasps, Container, GraspInput, GraspParams, ObjectSettings};
//! use nalgebra::{Isometry3, Vector3};
//! use rgbd_fusion::{CameraIntrinsics, DepthImage};
//!
//! // A camera 0.6 m above a tote floor (camera z pointing down).
//! let cam = CameraIntrinsics::new(600.0, 600.0, 159.5, 119.5, 320, 240)?;
//! let world_from_camera = Isometry3::rotation(Vector3::new(std::f64::consts::PI, 0.0, 0.0)) ;
//! let world_from_camera = Isometry3::translation(0.0, 0.0, 0.6) * world_from_camera;
//! let container = Container::tote(Isometry3::identity(), Vector3::new(0.6, 0.4, 0.2));
//! // A 10 cm box top 5 cm above the floor in the middle of the image.
//! let depth = DepthImage::from_fn(320, 240, |x, y| if (130..190).contains(&x) && (90..150).contains(&y) { 0.55 } else { 0.6 });
//! let mask: Vec<f32> = (0..320 * 240).map(|i| { let (x, y) = (i % 320, i / 320); ((130..190).contains(&x) && (90..150).contains(&y)) as u8 as f32 }).collect();
//! let input = GraspInput { mask: &mask, depth: &depth, intrinsics: &cam, world_from_camera, container: &container };
//! let grasps = select_grasps(&input, &ObjectSettings::default(), &GraspParams::default())?;
//! assert!((grasps[0].contact_world.z - 0.05).abs() < 0.005);
//! assert!(grasps[0].approach_world.z < -0.99); // straight down
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
pub mod fit;
mod interior;
pub mod params;
mod pixels;
mod rank;
#[cfg(feature = "ur10")]
pub mod reach;
mod seal;
pub mod select;
pub mod settings;
mod sweep;

pub use error::{GraspError, Result};
pub use params::{ClearanceParams, GraspParams, HeuristicParams, SealModel, SearchBudget, ToolGeometry};
pub use select::{Container, GraspCandidate, GraspInput, OpenSide, ScoreParts, evaluate_grasps, select_grasps};
pub use settings::{Heuristic, ObjectSettings};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
