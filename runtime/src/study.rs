//! The seed's study scenario (operating point II, fault at `lambda = 0.005` on the case's
//! first fault line, cleared at 0.64 s, sequence II, 5 s, output every 0.01 s): the
//! scenario `dfl bench` times and the criterion benchmarks run.

use crate::case::{Case, FaultScenario, ModelKind};
use crate::error::{Error, Result};
use crate::integrator::Method;
use crate::models::Law;
use crate::scenario::SimSpec;

/// Operating point of the study run.
pub const STUDY_OP: &str = "II";
/// Fault location (fraction of the circuit from its from-bus).
pub const STUDY_LAMBDA: f64 = 0.005;
/// Fault inception (s).
pub const STUDY_T0: f64 = 0.1;
/// Clearing time (s).
pub const STUDY_T1: f64 = 0.64;
/// Horizon (s).
pub const STUDY_T_END: f64 = 5.0;
/// Output step (s).
pub const STUDY_OUT_STEP: f64 = 0.01;

/// The spec of the study run with the given law, plant and tolerances.
pub fn study_spec(
    case: &Case,
    law: Law,
    plant: Option<ModelKind>,
    rtol: f64,
    atol: f64,
) -> Result<SimSpec> {
    case.operating_point(STUDY_OP)?;
    let line = case.faults.first().map(|f| f.line.clone()).ok_or_else(|| {
        Error::bad_input("the case has no fault scenario to take the study's faulted line from")
    })?;
    let fault = FaultScenario {
        name: "study".into(),
        description: String::new(),
        operating_point: None,
        line,
        circuit: 1,
        lambda: STUDY_LAMBDA,
        t0_s: STUDY_T0,
        t1_s: STUDY_T1,
        t2_s: None,
    };
    let mut spec = SimSpec::new(case, STUDY_OP, fault, law, plant);
    spec.t_end = STUDY_T_END;
    spec.out_step = STUDY_OUT_STEP;
    spec.rtol = rtol;
    spec.atol = atol;
    Ok(spec)
}

// ---------------------------------------------------------------------------------------
// Runs from caller options: the checks and the output fields shared by the `dfl` binary
// and the Python package, which differ only in how they name an option (`--lambda`,
// `lam`): the caller passes that naming as `name`.

use crate::case::excess_output_points;
use crate::cct::{CctBracket, critical_clearing_time_scanned};
use crate::disturbance::{BusFault, Disturbance};
use crate::fault_rules::{FaultDatum, violations};
use crate::{controller, init, scenario};
use serde_json::{Value, json};

/// An option of a run, as the caller names it ([`RunOptions`], [`spec_from`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Op,
    Line,
    Circuit,
    /// A fault datum: `t0`, `t1`, `t2`, `lambda` or the horizon.
    Fault(FaultDatum),
    Rtol,
    Atol,
    OutStep,
    /// CCT bisection tolerance.
    Tol,
    /// CCT: longest fault duration searched.
    Max,
    /// LQ: machine number (1-based).
    Machine,
    /// LQ: diagonal of Q.
    Q,
    /// LQ: R.
    R,
    /// Bus of a three-phase bus fault.
    FaultBus,
    /// Fault resistance `r_f`.
    FaultR,
    /// Fault reactance `x_f`.
    FaultX,
    /// Branches opened at the clearing time with a bus fault.
    Open,
    /// A case `[[disturbances]]` entry by name.
    Disturbance,
    /// Machine the reported angles are relative to.
    AngleRef,
    /// Network form (reduced, unreduced, auto).
    Network,
    /// Control law.
    Law,
    /// Machine-model override of every machine.
    Plant,
    /// Screening: the branches whose ends are faulted.
    Branches,
    /// Ranking screen: how many of the worst contingencies get a CCT search.
    Top,
    /// Ranking screen: the fixed clearing time t1 every contingency is run with.
    RankT1,
}

/// A three-phase fault at a bus through `r_f + j x_f`, removed at the clearing time
/// together with opening the branches `open` (reclosed at `t2`).
#[derive(Clone, Debug, PartialEq)]
pub struct BusFaultOptions {
    pub bus: String,
    /// Fault resistance (p.u., >= 0).
    pub r_f: f64,
    /// Fault reactance (p.u.).
    pub x_f: f64,
    /// Branch names (`A-B`, `A-B#2`) opened at the clearing time.
    pub open: Vec<String>,
}

/// The fault and model options of one run (the `dfl simulate` flags but op, lambda, t1).
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub law: Law,
    /// Plant override for every machine; `None`: the case's per-machine models.
    pub plant: Option<ModelKind>,
    /// Reclosing time (sequence I); `None`: sequence II.
    pub t2: Option<f64>,
    pub t0: f64,
    /// Faulted line; `None`: the line of the case's first fault scenario.
    pub line: Option<String>,
    /// Faulted circuit, 1-based.
    pub circuit: usize,
    /// Horizon (s); `None`: the case's.
    pub t_end: Option<f64>,
    pub rtol: f64,
    pub atol: f64,
    /// Integration method.
    pub method: Method,
    /// Output grid step (s); `None`: the case's.
    pub out_step: Option<f64>,
    /// A bus fault instead of a line fault (`line`, `circuit` and `lambda` unused).
    pub bus_fault: Option<BusFaultOptions>,
    /// A case `[[disturbances]]` entry by name: its timed events replace the fault.
    pub disturbance: Option<String>,
    /// Report angles relative to this machine (default: the infinite bus, or the
    /// centre of inertia without one).
    pub angle_ref: Option<String>,
    /// Network form (`--network`): auto (by size, the default), reduced or unreduced.
    pub network: crate::network_dae::NetworkForm,
}

impl Default for RunOptions {
    /// The `dfl simulate` defaults: no law, the case's machine models, sequence II, `t0 = 0.1` s,
    /// circuit 1, the case's horizon and output step, `rtol = 1e-6`, `atol = 1e-7`,
    /// Radau IIA.
    fn default() -> Self {
        RunOptions {
            law: Law::None,
            plant: None,
            t2: None,
            t0: STUDY_T0,
            line: None,
            circuit: 1,
            t_end: None,
            rtol: scenario::DEFAULT_RTOL,
            atol: scenario::DEFAULT_ATOL,
            method: Method::default(),
            out_step: None,
            bus_fault: None,
            disturbance: None,
            angle_ref: None,
            network: crate::network_dae::NetworkForm::default(),
        }
    }
}

/// How a caller names its options.
pub type Names<'a> = &'a dyn Fn(Field) -> &'static str;

/// Check that `op` names an operating point of `case`.
pub fn check_op(case: &Case, op: &str, name: Names) -> Result<()> {
    if case.operating_points.iter().any(|o| o.name == op) {
        return Ok(());
    }
    let names: Vec<&str> = case
        .operating_points
        .iter()
        .map(|o| o.name.as_str())
        .collect();
    Err(Error::bad_input(format!(
        "{} {op}: no such operating point (the case has: {})",
        name(Field::Op),
        names.join(", ")
    )))
}

/// The disturbance of `o`: the case's `[[disturbances]]` entry it names, its bus fault,
/// or a line fault at `lambda` (on its line, or the case's first fault's); a fault is
/// cleared at `t1`. The names are looked up here; the values are checked with the rest
/// of the spec by [`validate`].
pub fn disturbance_from(
    case: &Case,
    o: &RunOptions,
    lambda: Option<f64>,
    t1: f64,
    name: Names,
) -> Result<Disturbance> {
    if let Some(dname) = &o.disturbance {
        let d = case
            .disturbances
            .iter()
            .find(|d| &d.name == dname)
            .ok_or_else(|| {
                let names: Vec<&str> = case.disturbances.iter().map(|d| d.name.as_str()).collect();
                Error::bad_input(format!(
                    "{} {dname}: no such disturbance in the case (disturbances: {})",
                    name(Field::Disturbance),
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ))
            })?;
        return Ok(Disturbance::Events {
            name: d.name.clone(),
            events: d.events.clone(),
        });
    }
    if let Some(bf) = &o.bus_fault {
        return Ok(Disturbance::BusFault(BusFault {
            bus: bf.bus.clone(),
            r_f: bf.r_f,
            x_f: bf.x_f,
            open: bf.open.clone(),
            t0_s: o.t0,
            t1_s: t1,
            t2_s: o.t2,
        }));
    }
    let lambda = lambda.ok_or_else(|| {
        Error::bad_input(format!(
            "{} is required for a line fault (or give {} B, or {} NAME)",
            name(Field::Fault(FaultDatum::Lambda)),
            name(Field::FaultBus),
            name(Field::Disturbance)
        ))
    })?;
    let line = match &o.line {
        Some(l) => l.clone(),
        None => case.faults.first().map(|f| f.line.clone()).ok_or_else(|| {
            Error::bad_input(format!(
                "{} is required: the case has no fault scenario to take the line from",
                name(Field::Line)
            ))
        })?,
    };
    Ok(Disturbance::LineFault(FaultScenario {
        name: "cli".into(),
        description: String::new(),
        operating_point: None,
        line,
        circuit: o.circuit,
        lambda,
        t0_s: o.t0,
        t1_s: t1,
        t2_s: o.t2,
    }))
}

/// Check a line fault's line and circuit.
fn check_line_fault(case: &Case, f: &FaultScenario, name: Names) -> Result<()> {
    let Some(l) = case.line(&f.line) else {
        let names: Vec<&str> = case.lines.iter().map(|l| l.name.as_str()).collect();
        return Err(Error::bad_input(format!(
            "{} {}: no such line in the case (lines: {})",
            name(Field::Line),
            f.line,
            names.join(", ")
        )));
    };
    if f.circuit == 0 || f.circuit > l.circuits {
        return Err(Error::bad_input(format!(
            "{} {}: line `{}` has circuits 1..={} (1-based)",
            name(Field::Circuit),
            f.circuit,
            f.line,
            l.circuits
        )));
    }
    Ok(())
}

/// Check a bus fault: the bus and the opened branches exist, the impedance is finite
/// with `r_f >= 0`.
pub fn check_bus_fault(case: &Case, bf: &BusFault, name: Names) -> Result<()> {
    if case.bus_index(&bf.bus).is_none() {
        return Err(Error::bad_input(format!(
            "{} {}: no such bus in the case",
            name(Field::FaultBus),
            bf.bus
        )));
    }
    if !(bf.r_f.is_finite() && bf.r_f >= 0.0 && bf.x_f.is_finite()) {
        return Err(Error::bad_input(format!(
            "{} {} {} {}: the fault impedance must be finite with r_f >= 0",
            name(Field::FaultR),
            bf.r_f,
            name(Field::FaultX),
            bf.x_f
        )));
    }
    if let Some(b) = bf.open.iter().find(|b| case.branch_refs(b).is_empty()) {
        return Err(Error::bad_input(format!(
            "{} {b}: no such line or transformer in the case (nearest: {})",
            name(Field::Open),
            case.nearest_branch_names(b, 3).join(", ")
        )));
    }
    Ok(())
}

/// Check integrator tolerances.
pub fn check_tolerances(rtol: f64, atol: f64, name: Names) -> Result<()> {
    if !(rtol > 0.0 && rtol < 1.0) {
        return Err(Error::bad_input(format!(
            "{} {rtol}: must be in (0, 1)",
            name(Field::Rtol)
        )));
    }
    if !(atol > 0.0 && atol.is_finite()) {
        return Err(Error::bad_input(format!(
            "{} {atol}: must be positive",
            name(Field::Atol)
        )));
    }
    Ok(())
}

/// Every check of a spec, in one place (the front door: [`spec_from`] calls it, and so
/// should any caller that builds a [`SimSpec`] itself); what runs after it
/// ([`scenario::prepare`], the stage loop, the plant) takes the spec as checked. The
/// messages name the spec's data the way the caller does (`name`).
pub fn validate(case: &Case, spec: &SimSpec, name: Names) -> Result<()> {
    check_op(case, &spec.op, name)?;
    let lambda = match &spec.disturbance {
        Disturbance::LineFault(f) => {
            check_line_fault(case, f, name)?;
            f.lambda
        }
        Disturbance::BusFault(b) => {
            check_bus_fault(case, b, name)?;
            0.0
        }
        // A case's event list was checked with the case (its times are the case's).
        Disturbance::Events { .. } => 0.0,
    };
    let horizon = name(Field::Fault(FaultDatum::Horizon));
    if let Some(t) = spec.disturbance.times() {
        let fname = |d| name(Field::Fault(d)).to_string();
        if let Some(x) = violations(t.t0_s, t.t1_s, t.t2_s, lambda, Some(spec.t_end), fname).first()
        {
            return Err(Error::bad_input(format!(
                "{} {}: {}",
                name(Field::Fault(x.datum)),
                x.value,
                x.rule
            )));
        }
    } else if !(spec.t_end > 0.0 && spec.t_end.is_finite()) {
        return Err(Error::bad_input(format!(
            "{horizon} {}: must be positive",
            spec.t_end
        )));
    }
    check_tolerances(spec.rtol, spec.atol, name)?;
    if !(spec.out_step > 0.0 && spec.out_step.is_finite()) {
        return Err(Error::bad_input(format!(
            "{} {}: must be positive",
            name(Field::OutStep),
            spec.out_step
        )));
    }
    if let Some(points) = excess_output_points(spec.t_end, spec.out_step) {
        return Err(Error::bad_input(format!(
            "{horizon} {} with {} {}: gives {points:.3e} output points; at most {}",
            crate::case::num(spec.t_end),
            name(Field::OutStep),
            crate::case::num(spec.out_step),
            crate::case::MAX_OUTPUT_POINTS
        )));
    }
    if let Some(k) = spec.angle_ref
        && k >= case.machines.len()
    {
        return Err(Error::bad_input(format!(
            "{} {}: the case has machines 1..={}",
            name(Field::AngleRef),
            k + 1,
            case.machines.len()
        )));
    }
    let plant_case = scenario::with_plant(case, spec.plant);
    let law_on = scenario::law_machines(&plant_case, spec.law, spec.gains.is_some());
    for (m, on) in plant_case.machines.iter().zip(law_on) {
        if !on {
            continue;
        }
        if let Some(reason) = spec.law.misfit(m.model) {
            return Err(Error::bad_input(format!(
                "{} {}: cannot control machine {} ({} model): {reason} ({} one-axis or two-axis)",
                name(Field::Law),
                spec.law.name(),
                m.name,
                m.model.name(),
                name(Field::Plant)
            )));
        }
    }
    Ok(())
}

/// The checked spec of one run at operating point `op` with options `o`: a disturbance
/// of the case, a bus fault, or a line fault at `lambda`; cleared at `t1`
/// ([`disturbance_from`], [`validate`]).
pub fn spec_from(
    case: &Case,
    op: &str,
    o: &RunOptions,
    lambda: Option<f64>,
    t1: f64,
    name: Names,
) -> Result<SimSpec> {
    check_op(case, op, name)?;
    let disturbance = disturbance_from(case, o, lambda, t1, name)?;
    let mut spec = SimSpec::new(case, op, disturbance, o.law, o.plant);
    spec.network = o.network;
    if let Some(m) = &o.angle_ref {
        spec.angle_ref = Some(case.machine_index(m).ok_or_else(|| {
            Error::bad_input(format!(
                "{} {m}: no such machine in the case",
                name(Field::AngleRef)
            ))
        })?);
    }
    if let Some(t) = o.t_end {
        spec.t_end = t;
    }
    spec.rtol = o.rtol;
    spec.atol = o.atol;
    spec.method = o.method;
    if let Some(s) = o.out_step {
        spec.out_step = s;
    }
    validate(case, &spec, name)?;
    Ok(spec)
}

/// The `dfl simulate --json` object of a run.
pub fn simulate_summary(r: &scenario::SimResult) -> Value {
    json!({
        "stable": r.stable,
        "max_separation_deg": r.max_separation_deg,
        "delta0_deg": r.delta0_deg,
        "delta_post_deg": r.delta_post_deg,
        "final_deg": r.final_deg,
        "method": r.method.name(),
        "steps": r.stats.accepted,
        "rejected_steps": r.stats.rejected,
        "jacobian_evals": r.stats.jacobian_evals,
        "lu_factorizations": r.stats.lu_factorizations,
        "guard_hits": r.guard_hits,
        "limited_samples": r.limited_samples,
        "limiter_switches": r.limiter_switches,
        "t_unstable": r.t_unstable,
    })
}

/// The `dfl simulate --json` object of a run of `case` under `law`: [`simulate_summary`]
/// with `machines` (the machine names, in the order of the per-machine arrays) and
/// `field_drive` (per machine what drives its field: `exciter <model>`, `law <name>` or
/// `constant`, [`scenario::field_drives`]), `mechanical_drive` (what drives its `P_m`:
/// `governor <model>` or `constant`, [`scenario::mechanical_drives`]) and `law_holds`
/// (`{machine, from_s, to_s}` per stage in which a machine's field was held outside its
/// law's domain).
pub fn simulate_report(case: &Case, law: crate::models::Law, r: &scenario::SimResult) -> Value {
    let mut v = simulate_summary(r);
    v["machines"] = json!(
        case.machines
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
    );
    v["field_drive"] = json!(scenario::field_drives(case, law));
    v["mechanical_drive"] = json!(scenario::mechanical_drives(case));
    v["law_holds"] = json!(
        r.law_holds
            .iter()
            .map(|h| json!({
                "machine": case.machines.get(h.machine).map_or("?", |m| m.name.as_str()),
                "from_s": h.from_s,
                "to_s": h.to_s,
            }))
            .collect::<Vec<_>>()
    );
    v
}

/// The stages in which a machine's field was held outside its law's domain, in words
/// (`G2 from 0.1 s to 0.2 s, ...`), or `None` when there was none.
pub fn law_holds_text(case: &Case, r: &scenario::SimResult) -> Option<String> {
    if r.law_holds.is_empty() {
        return None;
    }
    let list: Vec<String> = r
        .law_holds
        .iter()
        .map(|h| {
            let name = case
                .machines
                .get(h.machine)
                .map_or("?", |m| m.name.as_str());
            format!("{name} from {} s to {} s", h.from_s, h.to_s)
        })
        .collect();
    Some(list.join(", "))
}

/// The intact network's load flow of `case` at operating point `op` (machines without
/// dynamic data as load-flow sources); a failure names the operating point.
pub fn network_load_flow(case: &Case, op: &str) -> Result<crate::loadflow::CaseLoadFlow> {
    crate::loadflow::report::network_load_flow(case, op, &Default::default()).map_err(|e| {
        Error::Init {
            context: format!("operating point {op}"),
            source: e.into(),
        }
    })
}

/// Load flow and machine state of operating point `op` with the `plant` override (`None`:
/// the case's per-machine models): the
/// `dfl loadflow --json` object (`delta_deg`, `e_q_prime`, `e_f`, `p_e`, `q_e`, `v_t`,
/// `seed_delta_deg`, `iterations`, `mismatch`, `buses`: `[{name, v_pu, angle_deg}]`,
/// `q_limited`: the machines that ended on a reactive limit, `slack_moved`: where the
/// slack went when the slack machine ended on one (`null`: it stayed),
/// `machines`: the machine names in the order of the per-machine arrays).
pub fn loadflow_report(
    case: &Case,
    op: &str,
    plant: Option<ModelKind>,
    name: Names,
) -> Result<Value> {
    let case = scenario::with_plant(case, plant);
    check_op(&case, op, name)?;
    if !case.machines_without_dynamics().is_empty() {
        // Machines without dynamic data are load-flow sources: the network's load flow.
        let lf = network_load_flow(&case, op)?;
        return Ok(crate::loadflow::report::network_json(&case, &lf));
    }
    // The machines' steady states need no Kron reduction (dense, and the whole cost of a
    // large system's report): the load flow and each machine's terminal quantities.
    let point = case.operating_point(op)?;
    let eq = init::equilibrium_with(
        &case,
        point,
        &crate::network::Stage::Intact,
        &Default::default(),
        false,
    )
    .map_err(|source| Error::Init {
        context: format!("operating point {op}"),
        source,
    })?;
    let printed: Vec<Option<f64>> = case
        .machines
        .iter()
        .map(|m| point.setpoint(&m.name).and_then(|s| s.delta_deg))
        .collect();
    let m = &eq.machines;
    Ok(json!({
        "delta_deg": eq.deltas_deg(),
        "e_q_prime": m.iter().map(|m| m.e_q_prime).collect::<Vec<_>>(),
        "e_f": m.iter().map(|m| m.e_f).collect::<Vec<_>>(),
        "p_e": m.iter().map(|m| m.p_e).collect::<Vec<_>>(),
        "q_e": m.iter().map(|m| m.q_e).collect::<Vec<_>>(),
        "v_t": m.iter().map(|m| m.v_t.norm()).collect::<Vec<_>>(),
        "machines": case.machines.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(),
        "seed_delta_deg": printed,
        "q_limited": crate::loadflow::report::q_limited_json(&eq.load_flow.q_limited),
        "slack_moved": crate::loadflow::report::slack_moved_json(eq.load_flow.slack_moved.as_ref()),
        "iterations": eq.load_flow.solution.iterations,
        "mismatch": eq.load_flow.solution.max_mismatch,
        "buses": eq.load_flow.bus_voltages().iter().map(|b| json!({
            "name": b.name, "v_pu": b.v_pu, "angle_deg": b.angle_deg,
        })).collect::<Vec<_>>(),
    }))
}

/// CCT bracket of operating point `op`, fault location `lambda`, options `o`, bisection
/// tolerance `tol`, longest duration `max` (s) and `scan` clearing times checked below
/// the bracket ([`critical_clearing_time_scanned`]), checked as `dfl cct` does.
#[allow(clippy::too_many_arguments)]
pub fn cct_checked(
    case: &Case,
    op: &str,
    lambda: Option<f64>,
    o: &RunOptions,
    tol: f64,
    max: f64,
    scan: usize,
    name: Names,
) -> Result<CctBracket> {
    check_cct_search(o, tol, max, name)?;
    let spec = spec_from(case, op, o, lambda, o.t0 + tol, name)?;
    critical_clearing_time_scanned(case, None, &spec, tol, max, scan)
}

/// Check a CCT search: a fault whose clearing time can move (not a case's event list,
/// whose times are fixed), bisection tolerance `tol` and longest duration `max` (s).
pub fn check_cct_search(o: &RunOptions, tol: f64, max: f64, name: Names) -> Result<()> {
    if let Some(d) = &o.disturbance {
        return Err(Error::bad_input(format!(
            "{} {d}: a CCT search varies the clearing time, and a disturbance's times are fixed: give the fault as {} B or {} L",
            name(Field::Disturbance),
            name(Field::FaultBus),
            name(Field::Line)
        )));
    }
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(Error::bad_input(format!(
            "{} {tol}: must be positive",
            name(Field::Tol)
        )));
    }
    if !(max > tol && max.is_finite()) {
        return Err(Error::bad_input(format!(
            "{} {max}: must be larger than {}",
            name(Field::Max),
            name(Field::Tol)
        )));
    }
    Ok(())
}

/// Gains of machine `machine` (1-based) and the closed-loop eigenvalues: an LQ design
/// with `q` (diagonal of Q) and `r`, or the case's gains when `q` is `None`. The
/// `dfl lq --json` object (`k`, `eigenvalues` as `[re, im]` pairs, `source`).
pub fn lq_report(
    case: &Case,
    machine: usize,
    q: Option<&[f64]>,
    r: f64,
    name: Names,
) -> Result<Value> {
    let n = case.machines.len();
    if machine == 0 || machine > n {
        return Err(Error::bad_input(format!(
            "{} {machine}: the case has machines 1..={n}",
            name(Field::Machine)
        )));
    }
    let k = machine - 1;
    let (gains, ev, source) = match q {
        Some(q) => {
            if q.len() != 3 {
                return Err(Error::bad_input(format!(
                    "{}: expected 3 comma-separated values (Δδ, Δω, ΔP_e weights), got {}",
                    name(Field::Q),
                    q.len()
                )));
            }
            let q3 = [q[0], q[1], q[2]];
            if !(r > 0.0 && r.is_finite()) {
                return Err(Error::bad_input(format!(
                    "{} {r}: must be positive",
                    name(Field::R)
                )));
            }
            if let Some(v) = q3.iter().find(|v| !(**v >= 0.0 && v.is_finite())) {
                return Err(Error::bad_input(format!(
                    "{}: entry {v} must be >= 0",
                    name(Field::Q)
                )));
            }
            let d = controller::lq_design(case, k, q3, r)?;
            (d.k, d.eigenvalues, "lq")
        }
        None => {
            let g = controller::case_gains(case, case.omega_0(), k)?;
            (g, controller::closed_loop(case, k, g), "case")
        }
    };
    let evs: Vec<[f64; 2]> = ev.iter().map(|c| [c.re, c.im]).collect();
    Ok(json!({"k": gains, "eigenvalues": evs, "source": source}))
}
