//! Caching a (fine-tuned) network in burn's own record format (burnpack).
//!
//! Build the network first (e.g. from the pretrained `.pth`), then
//! [`load_record`] overwrites every parameter from the cache. A record for a
//! different architecture is a [`WeightsError::Mismatch`].

use std::path::Path;

use burn::module::Module;
use burn::store::{ApplyError, BurnpackStore, ModuleSnapshot};

use crate::error::{KeyMismatch, WeightsError};

fn pack_error(e: impl std::fmt::Display) -> WeightsError {
    WeightsError::Reader { format: "burnpack", message: e.to_string() }
}

/// Saves every parameter of `module` to `path` (burnpack; overwrites).
///
/// # Errors
/// [`WeightsError::Reader`] if the file cannot be written.
pub fn save_record<M: Module + ModuleSnapshot>(module: &M, path: impl AsRef<Path>) -> Result<(), WeightsError> {
    let mut store = BurnpackStore::from_file(path.as_ref()).overwrite(true);
    module.save_into(&mut store).map_err(pack_error)
}

/// Loads every parameter of `module` from a burnpack file written by
/// [`save_record`] for the same architecture.
///
/// # Errors
/// I/O or format errors; [`WeightsError::Mismatch`] when the record lacks
/// parameters, has extra ones or different shapes.
pub fn load_record<M: Module + ModuleSnapshot>(module: &mut M, path: impl AsRef<Path>) -> Result<(), WeightsError> {
    let path = path.as_ref();
    if !path.is_file() {
        return Err(WeightsError::Io {
            path: path.to_owned(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        });
    }
    let mut store = BurnpackStore::from_file(path).validate(false).allow_partial(true);
    let result = module.load_from(&mut store).map_err(pack_error)?;
    let mut m = KeyMismatch {
        missing: result.missing.iter().map(|(k, _)| k.clone()).collect(),
        unexpected: result.unused.clone(),
        mis_shaped: Vec::new(),
    };
    for e in &result.errors {
        match e {
            ApplyError::ShapeMismatch { path, expected, found } => {
                m.mis_shaped.push((path.clone(), expected.to_vec(), found.to_vec()));
            }
            other => return Err(pack_error(other)),
        }
    }
    if m.is_empty() { Ok(()) } else { Err(WeightsError::Mismatch(m)) }
}
