//! `basecal design`: every design check of a scene ([`crate::study::design`]),
//! the stand's tolerances and stiffness limits.

use std::path::Path;

use crate::error::Result;
use crate::scene::Scene;
use crate::study::design::{DesignReport, design_report, stand_tolerances_text, stiffness_text, to_text};
use crate::study::overrides::Override;

/// What `basecal design` found: the scene checked and its report (its JSON
/// is `basecal/design@1`).
#[derive(Debug, Clone)]
pub struct DesignOutcome {
    /// The scene, with the `--set` changes.
    pub scene: Scene,
    /// The report.
    pub report: DesignReport,
}

impl DesignOutcome {
    /// How many checks failed (the command exits 3 if any).
    pub fn failed(&self) -> usize {
        self.report.failed
    }
}

impl serde::Serialize for DesignOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        self.report.serialize(serializer)
    }
}

impl crate::commands::Report for DesignOutcome {
    const COMMAND: &'static str = "design";

    fn text(&self) -> String {
        let report = &self.report;
        let mut text = to_text(&self.scene, &report.checks);
        if !report.stand_sensitivities.is_empty() {
            text.push_str(&stand_tolerances_text(&self.scene, &report.stand_sensitivities));
        }
        if let Some(limits) = &report.stand_stiffness {
            text.push_str(&stiffness_text(limits));
        }
        text
    }
}

/// `basecal design`: checks the scene (with `--set` changes).
pub fn design(scene_path: &Path, overrides: &[Override]) -> Result<DesignOutcome> {
    let (scene, report) = design_report(scene_path, overrides)?;
    Ok(DesignOutcome { scene, report })
}
