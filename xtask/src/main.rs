use std::path::PathBuf;
use std::process::ExitCode;

use xtask::{Options, Source, project_root, run};

const USAGE: &str = "\
usage: cargo xtask gen [--check] [--from-ir DIR]
       cargo xtask bench-compare [--repeat N] [--casadi-repeat N] [--scipy-repeat N] [--no-scipy] [--json]
                                 [--tolerances R1,R2,...]
       cargo xtask bench-report [--repeat N] [--cct-repeat N] [--scenarios N] [--compare-repeat N]
                                [--casadi-repeat N] [--scipy-repeat N] [--no-scipy] [--tend-300 T] [--dry-run]
                                [--tolerances R1,R2,...]

  gen              run modelgen (creating modelgen/.venv if needed) and regenerate generated/,
                   writing only files whose content changed
  gen --check      regenerate in memory and fail if generated/ differs (writes nothing)
  gen --from-ir D  emit from an existing IR directory (e.g. generated/ir), without Python
  bench-compare    time the study scenario with `dfl bench` (default 500 runs) and, on the
                   exported problem, with CasADi CVODES and IDAS (default 200 runs) and scipy
                   solve_ivp LSODA/BDF/Radau (default 10 runs); print a table (modelgen/.venv)
  bench-compare --tolerances R1,R2,...
                   also a work-precision table: dfl, CVODES and IDAS at each relative
                   tolerance R (absolute tolerance R/10), time and largest error against the
                   tight reference, and the fastest setting of each within 0.01 deg
  bench-report     run every `dfl bench` scenario (study none/proposed, cct, sweep, scaling,
                   N = 300 alone) and bench-compare, then rewrite README.md's performance
                   section between the bench-report markers (--dry-run: print it only);
                   its sweep uses --tolerances 1e-3,1e-4,1e-5,1e-6,1e-7 unless given
";

/// The value of `--tolerances`, or the message for a bad one.
fn tolerances(v: Option<&String>) -> Result<Vec<f64>, String> {
    let v = v.ok_or("--tolerances needs a comma-separated list, e.g. 1e-4,1e-6")?;
    xtask::bench_compare::parse_tolerances(v).map_err(|e| format!("--tolerances: {e:#}"))
}

/// A positive integer flag value.
fn positive(v: Option<&String>) -> Option<usize> {
    v.and_then(|v| v.parse::<usize>().ok()).filter(|n| *n > 0)
}

fn bench_compare(args: &[String]) -> ExitCode {
    let mut o = xtask::bench_compare::BenchOptions {
        root: project_root(),
        repeat: 500,
        casadi_repeat: 200,
        scipy_repeat: 10,
        no_scipy: false,
        json: false,
        tolerances: Vec::new(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let slot = match a.as_str() {
            "--repeat" => &mut o.repeat,
            "--casadi-repeat" => &mut o.casadi_repeat,
            "--scipy-repeat" => &mut o.scipy_repeat,
            "--no-scipy" => {
                o.no_scipy = true;
                continue;
            }
            "--json" => {
                o.json = true;
                continue;
            }
            "--tolerances" => {
                match tolerances(it.next()) {
                    Ok(t) => o.tolerances = t,
                    Err(e) => {
                        eprintln!("error: {e}\n\n{USAGE}");
                        return ExitCode::from(2);
                    }
                }
                continue;
            }
            "--help" | "-h" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!("error: unknown argument `{other}`\n\n{USAGE}");
                return ExitCode::from(2);
            }
        };
        match positive(it.next()) {
            Some(n) => *slot = n,
            None => {
                eprintln!("error: {a} needs a positive integer\n\n{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    match xtask::bench_compare::run(&o) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn bench_report(args: &[String]) -> ExitCode {
    let mut o = xtask::bench_report::ReportOptions {
        root: project_root(),
        repeat: 200,
        cct_repeat: 20,
        scenarios: 10_000,
        compare_repeat: 500,
        casadi_repeat: 200,
        scipy_repeat: 10,
        no_scipy: false,
        tend_300: None,
        dry_run: false,
        tolerances: xtask::bench_report::SWEEP_TOLERANCES.to_vec(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let slot = match a.as_str() {
            "--repeat" => &mut o.repeat,
            "--cct-repeat" => &mut o.cct_repeat,
            "--scenarios" => &mut o.scenarios,
            "--compare-repeat" => &mut o.compare_repeat,
            "--casadi-repeat" => &mut o.casadi_repeat,
            "--scipy-repeat" => &mut o.scipy_repeat,
            "--no-scipy" => {
                o.no_scipy = true;
                continue;
            }
            "--dry-run" => {
                o.dry_run = true;
                continue;
            }
            "--tolerances" => {
                match tolerances(it.next()) {
                    Ok(t) => o.tolerances = t,
                    Err(e) => {
                        eprintln!("error: {e}\n\n{USAGE}");
                        return ExitCode::from(2);
                    }
                }
                continue;
            }
            "--tend-300" => {
                match it
                    .next()
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|t| *t > 0.2)
                {
                    Some(t) => o.tend_300 = Some(t),
                    None => {
                        eprintln!("error: --tend-300 needs a horizon above 0.2 s\n\n{USAGE}");
                        return ExitCode::from(2);
                    }
                }
                continue;
            }
            "--help" | "-h" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!("error: unknown argument `{other}`\n\n{USAGE}");
                return ExitCode::from(2);
            }
        };
        match positive(it.next()) {
            Some(n) => *slot = n,
            None => {
                eprintln!("error: {a} needs a positive integer\n\n{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    match xtask::bench_report::run(&o) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    match it.next().map(String::as_str) {
        Some("gen") => {}
        Some("bench-compare") => return bench_compare(&args[1..]),
        Some("bench-report") => return bench_report(&args[1..]),
        Some("help" | "--help" | "-h") => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        _ => {
            eprint!("{USAGE}");
            return ExitCode::from(2);
        }
    }
    let root = project_root();
    let mut check = false;
    let mut source = Source::Venv;
    while let Some(a) = it.next() {
        match a.as_str() {
            "--check" => check = true,
            "--help" | "-h" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            "--from-ir" => match it.next() {
                Some(d) => {
                    let p = PathBuf::from(d);
                    // Relative to the invocation directory, as users expect.
                    source =
                        Source::FromIr(std::env::current_dir().map(|c| c.join(&p)).unwrap_or(p));
                }
                None => {
                    eprintln!("error: --from-ir needs a directory\n\n{USAGE}");
                    return ExitCode::from(2);
                }
            },
            other => {
                eprintln!("error: unknown argument `{other}`\n\n{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    match run(&Options {
        root,
        source,
        check,
        verbose: true,
    }) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
