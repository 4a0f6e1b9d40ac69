//! `dfl case`: print the embedded study case, check a case file, or import one.

use crate::args::{CaseOpt, bad};
use clap::{Args, Subcommand};
use dfl_runtime::case::DEFAULT_CASE;
use dfl_runtime::error::{IoError, Result};

#[derive(Args, Debug)]
pub struct CaseArgs {
    /// `dfl case import FILE`: MATPOWER or PSS/E RAW (+ DYR) to a TOML case.
    #[command(subcommand)]
    pub action: Option<CaseAction>,
    /// Print the embedded default case (the seed's study system).
    #[arg(long)]
    pub print_default: bool,
    /// Print a reproducible synthetic case of N one-axis machines on a meshed network
    /// (constant-impedance loads, an infinite bus, operating point I, one fault scenario).
    #[arg(long, value_name = "N", conflicts_with = "print_default")]
    pub synthetic: Option<usize>,
    /// Seed of the synthetic case (same N and seed give byte-identical output).
    #[arg(long, value_name = "S", requires = "synthetic")]
    pub seed: Option<u64>,
    /// Network of the synthetic case: random (a ring with random chords, the default) or
    /// grid (a planar lattice with a few local diagonals).
    #[arg(long, value_enum, requires = "synthetic")]
    pub topology: Option<dfl_runtime::synthetic::Topology>,
    #[command(flatten)]
    pub case: CaseOpt,
}

#[derive(Subcommand, Debug)]
pub enum CaseAction {
    /// Import a MATPOWER (.m) or PSS/E RAW (.raw, with --dyr) file as a TOML case.
    Import(crate::import_cmd::ImportArgs),
}

pub fn cmd_case(a: CaseArgs) -> Result<i32> {
    if let Some(CaseAction::Import(i)) = a.action {
        return crate::import_cmd::cmd_import(i);
    }
    if a.print_default {
        print!("{DEFAULT_CASE}");
        return Ok(0);
    }
    if let Some(n) = a.synthetic {
        if n == 0 {
            return Err(bad("--synthetic 0: at least one machine is required"));
        }
        let seed = a.seed.unwrap_or(dfl_runtime::synthetic::DEFAULT_SEED);
        let text =
            dfl_runtime::synthetic::synthetic_toml_with(n, seed, a.topology.unwrap_or_default())
                .map_err(|e| bad(format!("--synthetic {n}: {e}")))?;
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
            // A closed pipe (`| head`) is the reader's choice, not a failure.
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                return Err(
                    IoError::new("<stdout>".as_ref(), "writing the synthetic case", e).into(),
                );
            }
            _ => return Ok(0),
        }
    }
    let case = a.case.load_any()?;
    case.validate()?;
    println!(
        "case {}: {} buses, {} lines, {} machines, operating points: {}",
        case.name,
        case.buses.len(),
        case.lines.len(),
        case.machines.len(),
        case.operating_points
            .iter()
            .map(|o| o.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(0)
}
