//! `dfl`: the command-line simulator. See `dfl --help`. The commands live here and call
//! the `dfl_runtime` library; the exit code of a failure comes from the error's kind.

mod bench;
mod cli;
mod design;
mod eig;
mod import_cmd;
mod network_loadflow;
mod reproduce;
mod screen;
mod sweep;

use clap::Parser;
use cli::Cli;

fn main() {
    restore_sigpipe();
    let cli = Cli::parse();
    match cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(cli::exit_code(&e));
        }
    }
}

/// Rust ignores SIGPIPE, so writing to a closed pipe (`dfl loadflow | head -1`) makes
/// `print!` panic. A command-line tool should instead end quietly, as `cat` does: restore
/// the default disposition, so the process is ended by the signal (status 141 in a shell,
/// nothing on stderr). Output files are written atomically before anything is printed
/// about them, so they are complete either way.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread is spawned; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
