//! The `dfl` command line: flags, the small commands, and the exit code of an error.

use clap::{Args, Parser, Subcommand};
use dfl_runtime::case::{Case, DEFAULT_CASE, ModelKind};
use dfl_runtime::cct::critical_clearing_time;
use dfl_runtime::error::{Error, ErrorKind, IoError, Result};
use dfl_runtime::fault_rules::FaultDatum;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::output::write_csv;
use dfl_runtime::plot::{angle_columns, power_angle_chart, write_svg};
use dfl_runtime::scenario::LawAngleReference::CentreOfInertia;
use dfl_runtime::scenario::{SimSpec, simulate};
use dfl_runtime::study::{self, BusFaultOptions, Field, RunOptions};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Exit codes, documented in `--help`.
pub const EXIT_CHECK_FAILED: i32 = 1;
pub const EXIT_BAD_INPUT: i32 = 2;
pub const EXIT_NUMERICAL: i32 = 3;
pub const EXIT_IO: i32 = 4;

/// The exit code of a failed command: from the kind of the error.
pub fn exit_code(e: &Error) -> i32 {
    match e.kind() {
        ErrorKind::BadInput => EXIT_BAD_INPUT,
        ErrorKind::Numerical => EXIT_NUMERICAL,
        ErrorKind::Io => EXIT_IO,
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "dfl",
    version,
    about = "Transient-stability simulator for DFL excitation control of multimachine power systems",
    after_help = "Exit codes: 0 success; 1 the run finished but a requested check failed (e.g. --require-stable); \
                  2 bad input (case file, flags); 3 numerical failure (load flow, integrator); \
                  4 an output could not be written (the message names the path; no partial file is left, \
                  except a sweep's clearly named OUT.part, kept for --resume). A sweep whose scenarios fail \
                  still exits 0 (error rows, a count on stderr) unless --fail-fast."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print or inspect case files.
    Case(CaseArgs),
    /// Newton-Raphson load flow and the machines' initial state.
    Loadflow(LoadflowArgs),
    /// Simulate one fault scenario.
    Simulate(SimulateArgs),
    /// Critical clearing time by bisection on t1.
    Cct(CctArgs),
    /// LQ gains on the DFL-compensated linear model, or the case's gains and their closed loop.
    Lq(LqArgs),
    /// A grid of scenarios (lambda x clearing time x op x law) in parallel.
    Sweep(SweepArgs),
    /// Small-signal analysis: eigenvalues, damping and participation at a stage's equilibrium.
    Eig(crate::eig::EigArgs),
    /// LQ weights for a law that maximize the closed loop's smallest electromechanical
    /// damping ratio; writes a controller table.
    Design(crate::design::DesignArgs),
    /// Contingency screening: the CCT of a fault at each branch end (or bus) per law.
    Screen(crate::screen::ScreenArgs),
    /// Reproduce the seed's Fig. 4.2 and 4.3 scenarios with a report.
    Reproduce(ReproduceArgs),
    /// Time the study simulation (repeated runs in one process).
    Bench(crate::bench::BenchArgs),
}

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
        case.require_dynamics()?;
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

#[derive(Args, Debug)]
pub struct LoadflowArgs {
    /// Operating point name (I or II in the study case); optional when the case has
    /// only one.
    #[arg(long)]
    pub op: Option<String>,
    #[command(flatten)]
    pub case: CaseOpt,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Machine model of every machine, used to derive the internal state (default: each
    /// machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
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
    /// Integration method: Radau IIA (the reference), the Rosenbrock method Rodas5P or the
    /// variable-order BDF (NDF).
    #[arg(long, value_enum, default_value = "radau5")]
    pub method: Method,
    /// Network form: the Kron-reduced dense admittance (reduced), bus voltages as
    /// unknowns with a sparse LU (unreduced; runs without a law), or by size (auto:
    /// unreduced from 50 machines without a law).
    #[arg(long, value_enum, default_value = "reduced")]
    pub network: NetworkForm,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Line-fault location as a fraction of the circuit from its from-bus (0..=1).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Clearing time t1 (s): the faulted circuit (or the --open branches) is opened.
    #[arg(long, required_unless_present = "disturbance")]
    pub t1: Option<f64>,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Output grid step (s); default from the case (0.01 s).
    #[arg(long)]
    pub out_step: Option<f64>,
    /// Write the trajectory as CSV.
    #[arg(long, value_name = "F.csv")]
    pub out: Option<PathBuf>,
    /// Write a power-angle plot as SVG.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Exit with code 1 if the run is unstable.
    #[arg(long)]
    pub require_stable: bool,
    /// Extra columns of --out: `all` adds every unknown of every control component
    /// (exciter, governor, stabilizer states and algebraic variables), named
    /// `<variable>_<machine number>`.
    #[arg(long, value_enum, value_name = "WHICH")]
    pub states: Option<StatesArg>,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// `dfl simulate --states`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatesArg {
    /// Every control component's unknowns.
    All,
}

#[derive(Args, Debug)]
pub struct CctArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Line-fault location (fraction of the circuit from its from-bus): one value L, or a
    /// curve `A:B:N` (N points from A to B) or `a,b,c`, one bisected CCT per λ.
    #[arg(long, value_name = "L|A:B:N")]
    pub lambda: Option<String>,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Bisection tolerance on t1 (s).
    #[arg(long, default_value_t = 1e-4)]
    pub tol: f64,
    /// Longest fault duration searched, t1 - t0 (s).
    #[arg(long, default_value_t = 3.0)]
    pub max: f64,
    /// `{lower_s, upper_s, simulations}` (one λ) or an array of `{lambda, lower_s,
    /// upper_s, simulations}` (a λ curve); `lower_s`/`upper_s` are the last stable and first
    /// unstable clearing time t1 (s from t = 0), `upper_s` null when stable to t0 + --max.
    #[arg(long)]
    pub json: bool,
    /// With a λ curve: an SVG plot of the CCT against λ (a PNG for a `.png` path).
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub case: CaseOpt,
}

#[derive(Args, Debug)]
pub struct LqArgs {
    /// Machine number, 1-based in case order.
    #[arg(long)]
    pub machine: usize,
    /// Diagonal of Q for [Δδ, Δω, ΔP_e], e.g. 500,10,1.
    #[arg(long, value_delimiter = ',')]
    pub q: Option<Vec<f64>>,
    /// R (scalar).
    #[arg(long, default_value_t = 1.0)]
    pub r: f64,
    /// Analyse the case's gain table instead: implied Q11/R, return-difference minimum,
    /// closed loop with omega in rad/s and p.u., the Q = diag(500,10,1), R = 1 gains.
    #[arg(long, conflicts_with = "q")]
    pub check_table: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// Operating points, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "II")]
    pub op: Vec<String>,
    /// Laws, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "none,proposed")]
    pub laws: Vec<Law>,
    /// Fault locations: comma-separated values, or start:stop:count.
    #[arg(long, default_value = "0.005:0.99:12")]
    pub lambda: String,
    /// Clearing times t1 (s): comma-separated values, or start:stop:count.
    #[arg(long, default_value = "0.15:1.0:18")]
    pub t1: String,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only the K-th of N deterministic shards of the grid (contiguous blocks, 1-based
    /// K), for batch schedulers; the CSV gets a first `scenario` column (index in the whole
    /// grid) and a `# shard K/N of TOTAL` last line. Join with `dfl sweep merge`.
    #[arg(long, value_name = "K/N", conflicts_with = "plot")]
    pub shard: Option<String>,
    /// CSV of the grid [default: sweep.csv]. Rows are written to `F.csv.part` in grid
    /// order as they finish (flushed in batches); the file is renamed to F.csv when the
    /// last row is written, so F.csv is never half written. A scenario that fails is a
    /// row with its message in the last column, `error` (`stable` and
    /// `max_separation_deg` then empty); the sweep goes on, exits 0 and says on stderr
    /// how many failed.
    #[arg(long, value_name = "F.csv")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted sweep from `F.csv.part` (give the same other flags): its
    /// rows are checked to be the first rows of this grid, a torn last line is dropped,
    /// the remaining scenarios run, and F.csv comes out byte for byte as an
    /// uninterrupted run writes it. Works with --shard.
    #[arg(long, value_name = "F.csv")]
    pub resume: Option<PathBuf>,
    /// Rows written to F.csv.part at most between two flushes (also flushed 0.5 s after
    /// the last flush): 1 loses at most the running scenarios to a kill.
    #[arg(long, value_name = "N", default_value_t = dfl_runtime::sweep::part::FLUSH_ROWS)]
    pub flush_rows: usize,
    /// Stop at the first failed scenario (in grid order) and exit with its error's code
    /// (2 bad input, 3 numerical); the rows before it stay in F.csv.part.
    #[arg(long)]
    pub fail_fast: bool,
    /// SVG plot of the CCT estimate against lambda per law; a lambda stable at every t1
    /// of the grid is drawn as "stable to the limit" (a triangle at the grid's largest
    /// t1), one with no stable t1 as a downward triangle at the smallest, not as values.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

#[derive(Subcommand, Debug)]
pub enum SweepAction {
    /// Join the CSVs of all shards of `dfl sweep --shard K/N` (any order) into the CSV of
    /// the whole grid, as one unsharded `dfl sweep` writes it.
    Merge {
        /// The joined CSV.
        #[arg(value_name = "OUT.csv")]
        out: PathBuf,
        /// The shards' CSVs.
        #[arg(value_name = "PARTS", required = true)]
        parts: Vec<PathBuf>,
    },
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// A bad-input error (exit code 2) with this message.
pub fn bad(msg: impl Into<String>) -> Error {
    Error::bad_input(msg)
}

/// Print one JSON object on stdout (`Value`'s `Display` is compact JSON).
pub fn print_json(v: &serde_json::Value) {
    println!("{v}");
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
    }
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

/// The operating point of `--op`, or the case's only one.
pub fn op_name(case: &Case, op: &Option<String>) -> Result<String> {
    match op {
        Some(o) => Ok(o.clone()),
        None => Ok(case.operating_point_or_only(None)?.name.clone()),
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

/// Say on stderr when `--plant` overrides the case's machine models.
pub fn note_override(case: &Case, plant: Option<ModelKind>) {
    if let Some(note) = dfl_runtime::scenario::override_note(case, plant) {
        eprintln!("{note}");
    }
}

fn fmt_vec(v: &[f64], prec: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.prec$}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Run the CLI; returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    match cli.command {
        Command::Case(a) => cmd_case(a),
        Command::Loadflow(a) => cmd_loadflow(a),
        Command::Simulate(a) => cmd_simulate(a),
        Command::Cct(a) => cmd_cct(a),
        Command::Lq(a) => cmd_lq(a),
        Command::Sweep(a) => crate::sweep::cmd_sweep(a),
        Command::Eig(a) => crate::eig::cmd_eig(a),
        Command::Design(a) => crate::design::cmd_design(a),
        Command::Screen(a) => crate::screen::cmd_screen(a),
        Command::Reproduce(a) => crate::reproduce::cmd_reproduce(a),
        Command::Bench(a) => crate::bench::cmd_bench(a),
    }
}

fn cmd_case(a: CaseArgs) -> Result<i32> {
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

fn cmd_loadflow(a: LoadflowArgs) -> Result<i32> {
    let loaded = a.case.load_any()?;
    note_override(&loaded, a.plant);
    let plant_name = dfl_runtime::scenario::plant_name(&loaded, a.plant);
    let op_name = match &a.op {
        Some(op) => op.clone(),
        None => loaded.operating_point_or_only(None)?.name.clone(),
    };
    if !loaded.machines_without_dynamics().is_empty() {
        return crate::network_loadflow::print_network_load_flow(&loaded, &op_name, a.json);
    }
    let mut v = study::loadflow_report(&loaded, &op_name, a.plant, &flag)?;
    if a.json {
        v["q_limited"] = crate::network_loadflow::q_limited(&loaded, &op_name)?;
        print_json(&v);
        return Ok(0);
    }
    let col = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .map(|xs| xs.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
            .unwrap_or_default()
    };
    let (delta, e_q_prime, e_f) = (col("delta_deg"), col("e_q_prime"), col("e_f"));
    let (p_e, q_e, v_t) = (col("p_e"), col("q_e"), col("v_t"));
    let printed: Vec<Option<f64>> = v["seed_delta_deg"]
        .as_array()
        .map(|xs| xs.iter().map(|x| x.as_f64()).collect())
        .unwrap_or_default();
    println!(
        "load flow, operating point {} ({} plant): {} iterations, mismatch {:.1e}",
        op_name,
        plant_name,
        v["iterations"],
        v["mismatch"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "{:<8} {:>12} {:>12} {:>10} {:>10} {:>10} {:>10} {:>8}",
        "machine", "delta_deg", "seed_deg", "E'_q", "E_f", "P_e", "Q_e", "|V_t|"
    );
    for (k, m) in loaded.machines.iter().enumerate() {
        println!(
            "{:<8} {:>12.4} {:>12} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>8.4}",
            m.name,
            delta[k],
            printed[k]
                .map(|d| format!("{d:.3}"))
                .unwrap_or_else(|| "-".into()),
            e_q_prime[k],
            e_f[k],
            p_e[k],
            q_e[k],
            v_t[k]
        );
    }
    if loaded.infinite_bus.is_some() {
        println!(
            "angles relative to the infinite bus; the seed's printed angles are not an equilibrium of its model (docs/physics.md)"
        );
    } else {
        println!("angles in the load flow's frame (the slack machine's bus at its given angle)");
    }
    crate::network_loadflow::print_q_limits_of(&loaded, &op_name)?;
    Ok(0)
}

fn cmd_simulate(a: SimulateArgs) -> Result<i32> {
    let case = a.case.load()?;
    note_override(&case, a.fault.plant);
    let op = op_name(&case, &a.op)?;
    let spec = study::spec_from(
        &case,
        &op,
        &a.fault.options(a.out_step),
        a.lambda,
        a.t1.unwrap_or(0.0),
        &flag,
    )?;
    let mut spec = spec;
    spec.component_columns = a.states == Some(StatesArg::All);
    let r = simulate(&case, &spec)?;
    let drives = dfl_runtime::scenario::field_drives(&case, spec.law);
    let machines: Vec<&str> = case.machines.iter().map(|m| m.name.as_str()).collect();
    if let Some(p) = &a.out {
        write_csv(p, &r.header, &r.rows)?;
    }
    if let Some(p) = &a.plot {
        let (t, d) = angle_columns(&r);
        let seq = if spec.fault.t2_s.is_some() { "I" } else { "II" };
        let title = format!(
            "op {}, λ = {}, t1 = {} s, sequence {seq}, law {}, {} plant",
            spec.op,
            spec.fault.lambda,
            spec.fault.t1_s,
            spec.law.name(),
            dfl_runtime::scenario::plant_name(&case, spec.plant)
        );
        write_svg(p, &power_angle_chart(title, &t, &d))?;
    }
    if a.json {
        print_json(&study::simulate_report(&case, spec.law, &r));
    } else {
        // "G1: law proposed, G2: ..." for one list of drives in machine order.
        let per_machine = |ds: &[String]| -> String {
            let list: Vec<String> = machines
                .iter()
                .zip(ds)
                .map(|(m, d)| format!("{m}: {d}"))
                .collect();
            list.join(", ")
        };
        eprintln!("field voltage: {}", per_machine(&drives));
        let mech = dfl_runtime::scenario::mechanical_drives(&case);
        if mech.iter().any(|d| d != "constant") {
            eprintln!("mechanical power: {}", per_machine(&mech));
        }
        println!(
            "{}: max separation {:.3} deg{}",
            if r.stable { "stable" } else { "UNSTABLE" },
            r.max_separation_deg,
            r.t_unstable
                .map(|t| format!(", exceeds the limit at t = {t:.2} s"))
                .unwrap_or_default()
        );
        if spec.law != Law::None
            && dfl_runtime::scenario::law_angle_reference(&case) == CentreOfInertia
        {
            println!(
                "law angle reference: {}",
                dfl_runtime::scenario::law_angle_reference(&case).describe()
            );
        }
        println!("pre-fault delta (deg): {}", fmt_vec(&r.delta0_deg, 4));
        println!(
            "post-fault equilibrium delta (deg): {}",
            fmt_vec(&r.delta_post_deg, 4)
        );
        println!(
            "final delta at t = {} s (deg): {}",
            r.t_final,
            fmt_vec(&r.final_deg, 4)
        );
        println!(
            "integrator: {} steps ({} rejected), {} Jacobians, {} LU; law guard hits {}, samples on an E_f limit {}",
            r.stats.accepted,
            r.stats.rejected,
            r.stats.jacobian_evals,
            r.stats.lu_factorizations,
            r.guard_hits,
            r.limited_samples
        );
    }
    Ok(if a.require_stable && !r.stable {
        EXIT_CHECK_FAILED
    } else {
        0
    })
}

/// `--lambda` of `dfl cct`: one value (the single-λ output) or a curve.
fn cct_lambdas(s: &Option<String>) -> Result<(Option<Vec<f64>>, bool)> {
    let Some(s) = s else { return Ok((None, false)) };
    let curve = s.contains(':') || s.contains(',');
    let v = parse_grid("--lambda", s)?;
    if curve && let Some(l) = v.iter().find(|l| !(0.0..=1.0).contains(*l)) {
        return Err(bad(format!("--lambda {s}: {l} is outside [0, 1]")));
    }
    Ok((Some(v), curve))
}

fn cmd_cct(a: CctArgs) -> Result<i32> {
    let case = a.case.load()?;
    note_override(&case, a.fault.plant);
    study::check_cct_search(a.tol, a.max, &flag)?;
    let op = op_name(&case, &a.op)?;
    let (lambdas, curve) = cct_lambdas(&a.lambda)?;
    if curve && a.fault.fault_bus.is_some() {
        return Err(bad(
            "--lambda A:B:N is a curve along a faulted line: not with --fault-bus",
        ));
    }
    if a.plot.is_some() && !curve {
        return Err(bad("--plot is for a λ curve (--lambda A:B:N)"));
    }
    let fault_name = |l: Option<f64>| {
        a.fault
            .fault_bus
            .as_ref()
            .map(|b| format!("bus {b}"))
            .unwrap_or_else(|| format!("λ = {}", l.unwrap_or(f64::NAN)))
    };
    let law_ref = match a.fault.law {
        Law::None => String::new(),
        _ if dfl_runtime::scenario::law_angle_reference(&case) != CentreOfInertia => String::new(),
        _ => format!(
            "law angle reference: {}\n",
            dfl_runtime::scenario::law_angle_reference(&case).describe()
        ),
    };
    let f = |v: Option<f64>| {
        v.map(|x| format!("{x:.5} s"))
            .unwrap_or_else(|| "none".into())
    };
    if !curve {
        let lambda = lambdas.as_ref().map(|v| v[0]);
        let spec = spec_from(&case, &op, &a.fault, lambda, a.fault.t0 + a.tol)?;
        let b = critical_clearing_time(&case, &spec, a.tol, a.max)?;
        if a.json {
            print_json(
                &json!({"lower_s": b.lower_s, "upper_s": b.upper_s, "simulations": b.simulations}),
            );
        } else {
            print!("{law_ref}");
            println!(
                "CCT bracket (op {}, fault {}, law {}, {} plant): last stable t1 = {}, first unstable t1 = {} ({} simulations)",
                op,
                fault_name(lambda),
                a.fault.law.name(),
                dfl_runtime::scenario::plant_name(&case, a.fault.plant),
                f(b.lower_s),
                f(b.upper_s),
                b.simulations
            );
        }
        return Ok(0);
    }
    let lambdas = lambdas.unwrap_or_default();
    let mut rows = Vec::with_capacity(lambdas.len());
    for &l in &lambdas {
        let spec = spec_from(&case, &op, &a.fault, Some(l), a.fault.t0 + a.tol)?;
        let b = critical_clearing_time(&case, &spec, a.tol, a.max)
            .map_err(|e| e.within(format!("λ = {l}")))?;
        rows.push((l, b));
    }
    if let Some(p) = &a.plot {
        use dfl_runtime::plot::{Chart, Marker, Markers, Series};
        let (x, y): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .filter(|(_, b)| b.upper_s.is_some())
            .map(|(l, b)| (*l, b.lower_s.unwrap_or(a.fault.t0)))
            .unzip();
        let stable: Vec<String> = rows
            .iter()
            .filter(|(_, b)| b.upper_s.is_none())
            .map(|(l, _)| format!("{l}"))
            .collect();
        let title = format!(
            "critical clearing time along the line, op {op}, law {}, {} plant{}",
            a.fault.law.name(),
            dfl_runtime::scenario::plant_name(&case, a.fault.plant),
            if stable.is_empty() {
                String::new()
            } else {
                format!(" (stable to the limit at λ = {})", stable.join(", "))
            }
        );
        let chart = Chart {
            title,
            x_label: "fault location λ (from the line's from bus)",
            y_label: "critical clearing time t1 (s)",
            series: vec![Series {
                label: "last stable t1".into(),
                x: &x,
                y: &y,
            }],
            hlines: vec![(a.fault.t0 + a.max, "search limit t0 + max".into())],
            markers: vec![Markers {
                label: "stable to the limit (every t1 up to t0 + max stable)".into(),
                shape: Marker::Up,
                points: rows
                    .iter()
                    .filter(|(_, b)| b.upper_s.is_none())
                    .map(|(l, _)| (0, *l, a.fault.t0 + a.max))
                    .collect(),
            }]
            .into_iter()
            .filter(|m| !m.points.is_empty())
            .collect(),
        };
        write_svg(p, &chart)?;
    }
    if a.json {
        let v: Vec<Value> = rows
            .iter()
            .map(|(l, b)| {
                json!({"lambda": l, "lower_s": b.lower_s, "upper_s": b.upper_s, "simulations": b.simulations})
            })
            .collect();
        print_json(&Value::Array(v));
    } else {
        print!("{law_ref}");
        println!(
            "CCT curve (op {}, law {}, {} plant): clearing time t1 by bisection to {} s, searched to t1 = {} s",
            op,
            a.fault.law.name(),
            dfl_runtime::scenario::plant_name(&case, a.fault.plant),
            a.tol,
            a.fault.t0 + a.max
        );
        println!(
            "{:>10} {:>18} {:>20} {:>12}",
            "lambda", "last stable t1", "first unstable t1", "simulations"
        );
        for (l, b) in &rows {
            let stable_to = b.upper_s.is_none();
            println!(
                "{:>10} {:>18} {:>20} {:>12}",
                format!("{l:.4}"),
                f(b.lower_s),
                if stable_to {
                    "stable to the limit".to_string()
                } else {
                    f(b.upper_s)
                },
                b.simulations
            );
        }
    }
    Ok(0)
}

fn cmd_lq(a: LqArgs) -> Result<i32> {
    let case = a.case.load()?;
    if a.check_table {
        let n = case.machines.len();
        if a.machine == 0 || a.machine > n {
            return Err(bad(format!(
                "--machine {}: the case has machines 1..={n}",
                a.machine
            )));
        }
        let c = dfl_runtime::lq_check::check_table(&case, a.machine - 1)?;
        match a.json {
            // A struct of numbers, strings and arrays: serialization cannot fail.
            true => print_json(&json!(c)),
            false => println!("{}", c.summary()),
        }
        return Ok(0);
    }
    let v = study::lq_report(&case, a.machine, a.q.as_deref(), a.r, &flag)?;
    if a.json {
        print_json(&v);
    } else {
        let num = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
        let gains: Vec<f64> = v["k"]
            .as_array()
            .map(|g| g.iter().map(num).collect())
            .unwrap_or_default();
        let ev: Vec<(f64, f64)> = v["eigenvalues"]
            .as_array()
            .map(|e| e.iter().map(|c| (num(&c[0]), num(&c[1]))).collect())
            .unwrap_or_default();
        let source = v["source"].as_str().unwrap_or("");
        let k = a.machine - 1;
        println!(
            "machine {} ({}): K = [k_delta, k_omega, k_p] = [{}] ({})",
            a.machine,
            case.machines[k].name,
            fmt_vec(&gains, 4),
            if source == "lq" {
                "LQ design"
            } else {
                "case gains"
            }
        );
        println!(
            "closed-loop eigenvalues of A - B K: {}",
            ev.iter()
                .map(|(re, im)| format!("{re:.4}{im:+.4}i"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(0)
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
