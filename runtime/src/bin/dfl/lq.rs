//! `dfl lq`: LQ gains on the DFL-compensated linear model, or the case's gains, and
//! their closed loop.

use crate::args::{CaseOpt, bad, flag};
use crate::out::{fmt_vec, print_json};
use clap::Args;
use dfl_runtime::error::Result;
use dfl_runtime::study::{self};
use serde_json::{Value, json};

#[derive(Args, Debug)]
pub struct LqArgs {
    /// Machine number, 1-based in case order.
    #[arg(long)]
    pub machine: usize,
    /// Diagonal of Q for [Δδ, Δω, ΔP_e], e.g. 500,10,1.
    #[arg(long, value_delimiter = ',')]
    pub q: Option<Vec<f64>>,
    /// R (scalar).
    #[arg(long, default_value_t = 1.0)]
    pub r: f64,
    /// Analyse the case's gain table instead: implied Q11/R, return-difference minimum,
    /// closed loop with omega in rad/s and p.u., the Q = diag(500,10,1), R = 1 gains.
    #[arg(long, conflicts_with = "q")]
    pub check_table: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

pub fn cmd_lq(a: LqArgs) -> Result<i32> {
    let case = a.case.load()?;
    if a.check_table {
        let n = case.machines.len();
        if a.machine == 0 || a.machine > n {
            return Err(bad(format!(
                "--machine {}: the case has machines 1..={n}",
                a.machine
            )));
        }
        let c = dfl_runtime::lq_check::check_table(&case, a.machine - 1)?;
        match a.json {
            // A struct of numbers, strings and arrays: serialization cannot fail.
            true => print_json(&json!(c)),
            false => println!("{}", c.summary()),
        }
        return Ok(0);
    }
    let v = study::lq_report(&case, a.machine, a.q.as_deref(), a.r, &flag)?;
    if a.json {
        print_json(&v);
    } else {
        let num = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
        let gains: Vec<f64> = v["k"]
            .as_array()
            .map(|g| g.iter().map(num).collect())
            .unwrap_or_default();
        let ev: Vec<(f64, f64)> = v["eigenvalues"]
            .as_array()
            .map(|e| e.iter().map(|c| (num(&c[0]), num(&c[1]))).collect())
            .unwrap_or_default();
        let source = v["source"].as_str().unwrap_or("");
        let k = a.machine - 1;
        println!(
            "machine {} ({}): K = [k_delta, k_omega, k_p] = [{}] ({})",
            a.machine,
            case.machines[k].name,
            fmt_vec(&gains, 4),
            if source == "lq" {
                "LQ design"
            } else {
                "case gains"
            }
        );
        println!(
            "closed-loop eigenvalues of A - B K: {}",
            ev.iter()
                .map(|(re, im)| format!("{re:.4}{im:+.4}i"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(0)
}
