//! Typed errors of weight loading and the networks.

use std::path::PathBuf;

/// A weight file could not be read or does not fit the network.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file ends before a structure it declares.
    #[error("truncated weight file: {what} ends early (at byte {offset})")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Byte offset where the read failed.
        offset: usize,
    },
    /// The file is malformed.
    #[error("corrupt weight file at byte {offset}: {message}")]
    Corrupt {
        /// Byte offset of the problem.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// The bytes are not a format this crate reads.
    #[error("unrecognised weight file format ({0})")]
    UnknownFormat(String),
    /// A tensor's storage type is not supported.
    #[error("tensor {name}: unsupported element type {dtype}")]
    UnsupportedDType {
        /// Tensor name.
        name: String,
        /// The element type as the file names it.
        dtype: String,
    },
    /// A tensor view reaches outside its storage.
    #[error(
        "tensor {name}: view (offset {offset}, shape {shape:?}, strides {strides:?}) exceeds its storage of {storage_len} elements"
    )]
    ViewOutOfBounds {
        /// Tensor name.
        name: String,
        /// Storage offset.
        offset: usize,
        /// Shape.
        shape: Vec<usize>,
        /// Strides.
        strides: Vec<usize>,
        /// Storage length in elements.
        storage_len: usize,
    },
    /// Keys missing, unexpected or with the wrong shape for the network.
    #[error("state dict does not fit the network: {0}")]
    Mismatch(KeyMismatch),
    /// Reading a file failed: the file and the cause.
    #[error("{path}: {source}")]
    InFile {
        /// The file.
        path: PathBuf,
        /// What went wrong in it.
        source: Box<WeightsError>,
    },
    /// Error from a third-party reader (zip `.pth`, safetensors, burnpack).
    #[error("{format} reader: {message}")]
    Reader {
        /// Which format.
        format: &'static str,
        /// The reader's message.
        message: String,
    },
}

impl WeightsError {
    /// The underlying error, without the [`WeightsError::InFile`] wrappers.
    pub fn cause(&self) -> &WeightsError {
        match self {
            WeightsError::InFile { source, .. } => source.cause(),
            other => other,
        }
    }
}

/// Every way a state dict failed to match the network's parameter list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KeyMismatch {
    /// Keys the network needs that the file lacks.
    pub missing: Vec<String>,
    /// Keys in the file the network does not use.
    pub unexpected: Vec<String>,
    /// `(key, expected shape, shape in the file)`.
    pub mis_shaped: Vec<(String, Vec<usize>, Vec<usize>)>,
}

impl KeyMismatch {
    /// True when nothing is wrong.
    pub fn is_empty(&self) -> bool {
        self.missing.is_empty() && self.unexpected.is_empty() && self.mis_shaped.is_empty()
    }
}

impl std::fmt::Display for KeyMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if !self.missing.is_empty() {
            parts.push(format!("missing {:?}", self.missing));
        }
        if !self.unexpected.is_empty() {
            parts.push(format!("unexpected {:?}", self.unexpected));
        }
        for (k, want, got) in &self.mis_shaped {
            parts.push(format!("{k}: expected shape {want:?}, file has {got:?}"));
        }
        f.write_str(&parts.join("; "))
    }
}

/// Bad input to a network.
#[derive(Debug, thiserror::Error)]
pub enum BackboneError {
    /// Weights could not be loaded.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// The input tensor or image has the wrong shape.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A requested feature level does not exist.
    #[error("no feature level at stride {stride} (available: {available:?})")]
    NoSuchLevel {
        /// Requested stride.
        stride: usize,
        /// Strides the backbone offers.
        available: Vec<usize>,
    },
}
