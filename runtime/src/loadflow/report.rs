//! The load flow of a case as data for a report: bus voltages, each machine's terminal
//! power and voltage, the machines on a reactive limit. For every case, with or
//! without dynamic data (the network's load flow needs none).

use serde_json::{Value, json};

use super::{CaseLoadFlow, Options, QLimited, SlackMoved, solve_case};
use crate::case::Case;
use crate::network::Stage;

/// The intact network's load flow of `case` at operating point `op_name`.
pub fn network_load_flow(
    case: &Case,
    op_name: &str,
    opts: &Options,
) -> Result<CaseLoadFlow, super::LoadFlowError> {
    let op = case.operating_point(op_name)?;
    solve_case(case, op, &Stage::Intact, opts)
}

/// The machines on a reactive limit as JSON objects (`machine`, `bus`, `limit` =
/// `"q_max"`/`"q_min"`, `q_mvar`, `v_pu`, `v_set_pu`).
pub fn q_limited_json(q: &[QLimited]) -> Value {
    Value::Array(
        q.iter()
            .map(|q| {
                json!({
                    "machine": q.machine, "bus": q.bus, "limit": q.limit.name(),
                    "q_mvar": q.q_mvar, "v_pu": q.v_pu, "v_set_pu": q.v_set_pu,
                })
            })
            .collect(),
    )
}

/// Where the slack moved ([`CaseLoadFlow::slack_moved`]) as JSON: `null` when it
/// stayed, else an object with `bus` and `machine` (the slack machine's bus ended on a
/// reactive limit: `q_limited` lists it).
pub fn slack_moved_json(m: Option<&SlackMoved>) -> Value {
    m.map_or(
        Value::Null,
        |m| json!({ "bus": m.bus, "machine": m.machine }),
    )
}

/// The load flow `lf` of `case` as one JSON object, the machines as columns as in the
/// dynamic report (`dfl loadflow --json` of a case with dynamics): `network_only`
/// (true), `iterations`, `mismatch`, `buses` (`name`, `v_pu`, `angle_deg`), `machines`
/// (the names, in case order) and per machine `bus`, `p_e`, `q_e` (p.u. on the system
/// base), `p_mw`, `q_mvar`, `v_t` (p.u.), `v_angle_deg`; `q_limited`
/// ([`q_limited_json`]), `slack_moved` ([`slack_moved_json`]), `slack_mw`, `slack_mvar`
/// (at the bus holding the slack).
pub fn network_json(case: &Case, lf: &CaseLoadFlow) -> Value {
    let s = case.base_mva;
    let col =
        |f: &dyn Fn(&super::MachineTerminal) -> f64| lf.machines.iter().map(f).collect::<Vec<_>>();
    json!({
        "network_only": true,
        "iterations": lf.solution.iterations,
        "mismatch": lf.solution.max_mismatch,
        "buses": lf.bus_voltages().iter().map(|b| json!({
            "name": b.name, "v_pu": b.v_pu, "angle_deg": b.angle_deg,
        })).collect::<Vec<_>>(),
        "machines": case.machines.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(),
        "bus": case.machines.iter().map(|m| m.bus.as_str()).collect::<Vec<_>>(),
        "p_e": col(&|t| t.s.re),
        "q_e": col(&|t| t.s.im),
        "p_mw": col(&|t| t.s.re * s),
        "q_mvar": col(&|t| t.s.im * s),
        "v_t": col(&|t| t.v.norm()),
        "v_angle_deg": col(&|t| t.v.arg().to_degrees()),
        "q_limited": q_limited_json(&lf.q_limited),
        "slack_moved": slack_moved_json(lf.slack_moved.as_ref()),
        "slack_mw": lf.slack_power.re * s,
        "slack_mvar": lf.slack_power.im * s,
    })
}
