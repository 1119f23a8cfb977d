//! Stand-in for `record` in a build without the `rerun` cargo feature:
//! every request for a recording is refused with one clear error.

use std::path::Path;

use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::solve::Solution;
use crate::twin::Observer;

fn unavailable(path: &Path) -> Error {
    Error::FeatureDisabled {
        path: path.to_path_buf(),
        feature: "rerun",
        message: "this basecal was built without Rerun support (cargo feature `rerun`); \
                  rebuild with default features to write .rrd recordings"
            .to_string(),
    }
}

/// Refuses: this build cannot write Rerun recordings.
pub fn check_available(path: &Path) -> Result<()> {
    Err(unavailable(path))
}

/// Never constructed in this build: `to_file` refuses.
pub struct Recorder {
    _never: std::convert::Infallible,
}

impl Recorder {
    /// Refuses: this build cannot write Rerun recordings.
    pub fn to_file(_scene: &Scene, _seed: u64, path: &Path, _overwrite: bool) -> Result<Recorder> {
        Err(unavailable(path))
    }

    /// Unreachable: no `Recorder` exists in this build.
    pub fn finish(
        self,
        _scene: &Scene,
        _solutions: &[(String, std::result::Result<Solution, crate::Error>)],
    ) -> Result<()> {
        match self._never {}
    }
}

impl Observer for Recorder {
    fn on_step(&mut self, _world: &crate::twin::world::TwinWorld, _contact: usize, _phase: crate::twin::Phase) {
        match self._never {}
    }
}

/// Refuses: this build cannot write Rerun recordings.
pub fn write_sweep(_table: &crate::study::sweep::SweepTable, path: &Path, _overwrite: bool) -> Result<()> {
    Err(unavailable(path))
}
