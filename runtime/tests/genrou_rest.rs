//! GENROU machines at rest: IEEE 14 (`runtime/cases/ieee14/ieee14.toml`, its GENROU
//! records kept as GENROU with saturation) initialized through the generated steady
//! state is an equilibrium of the plant, and 10 s without a disturbance at constant E_f
//! and P_m stay there; the DFL laws are refused on it, naming the machine and model.

use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::disturbance::Disturbance;
use dfl_runtime::plant::Law;
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare, simulate_prepared};
use std::path::PathBuf;

fn ieee14() -> Case {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee14/ieee14.toml");
    Case::load(p).unwrap()
}

/// No disturbance: an empty event list.
fn no_fault() -> Disturbance {
    Disturbance::Events {
        name: "rest".into(),
        events: Vec::new(),
    }
}

fn spec(case: &Case, law: Law) -> SimSpec {
    let mut s = SimSpec::new(case, "base", no_fault(), law, None);
    s.t_end = 10.0;
    s.out_step = 0.5;
    s
}

#[test]
fn ieee14_genrou_stays_at_rest_for_10_s() {
    let case = ieee14();
    assert!(case.machines.iter().all(|m| m.model == ModelKind::Genrou));
    let sp = spec(&case, Law::None);
    let prep = prepare(&case, &sp).unwrap();
    for mi in &prep.pre.machines {
        assert!(mi.solve.converged, "{}: {:?}", mi.name, mi.solve);
        assert_eq!(mi.state.len(), 6);
    }
    // The initial state is an equilibrium of the whole plant (every residual row).
    let mut plant = build_plant(&prep, &sp).unwrap();
    let y0 = initial_vector(&prep, &plant);
    let mut f = vec![0.0; plant.n()];
    plant.eval(&y0, &mut f, None);
    let (k, worst) =
        f.iter().enumerate().fold(
            (0, 0.0_f64),
            |a, (k, v)| if v.abs() > a.1 { (k, v.abs()) } else { a },
        );
    assert!(
        worst < 1e-10,
        "residual {worst:e} at {}",
        plant.layout.name(k)
    );
    // Saturation is active at this operating point (S(1.0) = 0.09, S(1.2) = 0.38): the
    // field voltage exceeds its unsaturated value.
    let sat = prep
        .pre
        .machines
        .iter()
        .any(|mi| mi.e_f > mi.e_q_prime + 1e-3);
    assert!(sat);
    // 10 s at rest: every recorded state column stays at its initial value.
    let r = simulate_prepared(&prep, &sp).unwrap();
    assert!(r.stable);
    assert!((r.t_final - 10.0).abs() < 1e-9);
    let first = &r.rows[0];
    let mut drift = 0.0_f64;
    for row in &r.rows {
        for (c, name) in r.header.iter().enumerate() {
            let scale = if name.ends_with("_deg") {
                1f64.to_radians()
            } else {
                1.0
            };
            if name.starts_with("delta_")
                || name.starts_with("omega_")
                || name.starts_with("e_q_prime_")
                || name.starts_with("e_d_prime_")
            {
                drift = drift.max(((row[c] - first[c]) * scale).abs());
            }
        }
    }
    eprintln!("IEEE 14 GENROU: largest state drift over 10 s {drift:e}");
    assert!(drift < 1e-8, "largest state drift {drift:e}");
}

#[test]
fn dfl_laws_are_refused_on_genrou() {
    let case = ieee14();
    for law in [Law::Existing, Law::Alternative, Law::Proposed] {
        let mut sp = spec(&case, law);
        // The front door refuses the spec, naming the machine, the model and the law.
        let e = dfl_runtime::study::validate(&case, &sp, &|_| "field")
            .expect_err("a DFL law on GENROU is refused")
            .to_string();
        assert!(e.contains("machine G1 (genrou model)"), "{e}");
        assert!(e.contains(law.name()), "{e}");
        // The plant keeps the same rule as its own guard (a spec built past the front
        // door), with gains given so that nothing else stops it first.
        sp.gains = Some(vec![[1.0, 1.0, 1.0]; case.machines.len()]);
        let e = prepare(&case, &sp)
            .and_then(|p| build_plant(&p, &sp).map(|_| ()))
            .expect_err("the plant refuses a DFL law on GENROU")
            .to_string();
        assert!(e.contains("machine G1 (genrou model)"), "{e}");
        assert!(e.contains(law.name()), "{e}");
    }
}
