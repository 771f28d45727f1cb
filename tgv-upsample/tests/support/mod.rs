//! Test support code.

pub mod middlebury;
