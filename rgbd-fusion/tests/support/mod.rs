//! Locating the shared data sets for tests.

use std::path::PathBuf;

/// `$CLUTTER_SHARED_DATA/<name>` (default `<workspace>/../shared/data/<name>`)
/// if `<name>/<probe>` exists. Otherwise says SKIPPED and returns `None`,
/// except under CI (`CI` set), where missing data fails the test.
pub fn shared_data(name: &str, probe: &str) -> Option<PathBuf> {
    let base = std::env::var_os("CLUTTER_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let dir = base.join(name);
    if dir.join(probe).is_file() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
    eprintln!("SKIPPED: shared data not found at {} (set CLUTTER_SHARED_DATA)", dir.display());
    None
}
