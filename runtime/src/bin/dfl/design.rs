//! `dfl design`: LQ weights for the multimachine closed loop ([`dfl_runtime::design`]).

use crate::args::{CaseOpt, bad};
use crate::out::note_override;
use clap::Args;
use dfl_runtime::case::ModelKind;
use dfl_runtime::design::{self, Judged};
use dfl_runtime::eig::EigStage;
use dfl_runtime::error::Result;
use dfl_runtime::models::Law;
use dfl_runtime::output::write_atomic;
use dfl_runtime::scenario;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct DesignArgs {
    /// The law the design is for (one of the DFL laws); several, comma separated: one
    /// design that every one of them meets.
    #[arg(long, value_enum, value_delimiter = ',', required = true)]
    pub law: Vec<Law>,
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Machine model of every machine (default: each machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
    /// The damping ratio every electromechanical mode should reach.
    #[arg(long, default_value_t = 0.05)]
    pub min_damping: f64,
    /// Closed-loop evaluations the search may spend (the case's own weights are the first).
    #[arg(long, default_value_t = design::MAX_EVALUATIONS)]
    pub max_evaluations: usize,
    /// Controller file to write (a `[controller]` table, as `dfl case import --controller`
    /// takes).
    #[arg(long, value_name = "controller.toml")]
    pub out: PathBuf,
    #[command(flatten)]
    pub case: CaseOpt,
}

fn print_spectrum(what: &str, j: &Judged) {
    println!(
        "{what}: smallest electromechanical damping ratio {:.4}, rightmost real part {:.5} 1/s",
        j.min_damping, j.max_real
    );
    println!("  #   real (1/s) imag (rad/s)  freq (Hz)   damping  dominant states");
    for (k, m) in j.em_modes.iter().take(6).enumerate() {
        println!(
            "{:>3} {:>12.5} {:>12.5} {:>10.4} {:>9.4}  {}",
            k + 1,
            m.eigenvalue.re,
            m.eigenvalue.im,
            m.freq_hz,
            m.damping_ratio,
            m.dominant.join(", ")
        );
    }
}

pub fn cmd_design(a: DesignArgs) -> Result<i32> {
    if a.law.contains(&Law::None) {
        return Err(bad(
            "--law none: the design chooses a DFL law's gains; give existing, alternative, proposed or exact",
        ));
    }
    if !(a.min_damping.is_finite() && (0.0..1.0).contains(&a.min_damping)) {
        return Err(bad(format!(
            "--min-damping {}: must be in [0, 1)",
            a.min_damping
        )));
    }
    let case = a.case.load()?;
    let op = crate::args::op_name(&case, &a.op)?;
    let (specs, _) = dfl_runtime::eig::linearization_specs(
        &case,
        &op,
        &a.law,
        a.plant,
        EigStage::Pre,
        None,
        1,
        false,
        &crate::args::flag,
    )?;
    note_override(&case, a.plant);
    let preps = specs
        .iter()
        .map(|s| scenario::prepare(&case, s))
        .collect::<Result<Vec<_>>>()?;
    if a.max_evaluations == 0 {
        return Err(bad(
            "--max-evaluations 0: at least the case's own weights are evaluated",
        ));
    }
    let o = design::design(
        &preps,
        &specs,
        EigStage::Pre,
        a.min_damping,
        a.max_evaluations,
    )?;
    let names: Vec<&str> = a.law.iter().map(|l| l.name()).collect();
    let laws = names.join(",");
    println!(
        "design: law {laws}, op {op}, {} plant, pre-fault equilibrium; weights common to every machine, R = 1{}",
        scenario::plant_name(&case, a.plant),
        if names.len() > 1 {
            "; the worst law's modes"
        } else {
            ""
        }
    );
    print_spectrum("before (the case's weights)", &o.before);
    print_spectrum(
        &format!(
            "after (Q = diag({:.4}, {:.4}, {:.4}), {} evaluations)",
            o.q[0], o.q[1], o.q[2], o.evaluations
        ),
        &o.after,
    );
    if o.reached {
        println!("target damping ratio {} reached", a.min_damping);
    } else {
        let why = o.after.em_modes.first().map_or_else(
            || {
                format!(
                    "an unstable mode (rightmost real part {:.5})",
                    o.after.max_real
                )
            },
            |m| {
                format!(
                    "the mode {:.5} {:+.5}i ({}) stays at damping ratio {:.4}",
                    m.eigenvalue.re,
                    m.eigenvalue.im,
                    m.dominant.join(", "),
                    m.damping_ratio
                )
            },
        );
        println!(
            "target damping ratio {} not reached with weights common to every machine: {why}",
            a.min_damping
        );
    }
    let command = format!(
        "dfl design --case {} --law {laws}{} --min-damping {}",
        a.case
            .case
            .as_ref()
            .map_or("(the study)".to_string(), |p| p.display().to_string()),
        a.plant
            .map_or(String::new(), |p| format!(" --plant {}", p.name())),
        a.min_damping
    );
    let text = design::controller_file(&o, &command)?;
    write_atomic(&a.out, text.as_bytes())?;
    eprintln!("wrote {}", a.out.display());
    Ok(if o.reached { 0 } else { 1 })
}
