//! The crate's one error type.

use crate::io::OutputError;

/// Everything that can go wrong, split by who must act: the author of the case
/// ([`Error::Case`], [`Error::Parse`]) or the run itself (the rest).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The TOML text could not be read into a case (syntax, unknown key, wrong type).
    #[error("{message}")]
    Parse { message: String },
    /// A value is impossible or inconsistent; `key` is its path in the case file.
    #[error("`{key}`: {message}")]
    Case { key: String, message: String },
    /// A field became NaN or infinite.
    #[error("step {step} (t = {time:.6e} s): {quantity} of particle {particle} is not finite")]
    NonFinite { step: u64, time: f64, particle: usize, quantity: &'static str },
    /// The pressure Poisson solve stopped before meeting its tolerance.
    #[error(
        "step {step} (t = {time:.6e} s): pressure solve did not converge in {iterations} iterations \
         (relative residual {residual:.3e}); raise solver.max_iterations or set solver.on_failure = \"warn\""
    )]
    PpeNotConverged { step: u64, time: f64, iterations: usize, residual: f64 },
    /// The time step fell below `time.dt_min`.
    #[error("step {step} (t = {time:.6e} s): time step {dt:.3e} s fell below time.dt_min; max speed {max_speed:.3e} m/s at particle {particle}")]
    TimeStepTooSmall { step: u64, time: f64, dt: f64, max_speed: f64, particle: usize },
    /// The state has clearly diverged: a bound of `[divergence]` was crossed (`what` says which).
    #[error("step {step} (t = {time:.6e} s): the run has diverged: {what}; particle {particle} at {position:?}")]
    Diverged { step: u64, time: f64, particle: usize, position: Vec<f64>, what: String },
    /// No fluid particle is left in the domain.
    #[error("step {step} (t = {time:.6e} s): every fluid particle has left the domain")]
    NoFluidLeft { step: u64, time: f64 },
    /// A checkpoint cannot be resumed from (missing, damaged, another format version, another
    /// case). The run was not started, so this counts as bad input.
    #[error("{path}: cannot resume: {message}")]
    Checkpoint { path: String, message: String },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{path}: {source}")]
    Io { path: String, #[source] source: std::io::Error },
}

impl Error {
    /// Whether the input (rather than the run) is at fault: the CLI exits 2 for these, 1 otherwise.
    pub fn is_input_error(&self) -> bool {
        matches!(self, Error::Parse { .. } | Error::Case { .. } | Error::Checkpoint { .. })
    }

    pub(crate) fn case(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Case { key: key.into(), message: message.into() }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
