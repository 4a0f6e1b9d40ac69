//! The two network forms (issue 12, "Large systems"): the Kron-reduced dense admittance
//! and the unreduced form (bus voltages as algebraic unknowns, sparse Jacobian, sparse
//! LU) give the same trajectories, on WSCC 9 (classical), IEEE 39 with GENROU as
//! two-axis, and a synthetic 30-machine case with a line fault and a bus fault.
//!
//! Both forms are run at a tight tolerance (`rtol = atol = 1e-11`) so that what remains
//! of their difference is the integration error of each, far below the 1e-6 deg bound;
//! at the default tolerance they differ by about the tolerance (different unknowns,
//! hence different error norms and step sequences).

use dfl_numerics::radau5::DaeSystem;
use dfl_runtime::case::Case;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::scenario::{
    SimResult, SimSpec, build_unreduced_plant, initial_unreduced_vector, prepare, simulate_prepared,
};
use dfl_runtime::study::{self, BusFaultOptions, RunOptions};
use std::path::PathBuf;

fn case(rel: &str) -> Case {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(rel);
    Case::load(p).unwrap()
}

fn run(c: &Case, spec: &SimSpec, form: NetworkForm) -> SimResult {
    let mut s = spec.clone();
    s.network = form;
    let prep = prepare(c, &s).unwrap();
    assert_eq!(
        prep.unreduced.is_some(),
        form == NetworkForm::Unreduced,
        "{form:?}"
    );
    simulate_prepared(&prep, &s).unwrap()
}

/// Largest difference of the angle columns (deg) of the two forms' runs of `spec`, with
/// a check that the run swings (the comparison is not of two flat lines).
fn max_dev_deg(c: &Case, spec: &SimSpec) -> f64 {
    let mut spec = spec.clone();
    spec.rtol = 1e-11;
    spec.atol = 1e-11;
    let a = run(c, &spec, NetworkForm::Reduced);
    let b = run(c, &spec, NetworkForm::Unreduced);
    assert_eq!(a.rows.len(), b.rows.len());
    assert!(a.rows.len() > 10);
    let n = a.delta0_deg.len();
    let (mut dev, mut swing) = (0.0f64, 0.0f64);
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for k in 1..=n {
            dev = dev.max((ra[k] - rb[k]).abs());
            swing = swing.max((ra[k] - a.rows[0][k]).abs());
        }
    }
    assert!(swing > 1.0, "the run should swing: {swing} deg");
    eprintln!("max deviation {dev:.3e} deg, swing {swing:.1} deg");
    dev
}

fn bus_fault_spec(c: &Case, bus: &str, open: &[&str], t_end: f64) -> SimSpec {
    let o = RunOptions {
        t_end: Some(t_end),
        bus_fault: Some(BusFaultOptions {
            bus: bus.into(),
            r_f: 0.0,
            x_f: 0.0,
            open: open.iter().map(|s| s.to_string()).collect(),
        }),
        ..RunOptions::default()
    };
    let op = c.operating_points[0].name.clone();
    study::spec_from(c, &op, &o, None, 0.15, &|_| "field").unwrap()
}

#[test]
fn wscc9_classical_bus_fault_same_in_both_forms() {
    let c = case("wscc9/wscc9.toml");
    let spec = bus_fault_spec(&c, "7", &["7-5"], 2.0);
    let dev = max_dev_deg(&c, &spec);
    assert!(dev <= 1e-6, "WSCC 9: {dev} deg");
}

#[test]
fn ieee39_two_axis_bus_fault_same_in_both_forms() {
    let c = case("ieee39/ieee39_genrou.toml");
    let spec = bus_fault_spec(&c, "16", &["16-17"], 1.5);
    let dev = max_dev_deg(&c, &spec);
    assert!(dev <= 1e-6, "IEEE 39 two-axis: {dev} deg");
}

#[test]
fn synthetic_30_line_and_bus_faults_same_in_both_forms() {
    let c = dfl_runtime::synthetic::synthetic_case(30, dfl_runtime::synthetic::DEFAULT_SEED);
    // The case's line fault (ring-1 at lambda 0.5: a fault node), sequence II.
    let fault = c.faults[0].clone();
    let mut line = SimSpec::new(&c, "I", fault, Law::None, None);
    line.t_end = 1.5;
    let dev = max_dev_deg(&c, &line);
    assert!(dev <= 1e-6, "synthetic 30, line fault: {dev} deg");
    // A bolted bus fault at an HT bus, cleared without opening anything.
    let bus = bus_fault_spec(&c, "H7", &[], 1.5);
    let dev = max_dev_deg(&c, &bus);
    assert!(dev <= 1e-6, "synthetic 30, bus fault: {dev} deg");
}

/// The sparse Jacobian of the unreduced form against central differences of its
/// residual, in every stage of a line-fault run of IEEE 39 (two-axis, with ψ unknowns).
#[test]
fn unreduced_jacobian_matches_differences() {
    let c = case("ieee39/ieee39_genrou.toml");
    let o = RunOptions {
        t_end: Some(1.0),
        network: NetworkForm::Unreduced,
        line: Some(c.lines[3].name.clone()),
        ..RunOptions::default()
    };
    let op = c.operating_points[0].name.clone();
    let spec = study::spec_from(&c, &op, &o, Some(0.3), 0.2, &|_| "field").unwrap();
    let prep = prepare(&c, &spec).unwrap();
    let mut plant = build_unreduced_plant(&prep, &spec).unwrap();
    let mut y = initial_unreduced_vector(&prep, &plant);
    // Voltages and ψ away from zero so that every term is exercised.
    for (k, v) in y.iter_mut().enumerate().skip(plant.layout.n_diff) {
        *v = 0.3 + 0.01 * (k % 17) as f64;
    }
    let n = plant.n();
    let pattern = plant.jacobian_pattern().unwrap().clone();
    for stage in 0..prep.stages.len() {
        plant.set_stage(stage);
        let mut vals = vec![0.0; pattern.nnz()];
        plant.sparse_jacobian(0.0, &y, &mut vals).unwrap();
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        let mut worst = 0.0f64;
        for c in 0..n {
            let h = 1e-6 * (1.0 + y[c].abs());
            let mut yp = y.clone();
            yp[c] += h;
            let mut ym = y.clone();
            ym[c] -= h;
            plant.residual(0.0, &yp, &mut fp).unwrap();
            plant.residual(0.0, &ym, &mut fm).unwrap();
            for r in 0..n {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                let an = pattern.position(r, c).map_or(0.0, |k| vals[k]);
                worst = worst.max((fd - an).abs() / (1.0 + an.abs()));
            }
        }
        assert!(worst < 1e-6, "stage {stage}: worst difference {worst}");
    }
}

#[test]
fn unreduced_form_refuses_a_law_and_auto_picks_by_size() {
    let c = Case::default_study();
    let mut spec = SimSpec::new(&c, "II", c.faults[0].clone(), Law::Proposed, None);
    spec.network = NetworkForm::Unreduced;
    let err = prepare(&c, &spec)
        .err()
        .expect("a law in the unreduced form");
    assert!(err.to_string().contains("--network unreduced"), "{err}");
    assert_eq!(
        NetworkForm::Auto.resolve(3, Law::None),
        NetworkForm::Reduced
    );
    assert_eq!(
        NetworkForm::Auto.resolve(
            dfl_runtime::network_dae::AUTO_UNREDUCED_MIN_MACHINES,
            Law::None
        ),
        NetworkForm::Unreduced
    );
    assert_eq!(
        NetworkForm::Auto.resolve(1000, Law::Proposed),
        NetworkForm::Reduced
    );
}

/// `dfl simulate --network`: the unreduced form on the command line agrees with the
/// reduced one (default tolerances: to about the tolerance), and a law in the unreduced
/// form is bad input (exit 2) naming the flag.
#[test]
fn cli_network_flag() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9.toml");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--case",
            path.to_str().unwrap(),
            "--fault-bus",
            "7",
            "--t0",
            "0.1",
            "--t1",
            "0.15",
            "--open",
            "7-5",
            "--tend",
            "1",
            "--json",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
            .args(&args)
            .output()
            .unwrap()
    };
    let json = |o: &std::process::Output| -> serde_json::Value {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let a = json(&run(&[]));
    let b = json(&run(&["--network", "unreduced"]));
    let sep = |v: &serde_json::Value| v["max_separation_deg"].as_f64().unwrap();
    assert!(sep(&a) > 20.0, "{a}");
    assert!((sep(&a) - sep(&b)).abs() < 1e-2, "{a}\n{b}");
    let bad = run(&["--network", "unreduced", "--law", "proposed"]);
    assert_eq!(bad.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("--network unreduced"), "{msg}");
}
