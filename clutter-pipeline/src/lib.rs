//! # clutter-pipeline
//!
//! The thin integration layer of the clutter-perception workspace and the
//! `clutter` command-line tool. It wires the algorithm crates into the
//! picking (APC shelf / tote) and disaster-response pipelines of Schwarz et
//! al. (IJRR 2017).
//!
//! Modules: [`setup`] (the shipped picking and disaster setups, a user's
//! own as JSON), [`models`] (training both nets into a model folder,
//! loading it), [`prepare`] (depth fill + encoding shared by training and
//! inference), [`perceive`] (detector ∥ segmenter, combination),
//! [`workcell`] and [`pick`] (container placement, grasp, UR10 IK and a
//! checked motion), [`synthetic`] (the dual-SR300 + stereo front end on
//! scene-sim frames), [`run`], [`eval`], [`split`], [`mod@bench`], [`demo`] and
//! [`report`] (the `clutter` commands), [`recording`] (a rerun `.rrd` of
//! every stage, feature `rerun`), [`checks`] (stage checks against
//! known answers).
//!
//! ```no_run
//! use clutter_pipeline::models::{Models, default_weights};
//! use clutter_pipeline::setup::Setup;
//! // A model folder written by `clutter train` for the picking setup.
//! let setup = Setup::named("picking")?;
//! let models = Models::load("model".as_ref(), Some(&setup), &default_weights())?;
//! let bin = clutter_pipeline::shared_data_dir().join("apc2016-shelf-bin-b");
//! let trace = clutter_pipeline::pick::pick(&models, &bin, 7, "kleenex_tissue_box")?;
//! let grasp = trace.result?;
//! println!("grasp at pixel {:?}, joints {:?}", grasp.grasp.pixel, grasp.joints);
//! # Ok::<(), anyhow::Error>(())
//! ```

use std::path::PathBuf;

pub mod annotate;
pub mod bench;
pub mod checks;
pub mod dataset;
pub mod demo;
pub mod eval;
pub mod models;
pub mod perceive;
pub mod pick;
pub mod prepare;
pub mod recording;
pub mod report;
pub mod run;
pub mod setup;
pub mod split;
pub mod synthetic;
pub mod workcell;

/// Environment variable that overrides the location of the shared data sets.
pub const SHARED_DATA_ENV: &str = "CLUTTER_SHARED_DATA";

/// The shared data folder: `$CLUTTER_SHARED_DATA` if set, else
/// `../shared/data` relative to the current directory (the layout of a
/// checkout next to its data), else the same path relative to this crate's
/// workspace.
pub fn shared_data_dir() -> PathBuf {
    if let Some(p) = std::env::var_os(SHARED_DATA_ENV) {
        return PathBuf::from(p);
    }
    let cwd_relative = PathBuf::from("../shared/data");
    if cwd_relative.is_dir() {
        return cwd_relative;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data")
}

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
