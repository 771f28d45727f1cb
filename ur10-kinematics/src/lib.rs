//! # ur10-kinematics
//!
//! WIP
pub mod chain;
mod error;
pub mod robot;
pub mod ur;
pub use error::{KinematicsError, Result};
