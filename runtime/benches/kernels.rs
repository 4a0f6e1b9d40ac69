//! Kernel and plant micro-benchmarks plus one full study simulation.
//! `cargo bench -p dfl-runtime` (about a minute).

use criterion::{Criterion, criterion_group, criterion_main};
use dfl_generated::{flux_decay, law_proposed, network};
use dfl_runtime::case::Case;
use dfl_runtime::case::ModelKind;
use dfl_runtime::models::Law;
use dfl_runtime::scenario::{
    DEFAULT_ATOL, DEFAULT_RTOL, build_plant, initial_vector, prepare, simulate_prepared,
};
use dfl_runtime::study::study_spec;
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::Duration;

fn kernels(c: &mut Criterion) {
    let x = [0.7, 0.01, 1.05];
    let u = [1.8];
    let net = [0.3, 0.6];
    // The parameters by name (the generated index constants), r_a = 0.
    let p = {
        use flux_decay::rhs_p as pi;
        let mut p = [0.0; pi::LEN];
        for (k, v) in [
            (pi::OMEGA_0, 8.0),
            (pi::H, 2.0),
            (pi::D, 0.9),
            (pi::T_DO_PRIME, 0.3),
            (pi::X_D, 6.0),
            (pi::X_D_PRIME, 1.0),
            (pi::P_M, 0.8),
        ] {
            p[k] = v;
        }
        p
    };
    c.bench_function("flux_decay::rhs", |b| {
        b.iter(|| {
            let mut dx = [0.0; 3];
            flux_decay::rhs(
                black_box(&x),
                black_box(&u),
                black_box(&net),
                black_box(&p),
                &mut dx,
            );
            dx
        })
    });
    c.bench_function("flux_decay::rhs_jacobian", |b| {
        b.iter(|| {
            let (mut a, mut bu, mut bn) = ([0.0; 9], [0.0; 3], [0.0; 6]);
            flux_decay::rhs_jacobian(
                black_box(&x),
                black_box(&u),
                black_box(&net),
                black_box(&p),
                &mut a,
                &mut bu,
                &mut bn,
            );
            (a, bu, bn)
        })
    });
    let src = [1.1, 1.0];
    // The runtime calls the `*_trig` kernels with sin/cos of delta_i - delta_j.
    let trig = [(0.8f64 - 0.1).sin(), (0.8f64 - 0.1).cos()];
    let rate = [0.02, -0.01];
    let y = [0.5, -4.0];
    c.bench_function("network::pair_currents_trig", |b| {
        b.iter(|| {
            let mut i = [0.0; 2];
            network::pair_currents_trig(black_box(&src), black_box(&trig), black_box(&y), &mut i);
            i
        })
    });
    c.bench_function("network::pair_current_rates_trig_jacobian", |b| {
        b.iter(|| {
            let (mut a, mut r, mut g, mut h) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
            network::pair_current_rates_trig_jacobian(
                black_box(&src),
                black_box(&[0.01, 0.0]),
                black_box(&trig),
                black_box(&rate),
                black_box(&y),
                &mut a,
                &mut r,
                &mut g,
                &mut h,
            );
            (a, r, g, h)
        })
    });
    let meas = [0.5, 0.6, 0.01, 0.02, 0.8, 0.2];
    let k = [10.0, 5.0, 2.0, 1.0];
    let lp = [8.0, 6.0, 0.3, 1.0, 0.9];
    c.bench_function("law_proposed::field_voltage", |b| {
        b.iter(|| {
            let mut e = [0.0; 2];
            law_proposed::field_voltage(
                black_box(&x),
                black_box(&meas),
                black_box(&k),
                black_box(&lp),
                &mut e,
            );
            e
        })
    });
}

fn plant(c: &mut Criterion) {
    let case = Case::default_study();
    for law in [Law::None, Law::Proposed] {
        let spec = study_spec(
            &case,
            law,
            Some(ModelKind::OneAxis),
            DEFAULT_RTOL,
            DEFAULT_ATOL,
        )
        .expect("study spec");
        let prep = prepare(&case, &spec).expect("prepare");
        let mut plant = build_plant(&prep, &spec).expect("plant");
        let y = initial_vector(&prep, &plant);
        let n = plant.n();
        let mut f = vec![0.0; n];
        let mut jac = DMatrix::zeros(n, n);
        let name = spec.law.name();
        c.bench_function(&format!("plant::eval residual ({name})"), |b| {
            b.iter(|| {
                plant.eval(black_box(&y), &mut f, None);
                f[0]
            })
        });
        c.bench_function(&format!("plant::eval with jacobian ({name})"), |b| {
            b.iter(|| {
                jac.fill(0.0);
                plant.eval(black_box(&y), &mut f, Some(&mut jac));
                jac[(0, 0)]
            })
        });
        c.bench_function(&format!("simulate_prepared study ({name})"), |b| {
            b.iter(|| simulate_prepared(black_box(&prep), black_box(&spec)).expect("simulate"))
        });
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = kernels, plant }
criterion_main!(benches);
