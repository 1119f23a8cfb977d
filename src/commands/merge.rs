//! `basecal merge`: the CSV files of a sharded sweep read, checked and
//! merged into one table ([`crate::study::sweep::merge`]), its outputs
//! written as a sweep's ([`Outputs`]).

use std::path::{Path, PathBuf};

use super::sweep::{Outputs, SweepOutcome};
use crate::error::{Error, Result};
use crate::study::sweep::summary::SweepReport;
use crate::study::sweep::{SweepTable, merge};

/// `basecal merge`: reads the shards' results files, merges them and writes
/// the outputs (the same files whichever the format).
pub fn merge_shards(inputs: &[PathBuf], outputs: &Outputs) -> Result<SweepOutcome> {
    let (table, written) = merge_and_write(inputs, outputs)?;
    let mut report = SweepReport::of(&table, "merge", outputs.written());
    report.inputs = inputs.iter().map(|p| p.display().to_string()).collect();
    Ok(SweepOutcome {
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
