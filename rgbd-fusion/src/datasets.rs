//! Readers for on-disk RGB-D and stereo data sets.

pub mod apc;
pub mod middlebury_stereo;
