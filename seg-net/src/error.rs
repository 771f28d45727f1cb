//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in segmentation, training, the combination and model files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SegError {
    /// Bad input: empty image, sizes that disagree, non-finite values.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A detection names a class the segmenter does not know.
    #[error("detection {index} has class {class}, but there are only {classes} object classes")]
    UnknownClass {
        /// Index of the detection in the list given.
        index: usize,
        /// Its 0-based class.
        class: usize,
        /// Object classes known (without background).
        classes: usize,
    },
    /// A configuration value out of range (named).
    #[error("invalid configuration: {field}: {message}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A model directory that does not fit the network asked for, or whose
    /// weights do not fit its config.
    #[error("model mismatch in {path}: {message}")]
    ModelMismatch {
        /// The model directory or file.
        path: PathBuf,
        /// What differs.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file could not be parsed or written.
    #[error("JSON error in {path}: {message}")]
    Json {
        /// The path.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The backbone rejected its input.
    #[error(transparent)]
    Backbone(#[from] cnn_backbones::BackboneError),
    /// Pretrained weights could not be loaded.
    #[error(transparent)]
    Weights(#[from] cnn_backbones::WeightsError),
    /// Reading an RGB-D data set or computing HHA failed.
    #[error(transparent)]
    Rgbd(#[from] rgbd_fusion::RgbdError),
    /// Training data without labelled pixels.
    #[error("no training data: {0}")]
    NoTrainingData(String),
}

impl SegError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }
}
