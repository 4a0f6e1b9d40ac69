//! The command-line side of the importers: `dfl case import FILE [--dyr F] [--out
//! case.toml] [--model two-axis|one-axis] [--frequency HZ] [--controller F]`, and `--case` with a `.m` or
//! `.raw` file (with `--dyr F`) for every other command.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use dfl_runtime::case::Case;
use dfl_runtime::error::{Error, Result};
use dfl_runtime::import::{DefaultDynamics, DetailedAs, ImportOptions, Imported, import_file};

/// `dfl case import`.
#[derive(Args, Debug, Clone)]
pub struct ImportArgs {
    /// MATPOWER (.m, version 2) or PSS/E RAW (.raw, revision 32, 33 or 34) file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// PSS/E dynamic data (DYR) with the machine models (GENCLS, GENSAL, GENROU) and their
    /// exciters, governors and stabilizers (the models of docs/models.md; others are
    /// skipped with a warning).
    #[arg(long, value_name = "F")]
    pub dyr: Option<PathBuf>,
    /// Give each machine without dynamic data (no DYR record) stated typical data of this
    /// model (docs/import.md, "Default dynamics"): inertia by the unit's fuel or type
    /// where the file gives it, on the machine's MVA base; written per machine with a
    /// header saying they are assumed, not data.
    #[arg(long, value_enum, value_name = "MODEL")]
    pub default_dynamics: Option<DefaultModel>,
    /// Write the case here (TOML) instead of stdout.
    #[arg(long, value_name = "F")]
    pub out: Option<PathBuf>,
    /// Reduce GENROU and GENSAL to this model (dropping their subtransient and
    /// saturation data, with a warning each); without it they stay GENROU and GENSAL.
    #[arg(long, value_enum)]
    pub model: Option<DetailedModel>,
    /// Base frequency in Hz (MATPOWER files have none: 60 Hz by default; PSS/E RAW: from
    /// its header unless given).
    #[arg(long, value_name = "HZ")]
    pub frequency: Option<f64>,
    /// TOML file with a `[controller]` table (design, gains or LQ weights, field-voltage
    /// limits per machine) that replaces the imported case's empty controller.
    #[arg(long, value_name = "F")]
    pub controller: Option<PathBuf>,
    /// Leave the DYR's exciters, governors and stabilizers out of the case (a warning
    /// each): the machines keep a constant field and mechanical power under `--law none`.
    #[arg(long)]
    pub no_components: bool,
    /// Leave the generators' reactive limits (MATPOWER Qmax/Qmin, PSS/E QT/QB) out of
    /// the case: its load flow then holds every PV bus's voltage whatever the reactive
    /// power, as ANDES's does by default.
    #[arg(long)]
    pub no_q_limits: bool,
}

/// `--default-dynamics`: the model of the stated typical data.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum DefaultModel {
    Classical,
    OneAxis,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum DetailedModel {
    TwoAxis,
    OneAxis,
}

fn bad(e: impl std::fmt::Display) -> Error {
    Error::bad_input(e.to_string())
}

fn run_import(file: &Path, opts: &ImportOptions) -> Result<Imported> {
    Ok(import_file(file, opts)?)
}

/// `dfl case import`: the case on stdout or in `--out`, the warnings on stderr.
pub fn cmd_import(a: ImportArgs) -> Result<i32> {
    if let Some(f) = a.frequency
        && !(f.is_finite() && f > 0.0)
    {
        return Err(bad(format!(
            "--frequency {f}: must be a positive number of Hz"
        )));
    }
    let opts = ImportOptions {
        dyr: a.dyr.clone(),
        detailed_as: match a.model {
            None => DetailedAs::Native,
            Some(DetailedModel::TwoAxis) => DetailedAs::TwoAxis,
            Some(DetailedModel::OneAxis) => DetailedAs::OneAxis,
        },
        frequency_hz: a.frequency,
        controller: a.controller.clone(),
        no_components: a.no_components,
        no_q_limits: a.no_q_limits,
        default_dynamics: a.default_dynamics.map(|d| match d {
            DefaultModel::Classical => DefaultDynamics::Classical,
            DefaultModel::OneAxis => DefaultDynamics::OneAxis,
        }),
    };
    let imp = run_import(&a.file, &opts)?;
    for w in &imp.warnings {
        eprintln!("warning: {w}");
    }
    for m in &imp.missing {
        eprintln!("load-flow only: {m}");
    }
    let text = imp
        .to_toml()
        .map_err(|e| bad(format!("cannot write the imported case as TOML: {e}")))?;
    match &a.out {
        Some(p) => {
            dfl_runtime::output::write_atomic(p, text.as_bytes())?;
            eprintln!(
                "wrote {} ({} buses, {} branches, {} machines)",
                p.display(),
                imp.case.buses.len(),
                imp.case.lines.len() + imp.case.transformers.len(),
                imp.case.machines.len()
            );
        }
        None => print!("{text}"),
    }
    Ok(0)
}

/// `--case FILE [--dyr F]`: a TOML case, or a `.m`/`.raw` file imported on the fly (its
/// warnings on stderr). A load-flow-only import (machine data missing) is a case like
/// any other: `dfl loadflow` runs on it, the dynamic commands refuse it
/// (`Case::require_dynamics`).
pub fn load_case(path: &Path, dyr: Option<&Path>) -> Result<Case> {
    if !dfl_runtime::import::is_importable(path) {
        if dyr.is_some() {
            return Err(bad(format!(
                "--dyr is for a .m or .raw --case; {} is a TOML case",
                path.display()
            )));
        }
        return Ok(Case::load(path)?);
    }
    let opts = ImportOptions {
        dyr: dyr.map(Path::to_path_buf),
        ..ImportOptions::default()
    };
    let imp = run_import(path, &opts)?;
    for w in &imp.warnings {
        eprintln!("warning: {w}");
    }
    Ok(imp.case)
}
