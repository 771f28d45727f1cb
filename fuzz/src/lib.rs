//! Helpers shared by the fuzz targets.

use std::path::PathBuf;

/// Writes `bytes` to `name` in this process's scratch folder (readers that
/// take a path) and returns the path.
pub fn scratch_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("clutter-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("scratch file");
    path
}

/// Panics unless every value is finite: readers must never hand out NaN or
/// infinity.
pub fn assert_finite(what: &str, values: impl IntoIterator<Item = f64>) {
    for v in values {
        assert!(v.is_finite(), "{what}: {v}");
    }
}
