//! The crate's error type.

/// Everything that can go wrong in `tgv-upsample`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UpsampleError {
    /// A buffer's length does not match its declared size.
    #[error("{what}: buffer has {found} values, expected {width}x{height} = {}", width * height)]
    BufferLength {
        /// Which input.
        what: &'static str,
        /// Declared width.
        width: usize,
        /// Declared height.
        height: usize,
        /// Actual length.
        found: usize,
    },
    /// Two inputs that must have the same size do not.
    #[error("size mismatch: {what}: expected {expected:?}, found {found:?}")]
    SizeMismatch {
        /// Which input.
        what: &'static str,
        /// Expected (width, height).
        expected: (usize, usize),
        /// Actual (width, height).
        found: (usize, usize),
    },
    /// A NaN or infinite input value.
    #[error("non-finite value in {what} at pixel ({x}, {y})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Column.
        x: usize,
        /// Row.
        y: usize,
    },
    /// The data weights are all zero: there is nothing to upsample from.
    #[error("all data weights are zero (or negative): no depth to fill from")]
    NoData,
    /// A weight is negative.
    #[error("negative data weight {value} at pixel ({x}, {y})")]
    NegativeWeight {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The weight.
        value: f32,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// The sparse solver of the colorization baseline failed.
    #[error("sparse solver failed: {0}")]
    Solver(String),
}

/// Shorthand for `Result<T, UpsampleError>`.
pub type Result<T, E = UpsampleError> = std::result::Result<T, E>;
