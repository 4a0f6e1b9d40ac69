//! The sparse LU of the integrator's iteration matrices on a real network: ACTIVSg2000
//! (`runtime/cases/activsg2000/case_ACTIVSg2000.m`, imported with
//! `--default-dynamics classical`: 432 classical machines, 2,000 buses, 4,864 unknowns,
//! 33,656 Jacobian entries), the unreduced plant's Jacobian `J` in the fault-on stage of
//! a bolted fault at bus 1001, at the operating point. The iteration matrices are Radau
//! IIA's, `(γ/h) M - J` (real) and `((α + iβ)/h) M - J` (complex), at h = 10 ms.
//! `cargo bench -p dfl-runtime --bench sparse_lu` (about two minutes).
//!
//! Each figure is one numeric factorization followed by one solve (`factor_solve/…`), or
//! one solve alone (`solve/…`), of the same matrix each iteration:
//! - `faer_simplicial`: faer 0.24's simplicial LU after its symbolic analysis (COLAMD),
//!   the integrator's LU before `dfl_numerics::refactor_lu`: each numeric factorization
//!   searches each column's reach again and chooses its pivots;
//! - `refactor_amd`, `refactor_colamd`: `RefactorLu` on the kept pivot sequence and
//!   structure (values only), on the AMD ordering (the integrator's) and on COLAMD;
//! - `pivoting_amd`: `RefactorLu` with its pivot sequence forgotten each time (the
//!   pivoting factorization of the first step and of a fallback);
//! - with `--features bench-klu` also SuiteSparse KLU through the crate `klu-rs` 0.4 (its
//!   vendored C sources, built by `klu_sys`; default settings: BTF, AMD, `tol` 1e-3),
//!   `klu_analyze` once: `klu_refactor` (`klu_refactor`, then `klu_rcond`, as `klu-rs`
//!   refactors) and `klu_factor` (a fresh numeric object each time, as KLU factors).
//!   KLU is LGPL-2.1: the feature only builds this bench, never the simulator.
//!
//! The bench prints the nonzeros of the factors of each ordering before it runs.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dfl_numerics::DaeSystem;
use dfl_numerics::refactor_lu::{FactorScalar, Ordering, OrderingKind, RefactorLu};
use dfl_numerics::sparse::SparsePattern;
use dfl_runtime::import::{DefaultDynamics, ImportOptions, import_file};
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::scenario::{build_unreduced_plant, initial_unreduced_vector, prepare};
use dfl_runtime::study::{self, BusFaultOptions, RunOptions};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};
use num_complex::Complex64;
use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Radau IIA's eigenvalue constants (`1/u1`, `α`, `β` of `radau5.rs`).
fn radau_constants() -> (f64, f64, f64) {
    let c81 = 81f64.powf(1.0 / 3.0);
    let c9 = 9f64.powf(1.0 / 3.0);
    let u1 = (6.0 + c81 - c9) / 30.0;
    let alph = (12.0 - c81 + c9) / 60.0;
    let beta = (c81 + c9) * 3f64.sqrt() / 60.0;
    let cno = alph * alph + beta * beta;
    (1.0 / u1, alph / cno, beta / cno)
}

/// The pattern, the Jacobian on it and the number of differential unknowns.
fn activsg2000_jacobian() -> (SparsePattern, Vec<f64>, usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/activsg2000/case_ACTIVSg2000.m");
    let opts = ImportOptions {
        default_dynamics: Some(DefaultDynamics::Classical),
        ..ImportOptions::default()
    };
    let case = import_file(&path, &opts).expect("ACTIVSg2000 imports").case;
    let o = RunOptions {
        t_end: Some(5.0),
        network: NetworkForm::Unreduced,
        bus_fault: Some(BusFaultOptions {
            bus: "1001".into(),
            r_f: 0.0,
            x_f: 0.0,
            open: Vec::new(),
        }),
        ..RunOptions::default()
    };
    let op = case.operating_points[0].name.clone();
    let spec = study::spec_from(&case, &op, &o, None, 0.2, &|_| "field").unwrap();
    let prep = prepare(&case, &spec).unwrap();
    let mut plant = build_unreduced_plant(&prep, &spec).unwrap();
    let y = initial_unreduced_vector(&prep, &plant);
    let pattern = plant.jacobian_pattern().unwrap().clone();
    plant.set_stage(1);
    let mut jac = vec![0.0; pattern.nnz()];
    plant.sparse_jacobian(0.1, &y, &mut jac).unwrap();
    (pattern, jac, plant.n_diff())
}

/// `shift M - J` on the pattern.
fn shifted<T: FactorScalar>(
    p: &SparsePattern,
    jac: &[f64],
    nd: usize,
    shift: T,
    real: fn(f64) -> T,
) -> Vec<T> {
    let mut v: Vec<T> = jac.iter().map(|&j| real(-j)).collect();
    for j in 0..nd {
        v[p.diag(j)] = v[p.diag(j)] + shift;
    }
    v
}

/// faer's simplicial LU as the integrator used it.
struct Faer<T: faer::traits::ComplexField> {
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, T>,
    mem: MemBuffer,
}

impl<T: faer::traits::ComplexField> Faer<T> {
    fn new(p: &SparsePattern) -> Self {
        let symbolic = factorize_symbolic_lu(sym(p), Default::default()).unwrap();
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<T>(1, Par::Seq),
        ]);
        Faer {
            symbolic,
            numeric: NumericLu::new(),
            mem: MemBuffer::new(req),
        }
    }
    fn factor(&mut self, p: &SparsePattern, vals: &[T]) {
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                SparseColMatRef::new(sym(p), vals),
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .unwrap();
    }
    fn solve(&mut self, b: &mut [T]) {
        let n = b.len();
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }
}

fn sym(p: &SparsePattern) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(p.n(), p.n(), p.col_ptr(), None, p.row_idx())
}

/// The scalars every measured LU takes.
#[cfg(not(feature = "bench-klu"))]
trait Scalar: FactorScalar + faer::traits::ComplexField {}
#[cfg(not(feature = "bench-klu"))]
impl<T: FactorScalar + faer::traits::ComplexField> Scalar for T {}
#[cfg(feature = "bench-klu")]
trait Scalar: FactorScalar + faer::traits::ComplexField + klu_rs::KluData {}
#[cfg(feature = "bench-klu")]
impl<T: FactorScalar + faer::traits::ComplexField + klu_rs::KluData> Scalar for T {}

fn bench_scalar<T: Scalar>(
    c: &mut Criterion,
    name: &str,
    p: &SparsePattern,
    vals: &[T],
    rhs: &[T],
) {
    let mut g = c.benchmark_group(format!("factor_solve_{name}"));
    let mut faer = Faer::<T>::new(p);
    g.bench_function(BenchmarkId::from_parameter("faer_simplicial"), |b| {
        let mut x = rhs.to_vec();
        b.iter(|| {
            faer.factor(p, black_box(vals));
            x.copy_from_slice(rhs);
            faer.solve(&mut x);
            black_box(x[0])
        })
    });
    for (label, kind) in [
        ("refactor_amd", OrderingKind::Amd),
        ("refactor_colamd", OrderingKind::Colamd),
    ] {
        let mut lu = RefactorLu::<T>::new(Arc::new(Ordering::with(p, kind).unwrap()));
        lu.factor(vals).unwrap();
        eprintln!("{name} {label}: L+U nnz {} (A {})", lu.nnz(), p.nnz());
        g.bench_function(BenchmarkId::from_parameter(label), |b| {
            let mut x = rhs.to_vec();
            b.iter(|| {
                lu.factor(black_box(vals)).unwrap();
                x.copy_from_slice(rhs);
                lu.solve_in_place(&mut x);
                black_box(x[0])
            })
        });
    }
    #[cfg(feature = "bench-klu")]
    klu::bench(&mut g, p, vals, rhs);
    let mut lu = RefactorLu::<T>::new(Arc::new(Ordering::with(p, OrderingKind::Amd).unwrap()));
    g.bench_function(BenchmarkId::from_parameter("pivoting_amd"), |b| {
        let mut x = rhs.to_vec();
        b.iter(|| {
            lu.forget_pivots();
            lu.factor(black_box(vals)).unwrap();
            x.copy_from_slice(rhs);
            lu.solve_in_place(&mut x);
            black_box(x[0])
        })
    });
    g.finish();
    let mut g = c.benchmark_group(format!("solve_{name}"));
    faer.factor(p, vals);
    g.bench_function(BenchmarkId::from_parameter("faer_simplicial"), |b| {
        let mut x = rhs.to_vec();
        b.iter(|| {
            x.copy_from_slice(rhs);
            faer.solve(&mut x);
            black_box(x[0])
        })
    });
    let mut lu = RefactorLu::<T>::new(Arc::new(Ordering::with(p, OrderingKind::Amd).unwrap()));
    lu.factor(vals).unwrap();
    g.bench_function(BenchmarkId::from_parameter("refactor_amd"), |b| {
        let mut x = rhs.to_vec();
        b.iter(|| {
            x.copy_from_slice(rhs);
            lu.solve_in_place(&mut x);
            black_box(x[0])
        })
    });
    g.finish();
}

#[cfg(feature = "bench-klu")]
mod klu {
    use super::*;
    use criterion::BenchmarkGroup;
    use criterion::measurement::WallTime;
    use klu_rs::{FixedKluMatrix, KluData, KluMatrixBuilder, KluSettings};

    /// KLU's matrix on the pattern with the values `vals` (klu-rs sorts each column's
    /// rows, as the pattern stores them).
    fn matrix<D: KluData>(p: &SparsePattern, vals: &[D]) -> FixedKluMatrix<i32, D> {
        let mut builder = KluMatrixBuilder::<i32>::new(p.n() as i32);
        for c in 0..p.n() {
            for &r in &p.row_idx()[p.col_ptr()[c]..p.col_ptr()[c + 1]] {
                builder.add_entry(c as i32, r as i32);
            }
        }
        let m = builder
            .finish(KluSettings::new())
            .create_matrix::<D>()
            .expect("KLU analyzes the pattern");
        for (cell, &v) in m.data().iter().zip(vals) {
            cell.set(v);
        }
        m
    }

    pub fn bench<T: FactorScalar + KluData>(
        g: &mut BenchmarkGroup<'_, WallTime>,
        p: &SparsePattern,
        vals: &[T],
        rhs: &[T],
    ) {
        let mut m = matrix(p, vals);
        assert!(!m.lu_factorize(None), "KLU: singular");
        g.bench_function(BenchmarkId::from_parameter("klu_refactor"), |b| {
            let mut x = rhs.to_vec();
            b.iter(|| {
                // An rcond threshold of infinity: the refactorization is always kept.
                assert!(!m.lu_factorize(Some(f64::INFINITY)));
                x.copy_from_slice(rhs);
                m.solve_linear_system(&mut x);
                black_box(x[0])
            })
        });
        g.bench_function(BenchmarkId::from_parameter("klu_factor"), |b| {
            let mut x = rhs.to_vec();
            b.iter(|| {
                assert!(!m.lu_factorize(None));
                x.copy_from_slice(rhs);
                m.solve_linear_system(&mut x);
                black_box(x[0])
            })
        });
    }
}

fn benches(c: &mut Criterion) {
    let (p, jac, nd) = activsg2000_jacobian();
    let h = 0.01;
    let (u1, alph, beta) = radau_constants();
    let real = shifted(&p, &jac, nd, u1 / h, |v| v);
    let complex = shifted(&p, &jac, nd, Complex64::new(alph / h, beta / h), |v| {
        Complex64::new(v, 0.0)
    });
    let rhs_r: Vec<f64> = (0..p.n()).map(|i| 1.0 + (i % 13) as f64 * 0.1).collect();
    let rhs_c: Vec<Complex64> = rhs_r.iter().map(|&v| Complex64::new(v, 0.5 - v)).collect();
    bench_scalar(c, "f64", &p, &real, &rhs_r);
    bench_scalar(c, "c64", &p, &complex, &rhs_c);
}

criterion_group! {
    name = sparse_lu_benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    targets = benches
}
criterion_main!(sparse_lu_benches);
