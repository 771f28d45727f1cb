//! The crate's error type.

use std::path::PathBuf;

/// Boxed underlying error (kept opaque so that no dependency's error type
/// becomes part of this crate's public API).
pub type BoxedSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything that can go wrong in `rgbd-fusion`.
///
/// Every reader returns one of these for malformed input instead of
/// panicking; the variants say *what* was wrong so callers can react (e.g.
/// skip a frame with [`RgbdError::UnsupportedPixelFormat`], abort on
/// [`RgbdError::Io`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RgbdError {
    /// Reading or writing a file failed at the operating-system level.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file that was being accessed.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An image stream could not be decoded (truncated, corrupt, unknown
    /// format, or a header declaring more pixels than allowed).
    #[error("cannot decode image {name}: {source}")]
    ImageDecode {
        /// File name or `<memory>`.
        name: String,
        /// The decoder's error.
        #[source]
        source: BoxedSource,
    },
    /// An image could not be encoded.
    #[error("cannot encode image {name}: {source}")]
    ImageEncode {
        /// File name or `<memory>`.
        name: String,
        /// The encoder's error.
        #[source]
        source: BoxedSource,
    },
    /// The image decoded but has the wrong colour type or bit depth.
    #[error("{name}: expected {expected}, found {found}")]
    UnsupportedPixelFormat {
        /// File name or `<memory>`.
        name: String,
        /// What the reader needs, e.g. `16-bit grayscale`.
        expected: &'static str,
        /// What the file holds, e.g. `8-bit Rgb`.
        found: String,
    },
    /// A text file (calibration, YAML, JSON) is malformed.
    #[error("{name}:{line}: {message}")]
    Parse {
        /// File name or `<memory>`.
        name: String,
        /// 1-based line number where the problem was found (0 = unknown).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A required section or entry is absent from a file.
    #[error("{name}: missing {what}")]
    Missing {
        /// File name or `<memory>`.
        name: String,
        /// What was expected, e.g. `colour camera intrinsic matrix`.
        what: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which quantity, e.g. `depth-to-colour extrinsic matrix`.
        what: String,
    },
    /// Two inputs that must agree in size do not.
    #[error(
        "size mismatch for {what}: expected {expected_width}x{expected_height}, found {found_width}x{found_height}"
    )]
    SizeMismatch {
        /// Which input.
        what: String,
        /// Expected width in pixels.
        expected_width: u32,
        /// Expected height in pixels.
        expected_height: u32,
        /// Actual width in pixels.
        found_width: u32,
        /// Actual height in pixels.
        found_height: u32,
    },
    /// A buffer has the wrong number of elements for its declared size.
    #[error("buffer for {what} has {found} elements, expected {expected}")]
    BufferLength {
        /// Which buffer.
        what: String,
        /// Expected element count.
        expected: usize,
        /// Actual element count.
        found: usize,
    },
    /// Camera intrinsics are not physically meaningful.
    #[error("invalid camera intrinsics: {0}")]
    InvalidIntrinsics(String),
    /// A matrix that should be a rigid transform is not one.
    #[error("{what} is not a rigid transform: {reason}")]
    NotRigid {
        /// Which matrix.
        what: String,
        /// Why, e.g. `rotation part not orthonormal (error 0.2)`.
        reason: String,
    },
    /// A depth value is negative, NaN or infinite.
    #[error("invalid depth {value} m at pixel ({x}, {y}): depth must be finite and >= 0 (0 marks missing depth)")]
    InvalidDepth {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// The offending value.
        value: f32,
    },
    /// A depth cannot be represented in the requested file encoding.
    #[error("depth {value_m} m at pixel ({x}, {y}) is out of range for {encoding}")]
    DepthOutOfRange {
        /// Column.
        x: u32,
        /// Row.
        y: u32,
        /// The depth that does not fit.
        value_m: f32,
        /// The encoding, e.g. `16-bit PNG at 0.001 m per unit`.
        encoding: String,
    },
    /// An argument is outside its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// No input pixel has valid depth.
    #[error("no valid depth in {0}")]
    NoValidDepth(String),
}

/// Shorthand for `Result<T, RgbdError>`.
pub type Result<T, E = RgbdError> = std::result::Result<T, E>;

impl RgbdError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        RgbdError::Io { path: path.into(), source }
    }

    pub(crate) fn parse(name: &str, line: usize, message: impl Into<String>) -> Self {
        RgbdError::Parse { name: name.to_owned(), line, message: message.into() }
    }
}
