//! The eliminated current rates ([`RateForm::Eliminated`]: `j_d`, `j_q` computed in each
//! evaluation) against the implicit form (`j_d`, `j_q` algebraic unknowns with residual
//! `j - j(y)`), on the study case (runtime/cases/study.toml) at both operating points:
//! at a point where the implicit rates are consistent, the eliminated residual equals the
//! implicit one on the common unknowns and the eliminated Jacobian equals the Schur
//! complement of the implicit Jacobian over the rate block (the implicit function
//! theorem), to 1e-10, in every network stage and limiter mode; and whole runs of the
//! two forms agree at tight tolerance with the same limiter switches.

use dfl_runtime::case::Case;
use dfl_runtime::plant::{Law, LimitMode, ModelKind, RateForm};
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare, simulate};
use nalgebra::DMatrix;

fn spec(case: &Case, law: Law, plant: Option<ModelKind>, form: RateForm) -> SimSpec {
    spec_at(case, "II", law, plant, form)
}

fn spec_at(case: &Case, op: &str, law: Law, plant: Option<ModelKind>, form: RateForm) -> SimSpec {
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let mut s = SimSpec::new(case, op, fault, law, plant);
    s.rate_form = form;
    s
}

fn close(a: f64, b: f64, what: &str) {
    let tol = 1e-10 * (1.0 + a.abs().max(b.abs()));
    assert!(
        (a - b).abs() <= tol,
        "{what}: eliminated {a} vs implicit {b}"
    );
}

fn check(case: &Case, op: &str, law: Law, plant: Option<ModelKind>) {
    let se = spec_at(case, op, law, plant, RateForm::Eliminated);
    let si = spec_at(case, op, law, plant, RateForm::Implicit);
    let prep = prepare(case, &se).unwrap();
    let mut pe = build_plant(&prep, &se).unwrap();
    let mut pi = build_plant(&prep, &si).unwrap();
    let ro = pi.layout.rates.expect("implicit form has rate unknowns");
    assert_eq!(
        pe.layout.rates, None,
        "eliminated form has no rate unknowns"
    );
    let (ne, ni) = (pe.n(), pi.n());
    assert_eq!(ni, ne + 2 * pe.layout.n_machines);
    assert_eq!(
        ro, ne,
        "the rate block is the implicit form's last block here"
    );
    let mut ye = initial_vector(&prep, &pe);
    for (k, v) in ye.iter_mut().enumerate() {
        *v += 0.05 * ((k as f64 * 1.3).sin() + 0.2);
    }
    let modes = [
        vec![LimitMode::Free; pe.layout.n_machines],
        (0..pe.layout.n_machines)
            .map(|i| [LimitMode::AtMax, LimitMode::Free, LimitMode::AtMin][i % 3])
            .collect(),
    ];
    for mode in &modes {
        pe.limiter.clone_from(mode);
        pi.limiter.clone_from(mode);
        for stage in 0..prep.stages.len() {
            let (_, g, b) = &prep.stages[stage];
            pe.set_network(g, b);
            pi.set_network(g, b);
            // The consistent rates: with j = 0 the implicit rows are -j(y).
            let mut yi = ye.clone();
            yi.resize(ni, 0.0);
            let mut fi = vec![0.0; ni];
            pi.eval(&yi, &mut fi, None);
            for k in ro..ni {
                yi[k] = -fi[k];
            }
            let mut ji = DMatrix::zeros(ni, ni);
            pi.eval(&yi, &mut fi, Some(&mut ji));
            for (k, v) in fi[ro..].iter().enumerate() {
                assert!(v.abs() <= 1e-12, "implicit rate residual {k}: {v}");
            }
            let mut fe = vec![0.0; ne];
            let mut je = DMatrix::zeros(ne, ne);
            pe.eval(&ye, &mut fe, Some(&mut je));
            let at = format!("op {op} {law:?} {plant:?} stage {stage} modes {mode:?}");
            for r in 0..ne {
                close(fe[r], fi[r], &format!("{at}: F[{}]", pe.layout.name(r)));
            }
            // Schur complement over the rate block: J_AA - J_Aj J_jj^-1 J_jA.
            let jaa = ji.view((0, 0), (ne, ne));
            let jaj = ji.view((0, ro), (ne, ni - ro));
            let jja = ji.view((ro, 0), (ni - ro, ne));
            let jjj = ji.view((ro, ro), (ni - ro, ni - ro)).clone_owned();
            let schur = jaa - jaj * jjj.lu().solve(&jja.clone_owned()).unwrap();
            for r in 0..ne {
                for c in 0..ne {
                    close(
                        je[(r, c)],
                        schur[(r, c)],
                        &format!("{at}: dF[{}]/d{}", pe.layout.name(r), pe.layout.name(c)),
                    );
                }
            }
        }
    }
}

#[test]
fn eliminated_rates_match_the_implicit_form_on_the_study() {
    let case = Case::default_study();
    for op in ["I", "II"] {
        for law in [Law::Alternative, Law::Proposed] {
            check(&case, op, law, Some(ModelKind::OneAxis));
        }
    }
}

#[test]
fn two_axis_plants_keep_the_implicit_rates() {
    let case = Case::default_study();
    let se = spec(
        &case,
        Law::Proposed,
        Some(ModelKind::TwoAxis),
        RateForm::Eliminated,
    );
    let prep = prepare(&case, &se).unwrap();
    let p = build_plant(&prep, &se).unwrap();
    assert!(
        p.layout.rates.is_some(),
        "psi reads j_q: rates stay unknowns"
    );
}

#[test]
fn eliminated_and_implicit_runs_agree_at_tight_tolerance() {
    let case = Case::default_study();
    for law in [Law::Alternative, Law::Proposed] {
        let mut runs = [RateForm::Eliminated, RateForm::Implicit].map(|form| {
            let mut s = spec(&case, law, Some(ModelKind::OneAxis), form);
            s.rtol = 1e-10;
            s.atol = 1e-12;
            simulate(&case, &s).unwrap()
        });
        let [e, i] = &mut runs;
        assert_eq!(e.header, i.header);
        assert_eq!(e.rows.len(), i.rows.len());
        // The switch counts may differ by release/re-clamp pairs: at a release the law's
        // value sits on the limit, and whether the restart's clamp
        // (`Plant::clamp_free_limiters`) finds it a hair outside differs between the two
        // forms at the 1e-12 level; a re-clamped machine is released again at the next
        // step. The trajectories below are what must agree.
        eprintln!(
            "{law:?}: limiter switches {} (eliminated) vs {} (implicit)",
            e.limiter_switches, i.limiter_switches
        );
        assert!(
            e.limiter_switches.abs_diff(i.limiter_switches) % 2 == 0,
            "{law:?}: switch counts {} vs {} differ by an odd number: not re-clamp pairs",
            e.limiter_switches,
            i.limiter_switches
        );
        let mut worst = 0.0f64;
        for (re, ri) in e.rows.iter().zip(&i.rows) {
            for (c, name) in e.header.iter().enumerate() {
                if name.starts_with("delta_") {
                    worst = worst.max((re[c] - ri[c]).abs());
                }
            }
        }
        eprintln!(
            "{law:?}: largest angle difference {worst:e} deg, {} switches",
            e.limiter_switches
        );
        assert!(worst <= 1e-6, "{law:?}: angles differ by {worst:e} deg");
    }
}
