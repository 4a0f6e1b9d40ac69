//! Transient-stability simulator of the seed's multimachine DFL excitation-control study:
//! case files, network model and reduction, load flow and machine initialization.
//!
//! The library knows nothing of the command line: the `dfl` binary (`src/bin/dfl/`)
//! parses flags, prints and picks exit codes from [`error::ErrorKind`].
// `!(a > b)` is deliberate throughout: it also rejects NaN input.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
pub mod case;
pub mod cct;
pub mod control;
pub mod controller;
pub mod design;
pub mod disturbance;
pub mod eig;
pub mod error;
pub mod fault_rules;
pub mod import;
pub mod init;
pub mod integrator;
pub mod loadflow;
pub mod lq_check;
pub mod models;
pub mod network;
pub mod network_dae;
pub mod output;
pub mod plant;
pub mod plot;
pub mod profile;
pub mod scenario;
pub mod screen;
pub mod study;
pub mod sweep;
pub mod synthetic;

pub use error::{Error, ErrorKind, IoError};
