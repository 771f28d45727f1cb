//! Without the `rerun` feature: a recording cannot be made, and says so.

use std::path::{Path, PathBuf};

use super::RecordedView;
use crate::perceive::Perception;
use crate::pick::PickTrace;
use crate::prepare::PreparedDepth;

/// An open `.rrd` recording (module doc of [`crate::recording`]). This
/// build has no `rerun` feature: [`create`](Self::create) fails, so no
/// value of this type exists.
#[derive(Debug)]
pub struct Recording(std::convert::Infallible);

impl Recording {
    /// Always fails in this build.
    ///
    /// # Errors
    /// Always: the build has no `rerun` feature.
    pub fn create(path: &Path, _classes: &[String]) -> anyhow::Result<Self> {
        Err(super::unavailable(path))
    }

    /// Picks and frames logged so far.
    pub fn logged(&self) -> i64 {
        match self.0 {}
    }

    /// Logs one pick.
    ///
    /// # Errors
    /// None: no recording exists in this build.
    pub fn log_pick(&mut self, _view: &RecordedView<'_>, _trace: &PickTrace) -> anyhow::Result<()> {
        match self.0 {}
    }

    /// Logs one frame's perception.
    ///
    /// # Errors
    /// None: no recording exists in this build.
    pub fn log_frame(
        &mut self,
        _view: &RecordedView<'_>,
        _frame: i64,
        _depth: &PreparedDepth,
        _perception: &Perception,
    ) -> anyhow::Result<()> {
        match self.0 {}
    }

    /// Flushes the recording and moves it to its path.
    ///
    /// # Errors
    /// None: no recording exists in this build.
    pub fn finish(self) -> anyhow::Result<PathBuf> {
        match self.0 {}
    }
}
