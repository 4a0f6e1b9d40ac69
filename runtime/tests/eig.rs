//! Small-signal analysis (`dfl_runtime::eig`) checked end to end: the alternative law
//! against the LQ design, the existing law's shift against its residual (4.13), no
//! control against an independent finite-difference linearization, and the classical
//! machine against an infinite bus against the closed-form swing mode.

use dfl_runtime::case::{Case, FaultScenario};
use dfl_runtime::controller;
use dfl_runtime::eig::{self, EigStage, lq};
use dfl_runtime::models::{Law, ModelKind};
use dfl_runtime::scenario::SimSpec;
use nalgebra::DMatrix;
use num_complex::Complex64;

fn study_fault(case: &Case) -> FaultScenario {
    case.fault("near-h1-0.66").unwrap().clone()
}

fn spec(case: &Case, op: &str, law: Law, plant: ModelKind) -> SimSpec {
    SimSpec::new(case, op, study_fault(case), law, Some(plant))
}

/// Largest distance between paired eigenvalues, relative to `max(1, |λ|)`.
fn set_distance(a: &[Complex64], b: &[Complex64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let pair = eig::match_eigenvalues(a, b);
    a.iter()
        .zip(&pair)
        .map(|(x, &j)| (x - b[j]).norm() / x.norm().max(1.0))
        .fold(0.0, f64::max)
}

/// Union of each machine's `eig(A - B K)` for the plant's gains.
fn lq_union(case: &Case, gains: &[[f64; 3]]) -> Vec<Complex64> {
    gains
        .iter()
        .enumerate()
        .flat_map(|(k, g)| controller::closed_loop(case, k, *g))
        .collect()
}

fn eigenvalues(an: &eig::Analysis) -> Vec<Complex64> {
    an.modes.iter().map(|m| m.eigenvalue).collect()
}

#[test]
fn alternative_law_equals_lq_design_table_and_lq_gains() {
    let case = Case::default_study();
    let n = case.machines.len();
    let lq_gains: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            controller::lq_design(&case, k, [100.0, 1.0, 1.0], 0.5)
                .unwrap()
                .k
        })
        .collect();
    let table: Vec<[f64; 3]> = (0..n)
        .map(|k| controller::case_gains(&case, case.omega_0(), k).unwrap())
        .collect();
    assert!(
        (lq_gains[0][0] - table[0][0]).abs() > 1e-3,
        "two different gain sets"
    );
    for op in ["I", "II"] {
        for gains in [&table, &lq_gains] {
            let mut s = spec(&case, op, Law::Alternative, ModelKind::OneAxis);
            s.gains = Some(gains.clone());
            let an = eig::analyze(&case, &s, EigStage::Post).unwrap();
            assert!(an.on_limit.is_empty(), "op {op}: {:?}", an.on_limit);
            let got = eigenvalues(&an);
            assert_eq!(got.len(), 3 * n);
            let want = lq_union(&case, gains);
            let d = set_distance(&got, &want);
            println!("op {op}, gains {gains:?}: closed loop vs union of eig(A - B K): {d:.2e}");
            assert!(d <= 1e-8, "op {op}: {d:e}\n{got:?}\n{want:?}");
            let c = lq::compare(&an).unwrap().expect("comparison applies");
            assert!(c.max_shift <= 1e-8 * 50.0, "{}", c.max_shift);
            assert!(c.similarity_error <= 1e-9, "{}", c.similarity_error);
            assert!(c.residual.is_none());
        }
    }
}

#[test]
fn existing_law_shift_is_the_residual() {
    let case = Case::default_study();
    for op in ["I", "II"] {
        let s = spec(&case, op, Law::Existing, ModelKind::OneAxis);
        let an = eig::analyze(&case, &s, EigStage::Post).unwrap();
        assert!(an.on_limit.is_empty());
        let got = eigenvalues(&an);
        let c = lq::compare(&an).unwrap().expect("comparison applies");
        let r = c.residual.as_ref().expect("existing law has a residual");
        let worst = &c.pairs[0];
        println!(
            "op {op}: largest shift {:.4e} at {:.5}{:+.5}i (LQ {:.5}{:+.5}i); similarity {:.1e}; corrected model error {:.1e}",
            c.max_shift,
            worst.computed.re,
            worst.computed.im,
            worst.predicted.re,
            worst.predicted.im,
            c.similarity_error,
            r.corrected_error
        );
        for t in &r.terms {
            println!(
                "   {}: alone {:.4e} (to {:.5}{:+.5}i), without it {:.4e}",
                t.name, t.alone_shift, t.alone.re, t.alone.im, t.without_shift
            );
        }
        // The law does not reproduce the LQ design: a real shift.
        assert!(c.max_shift > 1e-2, "shift {}", c.max_shift);
        // The shift is exactly what the residual predicts: in the output coordinates the
        // closed loop is A - B K + E_R, and its eigenvalues are the closed loop's.
        assert!(c.similarity_error <= 1e-9, "{}", c.similarity_error);
        assert!(r.corrected_error <= 1e-8 * 50.0, "{}", r.corrected_error);
        assert!(set_distance(&got, &r.corrected) <= 1e-8);
        // Without the residual the model is off by the shift.
        let gains: Vec<[f64; 3]> = an.plant.control.iter().map(|c| c.k).collect();
        let lq_only = lq_union(&case, &gains);
        assert!(set_distance(&got, &lq_only) > 1e-2);
        // Every term of E_R together gives the computed mode exactly; the named cause
        // moves it most by itself, and leaving it out leaves a smaller shift than the
        // full residual's.
        let cause = &r.terms[0];
        assert!(r.terms.iter().all(|t| t.alone_shift <= cause.alone_shift));
        assert!(
            cause.alone_shift > 0.5 * c.max_shift,
            "{} vs {}",
            cause.alone_shift,
            c.max_shift
        );
        assert!(cause.without_shift < c.max_shift);
        // Independently of the attribution: the cause named is one of the self terms the
        // existing law's own-frame rule gets wrong (physics of (4.13)).
        assert!(cause.name.contains("(self)"), "{}", cause.name);
    }
}

/// Central finite differences of the residual (in the test only), the algebraic unknowns
/// eliminated independently, eigenvalues by nalgebra (not faer).
fn fd_eigenvalues(an: &mut eig::Analysis) -> Vec<Complex64> {
    let plant = &mut an.plant;
    let n = plant.n();
    let nd = plant.n_diff();
    let y = an.y.clone();
    let mut jac = DMatrix::<f64>::zeros(n, n);
    let mut fp = vec![0.0; n];
    let mut fm = vec![0.0; n];
    for k in 0..n {
        let h = 1e-6 * y[k].abs().max(1.0);
        let mut yp = y.clone();
        let mut ym = y.clone();
        yp[k] += h;
        ym[k] -= h;
        plant.eval(&yp, &mut fp, None);
        plant.eval(&ym, &mut fm, None);
        for r in 0..n {
            jac[(r, k)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    let jxx = jac.view((0, 0), (nd, nd)).into_owned();
    let a = if n == nd {
        jxx
    } else {
        let jxz = jac.view((0, nd), (nd, n - nd)).into_owned();
        let jzx = jac.view((nd, 0), (n - nd, nd)).into_owned();
        let jzz = jac.view((nd, nd), (n - nd, n - nd)).into_owned();
        jxx - jxz * jzz.try_inverse().unwrap() * jzx
    };
    a.complex_eigenvalues().iter().copied().collect()
}

#[test]
fn no_control_matches_finite_differences() {
    let case = Case::default_study();
    for plant in [ModelKind::Classical, ModelKind::OneAxis, ModelKind::TwoAxis] {
        for op in ["I", "II"] {
            for stage in [EigStage::Pre, EigStage::Post] {
                let s = spec(&case, op, Law::None, plant);
                let mut an = eig::analyze(&case, &s, stage).unwrap();
                let got = eigenvalues(&an);
                let fd = fd_eigenvalues(&mut an);
                let d = set_distance(&got, &fd);
                println!("{} op {op} {}: {d:.2e}", plant.name(), stage.name());
                assert!(
                    d <= 1e-6,
                    "{} op {op}: {d:e}\n{got:?}\n{fd:?}",
                    plant.name()
                );
            }
        }
    }
}

#[test]
fn laws_match_finite_differences() {
    // The generated Jacobian path with algebraic unknowns (E_f, j_d, j_q, psi).
    let case = Case::default_study();
    for (plant, law) in [
        (ModelKind::OneAxis, Law::Existing),
        (ModelKind::OneAxis, Law::Alternative),
        (ModelKind::TwoAxis, Law::Proposed),
    ] {
        let s = spec(&case, "II", law, plant);
        let mut an = eig::analyze(&case, &s, EigStage::Post).unwrap();
        let got = eigenvalues(&an);
        let fd = fd_eigenvalues(&mut an);
        let d = set_distance(&got, &fd);
        println!("{} {}: {d:.2e}", plant.name(), law.name());
        assert!(d <= 1e-6, "{d:e}");
    }
}

/// One classical machine behind `x_T = 0.1` on a double-circuit line (each 0.8, 0.4
/// intact) to an infinite bus.
fn smib() -> Case {
    let c = Case::from_toml_str(
        r#"
name = "smib"
omega_0_rad_s = 314.159
buses = [ { name = "T", kind = "terminal" }, { name = "H", kind = "ht" }, { name = "INF", kind = "infinite" } ]
transformers = [ { name = "TR", from = "T", to = "H", x_pu = 0.1 } ]
lines = [ { name = "L", from = "H", to = "INF", x_pu = 0.8, circuits = 2 } ]
infinite_bus = { bus = "INF", v_pu = 1.0 }

[[machines]]
name = "G"
bus = "T"
model = "classical"
x_d_pu = 1.8
x_d_prime_pu = 0.3
t_do_prime_s = 8.0
h_s = 4.0
d_pu = 2.0

[[operating_points]]
name = "A"
machines = [ { machine = "G", p_m_pu = 0.8, v_t_pu = 1.05 } ]

[controller]
e_f_min = -3.0
e_f_max = 6.0
design = "table"
machines = [ { machine = "G", gains = { k_delta = -20.0, k_omega = -8.0, k_p = 50.0 } } ]

[[faults]]
name = "f"
line = "L"
circuit = 1
lambda = 0.5
t0_s = 0.1
t1_s = 0.2
"#,
    )
    .unwrap();
    c.validate().unwrap();
    c
}

#[test]
fn classical_smib_swing_mode_is_closed_form() {
    let case = smib();
    let fault = case.faults[0].clone();
    let (omega_0, h, d, p_m) = (314.159, 4.0, 2.0, 0.8);
    for (stage, x) in [
        (EigStage::Pre, 0.3 + 0.1 + 0.4),
        (EigStage::Post, 0.3 + 0.1 + 0.8),
    ] {
        let s = SimSpec::new(
            &case,
            "A",
            fault.clone(),
            Law::None,
            Some(ModelKind::Classical),
        );
        let an = eig::analyze(&case, &s, stage).unwrap();
        let e = an.plant.machines[0].e_q_prime;
        let v = an.plant.infinite_bus[0];
        // Equilibrium angle: P_m = E' V sin(δ) / X.
        let delta = (p_m * x / (e * v)).asin();
        assert!(
            (an.y[0] - an.plant.infinite_bus[1] - delta).abs() < 1e-10,
            "{} vs {delta}",
            an.y[0]
        );
        let k_s = e * v * delta.cos() / x;
        let w_n = (omega_0 * k_s / (2.0 * h)).sqrt();
        let zeta = d / (2.0 * h) / (2.0 * w_n);
        let want = Complex64::new(-zeta * w_n, w_n * (1.0 - zeta * zeta).sqrt());
        assert_eq!(an.modes.len(), 2);
        let m = &an.modes[0];
        println!(
            "{}: λ = {:.6}{:+.6}i, closed form {:.6}{:+.6}i; f = {:.4} Hz, ζ = {:.5}",
            stage.name(),
            m.eigenvalue.re,
            m.eigenvalue.im,
            want.re,
            want.im,
            m.freq_hz,
            m.damping_ratio
        );
        assert!((m.eigenvalue - want).norm() < 1e-9 * want.norm());
        assert!((an.modes[1].eigenvalue - want.conj()).norm() < 1e-9 * want.norm());
        assert!((m.damping_ratio - zeta).abs() < 1e-10);
        assert!((m.freq_hz - want.im / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
        assert_eq!(m.dominant.len(), 2, "{:?}", m.dominant);
    }
}

#[test]
fn limits_take_the_law_out_of_the_loop() {
    // A field-voltage ceiling of 1.0 p.u. is below G2's post-fault E_f and above G1's:
    // G2 sits on it, its E_f is constant, and its law is out of the loop. G1's alternative
    // law stays exact and decoupled, so G1's eig(A - B K) is still among the eigenvalues,
    // G2's is not.
    let mut case = Case::default_study();
    case.controller.e_f_max = 1.0;
    let s = spec(&case, "II", Law::Alternative, ModelKind::OneAxis);
    let an = eig::analyze(&case, &s, EigStage::Post).unwrap();
    assert_eq!(an.on_limit.len(), 1, "{:?}", an.on_limit);
    let l = &an.on_limit[0];
    assert_eq!(l.machine, "G2");
    assert_eq!(l.limit, eig::Limit::Max);
    assert!((l.e_f - 1.0).abs() < 1e-12, "{}", l.e_f);
    assert!(l.u_law > 1.0);
    let got = eigenvalues(&an);
    let near = |w: &Complex64| {
        got.iter()
            .map(|g| (g - w).norm() / w.norm().max(1.0))
            .fold(f64::INFINITY, f64::min)
    };
    let g1 = controller::closed_loop(&case, 0, an.plant.control[0].k);
    let g2 = controller::closed_loop(&case, 1, an.plant.control[1].k);
    for w in &g1 {
        assert!(near(w) <= 1e-8, "G1 LQ eigenvalue {w} missing: {got:?}");
    }
    assert!(
        g2.iter().all(|w| near(w) > 1e-3),
        "G2's law is out of the loop: {got:?}"
    );
    // The LQ comparison does not apply with a machine on a limit.
    assert!(lq::compare(&an).unwrap().is_none());
    let js = an.to_json();
    let ol = js["on_limit"].as_array().unwrap();
    assert_eq!(ol.len(), 1);
    assert_eq!(ol[0]["machine"], "G2");
    assert_eq!(ol[0]["limit"], "max");
}

mod common;

#[test]
fn cli_json_contract_and_plot() {
    use serde_json::Value;
    let svg = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("eig-{}.svg", std::process::id()));
    let o = common::dfl(&[
        "eig",
        "--op",
        "II",
        "--law",
        "existing",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
    let v: Value = serde_json::from_str(&common::stdout(&o)).expect("one JSON object");
    let m = v.as_object().unwrap();
    let keys: Vec<&str> = m.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        ["eigenvalues", "on_limit", "machines", "law_loop_factors"]
    );
    assert_eq!(m["machines"].as_array().unwrap().len(), 2);
    // The existing law reads no current rate: no own-input loop.
    for d in m["law_loop_factors"].as_array().unwrap() {
        assert!((d.as_f64().unwrap() - 1.0).abs() < 1e-12, "{d}");
    }
    let ev = m["eigenvalues"].as_array().unwrap();
    assert_eq!(ev.len(), 6);
    for e in ev {
        let k: Vec<&str> = e.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(k, ["re", "im", "freq_hz", "damping_ratio", "dominant"]);
        assert!(e["re"].as_f64().unwrap() < 0.0);
        let dom = e["dominant"].as_array().unwrap();
        assert!(!dom.is_empty());
        assert!(
            dom.iter()
                .all(|d| d.as_str().unwrap().ends_with(['1', '2']))
        );
    }
    assert!(m["on_limit"].as_array().unwrap().is_empty());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("law existing") && text.contains("damping 5 %"));
}

#[test]
fn cli_several_laws_and_bad_input() {
    let o = common::dfl(&["eig", "--op", "II", "--law", "none,existing,alternative"]);
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    for law in ["none", "existing", "alternative"] {
        assert!(out.contains(&format!("law {law},")), "{out}");
    }
    assert!(out.contains("LQ prediction"), "{out}");
    for (args, needle) in [
        (
            vec!["eig", "--op", "II", "--law", "none,existing", "--json"],
            "--json",
        ),
        (vec!["eig", "--op", "IX"], "--op IX"),
        (
            vec![
                "eig",
                "--op",
                "II",
                "--plant",
                "classical",
                "--law",
                "existing",
            ],
            "--law existing",
        ),
        (vec!["eig", "--op", "II", "--line", "nope"], "--line nope"),
        (vec!["eig", "--op", "II", "--law", "none,none"], "twice"),
    ] {
        let o = common::dfl(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", common::stderr(&o));
        assert!(
            common::stderr(&o).contains(needle),
            "{args:?}: {}",
            common::stderr(&o)
        );
        assert!(common::stdout(&o).is_empty());
    }
}
