//! `basecal import`: a ROS 2 bag of a calibration turned into a readings
//! file ([`crate::bag`]).

use serde_json::json;

use crate::bag::{IMPORT_FORMAT, ImportOptions, ImportReport, import_text};
use crate::error::Result;
use crate::scene::Scene;

/// What `basecal import` did: the options (the readings file written) and
/// per contact its window; its JSON is `basecal/import@1`.
#[derive(Debug, Clone)]
pub struct ImportOutcome {
    /// What was read and written.
    pub options: ImportOptions,
    /// The windows found and the messages read.
    pub report: ImportReport,
}

impl serde::Serialize for ImportOutcome {
    /// `basecal/import@1`: the readings file written, per contact its robot
    /// and window, and the messages read per topic.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        let contacts: Vec<serde_json::Value> = self
            .report
            .windows
            .iter()
            .enumerate()
            .map(|(index, (robot, w))| {
                json!({
                    "index": index,
                    "robot": robot,
                    "window_start_s": w.start_s,
                    "window_end_s": w.end_s,
                    "samples": w.samples,
                    "joint_std": w.std,
                    "seat_distance_m": w.seat_distance_m,
                })
            })
            .collect();
        json!({
            "format": IMPORT_FORMAT,
            "out": self.options.out.display().to_string(),
            "contacts": contacts,
            "messages": self.report.messages,
        })
        .serialize(serializer)
    }
}

impl crate::commands::Report for ImportOutcome {
    const COMMAND: &'static str = "import";

    fn text(&self) -> String {
        import_text(&self.options, &self.report)
    }
}

/// `basecal import`: reads the bag of `scene`'s contacts and writes the readings.
pub fn import(scene: &Scene, options: ImportOptions) -> Result<ImportOutcome> {
    let report = crate::bag::import(scene, &options)?;
    Ok(ImportOutcome { options, report })
}
