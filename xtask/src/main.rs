use std::path::PathBuf;
use std::process::ExitCode;

use xtask::{Options, Source, project_root, run};

const USAGE: &str = "\
usage: cargo xtask gen [--check] [--from-ir DIR]

  gen              run modelgen (creating modelgen/.venv if needed) and regenerate generated/,
                   writing only files whose content changed
  gen --check      regenerate in memory and fail if generated/ differs (writes nothing)
  gen --from-ir D  emit from an existing IR directory (e.g. generated/ir), without Python
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    match it.next().map(String::as_str) {
        Some("gen") => {}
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
