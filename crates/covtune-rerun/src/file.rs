//! Writing recordings to files, whole or not at all: [`write_rrd`] (one run), and
//! `write_atomically`, which it and [`write_compare_rrd`] (several runs) write through.
//!
//! [`write_compare_rrd`]: crate::write_compare_rrd

use std::path::Path;

use rerun::{RecordingStream, RecordingStreamBuilder};

use covtune_core::atomic::AtomicFile;
use covtune_core::metrics::Metrics;
use covtune_core::trace::Trace;

use crate::{RecordError, Recorder, SceneInfo, stream_builder};

/// Writes a whole run to an `.rrd` file at `path`, with the scene's [`Layout`], each plot's span
/// widened to hold the run's values ([`Layout::covering`]).
///
/// The recording goes to a temporary file next to `path` that is renamed into place only once
/// everything has been written and flushed, so `path` never holds a half-written recording; on
/// failure the temporary file is removed and the error names `path`.
///
/// [`Layout`]: crate::Layout
/// [`Layout::covering`]: crate::Layout::covering
pub fn write_rrd(
    path: &Path,
    scene: &SceneInfo,
    trace: &Trace,
    metrics: &Metrics,
) -> Result<(), RecordError> {
    write_atomically(path, stream_builder(None), |stream| {
        let recorder = Recorder::new(stream.clone());
        recorder.log_layout(&scene.layout().covering(&trace.ticks))?;
        recorder.log_scene(scene)?;
        recorder.log_ticks(&trace.ticks, &trace.plant)?;
        recorder.log_mppi(&trace.mppi)?;
        recorder.log_sections(&trace.sections)?;
        recorder.log_metrics(metrics, trace.end_s)
    })
}

/// A recording from `builder` written by `log` into a temporary file next to `path`, flushed,
/// closed and renamed into place; on failure the temporary file is removed and the error
/// names `path`.
pub(crate) fn write_atomically(
    path: &Path,
    builder: RecordingStreamBuilder,
    log: impl FnOnce(&RecordingStream) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let file = AtomicFile::new(path)?;
    let stream = builder
        // An explicitly requested file is written even when RERUN=off is set.
        .enabled(true)
        .save(file.tmp_path())
        .map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
    log(&stream)?;
    stream
        .flush_blocking()
        .map_err(|source| RecordError::Flush {
            path: path.to_owned(),
            source,
        })?;
    // Dropping the last handle closes the file sink, which writes the footer.
    drop(stream);
    Ok(file.commit()?)
}
