//! # seg-net
//!
//! Semantic segmentation on RGB and HHA with frozen pretrained early layers, detection + segmentation fusion, and segmentation metrics.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with a later issue. See the crate README for the planned scope.
