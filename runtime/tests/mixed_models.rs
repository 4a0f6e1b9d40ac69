//! Mixed machine models in one case: each machine keeps the model its case
//! entry names, and a mixed run equals the same machines run on uniform plants where
//! that is exact. The study network is cut into two machines that each see only the
//! infinite bus (the H1-H2 line removed, a second H1-INF circuit added), so the reduced network has no
//! machine-machine coupling and every machine's trajectory depends on its own model only.

use dfl_runtime::case::{Case, FaultScenario, ModelKind};
use dfl_runtime::plant::Law;
use dfl_runtime::scenario::{SimResult, SimSpec, overridden_models, plant_name, simulate};

/// The study case with decoupled machines, `G1` on `m1`, `G2` on `m2`.
fn decoupled(m1: ModelKind, m2: ModelKind) -> Case {
    let mut case = Case::default_study();
    case.lines.retain(|l| l.name != "H1-H2");
    for l in &mut case.lines {
        if l.name == "H1-INF" {
            l.circuits = 2;
        }
    }
    case.faults.clear();
    case.machines[0].model = m1;
    case.machines[1].model = m2;
    // Two-axis data that differ from the one-axis reduction (x'_q != x'_d).
    case.machines[1].x_q_prime_pu = Some(0.45);
    case.validate().expect("decoupled case is valid");
    case
}

fn fault() -> FaultScenario {
    FaultScenario {
        name: "h1-inf".into(),
        description: String::new(),
        operating_point: None,
        line: "H1-INF".into(),
        circuit: 1,
        lambda: 0.3,
        t0_s: 0.1,
        t1_s: 0.25,
        t2_s: None,
    }
}

fn run(case: &Case, law: Law) -> SimResult {
    let mut spec = SimSpec::new(case, "II", fault(), law, None);
    spec.t_end = 3.0;
    spec.rtol = 1e-10;
    spec.atol = 1e-12;
    simulate(case, &spec).expect("simulation")
}

fn column(r: &SimResult, name: &str) -> Vec<f64> {
    let k = r
        .header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", r.header));
    r.rows.iter().map(|row| row[k]).collect()
}

/// Machine `i`'s columns of `mixed` equal those of `alone` (the same machine on a
/// uniform plant) to `tol` (relative to 1).
fn same_machine(mixed: &SimResult, alone: &SimResult, i: usize, what: &str) {
    assert_eq!(mixed.rows.len(), alone.rows.len());
    for q in [
        "delta_{i}_deg",
        "omega_{i}",
        "e_q_prime_{i}",
        "e_f_{i}",
        "p_e_{i}",
    ] {
        let name = q.replace("{i}", &i.to_string());
        let (a, b) = (column(mixed, &name), column(alone, &name));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
            .fold(0.0, f64::max);
        assert!(worst < 1e-7, "{what}: {name} differs by {worst:e}");
    }
}

#[test]
fn mixed_classical_and_two_axis_equal_the_machines_run_on_uniform_plants() {
    use ModelKind::{Classical, TwoAxis};
    let mixed = run(&decoupled(Classical, TwoAxis), Law::None);
    let classical = run(&decoupled(Classical, Classical), Law::None);
    let two_axis = run(&decoupled(TwoAxis, TwoAxis), Law::None);
    assert!(mixed.header.iter().any(|h| h == "e_d_prime_2"));
    // The fault on H1-INF moves G1; G2 sees only the infinite bus.
    let d1 = column(&mixed, "delta_1_deg");
    assert!(
        d1.iter().fold(0.0f64, |m, v| m.max(*v)) - d1[0] > 1.0,
        "G1 should swing"
    );
    same_machine(&mixed, &classical, 1, "G1 classical");
    same_machine(&mixed, &two_axis, 2, "G2 two-axis");
    // The classical machine has no E'_d: its column is 0.
    assert!(column(&mixed, "e_d_prime_1").iter().all(|v| *v == 0.0));
}

#[test]
fn mixed_one_axis_and_two_axis_under_a_law_equal_the_uniform_plants() {
    use ModelKind::{OneAxis, TwoAxis};
    // The proposed law measures the current rates: the algebraic loop of the mixed plant.
    for law in [Law::Existing, Law::Proposed] {
        let mixed = run(&decoupled(OneAxis, TwoAxis), law);
        let one = run(&decoupled(OneAxis, OneAxis), law);
        let two = run(&decoupled(TwoAxis, TwoAxis), law);
        same_machine(&mixed, &one, 1, &format!("G1 one-axis, law {}", law.name()));
        same_machine(&mixed, &two, 2, &format!("G2 two-axis, law {}", law.name()));
    }
}

#[test]
fn the_plant_flag_overrides_the_case_models_and_says_so() {
    let case = decoupled(ModelKind::Classical, ModelKind::TwoAxis);
    assert_eq!(plant_name(&case, None), "mixed (G1 classical, G2 two-axis)");
    assert_eq!(plant_name(&case, Some(ModelKind::OneAxis)), "one-axis");
    // G2 is already two-axis: only G1 changes.
    assert_eq!(
        overridden_models(&case, Some(ModelKind::TwoAxis)),
        ["G1 classical"]
    );
    assert!(overridden_models(&case, None).is_empty());
    // A law on a classical machine is refused, naming the machine.
    let spec = SimSpec::new(&case, "II", fault(), Law::Proposed, None);
    let err = simulate(&case, &spec).unwrap_err().to_string();
    assert!(
        err.contains("machine G1") && err.contains("classical"),
        "{err}"
    );
    // With the override every machine is one-axis (no E'_d columns).
    let mut spec = SimSpec::new(&case, "II", fault(), Law::None, Some(ModelKind::OneAxis));
    spec.t_end = 0.5;
    let r = simulate(&case, &spec).unwrap();
    assert!(!r.header.iter().any(|h| h.starts_with("e_d_prime")));
}
