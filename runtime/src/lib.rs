//! Transient-stability simulator of the seed's multimachine DFL excitation-control study:
//! case files, network model and reduction, load flow and machine initialization.
// `!(a > b)` is deliberate throughout: it also rejects NaN input.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
pub mod bench;
pub mod case;
pub mod cct;
pub mod cli;
pub mod controller;
pub mod import;
pub mod import_cmd;
pub mod init;
pub mod loadflow;
pub mod network;
pub mod output;
pub mod plant;
pub mod plot;
pub mod reproduce;
pub mod scenario;
pub mod sweep;
pub mod synthetic;
