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
        let per_machine = |ds: &[String]| drives_text(&machines, ds);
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
        println!(
            "pre-fault delta (deg): {}",
            angles_text(&machines, &r.delta0_deg)
        );
        println!(
            "post-fault equilibrium delta (deg): {}",
            angles_text(&machines, &r.delta_post_deg)
        );
        println!(
            "final delta at t = {} s (deg): {}",
            r.t_final,
            angles_text(&machines, &r.final_deg)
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

/// Up to this many machines, the drives and angles are listed machine by machine.
const DRIVES_LISTED: usize = 12;

/// One angle per machine in words: the values in machine order for a few machines; for
/// more, their count and range with the machines at its ends (`--json` and `--out` hold
/// every machine's).
fn angles_text(machines: &[&str], deg: &[f64]) -> String {
    if deg.len() <= DRIVES_LISTED || deg.len() != machines.len() {
        return fmt_vec(deg, 4);
    }
    let (mut lo, mut hi) = (0, 0);
    for (k, v) in deg.iter().enumerate() {
        if *v < deg[lo] {
            lo = k;
        }
        if *v > deg[hi] {
            hi = k;
        }
    }
    format!(
        "{} machines from {:.4} ({}) to {:.4} ({}); every machine's in --json or --out",
        deg.len(),
        deg[lo],
        machines[lo],
        deg[hi],
        machines[hi]
    )
}
/// Names shown per drive in the grouped form.
const NAMES_PER_DRIVE: usize = 6;

/// One list of drives in words: "G1: law proposed, G2: ..." in machine order for a few
/// machines; for more, grouped by drive in order of first appearance, "constant on 432
/// machines (G1004, G1006, ... and 426 more)" (`--json` lists every machine).
fn drives_text(machines: &[&str], drives: &[String]) -> String {
    if machines.len() <= DRIVES_LISTED {
        let list: Vec<String> = machines
            .iter()
            .zip(drives)
            .map(|(m, d)| format!("{m}: {d}"))
            .collect();
        return list.join(", ");
    }
    let mut groups: Vec<(&str, Vec<&str>)> = Vec::new();
    for (m, d) in machines.iter().zip(drives) {
        match groups.iter_mut().find(|(g, _)| *g == d.as_str()) {
            Some((_, names)) => names.push(m),
            None => groups.push((d, vec![m])),
        }
    }
    let text: Vec<String> = groups
        .iter()
        .map(|(d, names)| {
            let shown = names[..names.len().min(NAMES_PER_DRIVE)].join(", ");
            let more = names.len().saturating_sub(NAMES_PER_DRIVE);
            let tail = if more > 0 {
                format!(", ... and {more} more")
            } else {
                String::new()
            };
            let count = if names.len() == machines.len() {
                format!("all {} machines", names.len())
            } else {
                format!("{} machines", names.len())
            };
            format!("{d} on {count} ({shown}{tail})")
        })
        .collect();
    text.join("; ")
}

#[cfg(test)]
mod tests {
    use super::{angles_text, drives_text};

    fn names(n: usize) -> Vec<String> {
        (1..=n).map(|i| format!("G{i}")).collect()
    }

    fn refs(v: &[String]) -> Vec<&str> {
        v.iter().map(String::as_str).collect()
    }

    #[test]
    fn many_angles_are_a_range_with_its_machines() {
        let m = names(3);
        assert_eq!(
            angles_text(&refs(&m), &[1.0, -2.5, 3.0]),
            "1.0000, -2.5000, 3.0000"
        );
        let m = names(20);
        let mut deg: Vec<f64> = (0..20).map(|k| k as f64).collect();
        deg[7] = -16.5;
        assert_eq!(
            angles_text(&refs(&m), &deg),
            "20 machines from -16.5000 (G8) to 19.0000 (G20); every machine's in --json or --out"
        );
    }

    #[test]
    fn a_few_machines_are_listed_one_by_one() {
        let m = names(3);
        let d = vec![
            "law proposed".to_string(),
            "constant".into(),
            "law proposed".into(),
        ];
        assert_eq!(
            drives_text(&refs(&m), &d),
            "G1: law proposed, G2: constant, G3: law proposed"
        );
    }

    #[test]
    fn many_machines_are_grouped_by_drive() {
        let m = names(20);
        let mut d = vec!["constant".to_string(); 20];
        d[2] = "exciter esst3a".into();
        d[9] = "exciter esst3a".into();
        assert_eq!(
            drives_text(&refs(&m), &d),
            "constant on 18 machines (G1, G2, G4, G5, G6, G7, ... and 12 more); \
             exciter esst3a on 2 machines (G3, G10)"
        );
        assert_eq!(
            drives_text(&refs(&m), &vec!["constant".to_string(); 20]),
            "constant on all 20 machines (G1, G2, G3, G4, G5, G6, ... and 14 more)"
        );
    }
}
