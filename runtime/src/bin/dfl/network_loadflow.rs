//! `dfl loadflow` on the network alone: for a case whose machines (some or all) have
//! no dynamic data, the bus voltages and each machine's terminal power; for every case,
//! the machines that ended on a reactive limit.

use dfl_runtime::case::Case;
use dfl_runtime::error::Result;

/// The network's load flow of `case` at `op`: a table of the machines and a summary of
/// the buses (`--json`: [`dfl_runtime::study::loadflow_report`]).
pub fn print_network_load_flow(case: &Case, op: &str) -> Result<i32> {
    let lf = dfl_runtime::study::network_load_flow(case, op)?;
    let without = case.machines_without_dynamics().len();
    println!(
        "load flow, operating point {op} (network only: {without} of {} machines have no dynamic data): {} iterations, mismatch {:.1e}",
        case.machines.len(),
        lf.solution.iterations,
        lf.solution.max_mismatch
    );
    println!(
        "{:<10} {:>8} {:>12} {:>12} {:>8} {:>10}",
        "machine", "bus", "P_MW", "Q_MVAr", "|V_t|", "angle_deg"
    );
    let s = case.base_mva;
    for (t, m) in lf.machines.iter().zip(&case.machines) {
        println!(
            "{:<10} {:>8} {:>12.3} {:>12.3} {:>8.4} {:>10.4}",
            t.name,
            m.bus,
            t.s.re * s,
            t.s.im * s,
            t.v.norm(),
            t.v.arg().to_degrees()
        );
    }
    let buses = lf.bus_voltages();
    let (lo, hi) = buses
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.v_pu), b.max(x.v_pu))
        });
    let at = lf
        .slack_moved
        .as_ref()
        .map(|m| format!(" at bus {}", m.bus))
        .unwrap_or_default();
    println!(
        "{} buses: |V| from {lo:.4} to {hi:.4} p.u.; slack{at} {:.3} MW, {:.3} MVAr (--json for every bus)",
        buses.len(),
        lf.slack_power.re * s,
        lf.slack_power.im * s
    );
    print_q_limited(&dfl_runtime::loadflow::report::q_limited_json(
        &lf.q_limited,
    ));
    print_slack_moved(
        &dfl_runtime::loadflow::report::slack_moved_json(lf.slack_moved.as_ref()),
        case,
    );
    Ok(0)
}

/// Print where the slack went when the slack machine ended on a reactive limit, as the
/// report's `slack_moved` object ([`dfl_runtime::loadflow::report::slack_moved_json`])
/// says (nothing when it stayed).
pub fn print_slack_moved(slack_moved: &serde_json::Value, case: &Case) {
    if slack_moved.is_null() {
        return;
    }
    let given = case.slack.as_ref().map_or("", |s| s.machine.as_str());
    println!(
        "the slack machine {given} is on a reactive limit: the slack moved to bus {} (machine {}); angles still in the frame of {given}'s bus at its given angle",
        slack_moved["bus"].as_str().unwrap_or_default(),
        slack_moved["machine"].as_str().unwrap_or_default()
    );
}

/// Print the machines on a reactive limit, as the report's `q_limited` array
/// ([`dfl_runtime::loadflow::report::q_limited_json`]) lists them.
pub fn print_q_limited(q_limited: &serde_json::Value) {
    let Some(rows) = q_limited.as_array().filter(|r| !r.is_empty()) else {
        return;
    };
    println!(
        "{} machines on a reactive limit (their buses hold Q, not |V|; --no-q-limits to lift them):",
        rows.len()
    );
    let num = |q: &serde_json::Value, k: &str| q[k].as_f64().unwrap_or(f64::NAN);
    for q in rows {
        println!(
            "  {} at bus {}: {} = {:.3} MVAr, |V| = {:.4} (set point {:.4})",
            q["machine"].as_str().unwrap_or_default(),
            q["bus"].as_str().unwrap_or_default(),
            q["limit"].as_str().unwrap_or_default(),
            num(q, "q_mvar"),
            num(q, "v_pu"),
            num(q, "v_set_pu")
        );
    }
}
