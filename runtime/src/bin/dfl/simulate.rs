//! `dfl simulate`: one disturbance, its output table, plot and summary.

use crate::args::{CaseOpt, FaultArgs, flag, op_name};
use crate::out::{EXIT_CHECK_FAILED, fmt_vec, note_override, print_json};
use clap::Args;
use dfl_runtime::disturbance::Disturbance;
use dfl_runtime::error::Result;
use dfl_runtime::models::Law;
use dfl_runtime::output::write_csv;
use dfl_runtime::plot::{angle_columns, power_angle_chart, write_svg};
use dfl_runtime::scenario::LawAngleReference::CentreOfInertia;
use dfl_runtime::scenario::simulate;
use dfl_runtime::study::{self};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Line-fault location as a fraction of the circuit from its from-bus (0..=1).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Clearing time t1 (s): the faulted circuit (or the --open branches) is opened.
    #[arg(long, required_unless_present = "disturbance")]
    pub t1: Option<f64>,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Output grid step (s); default from the case (0.01 s).
    #[arg(long)]
    pub out_step: Option<f64>,
    /// Write the trajectory as CSV.
    #[arg(long, value_name = "F.csv")]
    pub out: Option<PathBuf>,
    /// Write a power-angle plot as SVG.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Exit with code 1 if the run is unstable.
    #[arg(long)]
    pub require_stable: bool,
    /// Extra columns of --out: `all` adds every unknown of every control component
    /// (exciter, governor, stabilizer states and algebraic variables), named
    /// `<variable>_<machine number>`.
    #[arg(long, value_enum, value_name = "WHICH")]
    pub states: Option<StatesArg>,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// `dfl simulate --states`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatesArg {
    /// Every control component's unknowns.
    All,
}

pub fn cmd_simulate(a: SimulateArgs) -> Result<i32> {
    let case = a.case.load()?;
    note_override(&case, a.fault.plant);
    let op = op_name(&case, &a.op)?;
    let spec = study::spec_from(
        &case,
        &op,
        &a.fault.options(a.out_step),
        a.lambda,
        a.t1.unwrap_or(0.0),
        &flag,
    )?;
    let mut spec = spec;
    spec.component_columns = a.states == Some(StatesArg::All);
    // The output table is read by --out and --plot, and by the count of samples on an
    // E_f limit that a law's run reports; without them it is not built (on a large
    // system its rows, the plant evaluated at every output point, are a tenth of a run).
    spec.record_rows = a.out.is_some() || a.plot.is_some() || spec.law != Law::None;
    let r = simulate(&case, &spec)?;
    let drives = dfl_runtime::scenario::field_drives(&case, spec.law);
    let machines: Vec<&str> = case.machines.iter().map(|m| m.name.as_str()).collect();
    if let Some(p) = &a.out {
        write_csv(p, &r.header, &r.rows)?;
    }
    if let Some(p) = &a.plot {
        let (t, d) = angle_columns(&r);
        let fault = match &spec.disturbance {
            Disturbance::LineFault(f) => format!(
                "λ = {}, t1 = {} s, sequence {}",
                f.lambda,
                f.t1_s,
                if f.t2_s.is_some() { "I" } else { "II" }
            ),
            Disturbance::BusFault(b) => format!("fault at bus {}, t1 = {} s", b.bus, b.t1_s),
            Disturbance::Events { name, .. } => format!("disturbance {name}"),
        };
        let title = format!(
            "op {}, {fault}, law {}, {} plant",
            spec.op,
            spec.law.name(),
            dfl_runtime::scenario::plant_name(&case, spec.plant)
        );
        write_svg(p, &power_angle_chart(title, &t, &d))?;
    }
    if a.json {
        print_json(&study::simulate_report(&case, spec.law, &r));
    } else {
        // "G1: law proposed, G2: ..." for one list of drives in machine order.
        let per_machine = |ds: &[String]| -> String {
            let list: Vec<String> = machines
                .iter()
                .zip(ds)
                .map(|(m, d)| format!("{m}: {d}"))
                .collect();
            list.join(", ")
        };
        eprintln!("field voltage: {}", per_machine(&drives));
        if let Some(h) = study::law_holds_text(&case, &r) {
            eprintln!(
                "field held outside the law's domain (its loop factor zero in that network): {h}"
            );
        }
        let mech = dfl_runtime::scenario::mechanical_drives(&case);
        if mech.iter().any(|d| d != "constant") {
            eprintln!("mechanical power: {}", per_machine(&mech));
        }
        println!(
            "{}: max separation {:.3} deg{}",
            if r.stable { "stable" } else { "UNSTABLE" },
            r.max_separation_deg,
            r.t_unstable
                .map(|t| format!(", exceeds the limit at t = {t:.2} s"))
                .unwrap_or_default()
        );
        if spec.law != Law::None
            && dfl_runtime::scenario::law_angle_reference(&case) == CentreOfInertia
        {
            println!(
                "law angle reference: {}",
                dfl_runtime::scenario::law_angle_reference(&case).describe()
            );
        }
        println!("pre-fault delta (deg): {}", fmt_vec(&r.delta0_deg, 4));
        println!(
            "post-fault equilibrium delta (deg): {}",
            fmt_vec(&r.delta_post_deg, 4)
        );
        println!(
            "final delta at t = {} s (deg): {}",
            r.t_final,
            fmt_vec(&r.final_deg, 4)
        );
        println!(
            "integrator: {} steps ({} rejected), {} Jacobians, {} LU; law guard hits {}, samples on an E_f limit {}",
            r.stats.accepted,
            r.stats.rejected,
            r.stats.jacobian_evals,
            r.stats.lu_factorizations,
            r.guard_hits,
            r.limited_samples
        );
    }
    Ok(if a.require_stable && !r.stable {
        EXIT_CHECK_FAILED
    } else {
        0
    })
}
