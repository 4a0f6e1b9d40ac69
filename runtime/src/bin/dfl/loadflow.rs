//! `dfl loadflow`: the load flow and the machines' initial state.

use crate::args::{CaseOpt, flag, op_name};
use crate::out::{note_override, print_json};
use clap::Args;
use dfl_runtime::case::ModelKind;
use dfl_runtime::error::Result;
use dfl_runtime::study::{self};

#[derive(Args, Debug)]
pub struct LoadflowArgs {
    /// Operating point name (I or II in the study case); optional when the case has
    /// only one.
    #[arg(long)]
    pub op: Option<String>,
    #[command(flatten)]
    pub case: CaseOpt,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Machine model of every machine, used to derive the internal state (default: each
    /// machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
}

pub fn cmd_loadflow(a: LoadflowArgs) -> Result<i32> {
    let loaded = a.case.load_any()?;
    note_override(&loaded, a.plant);
    let plant_name = dfl_runtime::scenario::plant_name(&loaded, a.plant);
    let op_name = op_name(&loaded, &a.op)?;
    if a.json {
        print_json(&study::loadflow_report(&loaded, &op_name, a.plant, &flag)?);
        return Ok(0);
    }
    if !loaded.machines_without_dynamics().is_empty() {
        return crate::network_loadflow::print_network_load_flow(&loaded, &op_name);
    }
    let v = study::loadflow_report(&loaded, &op_name, a.plant, &flag)?;
    let col = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .map(|xs| xs.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
            .unwrap_or_default()
    };
    let (delta, e_q_prime, e_f) = (col("delta_deg"), col("e_q_prime"), col("e_f"));
    let (p_e, q_e, v_t) = (col("p_e"), col("q_e"), col("v_t"));
    let printed: Vec<Option<f64>> = v["seed_delta_deg"]
        .as_array()
        .map(|xs| xs.iter().map(|x| x.as_f64()).collect())
        .unwrap_or_default();
    println!(
        "load flow, operating point {} ({} plant): {} iterations, mismatch {:.1e}",
        op_name,
        plant_name,
        v["iterations"],
        v["mismatch"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "{:<8} {:>12} {:>12} {:>10} {:>10} {:>10} {:>10} {:>8}",
        "machine", "delta_deg", "seed_deg", "E'_q", "E_f", "P_e", "Q_e", "|V_t|"
    );
    for (k, m) in loaded.machines.iter().enumerate() {
        println!(
            "{:<8} {:>12.4} {:>12} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>8.4}",
            m.name,
            delta[k],
            printed[k]
                .map(|d| format!("{d:.3}"))
                .unwrap_or_else(|| "-".into()),
            e_q_prime[k],
            e_f[k],
            p_e[k],
            q_e[k],
            v_t[k]
        );
    }
    if loaded.infinite_bus.is_some() {
        println!(
            "angles relative to the infinite bus; the seed's printed angles are not an equilibrium of its model (docs/physics.md)"
        );
    } else {
        println!("angles in the load flow's frame (the slack machine's bus at its given angle)");
    }
    crate::network_loadflow::print_q_limited(&v["q_limited"]);
    crate::network_loadflow::print_slack_moved(&v["slack_moved"], &loaded);
    Ok(0)
}
