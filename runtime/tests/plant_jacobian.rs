//! The plant's assembled Jacobian (chain rule over the generated kernels) against
//! central finite differences of its residual, for every plant and law, in the fault-on
//! and post-fault networks, away from equilibrium.

use dfl_runtime::case::Case;
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare};

mod common;
use common::check_jacobian;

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
        check_jacobian(
            &mut plant,
            &y,
            &format!("{plant_kind:?}/{law:?} stage {stage}"),
        );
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
