//! `basecal sweep` and `basecal merge` as commands (beside `episode`, the
//! `run` command): run (or merge) the sweep of [`crate::study::sweep`], then
//! write its output files — the CSV, the SVG box plots and the Rerun
//! recording ([`crate::record::write_sweep`]) — and return the summary. The
//! recording writer is called from here, so that the studies do not depend
//! on [`crate::record`] (which reads the sweep's [`SweepTable`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::study::sweep::{SweepSpec, SweepTable, merge, plot_svg, run_sweep};

/// Output files of a sweep or a merge.
#[derive(Debug, Clone, Copy)]
pub struct Outputs<'a> {
    /// The results CSV.
    pub csv: Option<&'a Path>,
    /// The SVG box plots.
    pub plot: Option<&'a Path>,
    /// A Rerun recording: one point per trial on the `trial` timeline.
    pub rrd: Option<&'a Path>,
    /// Replace existing files.
    pub overwrite: bool,
}

impl Outputs<'_> {
    /// Refuses, before any work, paths that exist (without `overwrite`), sit
    /// in a missing folder, are one of `inputs` or are given twice.
    pub fn check(&self, inputs: &[&Path]) -> Result<()> {
        let outputs: Vec<&Path> = [self.csv, self.plot, self.rrd].into_iter().flatten().collect();
        crate::readings::check_outputs(inputs, &outputs)?;
        if let Some(path) = self.rrd {
            crate::record::check_available(path)?;
        }
        for path in [self.csv, self.plot, self.rrd].into_iter().flatten() {
            if path.exists() && !self.overwrite {
                return Err(Error::file_exists(path));
            }
            let folder = path
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            if !folder.is_dir() {
                return Err(Error::invalid(
                    path,
                    "",
                    format!("the folder {} does not exist", folder.display()),
                ));
            }
        }
        Ok(())
    }

    /// Writes the table and its plot; returns lines saying where.
    pub fn write(&self, table: &SweepTable) -> Result<String> {
        let mut out = String::new();
        if let Some(path) = self.csv {
            crate::readings::write_new_file(path, &table.to_csv(), self.overwrite)?;
            let _ = writeln!(out, "results written to {} ({} rows)", path.display(), table.rows.len());
        }
        if let Some(path) = self.plot {
            crate::readings::write_new_file(path, &plot_svg(table), self.overwrite)?;
            let _ = writeln!(out, "plot written to {}", path.display());
        }
        if let Some(path) = self.rrd {
            crate::record::write_sweep(table, path, self.overwrite)?;
            let _ = writeln!(
                out,
                "recording written to {}; open it with `rerun {}`",
                path.display(),
                path.display()
            );
        }
        Ok(out)
    }
}

/// `basecal sweep`: runs the sweep, writes its outputs, returns the summary.
pub fn sweep_command(spec: &SweepSpec, outputs: &Outputs) -> Result<String> {
    outputs.check(&[spec.scene_path.as_path()])?;
    let (table, wall_s) = run_sweep(spec)?;
    let mut out = String::new();
    let shard = spec
        .shard
        .map(|s| format!(", shard {}/{}", s.index, s.count))
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "sweep of {} [{}]: {} trials{shard} in {:.2} s wall with {} jobs ({:.1} trials/s)",
        spec.scene_path.display(),
        spec.mode.label(),
        table.rows.len(),
        wall_s,
        spec.jobs,
        table.rows.len() as f64 / wall_s.max(1e-9)
    );
    out.push_str(&table.summary());
    out.push('\n');
    out.push_str(&outputs.write(&table)?);
    Ok(out)
}

/// `basecal merge`: reads shard results files, merges them, writes the
/// outputs, returns the summary.
pub fn merge_command(inputs: &[PathBuf], outputs: &Outputs) -> Result<String> {
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    outputs.check(&input_paths)?;
    let tables = inputs
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).map_err(|error| Error::Io {
                path: path.clone(),
                error,
            })?;
            Ok((path.clone(), SweepTable::from_csv(&text, path)?))
        })
        .collect::<Result<Vec<_>>>()?;
    let table = merge(&tables)?;
    let mut out = format!("merged {} files: {} trials\n", inputs.len(), table.rows.len());
    out.push_str(&table.summary());
    out.push('\n');
    out.push_str(&outputs.write(&table)?);
    Ok(out)
}
