//! `dfl`: the command-line simulator. See `dfl --help`.

use clap::Parser;
use dfl_runtime::cli::{self, BadInput, Cli};

fn main() {
    let cli = Cli::parse();
    match cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            let bad_input = e.chain().any(|c| {
                c.downcast_ref::<BadInput>().is_some()
                    || c.downcast_ref::<dfl_runtime::case::CaseError>().is_some()
            });
            std::process::exit(if bad_input {
                cli::EXIT_BAD_INPUT
            } else {
                cli::EXIT_NUMERICAL
            });
        }
    }
}
