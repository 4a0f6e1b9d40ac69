//! Real networks as distributed, without dynamic data: MATPOWER's `case_ACTIVSg2000.m`
//! (2,000 buses, 432 generators in service; `runtime/cases/activsg2000/`) imports to a
//! load-flow-only case with no NaN written, its load flow with the generators' reactive
//! limits reproduces the solved state stored in the file, and a dynamic study refuses
//! the case naming the machines without data. MATPOWER's `case_ACTIVSg10k.m` (10,000
//! buses, 1,937 generators in service, phase shifters, series capacitors, negative
//! winding resistances; `runtime/cases/activsg10k/`) the same way. PSS/E RAW files of
//! revision 34 as PSS/E 34.6 wrote them (IEEE 14, ACTIVSg2000; `runtime/cases/raw34/`):
//! their load flow reproduces the solved state stored in the file.

use std::path::{Path, PathBuf};

use dfl_runtime::case::{Case, CaseError};
use dfl_runtime::import::{ImportOptions, Imported, import_file};
use dfl_runtime::loadflow::{Options, solve_case};
use dfl_runtime::network::{Network, Stage};
use num_complex::Complex64;

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn activsg2000() -> Imported {
    let path = cases_dir().join("activsg2000/case_ACTIVSg2000.m");
    import_file(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The file's stored bus voltages (VM p.u., VA deg) by bus name, parsed here from the
/// `mpc.bus` matrix directly (columns `bus_i ... Vm Va`), independently of the importer.
fn stored_voltages(file: &str) -> Vec<(String, f64, f64)> {
    let text = std::fs::read_to_string(cases_dir().join(file)).unwrap();
    let start = text.find("mpc.bus = [").unwrap();
    let end = start + text[start..].find("];").unwrap();
    text[start..end]
        .lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.trim().trim_end_matches(';').split_whitespace().collect();
            (c.len() >= 9).then(|| {
                (
                    c[0].to_string(),
                    c[7].parse().unwrap(),
                    c[8].parse().unwrap(),
                )
            })
        })
        .collect()
}

/// The largest active and reactive mismatch (MW, MVAr) of voltages `v` (by node) in the
/// imported case's network with its generators' file Pg, Qg and loads, the slack bus
/// left out (how far the stored state is from a solution of the file's own data), and
/// the signed sum of the active mismatches over every bus (MW).
fn mismatch_mw(case: &Case, net: &Network, v: &[Complex64]) -> (f64, f64, f64) {
    let n = net.nodes().len();
    let mut cur = vec![Complex64::new(0.0, 0.0); n];
    for (r, c, y) in net.ybus_entries() {
        cur[r] += y * v[c];
    }
    let mut spec = vec![Complex64::new(0.0, 0.0); n];
    let op = &case.operating_points[0];
    for m in &case.machines {
        let sp = op.setpoint(&m.name).unwrap();
        let k = net.node_index(&m.bus).unwrap();
        spec[k] += Complex64::new(sp.p_m_pu, sp.q_pu.unwrap());
    }
    for l in &case.loads {
        let k = net.node_index(&l.bus).unwrap();
        spec[k] -= Complex64::new(l.p_pu, l.q_pu);
    }
    let slack = net
        .node_index(
            &case
                .machine(&case.slack.as_ref().unwrap().machine)
                .unwrap()
                .bus,
        )
        .unwrap();
    let (mut p, mut q) = (0.0_f64, 0.0_f64);
    let mut total = 0.0;
    for k in 0..n {
        total += (spec[k] - v[k] * cur[k].conj()).re * case.base_mva;
    }
    for k in (0..n).filter(|&k| k != slack) {
        let d = (spec[k] - v[k] * cur[k].conj()) * case.base_mva;
        p = p.max(d.re.abs());
        q = q.max(d.im.abs());
    }
    (p, q, total)
}

#[test]
fn activsg2000_load_flow_matches_the_stored_solution_with_q_limits() {
    let imp = activsg2000();
    let case = &imp.case;
    assert_eq!(case.buses.len(), 2000);
    assert_eq!(case.machines.len(), 432);
    // Load-flow only: every machine lacks dynamics, and nothing NaN is written.
    assert_eq!(case.machines_without_dynamics().len(), 432);
    assert_eq!(imp.missing.len(), 432);
    let text = imp.to_toml().unwrap();
    assert!(
        !text.to_ascii_lowercase().contains("nan"),
        "NaN in the case"
    );
    let back = Case::from_toml_str_checked(&text).unwrap_or_else(|e| panic!("{e}"));
    // (Debug form: the dynamic data not given are NaN in memory, and NaN != NaN.)
    assert!(
        format!("{back:?}") == format!("{case:?}"),
        "round trip differs"
    );

    let stored = stored_voltages("activsg2000/case_ACTIVSg2000.m");
    assert_eq!(stored.len(), 2000);
    let op = case.operating_point("base").unwrap();

    // The stored state solves the file's own data (Pg, Qg per generator) to 0.06 MW.
    let net = Network::new(case, &Stage::Intact).unwrap();
    let mut v = vec![Complex64::new(0.0, 0.0); net.nodes().len()];
    for (name, vm, va) in &stored {
        v[net.node_index(name).unwrap()] = Complex64::from_polar(*vm, va.to_radians());
    }
    let (p_mm, q_mm, imbalance) = mismatch_mw(case, &net, &v);
    println!(
        "stored state: largest mismatch {p_mm:.4} MW, {q_mm:.4} MVAr; the mismatches sum to {imbalance:.3} MW"
    );
    assert!(p_mm < 0.06 && q_mm < 0.06, "{p_mm} MW, {q_mm} MVAr");

    let lf = solve_case(case, op, &Stage::Intact, &Options::default()).unwrap();
    let mut dvm = 0.0_f64;
    let solved = lf.bus_voltages();
    let slack = &case.slack.as_ref().unwrap().machine;
    let slack_bus = &case.machine(slack).unwrap().bus;
    let mut dva: Vec<f64> = Vec::new();
    for (name, vm, va) in &stored {
        let b = solved.iter().find(|b| &b.name == name).unwrap();
        dvm = dvm.max((b.v_pu - vm).abs());
        if name != slack_bus {
            dva.push(b.angle_deg - va);
        }
    }
    let lo = dva.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = dva.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let shift = 0.5 * (lo + hi);
    let p_slack_file = 1236.1; // the file's Pg of the slack generator (bus 7098)
    let p_slack = lf.machines[case.machine_index(slack).unwrap()].s.re * case.base_mva;
    println!(
        "with Q limits: {} iterations, max |dVM| = {dvm:.2e} p.u.; VA - stored in [{lo:.4}, {hi:.4}] deg \
         (the slack bus 0), i.e. {shift:.4} deg +- {:.4}; slack P {p_slack:.2} MW (file {p_slack_file}); {} machines on a limit",
        lf.solution.iterations,
        0.5 * (hi - lo),
        lf.q_limited.len()
    );
    assert!(dvm < 1e-4, "VM differs by {dvm}");
    // The stored state leaves the imbalance above (its bus mismatches' sum) to the
    // slack, which takes it as extra generation; that flow out of the slack bus shifts
    // every other angle by one common amount. Up to that shift, the angles agree within
    // 0.01 deg.
    assert!(
        (p_slack - p_slack_file + imbalance).abs() < 0.2,
        "slack P {p_slack} vs {p_slack_file} - ({imbalance})"
    );
    assert!(shift.abs() < 0.05, "common shift {shift} deg");
    assert!(0.5 * (hi - lo) < 0.01, "VA spread {lo}..{hi} deg");
    assert!(!lf.q_limited.is_empty());
    for q in &lf.q_limited {
        let m = case.machine(&q.machine).unwrap();
        let limit = match q.limit {
            dfl_runtime::loadflow::q_limits::Limit::Max => m.q_max_mvar,
            dfl_runtime::loadflow::q_limits::Limit::Min => m.q_min_mvar,
        };
        assert!((q.q_mvar - limit.unwrap()).abs() < 1e-6, "{q:?}");
    }

    // Without the limits the generators hold voltages their limits do not allow: the
    // stored state is not reproduced.
    let free = Options {
        q_limits: false,
        ..Options::default()
    };
    let lf = solve_case(case, op, &Stage::Intact, &free).unwrap();
    assert!(lf.q_limited.is_empty());
    let dvm_free = stored
        .iter()
        .map(|(name, vm, _)| {
            let b = lf
                .bus_voltages()
                .into_iter()
                .find(|b| &b.name == name)
                .unwrap();
            (b.v_pu - vm).abs()
        })
        .fold(0.0_f64, f64::max);
    println!("without Q limits: max |dVM| = {dvm_free:.2e} p.u.");
    assert!(dvm_free > 1e-3, "{dvm_free}");
}

/// ACTIVSg10k: the load flow with reactive limits (from the DC load flow's angles: the
/// flat start is too far, a -26 deg phase shifter among its branches) reproduces the
/// file's solved state, VM within 1e-4 p.u. and VA within 0.01 deg, every machine on a
/// limit at it.
#[test]
fn activsg10k_load_flow_matches_the_stored_solution_with_q_limits() {
    let path = cases_dir().join("activsg10k/case_ACTIVSg10k.m");
    let imp = import_file(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let case = &imp.case;
    assert_eq!(case.buses.len(), 10000);
    assert_eq!(case.machines.len(), 1937);
    assert!(
        case.transformers.iter().any(|t| t.r_pu < 0.0),
        "negative winding resistance"
    );
    assert!(case.transformers.iter().any(|t| t.phase_shift_deg != 0.0));
    let op = case.operating_point("base").unwrap();
    let lf = solve_case(case, op, &Stage::Intact, &Options::default()).unwrap();
    let solved: std::collections::HashMap<String, (f64, f64)> = lf
        .bus_voltages()
        .into_iter()
        .map(|b| (b.name, (b.v_pu, b.angle_deg)))
        .collect();
    let stored = stored_voltages("activsg10k/case_ACTIVSg10k.m");
    assert_eq!(stored.len(), 10000);
    let (mut dvm, mut dva) = (0.0_f64, 0.0_f64);
    for (name, vm, va) in &stored {
        let (v, a) = solved[name];
        dvm = dvm.max((v - vm).abs());
        dva = dva.max((a - va).abs());
    }
    println!(
        "ACTIVSg10k with Q limits: {} iterations (last round), mismatch {:.1e} p.u., max |dVM| = {dvm:.2e} p.u., max |dVA| = {dva:.4} deg; {} machines on a limit",
        lf.solution.iterations,
        lf.solution.max_mismatch,
        lf.q_limited.len()
    );
    assert!(dvm < 1e-4, "VM differs by {dvm}");
    assert!(dva < 0.01, "VA differs by {dva} deg");
    for q in &lf.q_limited {
        let m = case.machine(&q.machine).unwrap();
        let limit = match q.limit {
            dfl_runtime::loadflow::q_limits::Limit::Max => m.q_max_mvar,
            dfl_runtime::loadflow::q_limits::Limit::Min => m.q_min_mvar,
        };
        assert!((q.q_mvar - limit.unwrap()).abs() < 1e-6, "{q:?}");
    }
}

#[test]
fn a_dynamic_study_refuses_a_load_flow_only_case_naming_its_machines() {
    let imp = activsg2000();
    let e = dfl_runtime::init::initialize(&imp.case, "base").unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(
            &e,
            dfl_runtime::init::InitError::Case(CaseError::NoDynamics { machines, total })
                if machines.len() == 432 && *total == 432
        ),
        "{text}"
    );
    assert!(text.contains(&imp.case.machines[0].name), "{text}");
    assert!(
        text.contains("a DYR file's machine records") && text.contains("stated default dynamics"),
        "{text}"
    );
    assert!(!text.contains("--"), "the library names no flags: {text}");
}

fn three_bus(opts: &ImportOptions) -> Imported {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("import/tests/files/three_bus_as_distributed.m");
    import_file(&path, opts).unwrap_or_else(|e| panic!("{e}"))
}

/// A file as distributed (mBase = 0, an out-of-service generator, two generators on one
/// bus, a series capacitor, parallel circuits, a phase-shifting tap) imports to a valid
/// load-flow-only case; its load flow splits bus 2's reactive power as the file's Qg
/// says, and `--default-dynamics` gives each machine the stated data of its fuel.
#[test]
fn a_file_as_distributed_imports_solves_and_splits_q_as_the_file() {
    let imp = three_bus(&ImportOptions::default());
    let w = imp.warnings.join("\n");
    assert!(
        w.contains("mBase = 0: not positive, the system base 100 MVA is used"),
        "{w}"
    );
    assert!(
        w.contains("generator at bus 2 id '2' is out of service"),
        "{w}"
    );
    let case = &imp.case;
    case.validate().unwrap();
    assert_eq!(case.machines.len(), 3);
    assert!(
        case.lines.iter().any(|l| l.x_pu < 0.0),
        "the series capacitor"
    );
    let op = case.operating_point("base").unwrap();
    let lf = solve_case(case, op, &Stage::Intact, &Options::default()).unwrap();
    assert!(lf.solution.max_mismatch < 1e-10);
    // Bus 2: G2#1 (Qg 30 MVAr, mBase 0 -> 100 MVA) and G2#3 (Qg 5, mBase 50) share the
    // bus's Q: each its own Qg and the rest by MVA base (100 : 50).
    let (a, b) = (&lf.machines[1], &lf.machines[2]);
    assert_eq!((a.name.as_str(), b.name.as_str()), ("G2#1", "G2#3"));
    let total = (a.s.im + b.s.im) * 100.0;
    let rest = total - (30.0 + 5.0);
    assert!((a.s.im * 100.0 - (30.0 + rest * 100.0 / 150.0)).abs() < 1e-9);
    assert!((b.s.im * 100.0 - (5.0 + rest * 50.0 / 150.0)).abs() < 1e-9);
    println!(
        "bus 2: Q = {total:.3} MVAr split {:.3} + {:.3}",
        a.s.im * 100.0,
        b.s.im * 100.0
    );

    let with = three_bus(&ImportOptions {
        default_dynamics: Some(dfl_runtime::import::DefaultDynamics::OneAxis),
        ..ImportOptions::default()
    });
    with.case.validate().unwrap();
    with.case.require_dynamics().unwrap();
    assert!(with.missing.is_empty());
    let h: Vec<f64> = with.case.machines.iter().map(|m| m.h_s).collect();
    assert_eq!(
        h,
        [4.0, 3.0, 4.0],
        "coal, hydro, solar (the stated default)"
    );
    let text = with.to_toml().unwrap();
    assert!(
        text.contains("# DEFAULT DYNAMICS, ASSUMED, NOT DATA"),
        "{text}"
    );
    assert!(
        text.contains("stated default, a two-pole thermal unit"),
        "{text}"
    );
    // The case with default dynamics initializes (a dynamic study can start).
    let back = Case::from_toml_str_checked(&text).unwrap();
    dfl_runtime::init::initialize(&back, "base").unwrap();
}

/// The solved bus voltages stored in a PSS/E RAW file (VM p.u., VA deg by bus name), read
/// here from its bus data directly (`I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA`,
/// between the lines that begin and end the bus data), independently of the importer.
fn stored_raw_voltages(file: &str) -> Vec<(String, f64, f64)> {
    let text = std::fs::read_to_string(cases_dir().join(file)).unwrap();
    let mut lines = text.lines().skip_while(|l| !l.contains("BEGIN BUS DATA"));
    lines.next();
    lines
        .take_while(|l| !l.trim_start().starts_with("0 /"))
        .filter(|l| !l.starts_with("@!"))
        .map(|l| {
            let c: Vec<&str> = l.split(',').map(str::trim).collect();
            (
                c[0].to_string(),
                c[7].parse().unwrap(),
                c[8].parse().unwrap(),
            )
        })
        .collect()
}

/// A RAW file of revision 34 as PSS/E 34.6 wrote it, imported and solved with the
/// generators' reactive limits as PSS/E solved it, its swing bus not held to them (the
/// slack machine's limits lifted): the largest |dVM| (p.u.) and |dVA| (deg) from the
/// file's stored solution, the stored state's largest bus mismatch (MW, MVAr; slack left
/// out), and the machines that end on a limit.
fn raw34_against_its_stored_solution(file: &str) -> (Imported, f64, f64, (f64, f64), Vec<String>) {
    let imp = import_file(&cases_dir().join(file), &ImportOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut swing_free = imp.case.clone();
    let slack = swing_free.slack.as_ref().unwrap().machine.clone();
    let k = swing_free.machine_index(&slack).unwrap();
    swing_free.machines[k].q_max_mvar = None;
    swing_free.machines[k].q_min_mvar = None;
    let case = &swing_free;
    let stored = stored_raw_voltages(file);
    assert_eq!(stored.len(), case.buses.len());
    let net = Network::new(case, &Stage::Intact).unwrap();
    let mut v = vec![Complex64::new(0.0, 0.0); net.nodes().len()];
    for (name, vm, va) in &stored {
        v[net.node_index(name).unwrap()] = Complex64::from_polar(*vm, va.to_radians());
    }
    let (p_mm, q_mm, _) = mismatch_mw(case, &net, &v);
    let op = case.operating_point("base").unwrap();
    let lf = solve_case(case, op, &Stage::Intact, &Options::default()).unwrap();
    let solved: std::collections::HashMap<String, (f64, f64)> = lf
        .bus_voltages()
        .into_iter()
        .map(|b| (b.name, (b.v_pu, b.angle_deg)))
        .collect();
    let (mut dvm, mut dva) = (0.0_f64, 0.0_f64);
    for (name, vm, va) in &stored {
        let (v, a) = solved[name];
        dvm = dvm.max((v - vm).abs());
        dva = dva.max((a - va).abs());
    }
    let limited = lf.q_limited.iter().map(|q| q.machine.clone()).collect();
    println!(
        "{file}: stored state mismatch {p_mm:.4} MW, {q_mm:.4} MVAr; load flow {} iterations, max |dVM| = {dvm:.2e} p.u., max |dVA| = {dva:.4} deg; {} machines on a limit",
        lf.solution.iterations,
        lf.q_limited.len()
    );
    (imp, dvm, dva, (p_mm, q_mm), limited)
}

/// IEEE 14 as PSS/E 34.6 wrote it (revision 34; a phase shifter 5-6 of 2.541 deg): the
/// load flow with the swing bus free, as PSS/E's, reproduces the stored VM and VA to
/// their printed digits, with the two machines the file has at a reactive limit (G2 at
/// QT = 50 MVAr, G6 at QB = -6 MVAr) on that limit. The stored solution has the slack
/// machine G1 below its QB = 0 (-8.3 MVAr): held to its limits, as MATPOWER's `runpf`
/// holds a slack, G1 ends on `q_min` and the slack moves to bus 3 (G3), the first bus
/// holding its voltage after the first round (G2, at bus 2, reached its QT in that round).
#[test]
fn ieee14_raw34_load_flow_matches_the_stored_solution() {
    let (imp, dvm, dva, (p_mm, q_mm), mut limited) =
        raw34_against_its_stored_solution("raw34/ieee-14-bus_d_rename_lodf.raw");
    assert_eq!(imp.case.buses.len(), 14);
    assert!(p_mm < 0.01 && q_mm < 0.01, "{p_mm} MW, {q_mm} MVAr");
    assert!(dvm < 2e-5, "VM differs by {dvm}");
    assert!(dva < 1e-3, "VA differs by {dva} deg");
    limited.sort();
    assert_eq!(limited, ["G2", "G6"]);

    let case = &imp.case;
    let op = case.operating_point("base").unwrap();
    let lf = solve_case(case, op, &Stage::Intact, &Options::default()).unwrap();
    let moved = lf.slack_moved.as_ref().expect("the slack moved");
    assert_eq!((moved.bus.as_str(), moved.machine.as_str()), ("3", "G3"));
    let on_limit: Vec<(&str, &str)> = lf
        .q_limited
        .iter()
        .map(|q| (q.machine.as_str(), q.limit.name()))
        .collect();
    assert_eq!(on_limit, [("G1", "q_min"), ("G6", "q_min")]);
    assert!(lf.q_limited[0].q_mvar.abs() < 1e-9, "{:?}", lf.q_limited[0]);
    // The angles stay in the frame of bus 1 at its given angle.
    let b1 = lf
        .bus_voltages()
        .into_iter()
        .find(|b| b.name == "1")
        .unwrap();
    let given = case.slack.as_ref().unwrap().angle_deg;
    assert!(
        (b1.angle_deg - given).abs() < 1e-12,
        "{} vs {given}",
        b1.angle_deg
    );
}

/// ACTIVSg2000 as PSS/E 34.6 wrote it (revision 34: 2,000 buses, 544 generators, 861
/// transformers, 150 switched shunts in service, at their stored susceptance): the load flow with
/// reactive limits reproduces the stored VM and VA.
#[test]
fn activsg2000_raw34_load_flow_matches_the_stored_solution() {
    let (imp, dvm, dva, (p_mm, q_mm), limited) =
        raw34_against_its_stored_solution("raw34/ACTIVSg2000_rename.raw");
    assert_eq!(imp.case.buses.len(), 2000);
    assert_eq!(imp.case.machines.len(), 432);
    // The stored state solves the file's own data to 0.25 MW and 1.7 MVAr at every bus.
    assert!(p_mm < 0.25 && q_mm < 1.7, "{p_mm} MW, {q_mm} MVAr");
    assert!(dvm < 5e-5, "VM differs by {dvm}");
    assert!(dva < 2e-3, "VA differs by {dva} deg");
    assert!(!limited.is_empty());
}
