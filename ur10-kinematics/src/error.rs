//! The crate's error type.

/// Everything that can go wrong in `ur10-kinematics`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// The URDF text could not be parsed.
    #[error("cannot parse URDF: {0}")]
    Urdf(String),
    /// The URDF has no serial chain between the requested links, or uses an
    /// unsupported joint type on it.
    #[error("invalid kinematic chain: {0}")]
    InvalidChain(String),
    /// A joint vector has the wrong length.
    #[error("expected {expected} joint values, got {found}")]
    JointCount {
        /// Joints of the chain.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A NaN or infinite number in an input.
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// No joint solution reaches the target within the tolerances and limits.
    #[error("target unreachable: {reason}")]
    Unreachable {
        /// Why (e.g. best residual, limits).
        reason: String,
    },
    /// A keyframe motion cannot be followed.
    #[error("keyframe {keyframe:?} (index {index}) cannot be followed: {reason}")]
    Motion {
        /// Name of the keyframe whose segment failed.
        keyframe: String,
        /// Its index in the motion.
        index: usize,
        /// What went wrong.
        reason: String,
    },
    /// A motion file is malformed.
    #[error("cannot parse motion file: {0}")]
    MotionFile(String),
    /// An argument is outside its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A file could not be read.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

/// True when every translation and quaternion component of a pose is finite
/// (the crate's one finiteness rule for poses; `rgbd_fusion::transform` has
/// the same rule for the perception crates, which this crate does not
/// depend on).
pub(crate) fn pose_is_finite(p: &nalgebra::Isometry3<f64>) -> bool {
    p.translation.vector.iter().chain(p.rotation.coords.iter()).all(|v| v.is_finite())
}

/// Shorthand for `Result<T, KinematicsError>`.
pub type Result<T, E = KinematicsError> = std::result::Result<T, E>;
