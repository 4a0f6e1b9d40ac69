use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::builder::{OsStringValueParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};
use xtask::bench_compare::BenchOptions;
use xtask::bench_report::{ReportOptions, SWEEP_TOLERANCES};
use xtask::{Options, Source, project_root, run};

/// Code generation (modelgen IR -> generated/) and benchmarks.
#[derive(Debug, Parser)]
#[command(
    name = "cargo xtask",
    bin_name = "cargo xtask",
    arg_required_else_help = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// `args_override_self`: a flag given twice takes its last value, as before clap.
#[derive(Debug, Subcommand)]
enum Command {
    /// Run modelgen (creating modelgen/.venv if needed) and regenerate generated/, writing
    /// only files whose content changed
    #[command(args_override_self = true)]
    Gen(GenArgs),
    /// Time the study scenario with `dfl bench`, CasADi CVODES/IDAS and scipy (modelgen/.venv)
    ///
    /// Times the study scenario with `dfl bench` and, on the exported problem, with CasADi
    /// CVODES and IDAS and scipy solve_ivp LSODA/BDF/Radau, and prints a table.
    #[command(args_override_self = true)]
    BenchCompare(BenchCompareArgs),
    /// Run every benchmark and write docs/performance.md
    ///
    /// Runs every `dfl bench` scenario (study with each law, cct, sweep, scaling, N = 300
    /// alone, the unreduced form), bench-compare and, when the ANDES venv of
    /// modelgen/bench/andes/ exists, the full IEEE 14 against ANDES; then writes the whole of
    /// docs/performance.md (the machine and date, the targets with the figures and the
    /// commands that produced them, the details), through a temporary file renamed over it.
    #[command(args_override_self = true)]
    BenchReport(BenchReportArgs),
    /// Run the randomized tests with many cases and the fuzz targets for a set time
    ///
    /// A third of the time goes to the proptests (rounds of `cargo test --release` with
    /// PROPTEST_CASES sized to the time left), two thirds to the cargo-fuzz targets (case
    /// parsing and the importers; skipped with a message when cargo-fuzz is missing).
    /// Prints what ran and what it found; fails when it found something.
    #[command(args_override_self = true)]
    Soak(SoakArgs),
    /// Screen a system under its own AVR + PSS and the DFL laws and write its page
    ///
    /// Runs `dfl screen --laws ...` and `dfl eig --law L --stage pre --json` per law (release
    /// build) for every run of the system and writes docs/compare-<SYSTEM>.md (the commands,
    /// the least-damped mode per law, the screen's summary and the whole CCT table) with
    /// the screens' plots beside it.
    #[command(args_override_self = true)]
    CompareReport(CompareReportArgs),
}

#[derive(Debug, Args)]
struct CompareReportArgs {
    /// The system: kundur, ieee14, ieee39, or all (every one, in turn)
    #[arg(long, value_name = "SYSTEM", value_parser = system_name)]
    system: String,
}

#[derive(Debug, Args)]
struct SoakArgs {
    /// Time to spend, in minutes (builds not counted)
    #[arg(long, value_name = "M", default_value_t = 10.0, value_parser = minutes, allow_hyphen_values = true)]
    minutes: f64,
}

/// The value of `--minutes`: a positive number.
fn minutes(v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|m| m.is_finite() && *m > 0.0)
        .ok_or_else(|| "needs a positive number of minutes".into())
}

#[derive(Debug, Args)]
struct GenArgs {
    /// Regenerate in memory and fail if generated/ differs (writes nothing)
    #[arg(long)]
    check: bool,
    /// Emit from an existing IR directory (e.g. generated/ir), without Python; relative to
    /// the current directory
    // Any string, as before clap (clap's PathBuf parser would refuse an empty one).
    #[arg(
        long,
        value_name = "DIR",
        allow_hyphen_values = true,
        value_parser = OsStringValueParser::new().map(PathBuf::from),
    )]
    from_ir: Option<PathBuf>,
}

// `allow_hyphen_values` on the options with a value: the next argument is always the value,
// as before clap, so `--repeat -1` is reported as a bad value of `--repeat`.

/// The solver flags that bench-compare and bench-report share.
#[derive(Debug, Args)]
struct SolverArgs {
    /// Timed CasADi runs per integrator
    #[arg(long, value_name = "N", default_value_t = 200, value_parser = positive, allow_hyphen_values = true)]
    casadi_repeat: usize,
    /// Timed scipy runs per method
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = positive, allow_hyphen_values = true)]
    scipy_repeat: usize,
    /// Skip scipy
    #[arg(long)]
    no_scipy: bool,
}

#[derive(Debug, Args)]
struct BenchCompareArgs {
    /// Timed `dfl bench` runs
    #[arg(long, value_name = "N", default_value_t = 500, value_parser = positive, allow_hyphen_values = true)]
    repeat: usize,
    #[command(flatten)]
    solvers: SolverArgs,
    /// Print the combined JSON instead of the table
    #[arg(long)]
    json: bool,
    /// Also a work-precision table: dfl, CVODES and IDAS at each relative tolerance R
    /// (absolute tolerance R/10), time and largest error against the tight reference, and
    /// the fastest setting of each within 0.01 deg
    #[arg(long, value_name = "R1,R2,...", value_parser = tolerances, allow_hyphen_values = true)]
    tolerances: Option<Tolerances>,
    /// Compare with a peer simulator instead: `andes` times one fault scenario with `dfl
    /// simulate` (the whole process) and with ANDES' TDS.run() (the venv of
    /// modelgen/bench/andes/), at equal accuracy (--system)
    #[arg(long, value_name = "PEER", value_parser = ["andes"])]
    peer: Option<String>,
    /// --peer andes: `ieee39` (all machines classical, bus fault, 5 s) or `ieee14-full`
    /// (GENROU with exciters, governors, stabilizers; bus fault cleared, 10 s)
    #[arg(long, value_name = "SYSTEM", value_parser = xtask::bench_andes::PeerSystem::NAMES, default_value = "ieee39")]
    system: String,
    /// --peer andes: timed `dfl simulate` processes per tolerance
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = positive, allow_hyphen_values = true)]
    dfl_runs: usize,
    /// --peer andes: timed ANDES runs per setting
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = positive, allow_hyphen_values = true)]
    andes_repeat: usize,
    /// --peer andes: ANDES fixed steps in seconds (besides its stock settings) [default:
    /// 0.01,0.001 for ieee39, 0.005 for ieee14-full]
    #[arg(long, value_name = "H1,H2,...", value_delimiter = ',')]
    andes_steps: Option<Vec<f64>>,
}

#[derive(Debug, Args)]
struct BenchReportArgs {
    /// Timed runs of the study bench (each law)
    #[arg(long, value_name = "N", default_value_t = 200, value_parser = positive, allow_hyphen_values = true)]
    repeat: usize,
    /// Timed CCT searches
    #[arg(long, value_name = "N", default_value_t = 20, value_parser = positive, allow_hyphen_values = true)]
    cct_repeat: usize,
    /// Scenarios of the sweep bench
    #[arg(long, value_name = "N", default_value_t = 10_000, value_parser = positive, allow_hyphen_values = true)]
    scenarios: usize,
    /// bench-compare: timed `dfl bench` runs
    #[arg(long, value_name = "N", default_value_t = 500, value_parser = positive, allow_hyphen_values = true)]
    compare_repeat: usize,
    #[command(flatten)]
    solvers: SolverArgs,
    /// Horizon of the N = 300 run in seconds, above 0.2 [default: 5 s unless that is
    /// estimated above ~30 s]
    #[arg(long = "tend-300", value_name = "T", value_parser = horizon, allow_hyphen_values = true)]
    tend_300: Option<f64>,
    /// Print the page instead of writing docs/performance.md (still runs the benchmarks)
    #[arg(long)]
    dry_run: bool,
    /// The full IEEE 14 against ANDES: timed `dfl simulate` processes per tolerance
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = positive, allow_hyphen_values = true)]
    andes_dfl_runs: usize,
    /// The full IEEE 14 against ANDES: timed ANDES runs per setting (about 30 s each)
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = positive, allow_hyphen_values = true)]
    andes_repeat: usize,
    /// Run only these groups of benchmarks (the others' rows say "not run"): study, cct,
    /// sweep, scaling, unreduced, compare, andes, real
    #[arg(long, value_name = "G1,G2,...", value_delimiter = ',', value_parser = xtask::bench_report::GROUPS)]
    only: Vec<String>,
    /// Relative tolerances of bench-compare's work-precision sweep
    #[arg(
        long,
        value_name = "R1,R2,...",
        value_parser = tolerances,
        allow_hyphen_values = true,
        default_value_t = Tolerances(SWEEP_TOLERANCES.to_vec()),
    )]
    tolerances: Tolerances,
}

/// A `--tolerances` value (a newtype, so that clap takes it as one value, not a list).
#[derive(Debug, Clone, PartialEq)]
struct Tolerances(Vec<f64>);

/// As written on the command line (`1e-3,1e-4`): the help's default, parsed back by
/// [`tolerances`] to the same values.
impl fmt::Display for Tolerances {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, r) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{r:e}")?;
        }
        Ok(())
    }
}

/// The value of `--tolerances`: each in (0, 1), sorted loose to tight, deduplicated.
fn tolerances(v: &str) -> Result<Tolerances, String> {
    xtask::bench_compare::parse_tolerances(v)
        .map(Tolerances)
        .map_err(|e| format!("{e:#}"))
}

/// A positive integer flag value.
fn positive(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|n| *n > 0)
        .ok_or_else(|| "needs a positive integer".into())
}

/// The value of `--tend-300`: a horizon above 0.2 s.
fn horizon(v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|t| *t > 0.2)
        .ok_or_else(|| "needs a horizon above 0.2 s".into())
}

impl GenArgs {
    fn options(self) -> Options {
        let source = match self.from_ir {
            // Relative to the invocation directory, as users expect.
            Some(p) => Source::FromIr(std::env::current_dir().map(|c| c.join(&p)).unwrap_or(p)),
            None => Source::Venv,
        };
        Options {
            root: project_root(),
            source,
            check: self.check,
            verbose: true,
        }
    }
}

impl BenchCompareArgs {
    fn options(self) -> BenchOptions {
        BenchOptions {
            root: project_root(),
            repeat: self.repeat,
            casadi_repeat: self.solvers.casadi_repeat,
            scipy_repeat: self.solvers.scipy_repeat,
            no_scipy: self.solvers.no_scipy,
            json: self.json,
            tolerances: self.tolerances.map_or_else(Vec::new, |t| t.0),
        }
    }
}

impl BenchReportArgs {
    fn options(self) -> ReportOptions {
        ReportOptions {
            root: project_root(),
            repeat: self.repeat,
            cct_repeat: self.cct_repeat,
            scenarios: self.scenarios,
            compare_repeat: self.compare_repeat,
            casadi_repeat: self.solvers.casadi_repeat,
            scipy_repeat: self.solvers.scipy_repeat,
            no_scipy: self.solvers.no_scipy,
            tend_300: self.tend_300,
            dry_run: self.dry_run,
            tolerances: self.tolerances.0,
            andes_dfl_runs: self.andes_dfl_runs,
            andes_repeat: self.andes_repeat,
            only: self.only,
        }
    }
}

fn main() -> ExitCode {
    // Usage errors exit with 2, --help with 0 (clap).
    let result = match Cli::parse().command {
        Command::Gen(a) => run(&a.options()).map(drop),
        Command::BenchCompare(a) if a.peer.is_some() => {
            xtask::bench_andes::run(&xtask::bench_andes::AndesOptions {
                root: project_root(),
                // One of PeerSystem::NAMES (clap checked it).
                system: xtask::bench_andes::PeerSystem::parse(&a.system).expect("a --system name"),
                repeat: a.dfl_runs,
                andes_repeat: a.andes_repeat,
                andes_steps: a.andes_steps,
            })
        }
        Command::BenchCompare(a) => xtask::bench_compare::run(&a.options()),
        Command::BenchReport(a) => xtask::bench_report::run(&a.options()),
        Command::Soak(a) => xtask::soak::run(&xtask::soak::SoakOptions {
            root: project_root(),
            minutes: a.minutes,
        }),
        Command::CompareReport(a) => compare_report(&a.system),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The value of `--system`: a system of the comparison, or `all`.
fn system_name(v: &str) -> Result<String, String> {
    if v == "all" || xtask::compare_report::system(v).is_ok() {
        Ok(v.to_string())
    } else {
        let names: Vec<&str> = xtask::compare_report::SYSTEMS
            .iter()
            .map(|s| s.name)
            .collect();
        Err(format!("one of {}, or all", names.join(", ")))
    }
}

/// `cargo xtask compare-report --system S`: one system's page, or every one.
fn compare_report(name: &str) -> anyhow::Result<()> {
    use xtask::compare_report as cr;
    let root = project_root();
    let systems: Vec<&cr::System> = if name == "all" {
        cr::SYSTEMS.iter().collect()
    } else {
        vec![cr::system(name)?]
    };
    for sys in systems {
        let page = cr::run(&root, sys)?;
        eprintln!("wrote {}", page.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;
    use clap::error::ErrorKind;

    use super::*;

    fn parse(args: &[&str]) -> Result<Command, clap::Error> {
        Cli::try_parse_from(std::iter::once("xtask").chain(args.iter().copied())).map(|c| c.command)
    }

    fn compare(args: &[&str]) -> BenchOptions {
        let mut v = vec!["bench-compare"];
        v.extend_from_slice(args);
        match parse(&v).unwrap() {
            Command::BenchCompare(a) => a.options(),
            c => panic!("{c:?}"),
        }
    }

    fn report(args: &[&str]) -> ReportOptions {
        let mut v = vec!["bench-report"];
        v.extend_from_slice(args);
        match parse(&v).unwrap() {
            Command::BenchReport(a) => a.options(),
            c => panic!("{c:?}"),
        }
    }

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn gen_flags() {
        let Command::Gen(a) = parse(&["gen"]).unwrap() else {
            panic!()
        };
        let o = a.options();
        assert!(!o.check && o.verbose && matches!(o.source, Source::Venv));
        let Command::Gen(a) = parse(&["gen", "--check", "--from-ir", "generated/ir"]).unwrap()
        else {
            panic!()
        };
        let o = a.options();
        let cwd = std::env::current_dir().unwrap();
        assert!(o.check);
        assert!(matches!(o.source, Source::FromIr(p) if p == cwd.join("generated/ir")));
        let Command::Gen(a) = parse(&["gen", "--from-ir", "/abs/ir"]).unwrap() else {
            panic!()
        };
        assert!(
            matches!(a.options().source, Source::FromIr(p) if p == std::path::Path::new("/abs/ir"))
        );
    }

    #[test]
    fn bench_compare_defaults_and_flags() {
        let o = compare(&[]);
        assert_eq!((o.repeat, o.casadi_repeat, o.scipy_repeat), (500, 200, 10));
        assert!(!o.no_scipy && !o.json && o.tolerances.is_empty());
        let Command::BenchCompare(a) = parse(&["bench-compare", "--peer", "andes"]).unwrap() else {
            panic!()
        };
        assert_eq!((a.system.as_str(), a.andes_steps), ("ieee39", None));
        let Command::BenchCompare(a) = parse(&[
            "bench-compare",
            "--peer",
            "andes",
            "--system",
            "ieee14-full",
            "--andes-steps",
            "0.005,0.0025",
        ])
        .unwrap() else {
            panic!()
        };
        assert_eq!(a.system, "ieee14-full");
        assert_eq!(a.andes_steps, Some(vec![0.005, 0.0025]));
        assert!(parse(&["bench-compare", "--system", "ieee14"]).is_err());
        let o = compare(&[
            "--repeat",
            "7",
            "--casadi-repeat",
            "8",
            "--scipy-repeat",
            "9",
            "--no-scipy",
            "--json",
            "--tolerances",
            "1e-6, 1e-4,1e-6",
        ]);
        assert_eq!((o.repeat, o.casadi_repeat, o.scipy_repeat), (7, 8, 9));
        assert!(o.no_scipy && o.json);
        assert_eq!(o.tolerances, vec![1e-4, 1e-6]);
        // The last of a repeated flag wins.
        let o = compare(&["--repeat", "3", "--repeat", "4", "--json", "--json"]);
        assert_eq!(o.repeat, 4);
    }

    #[test]
    fn bench_report_defaults_and_flags() {
        let o = report(&[]);
        assert_eq!(
            (o.repeat, o.cct_repeat, o.scenarios, o.compare_repeat),
            (200, 20, 10_000, 500)
        );
        assert_eq!((o.casadi_repeat, o.scipy_repeat), (200, 10));
        assert!(!o.no_scipy && !o.dry_run && o.tend_300.is_none());
        assert_eq!(o.tolerances, SWEEP_TOLERANCES.to_vec());
        assert_eq!((o.andes_dfl_runs, o.andes_repeat), (5, 3));
        assert!(o.only.is_empty());
        let o = report(&["--only", "andes,study", "--andes-repeat", "1"]);
        assert_eq!(o.only, vec!["andes", "study"]);
        assert_eq!(o.andes_repeat, 1);
        assert!(parse(&["bench-report", "--only", "andes,bogus"]).is_err());
        let o = report(&[
            "--repeat",
            "1",
            "--cct-repeat",
            "2",
            "--scenarios",
            "3",
            "--compare-repeat",
            "4",
            "--casadi-repeat",
            "5",
            "--scipy-repeat",
            "6",
            "--no-scipy",
            "--tend-300",
            "2.5",
            "--dry-run",
            "--tolerances",
            "1e-5,1e-3",
        ]);
        assert_eq!(
            (o.repeat, o.cct_repeat, o.scenarios, o.compare_repeat),
            (1, 2, 3, 4)
        );
        assert_eq!((o.casadi_repeat, o.scipy_repeat), (5, 6));
        assert!(o.no_scipy && o.dry_run);
        assert_eq!(o.tend_300, Some(2.5));
        assert_eq!(o.tolerances, vec![1e-3, 1e-5]);
    }

    #[test]
    fn soak_minutes() {
        let Command::Soak(a) = parse(&["soak"]).unwrap() else {
            panic!()
        };
        assert_eq!(a.minutes, 10.0);
        let Command::Soak(a) = parse(&["soak", "--minutes", "0.5"]).unwrap() else {
            panic!()
        };
        assert_eq!(a.minutes, 0.5);
    }

    #[test]
    fn help_default_tolerances_round_trip() {
        let t = Tolerances(SWEEP_TOLERANCES.to_vec());
        assert_eq!(t.to_string(), "1e-3,1e-4,1e-5,1e-6,1e-7");
        assert_eq!(tolerances(&t.to_string()).unwrap(), t);
    }

    #[test]
    fn usage_errors_name_flag_and_value() {
        for (args, flag, value) in [
            (&["bench-compare", "--repeat", "0"][..], "--repeat", "'0'"),
            (
                &["bench-compare", "--casadi-repeat", "x"][..],
                "--casadi-repeat",
                "'x'",
            ),
            (
                &["bench-compare", "--repeat", "--json"][..],
                "--repeat",
                "'--json'",
            ),
            (
                &["bench-compare", "--tolerances", "2"][..],
                "--tolerances",
                "'2'",
            ),
            (
                &["bench-report", "--scenarios", "-3"][..],
                "--scenarios",
                "'-3'",
            ),
            (
                &["bench-report", "--tend-300", "0.1"][..],
                "--tend-300",
                "'0.1'",
            ),
            (
                &["bench-report", "--tend-300", "nan"][..],
                "--tend-300",
                "'nan'",
            ),
            (
                &["bench-report", "--tolerances", "1e-4,,1e-5"][..],
                "--tolerances",
                "'1e-4,,1e-5'",
            ),
            (&["soak", "--minutes", "0"][..], "--minutes", "'0'"),
            (&["soak", "--minutes", "x"][..], "--minutes", "'x'"),
        ] {
            let e = parse(args).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::ValueValidation, "{args:?}");
            assert_eq!(e.exit_code(), 2);
            let msg = e.to_string();
            assert!(msg.contains(flag) && msg.contains(value), "{args:?}: {msg}");
        }
        for args in [
            &["frobnicate"][..],
            &["gen", "--bogus"],
            &["gen", "--from-ir"],
            &["bench-compare", "--tolerances"],
            &["bench-compare", "--dry-run"],
            &["bench-report", "--json"],
        ] {
            assert_eq!(parse(args).unwrap_err().exit_code(), 2, "{args:?}");
        }
        let e = parse(&[]).unwrap_err();
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn help_exits_zero() {
        for args in [
            &["--help"][..],
            &["-h"],
            &["help"],
            &["gen", "--help"],
            &["bench-compare", "-h"],
            &["bench-report", "--help"],
        ] {
            let e = parse(args).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::DisplayHelp, "{args:?}");
            assert_eq!(e.exit_code(), 0);
        }
    }
}
