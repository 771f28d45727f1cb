//! # clutter-pipeline
//!
//! The thin integration layer of the clutter-perception workspace and the
//! `clutter` command-line tool. It wires the algorithm crates into the
//! picking (APC shelf / tote) and disaster-response pipelines of Schwarz et
//! al. (IJRR 2017).
//!
//! **Status:** the sensor-calibration check and the arm motion exist so far
//! (the perception stages land with their issues); `clutter demo` runs the
//! calibration check on the real APC 2016 scene in `../shared/data` and a
//! collision-checked UR10 reach into a shelf bin.
//!
//! ```no_run
//! let data = clutter_pipeline::shared_data_dir();
//! let report = clutter_pipeline::demo::run_reprojection_demo(&data.join("apc2016-shelf-bin-b"))?;
//! println!("median error {:.4} m", report.stats.median_abs_m);
//! # Ok::<(), anyhow::Error>(())
//! ```

use std::path::PathBuf;

pub mod dataset;
pub mod demo;
pub mod eval;
pub mod models;
pub mod perceive;
pub mod pick;
pub mod prepare;
pub mod setup;
pub mod split;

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
