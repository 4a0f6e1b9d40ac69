//! The two network forms (docs/numerics.md, "Large systems"): the Kron-reduced dense admittance
//! and the unreduced form (bus voltages as algebraic unknowns, sparse Jacobian, sparse
//! LU) give the same trajectories, on WSCC 9 (classical), IEEE 39 with GENROU as
//! two-axis, and a synthetic 30-machine case with a line fault and a bus fault.
//!
//! Both forms are run at a tight tolerance (`rtol = atol = 1e-11`) so that what remains
//! of their difference is the integration error of each, far below the 1e-6 deg bound;
//! at the default tolerance they differ by about the tolerance (different unknowns,
//! hence different error norms and step sequences).

use dfl_runtime::case::Case;
use dfl_runtime::init::Equilibrium;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::scenario::{
    SimResult, SimSpec, build_unreduced_plant, initial_unreduced_vector, prepare, simulate_prepared,
};
use dfl_runtime::study::{self, BusFaultOptions, RunOptions};
use std::path::PathBuf;

mod common;
use common::check_sparse_jacobian;

fn case(rel: &str) -> Case {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(rel);
    Case::load(p).unwrap()
}

/// `spec` in `form`, on Radau IIA in both forms (the default method would take the BDF on
/// some unreduced runs: the comparison is of the forms, not of the methods).
fn run(c: &Case, spec: &SimSpec, form: NetworkForm) -> SimResult {
    let mut s = spec.clone();
    s.network = form;
    s.method = Method::Radau5;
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

/// Largest differences of the two forms' runs of `spec` at the tolerance `tol` (rtol =
/// atol): of the angle columns (deg) and of every other recorded column (speeds, field
/// voltages, `P_e`, `P_m`), with a check that the run swings and that the exciters move.
fn max_devs_all(c: &Case, spec: &SimSpec, tol: f64) -> (f64, f64) {
    let mut spec = spec.clone();
    spec.rtol = tol;
    spec.atol = tol;
    let a = run(c, &spec, NetworkForm::Reduced);
    let b = run(c, &spec, NetworkForm::Unreduced);
    assert_eq!(a.header, b.header);
    assert_eq!(a.rows.len(), b.rows.len());
    let n = a.delta0_deg.len();
    let e_f: Vec<usize> = (0..a.header.len())
        .filter(|&k| a.header[k].starts_with("e_f_"))
        .collect();
    assert_eq!(e_f.len(), n, "{:?}", a.header);
    let (mut dev_delta, mut dev_rest, mut swing, mut e_f_move) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for k in 1..ra.len() {
            let d = (ra[k] - rb[k]).abs();
            if k <= n {
                dev_delta = dev_delta.max(d);
                swing = swing.max((ra[k] - a.rows[0][k]).abs());
            } else {
                dev_rest = dev_rest.max(d);
            }
        }
        for &k in &e_f {
            e_f_move = e_f_move.max((ra[k] - a.rows[0][k]).abs());
        }
    }
    assert!(swing > 1.0, "the run should swing: {swing} deg");
    assert!(
        e_f_move > 0.1,
        "the exciters should act: E_fd moved {e_f_move} p.u."
    );
    eprintln!(
        "max deviation {dev_delta:.3e} deg, other columns {dev_rest:.3e}, swing {swing:.1} deg, E_fd moved {e_f_move:.2} p.u."
    );
    (dev_delta, dev_rest)
}

/// The full IEEE 14 system (GENROU with saturation, ESST3A/EXST1 exciters, TGOV1/IEEEG1
/// governors, IEEEST/ST2CUT stabilizers): a bus fault cleared with a line trip gives
/// the same trajectories in both forms, components' limits and all.
#[test]
fn ieee14_full_components_same_in_both_forms() {
    let c = case("ieee14/ieee14.toml");
    assert!(c.has_components());
    let spec = bus_fault_spec(&c, "4", &["2-4"], 3.0);
    let (dd, dr) = max_devs_all(&c, &spec, 1e-11);
    assert!(dd <= 1e-6, "IEEE 14 full: {dd} deg");
    assert!(dr <= 1e-6, "IEEE 14 full, other columns: {dr}");
}

/// The full Kundur system (GENROU with EXDC2 exciters and TGOV1 governors).
#[test]
fn kundur_full_components_same_in_both_forms() {
    let c = case("kundur/kundur_full.toml");
    assert!(c.has_components());
    let spec = bus_fault_spec(&c, "7", &[], 3.0);
    let (dd, dr) = max_devs_all(&c, &spec, 1e-11);
    assert!(dd <= 1e-6, "Kundur full: {dd} deg");
    assert!(dr <= 1e-6, "Kundur full, other columns: {dr}");
}

/// The sparse Jacobian of the unreduced form with control components against central
/// differences of its residual, in every stage of a bus-fault run of the full IEEE 14 and
/// of its variants with IEEEST's input codes 2 (the terminal-angle rows) and 6 and with
/// ST2CUT's inputs on codes 2 and 6.
#[test]
fn unreduced_jacobian_with_components_matches_differences() {
    for file in [
        "ieee14/ieee14.toml",
        "ieee14/ieee14_ieeest_freq.toml",
        "ieee14/ieee14_ieeest_dvdt.toml",
        "ieee14/ieee14_st2cut_freq_dvdt.toml",
    ] {
        let c = case(file);
        let mut spec = bus_fault_spec(&c, "4", &["2-4"], 1.0);
        spec.network = NetworkForm::Unreduced;
        let prep = prepare(&c, &spec).unwrap();
        let mut plant = build_unreduced_plant(&prep, &spec).unwrap();
        assert!(plant.has_components());
        let mut y = initial_unreduced_vector(&prep, &plant);
        // Bus voltages away from their rest values so that every term is exercised.
        for (k, v) in y.iter_mut().enumerate().skip(plant.layout.n) {
            *v += 0.02 + 0.01 * (k % 7) as f64;
        }
        check_sparse_jacobian(&mut plant, prep.stages.len(), &y, file);
    }
}

/// IEEE 14 with machine 3's IEEEST on input code 2 (bus frequency) and 6 (dV/dt), and with
/// machine 2's ST2CUT on both (ICS1 = 2, ICS2 = 6): the same trajectories in both forms.
#[test]
fn ieee14_input_codes_2_and_6_same_in_both_forms() {
    for file in [
        "ieee14/ieee14_ieeest_freq.toml",
        "ieee14/ieee14_ieeest_dvdt.toml",
        "ieee14/ieee14_st2cut_freq_dvdt.toml",
    ] {
        let c = case(file);
        let spec = bus_fault_spec(&c, "4", &[], 3.0);
        // With a dV/dt input 1e-10, not 1e-11: the dV/dt input is V_t through a 0.1 ms washout, which
        // amplifies V_t's rounding by 1/t_d = 1e4, about 1e-12 relative in the
        // stabilizer's filter states: at 1e-11 the step size can underflow against that
        // noise (it did at t = 1.10 s in the unreduced form at rtol = atol = 1e-11 and
        // 8e-12, and not at 9e-12 or 2e-11).
        let tol = if file.contains("dvdt") { 1e-10 } else { 1e-11 };
        let (dd, dr) = max_devs_all(&c, &spec, tol);
        assert!(dd <= 1e-6, "{file}: {dd} deg");
        assert!(dr <= 1e-6, "{file}, other columns: {dr}");
    }
}

/// Largest difference of the two operating points (states, field voltages, terminal
/// phasors of every machine, every bus voltage).
fn equilibrium_diff(a: &Equilibrium, b: &Equilibrium) -> f64 {
    let mut d = 0.0f64;
    assert_eq!(a.machines.len(), b.machines.len());
    for (x, y) in a.machines.iter().zip(&b.machines) {
        for (p, q) in x.state.iter().zip(&y.state) {
            d = d.max((p - q).abs());
        }
        d = d
            .max((x.e_f - y.e_f).abs())
            .max((x.e_d_source - y.e_d_source).abs())
            .max((x.v_t - y.v_t).norm())
            .max((x.i_t - y.i_t).norm());
    }
    let (va, vb) = (
        &a.load_flow.solution.voltages,
        &b.load_flow.solution.voltages,
    );
    assert_eq!(va.len(), vb.len());
    for (p, q) in va.iter().zip(vb) {
        d = d.max((p - q).norm());
    }
    d.max((a.infinite_voltage - b.infinite_voltage).norm())
}

/// The preparation of the unreduced form (sparse load flows, no Kron reduction) finds
/// the operating point of the dense one (dense load flows, reduced networks), pre- and
/// post-fault, to 1e-9, on WSCC 9 (slack machine, constant-power loads), IEEE 39 and
/// the synthetic 30-machine case.
#[test]
fn unreduced_prepare_matches_dense_operating_point() {
    let w = case("wscc9/wscc9.toml");
    let i = case("ieee39/ieee39_genrou.toml");
    let s = dfl_runtime::synthetic::synthetic_case(30, dfl_runtime::synthetic::DEFAULT_SEED);
    let s_spec = SimSpec::new(&s, "I", s.faults[0].clone(), Law::None, None);
    for (name, c, spec) in [
        ("WSCC 9", &w, bus_fault_spec(&w, "7", &["7-5"], 2.0)),
        ("IEEE 39", &i, bus_fault_spec(&i, "16", &["16-17"], 1.5)),
        ("synthetic 30", &s, s_spec),
    ] {
        let mut spec = spec;
        spec.network = NetworkForm::Reduced;
        let dense = prepare(c, &spec).unwrap();
        spec.network = NetworkForm::Unreduced;
        let sparse = prepare(c, &spec).unwrap();
        assert!(dense.pre.reduced.is_some() && dense.post.reduced.is_some());
        assert!(sparse.pre.reduced.is_none() && sparse.post.reduced.is_none());
        let pre = equilibrium_diff(&dense.pre, &sparse.pre);
        let post = equilibrium_diff(&dense.post, &sparse.post);
        eprintln!("{name}: pre-fault {pre:.2e}, post-fault {post:.2e}");
        assert!(pre <= 1e-9 && post <= 1e-9, "{name}: {pre:e}, {post:e}");
        // The post-fault operating point is another one (the comparison sees a change).
        assert!(equilibrium_diff(&sparse.pre, &sparse.post) > 1e-6, "{name}");
    }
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
    check_sparse_jacobian(&mut plant, prep.stages.len(), &y, "IEEE 39 GENROU");
}

#[test]
fn auto_picks_the_form_by_size() {
    assert_eq!(NetworkForm::Auto.resolve(3), NetworkForm::Reduced);
    assert_eq!(
        NetworkForm::Auto.resolve(dfl_runtime::network_dae::AUTO_UNREDUCED_MIN_MACHINES - 1),
        NetworkForm::Reduced
    );
    assert_eq!(
        NetworkForm::Auto.resolve(dfl_runtime::network_dae::AUTO_UNREDUCED_MIN_MACHINES),
        NetworkForm::Unreduced
    );
    assert_eq!(NetworkForm::Reduced.resolve(1000), NetworkForm::Reduced);
    assert_eq!(NetworkForm::Unreduced.resolve(3), NetworkForm::Unreduced);
    // A law run takes the unreduced form by size too.
    let c = dfl_runtime::synthetic::synthetic_case(
        dfl_runtime::network_dae::AUTO_UNREDUCED_MIN_MACHINES,
        dfl_runtime::synthetic::DEFAULT_SEED,
    );
    let spec = SimSpec::new(&c, "I", c.faults[0].clone(), Law::Proposed, None);
    assert_eq!(spec.network, NetworkForm::Auto);
    assert_eq!(
        dfl_runtime::scenario::network_form(&c, &spec),
        NetworkForm::Unreduced
    );
}

/// `dfl simulate --network`: the unreduced form on the command line agrees with the
/// reduced one (default tolerances: to about the tolerance), with and without a law.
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
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9_lq_one_axis.toml");
    let law = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--case",
            path.to_str().unwrap(),
            "--fault-bus",
            "7",
            "--t1",
            "0.15",
            "--open",
            "7-5",
            "--tend",
            "1",
            "--law",
            "proposed",
            "--json",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
            .args(&args)
            .output()
            .unwrap()
    };
    let a = json(&law(&["--network", "reduced"]));
    let b = json(&law(&["--network", "unreduced"]));
    assert!(sep(&a) > 5.0, "{a}");
    assert!((sep(&a) - sep(&b)).abs() < 1e-2, "{a}\n{b}");
    assert!(b["limiter_switches"].as_u64().unwrap() > 0, "{b}");
}

/// The unreduced form prepares a large case without a dense matrix: sparse load flows
/// converge and every machine delivers its set point's `P` at its `|V_t|` pre- and
/// post-fault. Its time and memory are benchmarks (`dfl bench --scenario scaling --sizes
/// 1000 --network unreduced`: `prepare_seconds`, `peak_rss_kb`), not asserted here.
fn prepare_large(n: usize) {
    let c = dfl_runtime::synthetic::synthetic_case(n, dfl_runtime::synthetic::DEFAULT_SEED);
    let mut spec = SimSpec::new(&c, "I", c.faults[0].clone(), Law::None, None);
    spec.network = NetworkForm::Unreduced;
    let prep = prepare(&c, &spec).unwrap();
    assert!(prep.unreduced.is_some() && prep.pre.reduced.is_none());
    let op = c.operating_point("I").unwrap();
    for eq in [&prep.pre, &prep.post] {
        let sol = &eq.load_flow.solution;
        assert!(sol.max_mismatch < 1e-12 && sol.iterations > 0);
        assert_eq!(eq.machines.len(), n);
        for t in &eq.load_flow.machines {
            let sp = op.setpoint(&t.name).unwrap();
            assert!((t.s.re - sp.p_m_pu).abs() < 1e-9, "{}", t.name);
            assert!((t.v.norm() - sp.v_t_pu).abs() < 1e-12, "{}", t.name);
        }
    }
}

#[test]
fn unreduced_prepare_of_300_machines() {
    prepare_large(300);
}

/// 25 s in a debug build: `cargo test -p dfl-runtime --test network_forms -- --ignored`.
#[test]
#[ignore]
fn unreduced_prepare_of_1000_machines() {
    prepare_large(1000);
}
