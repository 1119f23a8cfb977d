//! Writing a results file: the CSV cells of the column spec.

use super::{SweepTable, TrialRow};

/// Whether a spreadsheet would evaluate a cell: it starts with `= + - @`,
/// tab or carriage return (OWASP's list) and is not a plain number.
fn evaluated(cell: &str) -> bool {
    cell.starts_with(['=', '+', '-', '@', '\t', '\r']) && cell.parse::<f64>().is_err()
}

/// A cell as the CSV holds it: a cell a spreadsheet would evaluate, or one
/// starting with `'`, gets a leading `'` (shown as text, never run);
/// [`cell_text`] takes it off again.
fn csv_cell(cell: &str) -> String {
    if cell.starts_with('\'') || evaluated(cell) {
        format!("'{cell}")
    } else {
        cell.to_string()
    }
}

/// A CSV cell's text: [`csv_cell`] undone.
pub(crate) fn cell_text(cell: &str) -> &str {
    cell.strip_prefix('\'').unwrap_or(cell)
}

impl SweepTable {
    /// A row's fields as written (before [`csv_cell`]).
    pub(super) fn record(&self, row: &TrialRow, model_frames: bool) -> Vec<String> {
        self.column_spec(model_frames)
            .into_iter()
            .map(|c| c.cell(self, row))
            .collect()
    }

    /// CSV lines (RFC 4180, by the `csv` crate), each ending in `\n`.
    pub(super) fn csv_lines(records: impl IntoIterator<Item = Vec<String>>) -> String {
        let mut writer = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        for fields in records {
            // Writing to memory cannot fail; a failure would leave the file short, never wrong.
            let _ = writer.write_record(fields.iter().map(|f| csv_cell(f)));
        }
        writer
            .into_inner()
            .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
            .unwrap_or_default()
    }

    /// The results file (RFC 4180, written by the `csv` crate): a header and
    /// one row per trial.
    pub fn to_csv(&self) -> String {
        let model_frames = self.has_model_frames();
        Self::csv_lines(
            std::iter::once(self.columns_with(model_frames))
                .chain(self.rows.iter().map(|row| self.record(row, model_frames))),
        )
    }

    /// The header line of a partial results file (`--out FILE` while the
    /// sweep runs: `FILE.partial`). It has the columns of the errors between
    /// the robots' model bases whatever the rows hold (which rows will have
    /// them is known only at the end; [`Self::to_csv`] writes them only when
    /// some row has them).
    pub fn partial_header(&self) -> String {
        Self::csv_lines([self.columns_with(true)])
    }

    /// One row of a partial results file, as [`Self::partial_header`]'s
    /// columns, ending in `\n`.
    pub fn partial_line(&self, row: &TrialRow) -> String {
        Self::csv_lines([self.record(row, true)])
    }
}
