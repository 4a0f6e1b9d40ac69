//! `dfl cct`: the critical clearing time by bisection on t1, at one or several fault
//! locations.

use crate::args::{CaseOpt, FaultArgs, bad, flag, op_name, parse_grid, spec_from};
use crate::out::{note_override, print_json};
use clap::Args;
use dfl_runtime::cct::{CctBracket, critical_clearing_time_scanned};
use dfl_runtime::error::Result;
use dfl_runtime::models::Law;
use dfl_runtime::plot::write_svg;
use dfl_runtime::scenario::LawAngleReference::CentreOfInertia;
use dfl_runtime::study::{self};
use serde_json::{Value, json};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CctArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Line-fault location (fraction of the circuit from its from-bus): one value L, or a
    /// curve `A:B:N` (N points from A to B) or `a,b,c`, one bisected CCT per λ.
    #[arg(long, value_name = "L|A:B:N")]
    pub lambda: Option<String>,
    #[command(flatten)]
    pub fault: FaultArgs,
    /// Bisection tolerance on t1 (s).
    #[arg(long, default_value_t = 1e-4)]
    pub tol: f64,
    /// Longest fault duration searched, t1 - t0 (s).
    #[arg(long, default_value_t = 3.0)]
    pub max: f64,
    /// Clearing times checked below the bisection's stable end, evenly spaced from t0: an
    /// unstable one means stability is not monotone in t1, and the earlier boundary is
    /// bisected (a warning names both clearing times). 0: bisection only.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub scan: usize,
    /// `{lower_s, upper_s, simulations, scan, non_monotone}` (one λ) or an array of
    /// `{lambda, lower_s, upper_s, simulations, scan, non_monotone}` (a λ curve);
    /// `lower_s`/`upper_s` are the last stable and first unstable clearing time t1 (s from
    /// t = 0), `upper_s` null when stable to t0 + --max; `non_monotone` is null or
    /// `{unstable_s, stable_s}` (an unstable t1 the scan found below a stable one).
    #[arg(long)]
    pub json: bool,
    /// With a λ curve: an SVG plot of the CCT against λ (a PNG for a `.png` path).
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub case: CaseOpt,
}

/// `--lambda` of `dfl cct`: one value (the single-λ output) or a curve.
fn cct_lambdas(s: &Option<String>) -> Result<(Option<Vec<f64>>, bool)> {
    let Some(s) = s else { return Ok((None, false)) };
    let curve = s.contains(':') || s.contains(',');
    let v = parse_grid("--lambda", s)?;
    if curve && let Some(l) = v.iter().find(|l| !(0.0..=1.0).contains(*l)) {
        return Err(bad(format!("--lambda {s}: {l} is outside [0, 1]")));
    }
    Ok((Some(v), curve))
}

pub fn cmd_cct(a: CctArgs) -> Result<i32> {
    let case = a.case.load()?;
    note_override(&case, a.fault.plant);
    study::check_cct_search(&a.fault.options(None), a.tol, a.max, &flag)?;
    let op = op_name(&case, &a.op)?;
    let (lambdas, curve) = cct_lambdas(&a.lambda)?;
    if curve && a.fault.fault_bus.is_some() {
        return Err(bad(
            "--lambda A:B:N is a curve along a faulted line: not with --fault-bus",
        ));
    }
    if a.plot.is_some() && !curve {
        return Err(bad("--plot is for a λ curve (--lambda A:B:N)"));
    }
    let fault_name = |l: Option<f64>| {
        a.fault
            .fault_bus
            .as_ref()
            .map(|b| format!("bus {b}"))
            .unwrap_or_else(|| format!("λ = {}", l.unwrap_or(f64::NAN)))
    };
    let law_ref = match a.fault.law {
        Law::None => String::new(),
        _ if dfl_runtime::scenario::law_angle_reference(&case) != CentreOfInertia => String::new(),
        _ => format!(
            "law angle reference: {}\n",
            dfl_runtime::scenario::law_angle_reference(&case).describe()
        ),
    };
    let f = |v: Option<f64>| {
        v.map(|x| format!("{x:.5} s"))
            .unwrap_or_else(|| "none".into())
    };
    if !curve {
        let lambda = lambdas.as_ref().map(|v| v[0]);
        let spec = spec_from(&case, &op, &a.fault, lambda, a.fault.t0 + a.tol)?;
        let b = critical_clearing_time_scanned(&case, None, &spec, a.tol, a.max, a.scan)?;
        warn_non_monotone(&b, &fault_name(lambda));
        if a.json {
            print_json(&bracket_json(None, &b));
        } else {
            print!("{law_ref}");
            println!(
                "CCT bracket (op {}, fault {}, law {}, {} plant): last stable t1 = {}, first unstable t1 = {} ({} simulations)",
                op,
                fault_name(lambda),
                a.fault.law.name(),
                dfl_runtime::scenario::plant_name(&case, a.fault.plant),
                f(b.lower_s),
                f(b.upper_s),
                b.simulations
            );
        }
        return Ok(0);
    }
    let lambdas = lambdas.unwrap_or_default();
    let mut rows = Vec::with_capacity(lambdas.len());
    for &l in &lambdas {
        let spec = spec_from(&case, &op, &a.fault, Some(l), a.fault.t0 + a.tol)?;
        let b = critical_clearing_time_scanned(&case, None, &spec, a.tol, a.max, a.scan)
            .map_err(|e| e.within(format!("λ = {l}")))?;
        warn_non_monotone(&b, &fault_name(Some(l)));
        rows.push((l, b));
    }
    if let Some(p) = &a.plot {
        use dfl_runtime::plot::{Chart, Marker, Markers, Series};
        let (x, y): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .filter(|(_, b)| b.upper_s.is_some())
            .map(|(l, b)| (*l, b.lower_s.unwrap_or(a.fault.t0)))
            .unzip();
        let stable: Vec<String> = rows
            .iter()
            .filter(|(_, b)| b.upper_s.is_none())
            .map(|(l, _)| format!("{l}"))
            .collect();
        let title = format!(
            "critical clearing time along the line, op {op}, law {}, {} plant{}",
            a.fault.law.name(),
            dfl_runtime::scenario::plant_name(&case, a.fault.plant),
            if stable.is_empty() {
                String::new()
            } else {
                format!(" (stable to the limit at λ = {})", stable.join(", "))
            }
        );
        let chart = Chart {
            title,
            x_label: "fault location λ (from the line's from bus)",
            y_label: "critical clearing time t1 (s)",
            series: vec![Series {
                label: "last stable t1".into(),
                x: &x,
                y: &y,
            }],
            hlines: vec![(a.fault.t0 + a.max, "search limit t0 + max".into())],
            markers: vec![Markers {
                label: "stable to the limit (every t1 up to t0 + max stable)".into(),
                shape: Marker::Up,
                points: rows
                    .iter()
                    .filter(|(_, b)| b.upper_s.is_none())
                    .map(|(l, _)| (0, *l, a.fault.t0 + a.max))
                    .collect(),
            }]
            .into_iter()
            .filter(|m| !m.points.is_empty())
            .collect(),
        };
        write_svg(p, &chart)?;
    }
    if a.json {
        let v: Vec<Value> = rows
            .iter()
            .map(|(l, b)| bracket_json(Some(*l), b))
            .collect();
        print_json(&Value::Array(v));
    } else {
        print!("{law_ref}");
        println!(
            "CCT curve (op {}, law {}, {} plant): clearing time t1 by bisection to {} s, searched to t1 = {} s",
            op,
            a.fault.law.name(),
            dfl_runtime::scenario::plant_name(&case, a.fault.plant),
            a.tol,
            a.fault.t0 + a.max
        );
        println!(
            "{:>10} {:>18} {:>20} {:>12}",
            "lambda", "last stable t1", "first unstable t1", "simulations"
        );
        for (l, b) in &rows {
            let stable_to = b.upper_s.is_none();
            println!(
                "{:>10} {:>18} {:>20} {:>12}",
                format!("{l:.4}"),
                f(b.lower_s),
                if stable_to {
                    "stable to the limit".to_string()
                } else {
                    f(b.upper_s)
                },
                b.simulations
            );
        }
    }
    Ok(0)
}

/// One bracket as `--json` gives it (with `lambda` on a curve).
fn bracket_json(lambda: Option<f64>, b: &CctBracket) -> Value {
    let mut v = json!({
        "lower_s": b.lower_s,
        "upper_s": b.upper_s,
        "simulations": b.simulations,
        "scan": b.scan,
        "non_monotone": b.non_monotone,
    });
    if let Some(l) = lambda {
        v["lambda"] = json!(l);
    }
    v
}

/// The warning of a search whose scan found stability not monotone in t1.
fn warn_non_monotone(b: &CctBracket, fault: &str) {
    if let Some(n) = &b.non_monotone {
        eprintln!(
            "warning: fault {fault}: {n:.5}; the bracket is that of the earliest boundary found"
        );
    }
}
