//! `dfl`: the command-line simulator. See `dfl --help`. The commands live here and call
//! the `dfl_runtime` library; the exit code of a failure comes from the error's kind.

mod args;
mod bench;
mod case_cmd;
mod cct;
mod design;
mod eig;
mod import_cmd;
mod loadflow;
mod lq;
mod network_loadflow;
mod out;
mod reproduce;
mod screen;
mod simulate;
mod sweep;

use clap::{Parser, Subcommand};
use dfl_runtime::error::Result;

fn main() {
    restore_sigpipe();
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(out::exit_code(&e));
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
    Case(case_cmd::CaseArgs),
    /// Newton-Raphson load flow and the machines' initial state.
    Loadflow(loadflow::LoadflowArgs),
    /// Simulate one fault scenario.
    Simulate(simulate::SimulateArgs),
    /// Critical clearing time by bisection on t1.
    Cct(cct::CctArgs),
    /// LQ gains on the DFL-compensated linear model, or the case's gains and their closed loop.
    Lq(lq::LqArgs),
    /// A grid of scenarios (lambda x clearing time x op x law) in parallel.
    Sweep(sweep::SweepArgs),
    /// Small-signal analysis: eigenvalues, damping and participation at a stage's equilibrium.
    Eig(eig::EigArgs),
    /// LQ weights for a law that maximize the closed loop's smallest electromechanical
    /// damping ratio; writes a controller table.
    Design(design::DesignArgs),
    /// Contingency screening: the CCT of a fault at each branch end (or bus) per law.
    Screen(screen::ScreenArgs),
    /// Reproduce the seed's Fig. 4.2 and 4.3 scenarios with a report.
    Reproduce(reproduce::ReproduceArgs),
    /// Time the study simulation (repeated runs in one process).
    Bench(bench::BenchArgs),
}

/// Run the CLI; returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    match cli.command {
        Command::Case(a) => case_cmd::cmd_case(a),
        Command::Loadflow(a) => loadflow::cmd_loadflow(a),
        Command::Simulate(a) => simulate::cmd_simulate(a),
        Command::Cct(a) => cct::cmd_cct(a),
        Command::Lq(a) => lq::cmd_lq(a),
        Command::Sweep(a) => sweep::cmd_sweep(a),
        Command::Eig(a) => eig::cmd_eig(a),
        Command::Design(a) => design::cmd_design(a),
        Command::Screen(a) => screen::cmd_screen(a),
        Command::Reproduce(a) => reproduce::cmd_reproduce(a),
        Command::Bench(a) => bench::cmd_bench(a),
    }
}
