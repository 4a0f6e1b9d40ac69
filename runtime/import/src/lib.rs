//! Importers for the formats users have their systems in: MATPOWER case files (version 2),
//! PSS/E RAW (revisions 32, 33 and 34) and PSS/E dynamic data (DYR), into neutral typed
//! structs ([`Network`], [`Dyr`]). This crate knows nothing about the simulator's case
//! format; the conversion to a `dfl` case lives in the runtime.
//!
//! Every error names the file, the line and the field, and quotes the offending value
//! ([`ImportError`]); every record read and not imported is returned as a [`Warning`].

pub mod dyr;
pub mod error;
pub mod matpower;
pub mod network;
pub mod psse_raw;
mod record;

pub use record::parse_number;

pub use dyr::{
    Dyr, Gencls, Genrou, Gensal, MachineModel, MachineRecord, OtherRecord, match_machines,
    model_class, parse_dyr,
};
pub use error::{ImportError, Location, Problem, Warning};
pub use matpower::parse_matpower;
pub use network::{Branch, Bus, BusType, Generator, Network, SourceFormat, Transformer2W};
pub use psse_raw::parse_raw;

use std::path::Path;

/// The network file formats, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetworkFormat {
    /// `.m`
    Matpower,
    /// `.raw`
    PsseRaw,
}

impl NetworkFormat {
    /// `.m` or `.raw` (any case); `None` for anything else.
    pub fn from_path(path: &Path) -> Option<NetworkFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "m" => Some(NetworkFormat::Matpower),
            "raw" => Some(NetworkFormat::PsseRaw),
            _ => None,
        }
    }
}

fn read(path: &Path) -> Result<String, ImportError> {
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io {
        file: path.display().to_string(),
        source,
    })?;
    // Latin-1 is common in these files (names): decode byte by byte when not UTF-8.
    Ok(match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => e.into_bytes().into_iter().map(char::from).collect(),
    })
}

/// Reads a network file, the format chosen by its extension (`.m`, `.raw`).
pub fn read_network(path: &Path) -> Result<Network, ImportError> {
    let file = path.display().to_string();
    let text = read(path)?;
    match NetworkFormat::from_path(path) {
        Some(NetworkFormat::Matpower) => parse_matpower(&text, &file),
        Some(NetworkFormat::PsseRaw) => parse_raw(&text, &file),
        None => Err(ImportError::at(
            &file,
            0,
            "file",
            "extension",
            Problem::Unsupported(
                "not a network file: expected .m (MATPOWER) or .raw (PSS/E)".into(),
            ),
        )),
    }
}

/// Reads a DYR file.
pub fn read_dyr(path: &Path) -> Result<Dyr, ImportError> {
    let text = read(path)?;
    parse_dyr(&text, &path.display().to_string())
}
