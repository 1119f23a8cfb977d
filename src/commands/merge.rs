//! `basecal merge`: the CSV files of a sharded sweep read, checked and
//! merged into one table ([`crate::study::sweep::merge`]), its outputs
//! written as a sweep's ([`Outputs`]).

use std::path::{Path, PathBuf};

use super::sweep::Outputs;
use crate::error::{Error, Result};
use crate::study::sweep::summary::SweepReport;
use crate::study::sweep::{SweepTable, merge};

/// What `basecal merge` did: the `basecal/sweep@1` report of the merged
/// trials (its JSON), and for the text how many files and where the outputs went.
#[derive(Debug, Clone)]
pub struct MergeOutcome {
    /// The report.
    pub report: SweepReport,
    /// The text's first line: the files and trials merged.
    pub heading: String,
    /// Lines saying where the outputs went.
    pub written: String,
}

impl serde::Serialize for MergeOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        self.report.serialize(serializer)
    }
}

impl crate::commands::Report for MergeOutcome {
    const COMMAND: &'static str = "merge";

    fn text(&self) -> String {
        let mut out = self.heading.clone();
        out.push_str(&self.report.summary_text());
        out.push('\n');
        out.push_str(&self.written);
        out
    }
}

/// `basecal merge`: reads the shards' results files, merges them and writes
/// the outputs (the same files whichever the format).
pub fn merge_shards(inputs: &[PathBuf], outputs: &Outputs) -> Result<MergeOutcome> {
    let (table, written) = merge_and_write(inputs, outputs)?;
    let mut report = SweepReport::of(&table, "merge", outputs.written());
    report.inputs = inputs.iter().map(|p| p.display().to_string()).collect();
    Ok(MergeOutcome {
        report,
        heading: format!("merged {} files: {} trials\n", inputs.len(), table.rows.len()),
        written,
    })
}

/// Reads and merges the shards, writes the outputs; returns the table and
/// lines saying where the outputs went.
fn merge_and_write(inputs: &[PathBuf], outputs: &Outputs) -> Result<(SweepTable, String)> {
    if let Some(partial) = inputs.iter().find(|p| p.extension().is_some_and(|e| e == "partial")) {
        return Err(Error::invalid(
            partial,
            "",
            "an unfinished shard (its sweep stopped before its last trial): continue it with \
             `basecal sweep ... --resume --out FILE` (FILE without .partial, the same flags), then merge FILE",
        ));
    }
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    outputs.check(&input_paths)?;
    let tables = inputs
        .iter()
        .map(|path| {
            let text = crate::files::read_text(path, crate::files::Input::SweepCsv)?;
            Ok((path.clone(), SweepTable::from_csv(&text, path)?))
        })
        .collect::<Result<Vec<_>>>()?;
    let table = merge(&tables)?;
    let written = outputs.write(&table)?;
    Ok((table, written))
}
