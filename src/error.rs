//! The error a command's work ends in, and so its exit code: a mistake in the input or a
//! path (`Input`, exit 2, nothing changed) or a failure during the work (`Failed`, exit 1).
//! Its own module, below everything that reads or writes files (`bounded`, `outpath`,
//! `rundir`, the reports), so each of them can return it.

use crate::state::checkpoint::CheckpointError;
use core::fmt;

/// Why a command could not go on (`cli::code` gives its exit code).
#[derive(Debug)]
pub enum RunError {
    /// A user mistake: bad scene, existing directory, bad checkpoint. Nothing was changed.
    Input(String),
    /// The simulation or the file system failed during the run.
    Failed(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Input(m) | RunError::Failed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RunError {}

/// Checkpoint problems surface as input errors (the user pointed at a bad file).
impl From<CheckpointError> for RunError {
    fn from(e: CheckpointError) -> Self {
        RunError::Input(e.to_string())
    }
}
