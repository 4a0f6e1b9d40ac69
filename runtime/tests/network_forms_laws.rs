//! The control laws in the unreduced network form (docs/numerics.md, "Large systems"):
//! its sparse Jacobian (current rates and bus-voltage rates as unknowns) against finite
//! differences for every law and plant, and the same law runs in both forms agreeing to
//! 1e-6 deg at a tight tolerance, limiter events, guard and holds outside the laws'
//! domain included.

use dfl_numerics::radau5::DaeSystem;
use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::{NetworkForm, UnreducedPlant};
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

/// The plant of `spec` on `c` in the unreduced form, at a point away from rest (every
/// unknown moved, deterministically).
fn plant_away_from_rest(c: &Case, spec: &SimSpec) -> (UnreducedPlant, Vec<f64>, usize) {
    let mut spec = spec.clone();
    spec.network = NetworkForm::Unreduced;
    let prep = prepare(c, &spec).unwrap();
    let plant = build_unreduced_plant(&prep, &spec).unwrap();
    let mut y = initial_unreduced_vector(&prep, &plant);
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.05 * ((k as f64 * 1.7).sin() + 0.3);
    }
    (plant, y, prep.stages.len())
}

/// Every law on the seed's system (one-axis, two-axis, two-axis with `x'_q != x'_d`, so
/// that `ψ` reads `I_q` and its rate `j_q`), in every stage, limiters free and on their
/// limits.
#[test]
fn unreduced_law_jacobian_matches_differences() {
    for law in Law::ALL.into_iter().filter(|l| *l != Law::None) {
        for (model, xqp) in [
            (ModelKind::OneAxis, None),
            (ModelKind::TwoAxis, None),
            (ModelKind::TwoAxis, Some(0.45)),
        ] {
            let mut c = Case::default_study();
            if let Some(x) = xqp {
                for m in &mut c.machines {
                    m.x_q_prime_pu = Some(x);
                }
            }
            let fault = c.fault("near-h1-0.66").unwrap().clone();
            let spec = SimSpec::new(&c, "II", fault, law, Some(model));
            let (mut plant, y, stages) = plant_away_from_rest(&c, &spec);
            // The rate laws carry the current rates and the bus-voltage rates.
            let names: Vec<String> = (0..plant.n()).map(|k| plant.name(k)).collect();
            let has = |p: &str| names.iter().any(|s| s.starts_with(p));
            assert_eq!(
                has("j_q_1") && has("dv_re_"),
                law.needs_rates(),
                "{names:?}"
            );
            assert!(has("e_f_1") && !has("unknown_"), "{names:?}");
            let what = format!("{law:?} on {model:?} (x'_q {xqp:?})");
            check_sparse_jacobian(&mut plant, stages, &y, &what);
            // Machine 1 on its upper limit, machine 2 on its lower one.
            plant.switch_limiter(0);
            plant.switch_limiter(3);
            check_sparse_jacobian(&mut plant, stages, &y, &format!("{what}, limited"));
        }
    }
}

/// The centre-of-inertia reference (WSCC 9 one-axis without an infinite bus, IEEE 39
/// two-axis): the law rows read the two centre-of-inertia unknowns.
#[test]
fn unreduced_law_jacobian_with_the_centre_of_inertia() {
    for (file, bus, open) in [
        ("ieee39/ieee39_genrou.toml", "16", "16-17"),
        ("wscc9/wscc9_lq_one_axis.toml", "7", "7-5"),
    ] {
        let c = case(file);
        for law in [Law::Proposed, Law::Existing] {
            let spec = bus_fault_spec(&c, bus, &[open], 1.0, law, None);
            let (mut plant, y, stages) = plant_away_from_rest(&c, &spec);
            assert!(plant.law_reference().is_some(), "{file}");
            check_sparse_jacobian(&mut plant, stages, &y, &format!("{file} {law:?}"));
        }
    }
}

fn bus_fault_spec(
    c: &Case,
    bus: &str,
    open: &[&str],
    t_end: f64,
    law: Law,
    plant: Option<ModelKind>,
) -> SimSpec {
    let o = RunOptions {
        t_end: Some(t_end),
        law,
        plant,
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

/// The two forms' runs of `spec` at `rtol = atol = tol`: the largest difference of the
/// angle columns (deg) and of the field voltages, with checks that the run swings, that
/// the law moves the field, and that both forms switch their limiters and hold their
/// fields alike.
fn compare(c: &Case, spec: &SimSpec, tol: f64, what: &str) -> (f64, f64, SimResult) {
    let mut spec = spec.clone();
    spec.rtol = tol;
    spec.atol = tol;
    let a = run(c, &spec, NetworkForm::Reduced);
    let b = run(c, &spec, NetworkForm::Unreduced);
    assert_eq!(a.header, b.header, "{what}");
    assert_eq!(a.rows.len(), b.rows.len(), "{what}");
    assert!(a.rows.len() > 10, "{what}");
    let n = a.delta0_deg.len();
    let e_f: Vec<usize> = (0..a.header.len())
        .filter(|&k| a.header[k].starts_with("e_f_"))
        .collect();
    assert_eq!(e_f.len(), n, "{:?}", a.header);
    let (mut dev, mut dev_ef, mut swing, mut ef_move) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut t_dev = 0.0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        for k in 1..=n {
            if (ra[k] - rb[k]).abs() > dev {
                t_dev = ra[0];
            }
            dev = dev.max((ra[k] - rb[k]).abs());
            swing = swing.max((ra[k] - a.rows[0][k]).abs());
        }
        for &k in &e_f {
            dev_ef = dev_ef.max((ra[k] - rb[k]).abs());
            ef_move = ef_move.max((ra[k] - a.rows[0][k]).abs());
        }
    }
    assert!(swing > 1.0, "{what}: the run should swing: {swing} deg");
    assert!(ef_move > 0.1, "{what}: the law should move E_f: {ef_move}");
    eprintln!(
        "{what}: max deviation {dev:.3e} deg (t = {t_dev} s), E_f {dev_ef:.3e}, swing {swing:.1} deg, E_f moved {ef_move:.2}, {} limiter switches, {} holds, guard hits {} and {}",
        a.limiter_switches,
        a.law_holds.len(),
        a.guard_hits,
        b.guard_hits
    );
    assert_eq!(a.limiter_switches, b.limiter_switches, "{what}");
    assert_eq!(a.law_holds, b.law_holds, "{what}");
    assert_eq!(a.stable, b.stable, "{what}");
    // The I_q guard band is entered in both forms or in neither (the counts are of
    // evaluations, which differ).
    assert_eq!(a.guard_hits > 0, b.guard_hits > 0, "{what}");
    assert_eq!(a.limited_samples, b.limited_samples, "{what}");
    (dev, dev_ef, a)
}

/// The seed's study (runtime/cases/study.toml, op II, the near-H1 fault cleared at
/// 0.66 s, one-axis): every law, the same in both forms at `rtol = atol = 1e-11` (at
/// 1e-10 the existing law's run switches its limiters 28 times in one form and 29 in
/// the other: a knife-edge touch of a limit resolved differently). The field voltages
/// agree to 1e-4 only: the laws' `E_f` swings between its limits within milliseconds
/// while a fault drives `I_q` through its guard band, so a sample there differs by
/// the slope times the event times' difference.
#[test]
fn study_every_law_same_in_both_forms() {
    let c = case("study.toml");
    let fault = c.fault("near-h1-0.66").unwrap().clone();
    let mut switched = 0;
    for law in Law::ALL.into_iter().filter(|l| *l != Law::None) {
        let mut spec = SimSpec::new(&c, "II", fault.clone(), law, None);
        spec.t_end = 3.0;
        let (dev, dev_ef, a) = compare(&c, &spec, 1e-11, &format!("study {law:?}"));
        switched += a.limiter_switches;
        assert!(dev <= 1e-6, "study {law:?}: {dev} deg");
        assert!(dev_ef <= 1e-4, "study {law:?}: E_f {dev_ef}");
    }
    assert!(switched > 0, "some law's limiter switches in the study");
}

/// `law` through a bus fault on `file`, the same in both forms at `rtol = atol = tol`
/// to 1e-6 deg.
fn law_through_a_bus_fault(file: &str, bus: &str, open: &str, law: Law, tol: f64) {
    let c = case(file);
    let spec = bus_fault_spec(&c, bus, &[open], 2.0, law, None);
    let (dev, dev_ef, _) = compare(&c, &spec, tol, &format!("{file} {law:?}"));
    assert!(dev <= 1e-6, "{file} {law:?}: {dev} deg");
    assert!(dev_ef <= 1e-4, "{file} {law:?}: E_f {dev_ef}");
}

/// WSCC 9 on the one-axis plant with its LQ controller: no infinite bus, so the laws
/// measure from the centre of inertia and are anchored at the operating point.
#[test]
fn wscc9_laws_same_in_both_forms() {
    for law in [Law::Proposed, Law::Existing] {
        law_through_a_bus_fault("wscc9/wscc9_lq_one_axis.toml", "7", "7-5", law, 1e-10);
    }
}

/// IEEE 39 with GENROU as two-axis (the algebraic source `ψ`, whose rate reads `j_q`):
/// the existing law to 1e-6 deg; the proposed law's run of this fault does not settle
/// to 1e-6 deg in either form as the tolerance tightens (the reduced form's own runs at
/// 1e-10 and 1e-11 differ by 4.9e-5 deg, at 1e-11 and 1e-12 by 6e-5).
#[test]
fn ieee39_laws_same_in_both_forms() {
    let file = "ieee39/ieee39_genrou.toml";
    law_through_a_bus_fault(file, "16", "16-17", Law::Existing, 1e-10);
    let c = case(file);
    let spec = bus_fault_spec(&c, "16", &["16-17"], 2.0, Law::Proposed, None);
    agree_within_own_change(&c, &spec, 1e-10, "IEEE 39 proposed");
}

/// A bolted fault on G2's own terminal bus under the exact law (IEEE 14, GENROU, its
/// laws-only controller): both forms hold G2's field through the fault stage, and only
/// that, and agree.
#[test]
fn terminal_fault_holds_alike_in_both_forms() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee14");
    let mut c = Case::load(dir.join("ieee14.toml")).unwrap();
    dfl_runtime::import::apply_controller_file(&mut c, &dir.join("lq_controller.toml")).unwrap();
    let spec = bus_fault_spec(&c, "2", &["1-2"], 1.0, Law::Exact, None);
    let (dev, dev_ef, a) = compare(&c, &spec, 1e-10, "IEEE 14 exact, terminal fault");
    let g2 = c.machine_index("G2").unwrap();
    assert_eq!(
        a.law_holds.iter().map(|h| h.machine).collect::<Vec<_>>(),
        vec![g2]
    );
    assert!(dev <= 1e-6, "{dev} deg");
    assert!(dev_ef <= 1e-4, "E_f {dev_ef}");
}

/// The full Kundur system on two-axis machines under the proposed and existing laws:
/// its EXDC2 exciters give way to the law, its TGOV1 governors stay (their `P_m` enters
/// the rate rows), the laws measure from the centre of inertia. The Jacobian against
/// differences, and a bus fault the same in both forms.
#[test]
fn kundur_laws_with_governors_in_both_forms() {
    let c = case("kundur/kundur_full.toml");
    let spec = bus_fault_spec(&c, "7", &[], 3.0, Law::Proposed, Some(ModelKind::TwoAxis));
    let (mut plant, y, stages) = plant_away_from_rest(&c, &spec);
    assert!(plant.has_components() && plant.law_reference().is_some());
    check_sparse_jacobian(&mut plant, stages, &y, "Kundur proposed with governors");
    agree_within_own_change(&c, &spec, 1e-10, "Kundur proposed with governors");
    let spec = bus_fault_spec(&c, "7", &[], 3.0, Law::Existing, Some(ModelKind::TwoAxis));
    let (dev, dev_ef, _) = compare(&c, &spec, 1e-10, "Kundur existing with governors");
    assert!(dev <= 1e-6, "{dev} deg");
    assert!(dev_ef <= 1e-4, "E_f {dev_ef}");
}

/// Runs whose angles do not settle to 1e-6 deg in the reduced form itself as the
/// tolerance tightens (the proposed law on IEEE 39's and Kundur's bus faults, its `I_q`
/// in the guard band for thousands of evaluations): the two forms at `tol` agree to
/// within 1e-6 deg plus the reduced form's own change from `tol` to `tol / 10`.
fn agree_within_own_change(c: &Case, spec: &SimSpec, tol: f64, what: &str) {
    let (dev, _, _) = compare(c, spec, tol, what);
    let own = own_change(c, spec, tol);
    eprintln!(
        "{what}: the reduced form's own change from {tol:.0e} to {:.0e}: {own:.3e} deg",
        tol / 10.0
    );
    assert!(dev <= 1e-6 + own, "{what}: {dev} deg, own change {own} deg");
}

/// The largest change of the reduced form's angles (deg) from `rtol = atol = tol` to
/// `tol / 10`: its own integration error at `tol`.
fn own_change(c: &Case, spec: &SimSpec, tol: f64) -> f64 {
    let mut a = spec.clone();
    a.rtol = tol;
    a.atol = tol;
    let mut b = spec.clone();
    b.rtol = tol / 10.0;
    b.atol = tol / 10.0;
    let (ra, rb) = (
        run(c, &a, NetworkForm::Reduced),
        run(c, &b, NetworkForm::Reduced),
    );
    let n = ra.delta0_deg.len();
    ra.rows
        .iter()
        .zip(&rb.rows)
        .flat_map(|(x, y)| (1..=n).map(move |k| (x[k] - y[k]).abs()))
        .fold(0.0f64, f64::max)
}
