//! # tgv-upsample
//!
//! Guided depth upsampling and inpainting for RGB-D robots: fills sparse or
//! low-resolution depth, guided by an intensity image, with the anisotropic
//! Total Generalized Variation model of Ferstl et al. (ICCV 2013) —
//! the stage that completes the fused multi-sensor depth in Schwarz et al.
//! (IJRR 2017). It accepts **any non-negative real weight per pixel** (no
//! regular grid), so fused sensor data with per-pixel confidence can be
//! filled directly.
//!
//! - [`tgv_upsample`]: the preconditioned primal–dual TGV-L2 solver
//!   (defaults of the released code), started coarse-to-fine; see
//!   [`TgvParams`] and the [`tgv`] module docs for the
//!   model, the monitored energy and the implementation.
//! - [`baselines`]: bicubic upsampling of regular grids and joint
//!   bilateral upsampling.
//! - [`colorization`]: the robot's competition-time fill (Levin-style
//!   colorization on a sparse linear system, solved with faer).
//! - [`init::push_pull_fill`]: a fast pyramid fill for any weight mask.
//!
//! The crate depends on no image library: inputs are [`Plane`]s (row-major
//! `f32` buffers). Errors are typed ([`UpsampleError`]): size mismatch,
//! NaN data, all-zero weights never panic or produce NaN output.
//!
//! ## Example: fill holes in a depth map
//! ```
//! use tgv_upsample::{tgv_upsample, Plane, TgvParams};
//!
//! let (w, h) = (64, 48);
//! // A depth step at x = 32 that the guide image also shows.
//! let depth = Plane::from_fn(w, h, |x, _| if x < 32 { 0.8 } else { 1.2 });
//! let guide = Plane::from_fn(w, h, |x, _| if x < 32 { 0.2 } else { 0.7 });
//! // Confidence: 0 in a 12-pixel hole across the step, 1 elsewhere.
//! let weight = Plane::from_fn(w, h, |x, y| if (26..38).contains(&x) && (10..30).contains(&y) { 0.0 } else { 1.0 });
//! let (filled, report) = tgv_upsample(&depth, &weight, &guide, &TgvParams::default())?;
//! assert!((filled.at(28, 20) - 0.8).abs() < 0.05);
//! assert!((filled.at(35, 20) - 1.2).abs() < 0.05);
//! println!("{} iterations, energy {:.3}", report.iterations, report.energy);
//! # Ok::<(), tgv_upsample::UpsampleError>(())
//! ```

pub mod baselines;
pub mod colorization;
mod error;
pub mod init;
mod plane;
mod solver;
mod tensor;
pub mod tgv;

pub use error::{Result, UpsampleError};
pub use plane::{Plane, rmse};
pub use tgv::{TgvParams, TgvReport, fill_missing, tgv_upsample, tgv_upsample_multichannel};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
