//! The `.rrd` file a recording writes: the sink that encodes the stream
//! into a temporary file, the sink that sends the layout first, and the
//! file moved into place once complete.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::rerun;
use super::rerun::RecordingStream;
use super::rerun_error;
use crate::error::{Error, Result};
use crate::files::AtomicFile;

/// A recording's `.rrd` file while it is written: the encoder over the
/// temporary file ([`AtomicFile`]) that the stream's sink writes through,
/// and the first write error.
struct RrdState {
    encoder: Option<re_log_encoding::Encoder<AtomicFile>>,
    error: Option<String>,
}

fn lock(state: &Mutex<RrdState>) -> std::sync::MutexGuard<'_, RrdState> {
    state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The stream's sink: encodes each message into the temporary file and
/// keeps the first error (the system's reason, e.g. a full disk).
struct RrdSink(Arc<Mutex<RrdState>>);

impl rerun::sink::LogSink for RrdSink {
    fn send(&self, msg: rerun::log::LogMsg) {
        let mut state = lock(&self.0);
        if state.error.is_some() {
            return;
        }
        if let Some(encoder) = state.encoder.as_mut()
            && let Err(error) = encoder.append(&msg)
        {
            state.error = Some(error.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: std::time::Duration) -> std::result::Result<(), rerun::sink::SinkFlushError> {
        let mut state = lock(&self.0);
        if state.error.is_none()
            && let Some(encoder) = state.encoder.as_mut()
            && let Err(error) = encoder.flush_blocking()
        {
            state.error = Some(error.to_string());
        }
        match &state.error {
            Some(error) => Err(rerun::sink::SinkFlushError::failed(error.clone())),
            None => Ok(()),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

/// A sink that holds a stream's recording messages back until its layout
/// (a blueprint and its activation command) arrives, then passes the layout
/// on, the held messages after it, and every later message as it comes. So
/// the layout, sent once at the end with the plots' ranges, is the first
/// thing a viewer reads, and it opens the file on it while the rest loads
/// (the price: the episode's messages are held in memory until its end).
/// A stream that sends no layout passes its messages on when the sink is
/// dropped (not on a flush: swapping the sink in flushes it).
pub(super) struct LayoutFirst<S: rerun::sink::LogSink> {
    inner: S,
    /// The recording's messages until the layout came (`None` after).
    held: Mutex<Option<Vec<rerun::log::LogMsg>>>,
}

impl<S: rerun::sink::LogSink> LayoutFirst<S> {
    pub(super) fn new(inner: S) -> LayoutFirst<S> {
        LayoutFirst {
            inner,
            held: Mutex::new(Some(Vec::new())),
        }
    }
}

impl<S: rerun::sink::LogSink> Drop for LayoutFirst<S> {
    fn drop(&mut self) {
        let mut held = self.held.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.release(&mut held);
    }
}

impl<S: rerun::sink::LogSink> LayoutFirst<S> {
    /// Passes the held messages on (once).
    fn release(&self, held: &mut Option<Vec<rerun::log::LogMsg>>) {
        if let Some(messages) = held.take() {
            self.inner.send_all(messages);
        }
    }
}

impl<S: rerun::sink::LogSink> rerun::sink::LogSink for LayoutFirst<S> {
    fn send(&self, msg: rerun::log::LogMsg) {
        let mut held = self.held.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        match (&mut *held, &msg) {
            (Some(_), rerun::log::LogMsg::BlueprintActivationCommand(_)) => {
                self.inner.send(msg);
                self.release(&mut held);
            }
            (Some(messages), _) if msg.store_id().kind() == rerun::StoreKind::Recording => messages.push(msg),
            _ => self.inner.send(msg),
        }
    }

    fn flush_blocking(&self, timeout: std::time::Duration) -> std::result::Result<(), rerun::sink::SinkFlushError> {
        self.inner.flush_blocking(timeout)
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        self.inner.defers_finalization_to_shutdown()
    }
}

/// The `.rrd` file of a recording: written to a temporary file in the same
/// folder and moved into place by [`RrdFile::finish`] once complete, so an
/// interrupted or failed recording leaves no partial file at `path`.
pub(super) struct RrdFile {
    state: Arc<Mutex<RrdState>>,
    path: PathBuf,
}

impl RrdFile {
    /// A stream from `builder` writing the temporary file of `path` (an
    /// existing file is an error unless `overwrite`).
    pub(super) fn open(
        builder: rerun::RecordingStreamBuilder,
        path: &Path,
        overwrite: bool,
    ) -> Result<(RecordingStream, RrdFile)> {
        let file = AtomicFile::create(path, overwrite)?;
        let encoder = re_log_encoding::Encoder::new_eager(
            re_log_encoding::CrateVersion::LOCAL,
            re_log_encoding::EncodingOptions::PROTOBUF_COMPRESSED,
            file,
        )
        .map_err(|e| write_failed(path, e))?;
        let state = Arc::new(Mutex::new(RrdState {
            encoder: Some(encoder),
            error: None,
        }));
        let rec = builder.buffered().map_err(|e| rerun_error(path, e))?;
        rec.set_sink(Box::new(LayoutFirst::new(RrdSink(Arc::clone(&state)))));
        Ok((
            rec,
            RrdFile {
                state,
                path: path.to_path_buf(),
            },
        ))
    }

    /// Flushes `rec`, ends the stream (footer) and moves the file into place;
    /// a write error anywhere is reported here, naming the file.
    pub(super) fn finish(self, rec: RecordingStream) -> Result<()> {
        let flushed = rec.flush_blocking();
        drop(rec);
        let mut state = lock(&self.state);
        if let Some(error) = state.error.take() {
            return Err(write_failed(&self.path, error));
        }
        flushed.map_err(|e| write_failed(&self.path, e))?;
        let Some(mut encoder) = state.encoder.take() else {
            return Err(write_failed(&self.path, "the recording was already closed"));
        };
        encoder.finish().map_err(|e| write_failed(&self.path, e))?;
        let file = encoder.into_inner().map_err(|e| write_failed(&self.path, e))?;
        file.commit()
    }
}

/// A recording that could not be written: the reason, and that the file was not.
fn write_failed(path: &Path, error: impl std::fmt::Display) -> Error {
    rerun_error(
        path,
        format!(
            "writing the recording failed ({error}); {} was not written (an old file is left as it was)",
            path.display()
        ),
    )
}
