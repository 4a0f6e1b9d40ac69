use std::path::PathBuf;
use std::process::ExitCode;

use xtask::{Options, Source, project_root, run};

const USAGE: &str = "\
usage: cargo xtask gen [--check] [--from-ir DIR]
       cargo xtask bench-compare [--repeat N] [--casadi-repeat N] [--scipy-repeat N] [--no-scipy] [--json]

  gen              run modelgen (creating modelgen/.venv if needed) and regenerate generated/,
                   writing only files whose content changed
  gen --check      regenerate in memory and fail if generated/ differs (writes nothing)
  gen --from-ir D  emit from an existing IR directory (e.g. generated/ir), without Python
  bench-compare    time the study scenario with `dfl bench` (default 500 runs) and, on the
                   exported problem, with CasADi CVODES and IDAS (default 200 runs) and scipy
                   solve_ivp LSODA/BDF/Radau (default 10 runs); print a table (modelgen/.venv)
";

fn bench_compare(args: &[String]) -> ExitCode {
    let mut o = xtask::bench_compare::BenchOptions {
        root: project_root(),
        repeat: 500,
        casadi_repeat: 200,
        scipy_repeat: 10,
        no_scipy: false,
        json: false,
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
            "--help" | "-h" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!("error: unknown argument `{other}`\n\n{USAGE}");
                return ExitCode::from(2);
            }
        };
        match it
            .next()
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|n| *n > 0)
        {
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

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    match it.next().map(String::as_str) {
        Some("gen") => {}
        Some("bench-compare") => return bench_compare(&args[1..]),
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
