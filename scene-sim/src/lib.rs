//! # scene-sim
//!
//! Synthetic cluttered RGB-D scenes (shelf bin, tote, workbench) with sensor models and full ground truth.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with issue 3. See the crate README for the planned scope.
