//! # densecap-net
//!
//! DenseCap-style RGB-D object detector: backbone, region proposal network, bilinear RoI sampling, recognition head, and detection metrics.
//!
//! **Not implemented yet**: this crate is a placeholder in the workspace; its
//! API lands with a later issue. See the crate README for the planned scope.
