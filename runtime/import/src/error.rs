//! Import errors: every one names the file, the line (1-based) and the field, and quotes
//! the offending value where there is one.

use std::fmt;

/// Where an error is: the file as the user named it, the 1-based line, the record kind
/// (`"generator"`, `"mpc.branch"`, `"GENROU"`) and the field (`"PG"`, `"column 9 (ratio)"`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub file: String,
    pub line: usize,
    pub record: String,
    pub field: String,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {} record", self.file, self.line, self.record)?;
        if !self.field.is_empty() {
            write!(f, ", field {}", self.field)?;
        }
        Ok(())
    }
}

/// What is wrong at a [`Location`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    #[error("'{value}' is not a number")]
    NotANumber { value: String },
    #[error("'{value}' is not an integer")]
    NotAnInteger { value: String },
    #[error("missing (the record has {found} fields)")]
    MissingField { found: usize },
    #[error("'{value}' is out of range: {expected}")]
    OutOfRange { value: String, expected: String },
    #[error("the row has {found} columns, expected {expected}")]
    ColumnCount { found: usize, expected: String },
    #[error("the file ends inside the {section} section (no terminating 0 record)")]
    Truncated { section: String },
    #[error("the file ends before this matrix's closing '{close}'")]
    Unclosed { close: char },
    #[error("the file ends inside this {lines}-line record")]
    CutRecord { lines: usize },
    #[error("the file ends inside this record (no terminating '/')")]
    UnterminatedRecord,
    #[error("bus {bus} is not in {network_file}")]
    UnknownBus { bus: i64, network_file: String },
    #[error("no in-service generator at bus {bus} with id '{id}' in {network_file}")]
    UnknownGenerator {
        bus: i64,
        id: String,
        network_file: String,
    },
    #[error("bus {bus} is defined twice (first on line {first_line})")]
    DuplicateBus { bus: i64, first_line: usize },
    #[error("generator at bus {bus} id '{id}' already has a machine model (line {first_line})")]
    DuplicateModel {
        bus: i64,
        id: String,
        first_line: usize,
    },
    #[error("{0}")]
    Unsupported(String),
    #[error("{0}")]
    Missing(String),
}

/// An import failure. `Io` when the file cannot be read, `At` for everything in a file.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("cannot read {file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{at}: {problem}")]
    At {
        at: Box<Location>,
        problem: Box<Problem>,
    },
}

impl ImportError {
    pub fn at(
        file: &str,
        line: usize,
        record: impl Into<String>,
        field: impl Into<String>,
        problem: Problem,
    ) -> Self {
        ImportError::At {
            at: Box::new(Location {
                file: file.to_string(),
                line,
                record: record.into(),
                field: field.into(),
            }),
            problem: Box::new(problem),
        }
    }

    /// The location, when the error is in a file's content.
    pub fn location(&self) -> Option<&Location> {
        match self {
            ImportError::At { at, .. } => Some(at),
            ImportError::Io { .. } => None,
        }
    }
}

/// A record that was read and not imported (an exciter, a governor, a DC line...), or a
/// simplification made on import. Never silent: every one is returned to the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    pub file: String,
    pub line: usize,
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}
