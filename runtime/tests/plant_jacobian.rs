//! The plant's assembled Jacobian (chain rule over the generated kernels) against
//! central finite differences of its residual, for every plant and law, in the fault-on
//! and post-fault networks, away from equilibrium.

use dfl_runtime::case::Case;
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare};
use nalgebra::DMatrix;

fn check(plant_kind: ModelKind, law: Law, x_q_prime: Option<f64>) {
    check_case(Case::default_study(), Some(plant_kind), law, x_q_prime);
}

/// `case` with its machines' own models (`plant` None) or all on `plant`.
fn check_case(mut case: Case, plant: Option<ModelKind>, law: Law, x_q_prime: Option<f64>) {
    let plant_kind = plant;
    if let Some(xqp) = x_q_prime {
        for m in &mut case.machines {
            m.x_q_prime_pu = Some(xqp);
        }
    }
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let spec = SimSpec::new(&case, "II", fault, law, plant_kind);
    let prep = prepare(&case, &spec).unwrap();
    let mut plant = build_plant(&prep, &spec).unwrap();
    let mut y = initial_vector(&prep, &plant);
    // Move away from the equilibrium deterministically.
    for (k, v) in y.iter_mut().enumerate() {
        *v += 0.05 * ((k as f64 * 1.7).sin() + 0.3);
    }
    for stage in 1..prep.stages.len() {
        let (_, g, b) = &prep.stages[stage];
        plant.set_network(g, b);
        let n = plant.n();
        let mut f = vec![0.0; n];
        let mut jac = DMatrix::zeros(n, n);
        plant.eval(&y, &mut f, Some(&mut jac));
        for c in 0..n {
            let h = 1e-6 * (1.0 + y[c].abs());
            let mut yp = y.clone();
            let mut ym = y.clone();
            yp[c] += h;
            ym[c] -= h;
            let mut fp = vec![0.0; n];
            let mut fm = vec![0.0; n];
            plant.eval(&yp, &mut fp, None);
            plant.eval(&ym, &mut fm, None);
            for r in 0..n {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                let an = jac[(r, c)];
                let tol = 1e-6 * (1.0 + fd.abs().max(an.abs()));
                assert!(
                    (fd - an).abs() <= tol,
                    "{plant_kind:?}/{law:?} stage {stage}: dF[{r}]/dy[{c}] analytic {an} vs FD {fd}"
                );
            }
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_for_every_plant_and_law() {
    for law in Law::ALL {
        check(ModelKind::OneAxis, law, None);
        check(ModelKind::TwoAxis, law, None);
        check(ModelKind::TwoAxis, law, Some(0.45));
    }
    check(ModelKind::Classical, Law::None, None);
}

#[test]
fn jacobian_matches_finite_differences_for_mixed_models() {
    let mixed = |a: ModelKind, b: ModelKind| {
        let mut case = Case::default_study();
        case.machines[0].model = a;
        case.machines[1].model = b;
        case
    };
    check_case(
        mixed(ModelKind::Classical, ModelKind::TwoAxis),
        None,
        Law::None,
        Some(0.45),
    );
    check_case(
        mixed(ModelKind::TwoAxis, ModelKind::Classical),
        None,
        Law::None,
        None,
    );
    for law in Law::ALL {
        check_case(
            mixed(ModelKind::OneAxis, ModelKind::TwoAxis),
            None,
            law,
            Some(0.45),
        );
        check_case(
            mixed(ModelKind::TwoAxis, ModelKind::OneAxis),
            None,
            law,
            None,
        );
    }
}
