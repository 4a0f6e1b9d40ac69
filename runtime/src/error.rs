//! The library's errors: one enum, one variant per way a run can fail. A caller (the
//! `dfl` binary) takes its exit code from [`Error::kind`]; every message is complete in
//! its `Display` (the inner error's text included), so printing the top error is enough.

use crate::case::CaseError;
use crate::init::InitError;
use crate::network::NetworkError;
use dfl_numerics::radau5::IntegratorError;
use std::path::{Path, PathBuf};

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What kind of failure an [`Error`] is (the `dfl` exit code follows it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The input is wrong: a case file, a flag, a spec value (`dfl` exit code 2).
    BadInput,
    /// The input is accepted but the computation failed: load flow, network reduction,
    /// integrator, controller design (`dfl` exit code 3).
    Numerical,
    /// An output could not be written (`dfl` exit code 4).
    Io,
}

/// Every failure of the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value given by the caller is out of range or names nothing in the case; the
    /// message names the flag or field and the value.
    #[error("{0}")]
    BadInput(String),
    /// Reading, parsing or validating a case, or looking a name up in it.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The plant cannot be built as configured (a law on a model without field dynamics).
    #[error(transparent)]
    Plant(#[from] crate::plant::PlantError),
    /// Load flow or machine initialization of one equilibrium.
    #[error("{context}: {source}")]
    Init {
        /// Which equilibrium (`pre-fault equilibrium of operating point II`).
        context: String,
        #[source]
        source: InitError,
    },
    /// Building or reducing the network of one stage.
    #[error("{context}: {source}")]
    Network {
        /// Which stage.
        context: String,
        #[source]
        source: NetworkError,
    },
    /// The integrator failed.
    #[error("{context}: {source}{}", unknown.as_ref().map(|u| format!(" [{u}]")).unwrap_or_default())]
    Integrator {
        /// Where (`integration failed in stage 1 (0.1 s to 0.64 s)`).
        context: String,
        #[source]
        source: IntegratorError,
        /// The offending unknown, `unknown 4 = omega_2`, when the integrator names one.
        unknown: Option<String>,
    },
    /// The field-voltage limiters switched more often than a run allows (chattering).
    #[error(
        "field-voltage limiters switched more than {limit} times (last at t = {t} s): chattering"
    )]
    LimiterChattering {
        /// The bound ([`crate::scenario::MAX_LIMITER_SWITCHES`]).
        limit: usize,
        /// Time of the last switch (s).
        t: f64,
    },
    /// A prepared case used with a fault of another switching sequence.
    #[error(
        "the prepared case has {prepared} network stages but the fault sequence has {sequence} (prepare with the same sequence)"
    )]
    StageMismatch {
        /// Stages prepared.
        prepared: usize,
        /// Stages of the spec's fault sequence.
        sequence: usize,
    },
    /// A switching stage splits the network into several islands with a source.
    #[error("the network splits into {} islands at t = {t_s} s: {}", islands.len(), islands.iter().map(|i| format!("[{}]", i.join(", "))).collect::<Vec<_>>().join(" "))]
    Islanded {
        /// Start of the islanding stage, s.
        t_s: f64,
        /// Bus names of each island with a source.
        islands: Vec<Vec<String>>,
    },
    /// The run produced no output point (a horizon before the first grid point).
    #[error("no output point was produced")]
    NoOutput,
    /// The small-signal analysis failed at an equilibrium (Newton, a singular block,
    /// the eigendecomposition).
    #[error(transparent)]
    Eig(#[from] crate::eig::EigError),
    /// Controller gains or LQ design failed (the controller module reports text).
    #[error("{0}")]
    Controller(String),
    /// An output file or directory could not be written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// One failure shared by several scenarios of a sweep (the preparation of their
    /// fault); its kind is the inner one's.
    #[error(transparent)]
    Shared(std::sync::Arc<Error>),
    /// Another error, with where it happened (`Fig. 4.2a`); its kind is the inner one's.
    #[error("{context}: {source}")]
    Within {
        context: String,
        #[source]
        source: Box<Error>,
    },
}

impl Error {
    /// The kind of failure, for the exit code.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::BadInput(_)
            | Error::Case(_)
            | Error::Plant(_)
            | Error::StageMismatch { .. }
            | Error::Islanded { .. } => ErrorKind::BadInput,
            Error::Init {
                source: InitError::Case(_),
                ..
            } => ErrorKind::BadInput,
            Error::Init { .. }
            | Error::Network { .. }
            | Error::Integrator { .. }
            | Error::LimiterChattering { .. }
            | Error::NoOutput
            | Error::Eig(_)
            | Error::Controller(_) => ErrorKind::Numerical,
            Error::Io(_) => ErrorKind::Io,
            Error::Within { source, .. } => source.kind(),
            Error::Shared(source) => source.kind(),
        }
    }

    /// This error, said to have happened in `context`.
    pub fn within(self, context: impl Into<String>) -> Error {
        Error::Within {
            context: context.into(),
            source: Box::new(self),
        }
    }

    /// A [`Error::BadInput`] with this message.
    pub fn bad_input(msg: impl Into<String>) -> Error {
        Error::BadInput(msg.into())
    }
}

/// An output that could not be written: the path the caller asked for, what was being
/// done, and the operating system's error.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {action}: {source}", path.display())]
pub struct IoError {
    /// The output path as given (not a temporary file beside it).
    pub path: PathBuf,
    /// What failed (`creating directory /x`, `writing`, `renaming into place`).
    pub action: String,
    #[source]
    pub source: std::io::Error,
}

impl IoError {
    /// An I/O failure on `path` while doing `action`.
    pub fn new(path: &Path, action: impl Into<String>, source: std::io::Error) -> IoError {
        IoError {
            path: path.to_path_buf(),
            action: action.into(),
            source,
        }
    }
}
