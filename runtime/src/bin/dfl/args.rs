//! The argument types the commands share (the case, the fault and model flags) and
//! their translation into the library's calls, with the flags' spellings of its fields.

use clap::Args;
use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::error::{Error, Result};
use dfl_runtime::fault_rules::FaultDatum;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::scenario::SimSpec;
use dfl_runtime::study::{self, BusFaultOptions, Field, RunOptions};
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct CaseOpt {
    /// Case file (TOML; or MATPOWER .m / PSS/E .raw, imported with --dyr); default: the
    /// embedded study system of the seed.
    #[arg(long = "case", value_name = "F")]
    pub case: Option<PathBuf>,
    /// PSS/E DYR machine data for a .m or .raw --case.
    #[arg(long = "dyr", value_name = "F", requires = "case")]
    pub dyr: Option<PathBuf>,
    /// Controller file (a `[controller]` table, as `dfl design` writes it) replacing the
    /// case's controller.
    #[arg(long = "controller", value_name = "F")]
    pub controller: Option<PathBuf>,
    /// Lift the machines' reactive limits (`q_max_mvar`, `q_min_mvar`): every PV bus
    /// holds its voltage in the load flow whatever its reactive power.
    #[arg(long)]
    pub no_q_limits: bool,
}

impl CaseOpt {
    /// The case for a dynamic study: refused when some machine has no dynamic data.
    pub fn load(&self) -> Result<Case> {
        let case = self.load_any()?;
        case.require_dynamics().map_err(|e| {
            bad(format!(
                "{e}\n(dfl case import FILE --dyr F.dyr, or dfl case import FILE --default-dynamics classical|one-axis)"
            ))
        })?;
        Ok(case)
    }

    /// The case, with or without dynamic data (the load flow needs none).
    pub fn load_any(&self) -> Result<Case> {
        let mut case = match &self.case {
            Some(p) => crate::import_cmd::load_case(p, self.dyr.as_deref())?,
            None => Case::default_study(),
        };
        if let Some(p) = &self.controller {
            dfl_runtime::import::apply_controller_file(&mut case, p)
                .map_err(|e| bad(e.to_string()))?;
        }
        if self.no_q_limits {
            case = case.without_q_limits();
        }
        Ok(case)
    }
}

/// Fault and model flags shared by simulate, cct and sweep.
#[derive(Args, Debug, Clone)]
pub struct FaultArgs {
    /// Control law.
    #[arg(long, value_enum, default_value = "none")]
    pub law: Law,
    /// Machine model of every machine (default: each machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
    /// Reclosing time t2 (s): sequence I (temporary fault). Without it: sequence II.
    #[arg(long)]
    pub t2: Option<f64>,
    /// Fault inception time (s).
    #[arg(long, default_value_t = 0.1)]
    pub t0: f64,
    /// Faulted line (default: the line of the case's first fault scenario).
    #[arg(long)]
    pub line: Option<String>,
    /// Faulted circuit of the line, 1-based.
    #[arg(long, default_value_t = 1)]
    pub circuit: usize,
    /// Three-phase fault at this bus (instead of a line fault) from --t0 to --t1.
    #[arg(long, value_name = "B", conflicts_with = "line")]
    pub fault_bus: Option<String>,
    /// Fault resistance (p.u.; default: a bolted fault).
    #[arg(long = "r-f", value_name = "R", default_value_t = 0.0)]
    pub r_f: f64,
    /// Fault reactance (p.u.; default: a bolted fault).
    #[arg(long = "x-f", value_name = "X", default_value_t = 0.0)]
    pub x_f: f64,
    /// Branches opened at --t1 with the bus fault (reclosed at --t2), `A-B[,C-D...]`.
    #[arg(
        long,
        value_name = "A-B",
        value_delimiter = ',',
        requires = "fault_bus"
    )]
    pub open: Vec<String>,
    /// A case `[[disturbances]]` entry by name (its timed events; no other fault flag).
    #[arg(long, value_name = "NAME", conflicts_with_all = ["line", "fault_bus"])]
    pub disturbance: Option<String>,
    /// Report angles relative to this machine (default: the infinite bus, or the centre
    /// of inertia when the case has none).
    #[arg(long, value_name = "NAME")]
    pub angle_ref: Option<String>,
    /// Horizon (s); default from the case (5 s for the study).
    #[arg(long)]
    pub tend: Option<f64>,
    /// Integrator relative tolerance.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Integrator absolute tolerance.
    #[arg(long, default_value_t = 1e-7)]
    pub atol: f64,
    /// Integration method: auto (the default: the BDF in the unreduced network form
    /// when nothing switches, no law and no limited control component; Radau IIA
    /// otherwise), Radau IIA (the reference), the Rosenbrock method Rodas5P or the
    /// variable-order BDF (NDF).
    #[arg(long, value_enum, default_value = "auto")]
    pub method: Method,
    /// Network form: by size (auto, the default: unreduced from 50 machines, else
    /// reduced), the Kron-reduced dense admittance (reduced), or bus voltages as unknowns
    /// with a sparse LU (unreduced).
    #[arg(long, value_enum, default_value = "auto")]
    pub network: NetworkForm,
}

impl FaultArgs {
    /// The library's run options of these flags (`out_step` is `dfl simulate`'s own).
    pub fn options(&self, out_step: Option<f64>) -> RunOptions {
        RunOptions {
            law: self.law,
            plant: self.plant,
            t2: self.t2,
            t0: self.t0,
            line: self.line.clone(),
            circuit: self.circuit,
            t_end: self.tend,
            rtol: self.rtol,
            atol: self.atol,
            method: self.method,
            out_step,
            bus_fault: self.fault_bus.as_ref().map(|bus| BusFaultOptions {
                bus: bus.clone(),
                r_f: self.r_f,
                x_f: self.x_f,
                open: self.open.clone(),
            }),
            disturbance: self.disturbance.clone(),
            angle_ref: self.angle_ref.clone(),
            network: self.network,
        }
    }
}

/// The name of a run option on the command line.
pub fn flag(f: Field) -> &'static str {
    match f {
        Field::Op => "--op",
        Field::Line => "--line",
        Field::Circuit => "--circuit",
        Field::Fault(FaultDatum::T0) => "--t0",
        Field::Fault(FaultDatum::T1) => "--t1",
        Field::Fault(FaultDatum::T2) => "--t2",
        Field::Fault(FaultDatum::Lambda) => "--lambda",
        Field::Fault(FaultDatum::Horizon) => "--tend",
        Field::Rtol => "--rtol",
        Field::Atol => "--atol",
        Field::OutStep => "--out-step",
        Field::Tol => "--tol",
        Field::Max => "--max",
        Field::Machine => "--machine",
        Field::Q => "--q",
        Field::R => "--r",
        Field::FaultBus => "--fault-bus",
        Field::FaultR => "--r-f",
        Field::FaultX => "--x-f",
        Field::Open => "--open",
        Field::Disturbance => "--disturbance",
        Field::AngleRef => "--angle-ref",
        Field::Network => "--network",
        Field::Law => "--law",
        Field::Plant => "--plant",
        Field::Branches => "--branches",
        Field::Top => "--top",
        Field::RankT1 => "--rank-t1",
    }
}

/// The output of a resumable command: `--resume F` or `--out F` (the same file when
/// both are given), `None` without either.
pub fn out_or_resume(
    out: &Option<std::path::PathBuf>,
    resume: &Option<std::path::PathBuf>,
) -> Result<Option<std::path::PathBuf>> {
    match (out, resume) {
        (Some(o), Some(r)) if o != r => Err(bad(format!(
            "--resume {} with --out {}: give the same file (or only --resume)",
            r.display(),
            o.display()
        ))),
        (_, Some(r)) => Ok(Some(r.clone())),
        (o, None) => Ok(o.clone()),
    }
}

/// A bad-input error (exit code 2) with this message.
pub fn bad(msg: impl Into<String>) -> Error {
    Error::bad_input(msg)
}

/// The operating point of `--op`, or the case's only one.
pub fn op_name(case: &Case, op: &Option<String>) -> Result<String> {
    match op {
        Some(o) => Ok(o.clone()),
        None => case
            .operating_point_or_only(None)
            .map(|o| o.name.clone())
            .map_err(|e| bad(format!("{e} (--op)"))),
    }
}

/// The checked spec of the flags: a `--disturbance`, a `--fault-bus` or a line fault
/// ([`study::spec_from`] with the flags' names).
pub fn spec_from(
    case: &Case,
    op: &str,
    a: &FaultArgs,
    lambda: Option<f64>,
    t1: f64,
) -> Result<SimSpec> {
    study::spec_from(case, op, &a.options(None), lambda, t1, &flag)
}

/// The `--rtol` and `--atol` flags.
pub fn check_tolerances(rtol: f64, atol: f64) -> Result<()> {
    study::check_tolerances(rtol, atol, &flag)
}

/// Parse `a,b,c` or `start:stop:count`.
pub fn parse_grid(flag: &str, s: &str) -> Result<Vec<f64>> {
    let err = || {
        bad(format!(
            "{flag} {s}: expected comma-separated numbers or start:stop:count"
        ))
    };
    if s.contains(':') {
        let p: Vec<&str> = s.split(':').collect();
        if p.len() != 3 {
            return Err(err());
        }
        let a: f64 = p[0].trim().parse().map_err(|_| err())?;
        let b: f64 = p[1].trim().parse().map_err(|_| err())?;
        let n: usize = p[2].trim().parse().map_err(|_| err())?;
        if n == 0 || !a.is_finite() || !b.is_finite() {
            return Err(err());
        }
        if n == 1 {
            return Ok(vec![a]);
        }
        Ok((0..n)
            .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
            .collect())
    } else {
        s.split(',')
            .map(|v| v.trim().parse::<f64>().map_err(|_| err()))
            .collect()
    }
}
