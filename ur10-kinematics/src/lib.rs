//! # ur10-kinematics
//!
//! Kinematics of a UR10 arm with the NimbRo Picking (APC 2016) suction end
//! effector — an extender, a linear joint (0–0.36 m) and a rotary joint
//! (0–π/2) at the finger tip, 8 joints in all — loaded from a shipped URDF:
//!
//! - [`chain`]: generic serial chains from any URDF (FK of every link,
//!   geometric Jacobian).
//! - [`ur`]: closed-form UR FK and **analytic IK** (all up to 8 solutions,
//!   singularity flags, `q6` hint for the wrist singularity, closest-to-seed
//!   selection within joint limits).
//! - [`robot`]: the 8-joint robot with closed-form fast paths.
//! - [`redundant`]: **redundant IK** with selectively damped least squares
//!   (Buss & Kim 2005), a null-space cost (convenient posture, seed, joint
//!   limit barrier) and a closed-form initialisation; full pose or position
//!   + approach axis targets.
//! - [`motion`]: YAML keyframe motions (joint or Cartesian) with velocity
//!   limits, trapezoidal timing, per-sample IK with seed continuity.
//! - [`collision`]: parry3d collision checks against the APC Kiva shelf
//!   (3 × 4 bins), a tote or any triangle mesh, and self-collision.
//!
//! Frames: poses are `base_link_from_tcp` (`Isometry3<f64>`, metres); the
//! TCP is the suction cup, its z axis the approach direction.
//!
//! ## Example
//! ```
//! use ur10_kinematics::redundant::{solve_redundant, IkTarget, RedundantIkParams};
//! use ur10_kinematics::robot::Ur10Suction;
//! use ur10_kinematics::ur::UR10;
//! use nalgebra::{Point3, Unit, Vector3};
//!
//! // Closed-form arm IK: every solution reproduces the pose.
//! let q = [0.3, -1.1, 1.4, -0.9, 1.2, -2.5];
//! let target = UR10.fk(&q);
//! let solutions = UR10.ik(&target, 0.0);
//! assert_eq!(solutions.len(), 8);
//!
//! // Redundant IK for the suction cup: reach a point inside the shelf with
//! // the cup pointing into it (+x); the roll about the cup axis is free.
//! let robot = Ur10Suction::new();
//! let params = RedundantIkParams::default();
//! let target = IkTarget::PositionApproach {
//!     position: Point3::new(1.75, 0.0, 0.5),
//!     approach: Unit::new_normalize(Vector3::x()),
//! };
//! let sol = solve_redundant(&robot, &target, &params.q_convenient, &params)?;
//! let tcp = robot.fk(&sol.q);
//! assert!((tcp.translation.vector - Vector3::new(1.75, 0.0, 0.5)).norm() < 1e-4);
//! # Ok::<(), ur10_kinematics::KinematicsError>(())
//! ```

pub mod chain;
pub mod collision;
mod error;
pub mod motion;
pub mod redundant;
pub mod robot;
pub mod sampling;
pub mod ur;

pub use error::{KinematicsError, Result};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
