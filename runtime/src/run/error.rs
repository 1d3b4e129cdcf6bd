//! Why a run could not be made or carried on: configuration, backend, trace, or a construct the
//! run loop does not execute.

use crate::{backend::BackendError, model::kin::WeightError, trace::TraceError};

/// Why a run could not be made or carried on. A backend failure or a control fault once the
/// robot moves is not an error but the outcome [`RunOutcome::Fault`](crate::trace::RunOutcome::Fault), the robot stopped and the
/// trace complete; these are what ends a run without that outcome.
#[derive(Debug)]
pub enum RunError {
    /// The mission cannot be set up on this robot: found before anything moves.
    Config(ConfigError),
    /// The backend failed where the run cannot record a fault: at the first observation, or
    /// when stopping the robot at the end.
    Backend(BackendError),
    /// The trace could not be written.
    Trace(TraceError),
    /// The mission uses a construct this run loop does not execute (see [`super::support`]).
    Unsupported(String),
}

/// A mission that cannot be set up on its robot.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// A constraint names a joint the robot does not have.
    UnknownJoint(String),
    /// The pseudo-inverse's weighting cannot be used (at the start configuration).
    Weighting(WeightError),
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConfigError::UnknownJoint(name) => write!(f, "unknown joint `{name}`"),
            ConfigError::Weighting(e) => write!(f, "inertia weighting: {e}"),
        }
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Config(e) => e.fmt(f),
            RunError::Backend(e) => e.fmt(f),
            RunError::Trace(e) => e.fmt(f),
            RunError::Unsupported(what) => write!(
                f,
                "this version of wmm checks but does not yet execute {what}"
            ),
        }
    }
}

impl std::error::Error for RunError {}

impl From<BackendError> for RunError {
    fn from(e: BackendError) -> Self {
        RunError::Backend(e)
    }
}

impl From<TraceError> for RunError {
    fn from(e: TraceError) -> Self {
        RunError::Trace(e)
    }
}

impl From<ConfigError> for RunError {
    fn from(e: ConfigError) -> Self {
        RunError::Config(e)
    }
}
