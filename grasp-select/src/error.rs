//! The crate's error type.

/// Why no grasp could be selected, or what was wrong with the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// The mask has no pixel at or above the threshold.
    #[error("the target mask is empty")]
    EmptyMask,
    /// No masked pixel has valid depth.
    #[error("no masked pixel has valid depth")]
    NoValidDepth,
    /// Candidates exist but none lets the cup seal (too little support or
    /// not planar enough) — e.g. an object narrower than the cup.
    #[error("no candidate lets the suction cup seal (best disc support {best_support:.2}, needed {required:.2})")]
    NoSeal {
        /// Best cup-disc support found.
        best_support: f64,
        /// Required support.
        required: f64,
    },
    /// Every sealing candidate's approach is blocked by the container or
    /// other objects.
    #[error("every candidate's approach is blocked ({candidates} candidates)")]
    AllBlocked {
        /// Number of blocked candidates.
        candidates: usize,
    },
    /// The robot reaches none of the candidates without collision (only
    /// from the `ur10` feature's reachability filter).
    #[error("the robot reaches none of the {candidates} candidates without collision")]
    Unreachable {
        /// Number of candidates tried.
        candidates: usize,
    },
    /// Inputs disagree in size.
    #[error("size mismatch: {0}")]
    SizeMismatch(String),
    /// A NaN or infinite value in an input.
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}

/// Shorthand for `Result<T, GraspError>`.
pub type Result<T, E = GraspError> = std::result::Result<T, E>;
