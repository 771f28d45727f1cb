//! # scene-sim
//!
//! Synthetic cluttered RGB-D scenes with sensor models and exact ground
//! truth — the embedded default data of the clutter-perception workspace
//! (demo, tests, training and evaluation benchmarks).
//!
//! - [`scene`]: an APC 2016 shelf bin (27 × 22 × 43 cm, front lip, metal
//!   floor, 1–10 objects), a 60 × 40 × 20 cm tote (5–12 objects in a pile)
//!   or a disaster-response workbench (six tool classes plus distractors);
//!   resting poses without interpenetration (parry3d on oriented boxes),
//!   seeded.
//! - [`objects`]: the 39 APC 2016 classes sized from the NimbRo release
//!   (box, cylinder, sphere, torus, slab, bag, brush shapes; matte, glossy,
//!   metallic, transparent, black, white materials), and the workbench
//!   classes.
//! - [`raster`], [`render`]: a multi-threaded CPU rasteriser (z-buffer,
//!   perspective-correct attributes) with Lambert + Blinn–Phong shading
//!   under an LED light and procedural textures ([`texture`]); per camera:
//!   colour, exact depth, instance and class ids, visible boxes and visible
//!   fractions, poses.
//! - [`sensor`]: dual Intel SR300 (noise ∝ z², holes on black, shiny,
//!   transparent and grazing surfaces, the one-sided wall artefact), Kinect
//!   v2 (ToF noise, flying pixels, multipath bias, no depth in the colour
//!   margins) and an `ideal` preset. The two SR300 colour cameras form the
//!   calibrated, un-rectified stereo pair.
//! - [`dataset`]: writes the APC vision-toolbox layout (readable by
//!   `rgbd_fusion::datasets::apc::ApcScene`), `dataset.json` and COCO
//!   `annotations.json` with RLE masks; byte-identical for the same seed.
//!   [`reader`] reads such a folder back (class list, scene and unit
//!   folders, scene selections like `0-199,300-599`).
//!
//! ## Example
//! ```
//! use scene_sim::render::{render, sample_view, Rig};
//! use scene_sim::scene::{Scene, SceneKind};
//! use scene_sim::sensor::SensorParams;
//!
//! let scene = Scene::generate(SceneKind::Shelf, 42);
//! let rig = Rig::dual_sr300(SensorParams::default());
//! let frame = render(&scene, &rig, &sample_view(&scene, 0), 7);
//! let upper = &frame.units[0];
//! assert_eq!((upper.color.width(), upper.depth_sensor.width()), (960, 640));
//! // Every visible object has a box and a visible fraction.
//! for t in upper.objects.iter().filter(|t| t.visible_pixels > 0) {
//!     assert!(t.visible_box.is_some() && t.visible_fraction > 0.0);
//! }
//! ```

pub mod dataset;
pub mod mesh;
pub mod objects;
pub mod raster;
pub mod reader;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sensor;
pub mod texture;

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
