//! `dfl loadflow` on the network alone: for a case whose machines (some or all) have
//! no dynamic data, the bus voltages and each machine's terminal power; for every case,
//! the machines that ended on a reactive limit.

use dfl_runtime::case::Case;
use dfl_runtime::error::Result;
use dfl_runtime::loadflow::report::network_load_flow;
use dfl_runtime::loadflow::{CaseLoadFlow, Options};

fn solve(case: &Case, op: &str) -> Result<CaseLoadFlow> {
    network_load_flow(case, op, &Options::default()).map_err(|e| dfl_runtime::error::Error::Init {
        context: format!("operating point {op}"),
        source: e.into(),
    })
}

/// The network's load flow of `case` at `op`: a table of the machines and a summary of
/// the buses (`--json`: [`dfl_runtime::study::loadflow_report`]).
pub fn print_network_load_flow(case: &Case, op: &str) -> Result<i32> {
    let lf = solve(case, op)?;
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
    println!(
        "{} buses: |V| from {lo:.4} to {hi:.4} p.u.; slack {:.3} MW, {:.3} MVAr (--json for every bus)",
        buses.len(),
        lf.slack_power.re * s,
        lf.slack_power.im * s
    );
    print_q_limited(&lf);
    Ok(0)
}

/// Print the machines on a reactive limit in the load flow of `case` at `op`.
pub fn print_q_limits_of(case: &Case, op: &str) -> Result<()> {
    print_q_limited(&solve(case, op)?);
    Ok(())
}

fn print_q_limited(lf: &CaseLoadFlow) {
    if lf.q_limited.is_empty() {
        return;
    }
    println!(
        "{} machines on a reactive limit (their buses hold Q, not |V|; --no-q-limits to lift them):",
        lf.q_limited.len()
    );
    for q in &lf.q_limited {
        println!(
            "  {} at bus {}: {} = {:.3} MVAr, |V| = {:.4} (set point {:.4})",
            q.machine,
            q.bus,
            q.limit.name(),
            q.q_mvar,
            q.v_pu,
            q.v_set_pu
        );
    }
}
