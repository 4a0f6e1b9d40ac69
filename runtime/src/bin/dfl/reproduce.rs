//! `dfl reproduce`: every scenario of the seed's Fig. 4.2(a)-(l) and 4.3(a)-(f), with
//! CSV and SVG power-angle plots per figure and `report.md` comparing what the seed
//! says with what the simulator finds. Disagreements are reported, not hidden.

use crate::args::CaseOpt;
use clap::Args;
use dfl_runtime::case::{Case, FaultScenario};
use dfl_runtime::cct::critical_clearing_time;
use dfl_runtime::controller;
use dfl_runtime::error::{Error, IoError, Result};
use dfl_runtime::init;
use dfl_runtime::models::{Law, ModelKind};
use dfl_runtime::output::{write_atomic, write_csv};
use dfl_runtime::plot::{Chart, Series, angle_columns, write_svg};
use dfl_runtime::scenario::{SimResult, SimSpec, simulate};
use rayon::prelude::*;
use std::path::PathBuf;

/// The report text; `writeln!` into it cannot fail (it is a `String`).
#[derive(Default)]
struct Report(String);

impl Report {
    fn write_fmt(&mut self, args: std::fmt::Arguments) {
        use std::fmt::Write as _;
        let _ = self.0.write_fmt(args);
    }
}

/// What the seed says about a figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Claim {
    Stable,
    Unstable,
}

/// One figure of the seed.
#[derive(Clone, Debug)]
pub struct Figure {
    pub id: &'static str,
    pub caption: &'static str,
    pub op: &'static str,
    pub lambda: f64,
    pub t1: f64,
    pub t2: Option<f64>,
    pub law: Law,
    /// The seed's statement about the run.
    pub claim: Claim,
    /// The seed's words, or why a value was chosen where the caption is silent.
    pub seed_says: &'static str,
    /// Parameters chosen here because the text does not give them.
    pub chosen: &'static str,
}

/// The figure table. `t0 = 0.1` s for all (seed 4.5).
pub fn figures() -> Vec<Figure> {
    use Claim::*;
    const NONE: Law = Law::None;
    const PROPOSED: Law = Law::Proposed;
    let f = |id, caption, op, lambda, t1, t2, law, claim, seed_says, chosen| Figure {
        id,
        caption,
        op,
        lambda,
        t1,
        t2,
        law,
        claim,
        seed_says,
        chosen,
    };
    vec![
        f(
            "4.2a",
            "power angle response without excitation control",
            "II",
            0.005,
            0.66,
            None,
            NONE,
            Unstable,
            "generator #1 becomes unstable for t1 = 0.66 s (fault near the H.T. terminals of T1, lambda = 0.005)",
            "",
        ),
        f(
            "4.2b",
            "power angle response without excitation control",
            "II",
            0.005,
            0.64,
            None,
            NONE,
            Stable,
            "remains stable at t1 = 0.64 s, but the post-fault response is highly oscillatory",
            "",
        ),
        f(
            "4.2c",
            "power angle response with proposed excitation control",
            "II",
            0.005,
            0.66,
            None,
            PROPOSED,
            Stable,
            "with the proposed control generator #1 remains stable for t1 = 0.66 s, good post-fault response",
            "",
        ),
        f(
            "4.2d",
            "power angle response without excitation control",
            "II",
            0.5,
            0.45,
            None,
            NONE,
            Stable,
            "different fault locations and clearing times (values not printed)",
            "lambda = 0.5 and t1 = 0.45 s chosen: the text gives no values for (d)-(g)",
        ),
        f(
            "4.2e",
            "power angle response with proposed excitation control",
            "II",
            0.5,
            0.45,
            None,
            PROPOSED,
            Stable,
            "the proposed controller improves the 1st swing and gives good post-fault response",
            "same scenario as (d)",
        ),
        f(
            "4.2f",
            "power angle response without excitation control",
            "II",
            0.25,
            0.55,
            None,
            NONE,
            Stable,
            "different fault locations and clearing times (values not printed)",
            "lambda = 0.25 and t1 = 0.55 s chosen: the text gives no values",
        ),
        f(
            "4.2g",
            "power angle response with proposed excitation control",
            "II",
            0.25,
            0.55,
            None,
            PROPOSED,
            Stable,
            "the proposed controller improves the 1st swing and gives good post-fault response",
            "same scenario as (f)",
        ),
        f(
            "4.2h",
            "power angle response without excitation control",
            "II",
            0.99,
            0.52,
            None,
            NONE,
            Unstable,
            "fault near the H.T. terminals of T2 (lambda = 0.99): generator #2 unstable for t1 = 0.52 s",
            "",
        ),
        f(
            "4.2i",
            "power angle response without excitation control",
            "II",
            0.99,
            0.50,
            None,
            NONE,
            Stable,
            "remains stable for t1 = 0.5 s, but the post-fault response is undesirable",
            "",
        ),
        f(
            "4.2j",
            "power angle response with proposed excitation control",
            "II",
            0.99,
            0.52,
            None,
            PROPOSED,
            Stable,
            "appreciable reduction in the 1st swing and the post-fault oscillations",
            "t1 = 0.52 s assumed (the unstable case of (h)); the text does not print it",
        ),
        f(
            "4.2k",
            "power angle response with proposed excitation control",
            "II",
            0.005,
            0.66,
            Some(1.2),
            PROPOSED,
            Stable,
            "reclosing at t2 = 1.2 s: the proposed controller is insensitive to such network changes",
            "lambda = 0.005, t1 = 0.66 s assumed (the scenario of (c)); the text gives only t2",
        ),
        f(
            "4.2l",
            "power angle response with excitation control",
            "II",
            0.99,
            0.52,
            Some(1.2),
            PROPOSED,
            Stable,
            "reclosing at t2 = 1.2 s: insensitive to network changes",
            "lambda = 0.99, t1 = 0.52 s assumed (the scenario of (j)); 'with excitation control' read as the proposed law",
        ),
        f(
            "4.3a",
            "power angle response",
            "I",
            0.005,
            0.15,
            None,
            PROPOSED,
            Stable,
            "operating point I, sequence II: controller performance highly satisfactory",
            "lambda = 0.005, t1 = 0.15 s chosen (a 50 ms fault the uncontrolled system survives at every lambda); the text gives no values for Fig. 4.3",
        ),
        f(
            "4.3b",
            "power angle response",
            "I",
            0.005,
            0.15,
            Some(1.2),
            PROPOSED,
            Stable,
            "operating point I, sequence I, t2 = 1.2 s: highly satisfactory",
            "as (a), reclosed at t2 = 1.2 s",
        ),
        f(
            "4.3c",
            "power angle response",
            "I",
            0.5,
            0.15,
            None,
            PROPOSED,
            Stable,
            "operating point I, sequence II: highly satisfactory",
            "lambda = 0.5, t1 = 0.15 s chosen",
        ),
        f(
            "4.3d",
            "power angle response",
            "I",
            0.5,
            0.15,
            Some(1.2),
            PROPOSED,
            Stable,
            "operating point I, sequence I, t2 = 1.2 s: highly satisfactory",
            "as (c), reclosed at t2 = 1.2 s",
        ),
        f(
            "4.3e",
            "power angle response",
            "I",
            0.99,
            0.15,
            None,
            PROPOSED,
            Stable,
            "operating point I, sequence II: highly satisfactory",
            "lambda = 0.99, t1 = 0.15 s chosen",
        ),
        f(
            "4.3f",
            "power angle response",
            "I",
            0.99,
            0.15,
            Some(1.2),
            PROPOSED,
            Stable,
            "operating point I, sequence I, t2 = 1.2 s: highly satisfactory",
            "as (e), reclosed at t2 = 1.2 s",
        ),
    ]
}

fn fault_for(case: &Case, lambda: f64, t1: f64, t2: Option<f64>) -> Result<FaultScenario> {
    let base = case.faults.first().ok_or_else(|| {
        Error::bad_input("the case has no fault scenario to take the faulted line from")
    })?;
    Ok(FaultScenario {
        name: "reproduce".into(),
        description: String::new(),
        operating_point: None,
        line: base.line.clone(),
        circuit: base.circuit,
        lambda,
        t0_s: 0.1,
        t1_s: t1,
        t2_s: t2,
    })
}

/// First-swing peak of each machine's angle (deg) and the settling measure: the
/// peak-to-peak swing over the last second.
fn swing_summary(r: &SimResult) -> (Vec<f64>, Vec<f64>) {
    let (t, d) = angle_columns(r);
    let t_end = t.last().copied().unwrap_or(0.0);
    let peaks = d
        .iter()
        .map(|di| {
            let mut best = di[0];
            for w in 1..di.len().saturating_sub(1) {
                best = if (di[w] - di[0]).abs() > (best - di[0]).abs() {
                    di[w]
                } else {
                    best
                };
                if t[w] > 0.1 && (di[w] - di[w - 1]) * (di[w + 1] - di[w]) < 0.0 && t[w] > 0.2 {
                    break;
                }
            }
            best
        })
        .collect();
    let tail = d
        .iter()
        .map(|di| {
            let vals: Vec<f64> = di
                .iter()
                .zip(&t)
                .filter(|(_, tt)| **tt >= t_end - 1.0)
                .map(|(v, _)| *v)
                .collect();
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            hi - lo
        })
        .collect();
    (peaks, tail)
}

pub fn cmd_reproduce(a: ReproduceArgs) -> Result<i32> {
    let case = a.case.load()?;
    let out = &a.out;
    std::fs::create_dir_all(out).map_err(|e| IoError::new(out, "creating the directory", e))?;
    let mut rep = Report::default();
    writeln!(
        rep,
        "# Reproduction of the seed's section 4.5 (Fig. 4.2, 4.3)\n"
    );
    writeln!(
        rep,
        "Generated by `dfl reproduce` on case `{}` (one-axis plant, the seed's gain table, \
         `-3 <= E_f <= 6`, `t0 = 0.1` s, horizon {} s, unstable when the largest rotor-angle separation, \
         infinite bus included, passes {} deg). Every number below was produced by this run.\n",
        case.name, case.simulation.t_end_s, case.stability.max_separation_deg
    );
    writeln!(rep, "## Operating points: seed against load flow\n");
    writeln!(
        rep,
        "The controller target is the post-fault equilibrium from a load flow of the post-fault network \
         (one H1-H2 circuit open) with the same `P_m`, `|V_t|`. The two-axis column is the q-axis angle \
         with the stated assumption `x_q = x_d`.\n"
    );
    writeln!(
        rep,
        "| op | machine | seed delta (deg) | load flow, one-axis (deg) | two-axis q-axis, x_q = x_d (deg) | post-fault target (deg) | E'_q | E_f |"
    );
    writeln!(rep, "|---|---|---|---|---|---|---|---|");
    for op in ["I", "II"] {
        let init_error = |what: &str| {
            let context = format!("{what} of operating point {op}");
            move |source| Error::Init { context, source }
        };
        let eq = init::initialize(&case, op).map_err(init_error("equilibrium"))?;
        let c2 = dfl_runtime::scenario::with_plant(&case, Some(ModelKind::TwoAxis));
        let eq2 = init::initialize(&c2, op).map_err(init_error("two-axis equilibrium"))?;
        let fault = fault_for(&case, 0.5, 0.5, None)?;
        let post = init::equilibrium(&case, case.operating_point(op)?, &fault.post_fault_stage())
            .map_err(init_error("post-fault equilibrium"))?;
        let opd = case.operating_point(op)?;
        for (k, m) in case.machines.iter().enumerate() {
            let seed = opd.setpoint(&m.name).and_then(|s| s.delta_deg);
            writeln!(
                rep,
                "| {op} | {} | {} | {:.3} | {:.3} | {:.3} | {:.4} | {:.4} |",
                m.name,
                seed.map(|s| format!("{s:.3}"))
                    .unwrap_or_else(|| "-".into()),
                eq.deltas_deg()[k],
                eq2.deltas_deg()[k],
                post.deltas_deg()[k],
                eq.machines[k].e_q_prime,
                eq.machines[k].e_f
            );
        }
    }
    writeln!(rep);

    let figs = figures();
    let mut agree_count = 0;
    for plant in [ModelKind::OneAxis, ModelKind::TwoAxis] {
        let n = figure_section(&case, plant, out, &mut rep)?;
        if plant == ModelKind::OneAxis {
            agree_count = n;
        }
    }

    writeln!(rep, "## Critical clearing times (sequence II)\n");
    writeln!(
        rep,
        "Bisection on `t1` to 1e-4 s (`dfl cct`), one-axis plant. The seed brackets the uncontrolled CCT at \
         op II between 0.64 and 0.66 s at lambda = 0.005 and between 0.50 and 0.52 s at lambda = 0.99, and \
         shows the proposed law stable at 0.66 s (Fig. 4.2c) and, as read here, 0.52 s (Fig. 4.2j).\n"
    );
    writeln!(
        rep,
        "| op | lambda | law | seed | last stable t1 (s) | first unstable t1 (s) | agree |"
    );
    writeln!(rep, "|---|---|---|---|---|---|---|");
    let mut jobs: Vec<(&str, f64, Law)> = Vec::new();
    for op in ["II", "I"] {
        for lambda in [0.005, 0.5, 0.99] {
            for law in Law::SEED {
                jobs.push((op, lambda, law));
            }
        }
    }
    let cct: Vec<Result<dfl_runtime::cct::CctBracket>> = jobs
        .par_iter()
        .map(|&(op, lambda, law)| {
            let fault = fault_for(&case, lambda, 0.2, None)?;
            let spec = SimSpec::new(&case, op, fault, law, ModelKind::OneAxis);
            critical_clearing_time(&case, &spec, 1e-4, 3.0)
        })
        .collect();
    for ((op, lambda, law), b) in jobs.iter().zip(cct) {
        let b = b?;
        let f = |v: Option<f64>| {
            v.map(|x| format!("{x:.4}"))
                .unwrap_or_else(|| "none".into())
        };
        let seed_bracket = match *op {
            "II" if *lambda == 0.005 => Some((0.64, 0.66)),
            "II" if *lambda == 0.99 => Some((0.50, 0.52)),
            _ => None,
        };
        let (seed, agree) = match (seed_bracket, *law) {
            (Some((lo, hi)), Law::None) => {
                let ok = b.lower_s.is_some_and(|l| l >= lo) && b.upper_s.is_some_and(|u| u <= hi);
                (
                    format!("stable {lo}, unstable {hi}"),
                    if ok { "yes" } else { "**no**" }.to_string(),
                )
            }
            (Some((_, hi)), Law::Proposed) => {
                let ok = b.lower_s.is_some_and(|l| l >= hi);
                (
                    format!("stable at {hi}"),
                    if ok { "yes" } else { "**no**" }.to_string(),
                )
            }
            (Some((_, hi)), _) => {
                let ok = b.lower_s.is_some_and(|l| l >= hi);
                (
                    "-".to_string(),
                    format!("(stable at {hi}: {})", if ok { "yes" } else { "no" }),
                )
            }
            (None, _) => ("-".to_string(), "-".to_string()),
        };
        writeln!(
            rep,
            "| {op} | {lambda} | {} | {seed} | {} | {} | {agree} |",
            law.name(),
            f(b.lower_s),
            f(b.upper_s)
        );
    }
    writeln!(rep);

    let post_fault = fault_for(&case, 0.5, 0.5, None)?;
    for plant in [ModelKind::OneAxis, ModelKind::TwoAxis] {
        rep.0
            .push_str(&dfl_runtime::eig::report::least_damped_section(
                &case,
                &["I", "II"],
                &post_fault,
                plant,
            )?);
    }

    writeln!(rep, "## Gains\n");
    writeln!(
        rep,
        "The seed's gain table and the closed-loop eigenvalues of the generated compensated model (4.11), (4.12), (4.16).\n"
    );
    writeln!(
        rep,
        "| machine | k_delta | k_omega | k_p | closed-loop eigenvalues |"
    );
    writeln!(rep, "|---|---|---|---|---|");
    for k in 0..case.machines.len() {
        let g = controller::case_gains(&case, case.omega_0(), k)?;
        let ev = controller::closed_loop(&case, k, g);
        writeln!(
            rep,
            "| {} | {} | {} | {} | {} |",
            case.machines[k].name,
            g[0],
            g[1],
            g[2],
            ev.iter()
                .map(|c| format!("{:.4}{:+.4}i", c.re, c.im))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    writeln!(rep);
    write_atomic(&out.join("report.md"), rep.0.as_bytes())?;
    println!(
        "wrote {} figures and report.md to {}",
        figs.len(),
        out.display()
    );
    println!(
        "{agree_count} of {} figures agree with the seed's statement",
        figs.len()
    );
    Ok(0)
}

/// Run the figure table on one plant, write CSV/SVG per figure and the report section;
/// returns how many figures agree with the seed's statement.
fn figure_section(
    case: &Case,
    plant: ModelKind,
    out: &std::path::Path,
    rep: &mut Report,
) -> Result<usize> {
    let case = case.clone();
    let suffix = if plant == ModelKind::OneAxis {
        String::new()
    } else {
        format!("_{}", plant.name().replace('-', "_"))
    };
    let figs = figures();
    // Every figure, plus the uncontrolled run of each controlled figure for comparison.
    let runs: Vec<Result<(SimResult, Option<SimResult>)>> = figs
        .par_iter()
        .map(|fig| {
            let fault = fault_for(&case, fig.lambda, fig.t1, fig.t2)?;
            let spec = SimSpec::new(&case, fig.op, fault.clone(), fig.law, plant);
            let r = simulate(&case, &spec).map_err(|e| e.within(format!("Fig. {}", fig.id)))?;
            let base = if fig.law != Law::None {
                let s0 = SimSpec::new(&case, fig.op, fault, Law::None, plant);
                Some(
                    simulate(&case, &s0)
                        .map_err(|e| e.within(format!("Fig. {} without control", fig.id)))?,
                )
            } else {
                None
            };
            Ok((r, base))
        })
        .collect();
    let mut agree_count = 0;
    writeln!(*rep, "## Figures, {} plant\n", plant.name());
    writeln!(
        *rep,
        "Each figure: `fig_<id>.csv` (the `dfl simulate` columns) and `fig_<id>.svg` (rotor angles relative \
         to the infinite bus; controlled figures also show the uncontrolled run). *Chosen* marks values the \
         seed does not print.\n"
    );
    writeln!(
        *rep,
        "| fig | op | lambda | t1 (s) | t2 (s) | law | seed says | simulator finds | agree |"
    );
    writeln!(*rep, "|---|---|---|---|---|---|---|---|---|");
    let mut notes = Report::default();
    for (fig, run) in figs.iter().zip(runs) {
        let (r, base) = run?;
        let csv = out.join(format!("fig_{}{suffix}.csv", fig.id.replace('.', "_")));
        write_csv(&csv, &r.header, &r.rows)?;
        let (t, d) = angle_columns(&r);
        let mut series: Vec<Series> = d
            .iter()
            .enumerate()
            .map(|(i, di)| Series {
                label: format!("δ{} ({})", i + 1, fig.law.name()),
                x: &t,
                y: di,
            })
            .collect();
        let base_cols = base.as_ref().map(angle_columns);
        if let Some((tb, db)) = &base_cols {
            for (i, di) in db.iter().enumerate() {
                series.push(Series {
                    label: format!("δ{} (no control)", i + 1),
                    x: tb,
                    y: di,
                });
            }
        }
        let title = format!(
            "Fig. {}: {} (op {}, λ = {}, t1 = {} s{}, {} plant)",
            fig.id,
            fig.caption,
            fig.op,
            fig.lambda,
            fig.t1,
            fig.t2.map(|t| format!(", t2 = {t} s")).unwrap_or_default(),
            plant.name()
        );
        let chart = Chart {
            title,
            x_label: "time (s)",
            y_label: "rotor angle relative to the infinite bus (deg)",
            series,
            hlines: vec![],
            markers: vec![],
        };
        write_svg(
            &out.join(format!("fig_{}{suffix}.svg", fig.id.replace('.', "_"))),
            &chart,
        )?;
        let found = if r.stable {
            Claim::Stable
        } else {
            Claim::Unstable
        };
        let agree = found == fig.claim;
        if agree {
            agree_count += 1;
        }
        let (peaks, tail) = swing_summary(&r);
        let mut finds = Report(format!(
            "{}, max separation {:.1} deg, first-swing peaks {} deg",
            if r.stable { "stable" } else { "unstable" },
            r.max_separation_deg,
            peaks
                .iter()
                .map(|p| format!("{p:.1}"))
                .collect::<Vec<_>>()
                .join(" / ")
        ));
        if r.stable {
            write!(
                finds,
                ", last-second swing {} deg",
                tail.iter()
                    .map(|p| format!("{p:.2}"))
                    .collect::<Vec<_>>()
                    .join(" / ")
            );
        }
        if let Some(b) = &base {
            write!(
                finds,
                "; without control: {} (max separation {:.1} deg)",
                if b.stable { "stable" } else { "unstable" },
                b.max_separation_deg
            );
        }
        if r.limited_samples > 0 {
            write!(
                finds,
                "; E_f on a limit at {} of {} samples",
                r.limited_samples,
                r.rows.len()
            );
        }
        writeln!(
            rep,
            "| {} | {} | {} | {} | {} | {} | {}{} | {} | {} |",
            fig.id,
            fig.op,
            fig.lambda,
            fig.t1,
            fig.t2.map(|t| t.to_string()).unwrap_or_else(|| "-".into()),
            fig.law.name(),
            fig.seed_says,
            if fig.chosen.is_empty() {
                String::new()
            } else {
                format!(" (*chosen*: {})", fig.chosen)
            },
            finds.0,
            if agree { "yes" } else { "**no**" }
        );
        if !agree {
            writeln!(
                notes,
                "- Fig. {}: the seed says {}, the simulator finds {}.",
                fig.id,
                if fig.claim == Claim::Stable {
                    "stable"
                } else {
                    "unstable"
                },
                if r.stable { "stable" } else { "unstable" }
            );
        }
    }
    writeln!(
        *rep,
        "\n{agree_count} of {} figures agree with the seed's statement.\n",
        figs.len()
    );
    if !notes.0.is_empty() {
        writeln!(*rep, "Disagreements:\n\n{}", notes.0);
    }

    if plant == ModelKind::TwoAxis {
        writeln!(
            *rep,
            "The two-axis plant uses the stated assumption x_q = x_d, x'_q = x'_d, T'_qo = 0.5 s (docs/physics.md); \
             the seed gives no two-axis data. The proposed law is built for this model: in steady state \
             E_q I_q = P_e only when x_q = x_d (erratum 5 in generated/derivations/errata.md).\n"
        );
    }
    Ok(agree_count)
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    #[command(flatten)]
    pub case: CaseOpt,
}
