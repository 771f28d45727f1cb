//! Readers for on-disk RGB-D data sets.

pub mod apc;
