//! `basecal sweep`: runs the sweep of [`crate::study::sweep`], then writes
//! its output files (the CSV, the SVG box plots and the Rerun recording,
//! [`crate::record::write_sweep`]) and returns the `basecal/sweep@1` report
//! ([`crate::study::sweep::summary`]), the text rendered from the report.
//! The recording writer is called from here, so that the studies do not
//! depend on [`crate::record`] (which reads the sweep's [`SweepTable`]).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::names::{path_command_word, path_text};
use std::sync::Mutex;

use crate::files::{PartialFile, partial_path};
use crate::output::exists;
use crate::study::sweep::summary::{ShardRecord, SweepReport, WrittenFiles};
use crate::study::sweep::{
    SweepSpec, SweepTable, TrialRow, cases, empty_table, plot_svg, read_resumed, run_cases_resumed, trials_in_shard,
};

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
    /// `sweep --resume`: continue the CSV's partial file (`CSV.partial`),
    /// or take a finished CSV of the same sweep as done.
    pub resume: bool,
}

impl Outputs<'_> {
    /// Refuses, before any work, paths that exist (without `overwrite`) and
    /// what [`crate::output::check_paths`] refuses (an input, by path or
    /// file identity; a folder; a missing or unwritable folder; one file twice).
    pub fn check(&self, inputs: &[&Path]) -> Result<()> {
        let outputs: Vec<&Path> = [self.csv, self.plot, self.rrd].into_iter().flatten().collect();
        crate::output::check_paths(inputs, &outputs)?;
        if let Some(path) = self.rrd {
            crate::record::check_available(path)?;
        }
        crate::output::refuse_existing(&outputs, self.overwrite)
    }

    /// The paths written (once [`Outputs::write`] has written them).
    pub fn written(&self) -> WrittenFiles {
        let text = |p: Option<&Path>| p.map(|p| p.display().to_string());
        WrittenFiles {
            csv: text(self.csv),
            plot: text(self.plot),
            recording: text(self.rrd),
        }
    }

    /// Writes the table and its plot; returns lines saying where.
    pub fn write(&self, table: &SweepTable) -> Result<String> {
        let mut out = String::new();
        if let Some(path) = self.csv {
            crate::files::write_atomic(path, table.to_csv().as_bytes(), self.overwrite)?;
            let _ = writeln!(
                out,
                "results written to {} ({} rows)",
                path_text(path),
                table.rows.len()
            );
        }
        out.push_str(&self.write_plot_and_recording(table)?);
        Ok(out)
    }

    /// Writes the plot and the recording (not the CSV); returns lines saying where.
    fn write_plot_and_recording(&self, table: &SweepTable) -> Result<String> {
        let mut out = String::new();
        if let Some(path) = self.plot {
            crate::files::write_atomic(path, plot_svg(table).as_bytes(), self.overwrite)?;
            let _ = writeln!(out, "plot written to {}", path_text(path));
        }
        if let Some(path) = self.rrd {
            crate::record::write_sweep(table, path, self.overwrite)?;
            let _ = writeln!(
                out,
                "recording written to {}; open it with `rerun {}`",
                path_text(path),
                path_command_word(path)
            );
        }
        Ok(out)
    }
}

/// A sweep run and its outputs written.
struct SweepRun {
    table: SweepTable,
    wall_s: f64,
    /// Trials taken from a partial (or finished) results file by `--resume`.
    resumed: usize,
    /// Lines saying where the outputs went.
    written: String,
}

/// Where a sweep's CSV rows go as the trials finish, and the rows done before.
enum CsvStart {
    /// No `--out`: the rows stay in memory.
    None,
    /// Rows appended to `CSV.partial` (new, or continued by `--resume`).
    Partial(PartialFile, Vec<TrialRow>),
    /// `--resume` of a finished CSV of this sweep: every trial done.
    Complete(Vec<TrialRow>),
}

/// The checks before a sweep's work and its CSV's start: an existing CSV or
/// partial file without `--resume` or `--force` is refused; with `--resume`
/// the partial file (or a finished CSV) is read back and checked against
/// the sweep.
fn start_csv(spec: &SweepSpec, cases: &[crate::study::sweep::Case], outputs: &Outputs) -> Result<CsvStart> {
    let Some(csv) = outputs.csv else {
        return Ok(CsvStart::None);
    };
    let partial = partial_path(csv);
    let header = empty_table(spec).partial_header();
    if outputs.resume && exists(&partial) {
        if exists(csv) && !outputs.overwrite {
            return Err(Error::file_exists(csv));
        }
        let text = crate::files::read_text(&partial, crate::files::Input::SweepCsv)?;
        // A line cut off by the stop (no line end yet) is dropped.
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        let rows = read_resumed(&text[..keep], &partial, spec, cases)?;
        // The kept rows again, in this sweep's partial layout (a partial file
        // made from a finished CSV may lack the model-frame columns), in one
        // step; the new rows are appended after them.
        let layout = empty_table(spec);
        let mut kept = header;
        for row in &rows {
            kept.push_str(&layout.partial_line(row));
        }
        crate::files::write_atomic(&partial, kept.as_bytes(), true)?;
        let file = PartialFile::resume(csv, kept.len() as u64)?;
        return Ok(CsvStart::Partial(file, rows));
    }
    if outputs.resume && exists(csv) {
        let text = crate::files::read_text(csv, crate::files::Input::SweepCsv)?;
        let rows = read_resumed(&text, csv, spec, cases)?;
        let expected = trials_in_shard(spec, cases.len());
        if rows.len() != expected {
            return Err(Error::invalid(
                csv,
                "",
                format!(
                    "holds {} of this sweep's {expected} trials and there is no {}: \
                     not a finished results file; start again with --force instead of --resume",
                    rows.len(),
                    path_text(&partial)
                ),
            ));
        }
        return Ok(CsvStart::Complete(rows));
    }
    if exists(&partial) && !outputs.overwrite {
        return Err(Error::invalid(
            &partial,
            "",
            "the rows of an interrupted sweep: continue it with --resume (and the same flags), \
             or start again with --force",
        ));
    }
    if exists(csv) && !outputs.overwrite {
        return Err(Error::file_exists(csv));
    }
    Ok(CsvStart::Partial(
        PartialFile::create(csv, header.as_bytes(), outputs.overwrite)?,
        Vec::new(),
    ))
}

/// Runs the sweep's trials and writes its outputs.
fn run_and_write(spec: &SweepSpec, outputs: &Outputs) -> Result<SweepRun> {
    // Every case's files are inputs (a `--set` or `--vary` may name another URDF).
    let cases = cases(spec)?;
    let mut inputs = vec![spec.scene_path.as_path()];
    inputs.extend(cases.iter().flat_map(|case| case.scene.input_files()));
    let partial = outputs.csv.map(partial_path);
    let paths: Vec<&Path> = [outputs.csv, outputs.plot, outputs.rrd, partial.as_deref()]
        .into_iter()
        .flatten()
        .collect();
    crate::output::check_paths(&inputs, &paths)?;
    if let Some(path) = outputs.rrd {
        crate::record::check_available(path)?;
    }
    // The CSV and its partial file are [`start_csv`]'s (`--resume`).
    let replaced: Vec<&Path> = [outputs.plot, outputs.rrd].into_iter().flatten().collect();
    crate::output::refuse_existing(&replaced, outputs.overwrite)?;
    let vary_keys: Vec<String> = spec.varies.iter().map(|v| v.key.clone()).collect();
    let mut written = String::new();
    let (table, wall_s, resumed) = match start_csv(spec, &cases, outputs)? {
        CsvStart::None => {
            let (table, wall_s) = run_cases_resumed(spec, &cases, vary_keys, Vec::new(), &|_| Ok(()))?;
            (table, wall_s, 0)
        }
        CsvStart::Complete(rows) => {
            let resumed = rows.len();
            let (table, wall_s) = run_cases_resumed(spec, &cases, vary_keys, rows, &|_| Ok(()))?;
            if let Some(csv) = outputs.csv {
                let _ = writeln!(
                    written,
                    "results already complete in {} ({} rows): nothing to resume",
                    path_text(csv),
                    table.rows.len()
                );
            }
            (table, wall_s, resumed)
        }
        CsvStart::Partial(file, rows) => {
            let resumed = rows.len();
            let layout = empty_table(spec);
            let file = Mutex::new(file);
            let append = |row: &TrialRow| -> Result<()> {
                let line = layout.partial_line(row);
                // A poisoned lock is a panicked worker: its row is not written.
                let file = file
                    .lock()
                    .map_err(|_| Error::invalid("", "sweep", "a worker thread failed"))?;
                file.append(line.as_bytes())
            };
            let (table, wall_s) = run_cases_resumed(spec, &cases, vary_keys, rows, &append)?;
            let file = file
                .into_inner()
                .map_err(|_| Error::invalid("", "sweep", "a worker thread failed"))?;
            file.finish(table.to_csv().as_bytes(), outputs.overwrite)?;
            if let Some(csv) = outputs.csv {
                let _ = writeln!(
                    written,
                    "results written to {} ({} rows{})",
                    path_text(csv),
                    table.rows.len(),
                    if resumed > 0 {
                        format!(", {resumed} of them from {}", path_text(&partial_path(csv)))
                    } else {
                        String::new()
                    }
                );
            }
            (table, wall_s, resumed)
        }
    };
    written.push_str(&outputs.write_plot_and_recording(&table)?);
    Ok(SweepRun {
        table,
        wall_s,
        resumed,
        written,
    })
}

/// The `basecal/sweep@1` report of a sweep run.
fn sweep_run_report(spec: &SweepSpec, outputs: &Outputs, run: &SweepRun) -> SweepReport {
    let mut report = SweepReport::of(&run.table, "sweep", outputs.written());
    report.scene_path = Some(spec.scene_path.display().to_string());
    report.shard = spec.shard.map(|s| ShardRecord {
        index: s.index,
        count: s.count,
    });
    report.jobs = Some(spec.jobs);
    report.wall_s = Some(run.wall_s);
    report
}

/// What `basecal sweep` (or `basecal merge`) did: the `basecal/sweep@1`
/// report (its JSON), and for the text the first line and where the
/// outputs went.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The report.
    pub report: SweepReport,
    /// The text's first line: the scene, the mode, the trials and the speed
    /// (a merge: the files and trials merged).
    pub heading: String,
    /// Lines saying where the outputs went.
    pub written: String,
}

impl serde::Serialize for SweepOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        self.report.serialize(serializer)
    }
}

impl crate::commands::Report for SweepOutcome {
    /// `merge` reports the same `basecal/sweep@1` document.
    const COMMAND: &'static str = "sweep";

    fn text(&self) -> String {
        let mut out = self.heading.clone();
        out.push_str(&self.report.summary_text());
        out.push('\n');
        out.push_str(&self.written);
        out
    }
}

/// `basecal sweep`: runs the sweep and writes its outputs (the same files
/// whichever the format).
pub fn sweep(spec: &SweepSpec, outputs: &Outputs) -> Result<SweepOutcome> {
    let run = run_and_write(spec, outputs)?;
    let report = sweep_run_report(spec, outputs, &run);
    let SweepRun {
        table,
        wall_s,
        resumed,
        written,
    } = run;
    let shard = spec
        .shard
        .map(|s| format!(", shard {}/{}", s.index, s.count))
        .unwrap_or_default();
    let ran = table.rows.len() - resumed;
    let resumed_text = if resumed > 0 {
        format!(" ({resumed} done before, resumed; {ran} run now)")
    } else {
        String::new()
    };
    let heading = format!(
        "sweep of {} [{}]: {} trials{resumed_text}{shard} in {:.2} s wall with {} jobs ({:.1} trials/s)\n",
        path_text(&spec.scene_path),
        spec.mode.label(),
        table.rows.len(),
        wall_s,
        spec.jobs,
        ran as f64 / wall_s.max(1e-9)
    );
    Ok(SweepOutcome {
        report,
        heading,
        written,
    })
}
