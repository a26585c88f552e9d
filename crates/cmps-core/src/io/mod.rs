//! Files of a run: particle frames as one VTKHDF time series ([`vtkhdf`]), diagnostics as CSV
//! ([`csv`]), checkpoints ([`checkpoint`]), and the run that writes them ([`run`]).

pub mod checkpoint;
pub mod csv;
pub mod run;
pub mod vtkhdf;

pub use self::csv::{DiagnosticsCsv, read_csv};
pub use self::vtkhdf::{ExtraArray, ExtraData, FrameColumn, FrameData, ParticleFile, read_frame, read_times};

/// Result of an output operation.
pub type OutputResult<T> = std::result::Result<T, OutputError>;

/// Why reading or writing an output file failed. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The HDF5 library reported an error (the message says which step failed).
    #[error("HDF5 error on {path}: {message}")]
    Hdf5 { path: String, message: String },
    /// An operating-system I/O error.
    #[error("I/O error on {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The file (or the data handed to the writer) does not have the expected layout:
    /// e.g. not a file written by [`ParticleFile`], a CSV row of the wrong width, a frame index out of range.
    #[error("invalid data for {path}: {message}")]
    Invalid { path: String, message: String },
}

impl OutputError {
    pub(crate) fn hdf5(path: &std::path::Path, what: &str, err: impl std::fmt::Display) -> Self {
        Self::Hdf5 {
            path: path.display().to_string(),
            message: format!("{what}: {err}"),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.display().to_string(),
            source,
        }
    }

    pub(crate) fn invalid(path: &std::path::Path, message: impl Into<String>) -> Self {
        Self::Invalid {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}

/// A unique, not yet existing path in the system temp directory, for tests.
#[cfg(test)]
pub(crate) fn test_path(name: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!(
        "cmps-test-{}-{nanos}-{k}-{name}",
        std::process::id()
    ))
}
