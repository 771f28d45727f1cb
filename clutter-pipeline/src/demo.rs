//! The `clutter demo` command.

use std::path::Path;

use anyhow::Context as _;
use rgbd_fusion::ReprojectOptions;
use rgbd_fusion::datasets::apc::{ApcScene, ReprojectionReport, reprojection_check};

/// Runs the depth-to-colour reprojection check on an APC toolbox scene.
///
/// # Errors
/// When the scene cannot be read.
pub fn run_reprojection_demo(scene_dir: &Path) -> anyhow::Result<ReprojectionReport> {
    let scene = ApcScene::open(scene_dir).with_context(|| {
        format!(
            "cannot open the APC scene at {} (set {} to the shared data folder)",
            scene_dir.display(),
            crate::SHARED_DATA_ENV
        )
    })?;
    Ok(reprojection_check(&scene, &ReprojectOptions::default())?)
}
