//! # grasp-select
//!
//! Suction grasp selection from a segmentation mask, depth image and container geometry.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with issue 8. See the crate README for the planned scope.
