//! The CLI's commands, one module per command: each runs its work (reading
//! inputs, checking and writing its output files) and returns a typed,
//! serialisable report, which [`render`] prints as text or JSON.

pub mod budget;
pub mod design;
pub mod fk;
pub mod import;
pub mod merge;
pub mod plan;
pub mod run;
pub mod solve;
pub mod sweep;

use crate::error::Result;

/// How a command prints its report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Readable tables.
    Text,
    /// The report's JSON (`basecal/<command>@1`), for scripts.
    Json,
}

/// A command's report: its JSON is its serialisation, its text [`Report::text`].
pub trait Report: serde::Serialize {
    /// The command's name (in the error of a JSON that cannot be written).
    const COMMAND: &'static str;

    /// The readable report.
    fn text(&self) -> String;
}

/// The one text/JSON path: the report's text, or its pretty JSON with a final newline.
pub fn render<R: Report>(report: &R, format: Format) -> Result<String> {
    match format {
        Format::Text => Ok(report.text()),
        Format::Json => crate::report::json_text(report, R::COMMAND),
    }
}
