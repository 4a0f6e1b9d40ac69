//! `dfl eig`: small-signal analysis of the closed loop at a stage's equilibrium.

use crate::args::{CaseOpt, bad, flag};
use crate::out::{note_override, print_json};
use clap::{Args, ValueEnum};
use dfl_runtime::case::ModelKind;
use dfl_runtime::eig::{self, EigStage, lq::LqComparison, plot::EigSeries};
use dfl_runtime::error::Result;
use dfl_runtime::models::Law;
use dfl_runtime::scenario;
use dfl_runtime::study;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum StageArg {
    /// The intact pre-fault network.
    Pre,
    /// The network after clearing (the circuit open; intact again with --reclosed).
    Post,
}

#[derive(Args, Debug)]
pub struct EigArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Control laws, comma separated (several: one text block each, one marker each in the plot).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "none")]
    pub law: Vec<Law>,
    /// Machine model of every machine (default: each machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
    /// Which network's equilibrium is linearized.
    #[arg(long, value_enum, default_value = "post")]
    pub stage: StageArg,
    /// Faulted line whose circuit is opened at clearing (default: the case's first fault's line).
    #[arg(long)]
    pub line: Option<String>,
    /// Faulted circuit of the line, 1-based.
    #[arg(long, default_value_t = 1)]
    pub circuit: usize,
    /// Sequence I: the circuit is reclosed, so the post-fault network is the intact one.
    #[arg(long)]
    pub reclosed: bool,
    /// Print one JSON object (one law only): {"eigenvalues": [...], "on_limit": [...]}.
    #[arg(long)]
    pub json: bool,
    /// Plot the eigenvalues on the complex plane (SVG; PNG when the name ends in .png).
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// Write the closed loop at the equilibrium as JSON (one law only): network, machine
    /// data, controller parameters, the laws' angle reference, the equilibrium unknowns
    /// with their names, every eigenvalue (docs/eig.md).
    #[arg(long, value_name = "FILE.json")]
    pub export_loop: Option<PathBuf>,
    #[command(flatten)]
    pub case: CaseOpt,
}

pub fn cmd_eig(a: EigArgs) -> Result<i32> {
    let case = a.case.load()?;
    let op = crate::args::op_name(&case, &a.op)?;
    study::check_op(&case, &op, &flag)?;
    if a.json && a.law.len() != 1 {
        return Err(bad(format!(
            "--json prints one law's analysis; --law lists {}",
            a.law.len()
        )));
    }
    if a.export_loop.is_some() && a.law.len() != 1 {
        return Err(bad(format!(
            "--export-loop writes one law's closed loop; --law lists {}",
            a.law.len()
        )));
    }
    let mut laws: Vec<Law> = Vec::new();
    for &l in &a.law {
        if laws.contains(&l) {
            return Err(bad(format!("--law {}: listed twice", l.name())));
        }
        laws.push(l);
    }
    let stage = match a.stage {
        StageArg::Pre => EigStage::Pre,
        StageArg::Post => EigStage::Post,
    };
    let (specs, network) = eig::linearization_specs(
        &case,
        &op,
        &laws,
        a.plant,
        stage,
        a.line.clone(),
        a.circuit,
        a.reclosed,
        &flag,
    )?;
    note_override(&case, a.plant);
    let mut results = Vec::new();
    for spec in specs {
        let an = eig::analyze(&case, &spec, stage)?;
        let cmp = eig::lq::compare(&an)?;
        results.push((an, cmp));
    }
    // The plot first: nothing is printed when it cannot be written.
    if let Some(p) = &a.plot {
        let series: Vec<EigSeries> = results
            .iter()
            .map(|(an, _)| EigSeries {
                label: format!("law {}", an.law.name()),
                eigenvalues: an.modes.iter().map(|m| m.eigenvalue).collect(),
            })
            .collect();
        let title = format!(
            "eigenvalues, op {}, {} plant, {}-fault equilibrium",
            op,
            scenario::plant_name(&case, a.plant),
            stage.name()
        );
        eig::plot::write_eig_plot(p, &title, &series)?;
    }
    if let (Some(path), Some((an, _))) = (&a.export_loop, results.first()) {
        let value = eig::export::closed_loop(an).map_err(|e| bad(e.to_string()))?;
        let text = serde_json::to_string_pretty(&value).expect("a JSON value serializes") + "\n";
        dfl_runtime::output::write_atomic(path, text.as_bytes())?;
    }
    for (k, (an, cmp)) in results.iter().enumerate() {
        if a.json {
            print_json(&an.to_json());
        } else {
            if k > 0 {
                println!();
            }
            print_text(an, &op, &network, cmp.as_ref());
        }
    }
    Ok(0)
}

fn print_text(an: &eig::Analysis, op: &str, network: &str, cmp: Option<&LqComparison>) {
    println!(
        "small-signal analysis: op {op}, {} plant, law {}, {network}",
        an.plant_name,
        an.law.name()
    );
    println!(
        "equilibrium: Newton {} iterations, largest residual {:.1e}; {} states after eliminating {} algebraic unknowns",
        an.newton.iterations,
        an.newton.residual,
        an.plant.n_diff(),
        an.plant.n() - an.plant.n_diff()
    );
    if an.law != Law::None {
        let list: Vec<String> = an
            .machine_names
            .iter()
            .zip(&an.law_loop_factors)
            .map(|(m, d)| format!("{m} {d:.3}"))
            .collect();
        println!(
            "law own-input loop factors (1 - dE_f/dj dj/dE_f; 1: no loop, <= 0: beyond the law's network singularity): {}",
            list.join(", ")
        );
    }
    if an.on_limit.is_empty() {
        if an.law != Law::None {
            println!("E_f on a limit: none (every law in the loop)");
        }
    } else {
        for l in &an.on_limit {
            println!(
                "E_f on a limit: {} at E_f,{} = {} (the law asks {:.4}): law out of the loop",
                l.machine,
                match l.limit {
                    eig::Limit::Max => "max",
                    eig::Limit::Min => "min",
                },
                l.e_f,
                l.u_law
            );
        }
    }
    println!(
        "{:>3} {:>12} {:>12} {:>10} {:>9}  dominant states",
        "#", "real (1/s)", "imag (rad/s)", "freq (Hz)", "damping"
    );
    for (k, m) in an.modes.iter().enumerate() {
        // A zero eigenvalue has no damping ratio (eig::Mode::damping_ratio is NaN).
        let damping = if m.damping_ratio.is_nan() {
            "n/a".to_string()
        } else {
            format!("{:.4}", m.damping_ratio)
        };
        println!(
            "{:>3} {:>12.5} {:>12.5} {:>10.4} {:>9}  {}",
            k + 1,
            m.eigenvalue.re,
            m.eigenvalue.im,
            m.freq_hz,
            damping,
            m.dominant.join(", ")
        );
    }
    if let Some(c) = cmp {
        let w = &c.pairs[0];
        println!(
            "LQ prediction (union of each machine's eig(A - B K)): largest shift {:.3e} at {:.5}{:+.5}i (LQ {:.5}{:+.5}i)",
            c.max_shift, w.computed.re, w.computed.im, w.predicted.re, w.predicted.im
        );
        println!(
            "  in the coordinates [Δδ, Δω, ΔP_e]: T A T^-1 = blockdiag(A - B K) + E_R to {:.1e}",
            c.similarity_error
        );
        if let Some(r) = &c.residual {
            let t = &r.terms[0];
            println!(
                "  residual (4.13): eig(blockdiag(A - B K) + E_R) = the closed loop to {:.1e}; cause: {}",
                r.corrected_error, t.name
            );
            println!(
                "    (alone it moves that mode by {:.3} to {:.5}{:+.5}i; every other term together, without it: by {:.3})",
                t.alone_shift, t.alone.re, t.alone.im, t.without_shift
            );
        }
    }
}
