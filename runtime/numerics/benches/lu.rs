//! Dense LU micro-benchmarks: `DenseLu::factor` and `DenseLu::solve` for `f64`
//! and `Complex64` at the sizes the Radau IIA integrator sees (the study's 9 and
//! 18 unknowns, and synthetic cases of 100 and 300).
//! `cargo bench -p dfl-numerics --bench lu` (about three minutes).
//!
//! Two kinds of matrices:
//! - `dense`: pseudo-random entries in [-1, 1] (partial pivoting swaps rows in
//!   most columns);
//! - `grid`: the pattern of the simulator's Newton matrices for N one-axis
//!   machines (n = 3N; per machine delta, omega, e_q'), about 45 % nonzero: the
//!   delta row has the diagonal and omega_i, the omega and e_q' rows couple to
//!   every machine's delta and e_q' (dense reduced network), diagonal about 111.
//!
//! `factor` is timed on a fresh copy of the matrix each iteration (the copy is
//! made outside the timed region). `reference_factor` is the previous
//! (unblocked, textbook) implementation, kept here to compare in the same run.

// `DenseLu` is crate-private; compile its source into this bench crate.
#[allow(dead_code, unused_imports)]
#[path = "../src/lu.rs"]
mod lu;
// The random numbers of its unit tests (which `cargo clippy --all-targets` builds) and of
// this bench's matrices.
#[path = "../src/test_rng.rs"]
mod test_rng;

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use lu::{DenseLu, LuScalar};
use num_complex::Complex64;
use std::hint::black_box;
use std::time::Duration;
use test_rng::Rng;

const SIZES: [usize; 4] = [9, 18, 100, 300];
const GRID_SIZES: [usize; 2] = [99, 300];

trait Random: LuScalar {
    const NAME: &'static str;
    fn random(rng: &mut Rng) -> Self;
    fn real(x: f64) -> Self;
    /// The diagonal shift of the Newton matrix (gamma / h, complex for the
    /// complex matrix).
    fn shift() -> Self;
}

impl Random for f64 {
    const NAME: &'static str = "f64";
    fn random(rng: &mut Rng) -> Self {
        rng.next()
    }
    fn real(x: f64) -> Self {
        x
    }
    fn shift() -> Self {
        111.0
    }
}

impl Random for Complex64 {
    const NAME: &'static str = "c64";
    fn random(rng: &mut Rng) -> Self {
        Complex64::new(rng.next(), rng.next())
    }
    fn real(x: f64) -> Self {
        Complex64::new(x, 0.0)
    }
    fn shift() -> Self {
        Complex64::new(87.0, 106.0)
    }
}

fn dense<T: Random>(n: usize) -> DenseLu<T> {
    let mut rng = Rng(0x5eed ^ n as u64);
    let mut lu = DenseLu::<T>::new(n);
    for v in lu.a.as_mut_slice() {
        *v = T::random(&mut rng);
    }
    lu
}

fn grid<T: Random>(n: usize) -> DenseLu<T> {
    assert_eq!(n % 3, 0);
    let mut rng = Rng(0x9a1d ^ n as u64);
    let mut lu = DenseLu::<T>::new(n);
    let machines = n / 3;
    for i in 0..machines {
        let (d, w, e) = (3 * i, 3 * i + 1, 3 * i + 2);
        lu.a[(d, w)] = T::real(-1.0);
        for j in 0..machines {
            let (dj, ej) = (3 * j, 3 * j + 2);
            let local = if i == j { 100.0 } else { 1.0 };
            lu.a[(w, dj)] = T::real(0.4 * local * rng.next());
            lu.a[(w, ej)] = T::real(0.1 * local * rng.next());
            lu.a[(e, dj)] = T::real(1e-3 * local * rng.next());
            lu.a[(e, ej)] = T::real(3e-3 * local * rng.next());
        }
    }
    for k in 0..n {
        lu.a[(k, k)] = lu.a[(k, k)] + T::shift();
    }
    lu
}

/// The previous `DenseLu::factor`: textbook right-looking elimination.
fn reference_factor<T: LuScalar>(data: &mut [T], perm: &mut [usize]) -> Result<(), usize> {
    let n = perm.len();
    let data = &mut data[..n * n];
    let zero = T::zero();
    for k in 0..n {
        let colk = &data[k * n..(k + 1) * n];
        let mut p = k;
        let mut pmax = colk[k].magnitude();
        for (i, v) in colk.iter().enumerate().skip(k + 1) {
            let m = v.magnitude();
            if m > pmax {
                pmax = m;
                p = i;
            }
        }
        perm[k] = p;
        if !(pmax > 0.0 && pmax.is_finite()) {
            return Err(k);
        }
        if p != k {
            for col in data.chunks_exact_mut(n) {
                col.swap(k, p);
            }
        }
        let (left, right) = data.split_at_mut((k + 1) * n);
        let colk = &mut left[k * n..];
        let piv = colk[k];
        let lk = &mut colk[k + 1..];
        for v in lk.iter_mut() {
            *v = *v / piv;
        }
        let lk = &*lk;
        for colj in right.chunks_exact_mut(n) {
            let akj = colj[k];
            if akj != zero {
                for (a, &l) in colj[k + 1..].iter_mut().zip(lk) {
                    *a = *a - l * akj;
                }
            }
        }
    }
    Ok(())
}

fn bench_factor<T: Random>(
    c: &mut Criterion,
    kind: &str,
    sizes: &[usize],
    make: fn(usize) -> DenseLu<T>,
) {
    let mut g = c.benchmark_group(format!("factor_{}_{kind}", T::NAME));
    for &n in sizes {
        let lu0 = make(n);
        g.bench_with_input(BenchmarkId::new("new", n), &n, |b, _| {
            b.iter_batched_ref(
                || lu0.clone(),
                |lu| black_box(lu.factor()),
                BatchSize::LargeInput,
            )
        });
        g.bench_with_input(BenchmarkId::new("reference", n), &n, |b, _| {
            b.iter_batched_ref(
                || (lu0.a.clone(), vec![0; n]),
                |(a, perm)| black_box(reference_factor(a.as_mut_slice(), perm)),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn bench_solve<T: Random>(c: &mut Criterion) {
    let mut g = c.benchmark_group(format!("solve_{}_dense", T::NAME));
    for n in SIZES {
        let mut lu = dense::<T>(n);
        lu.factor().expect("random matrix is regular");
        let mut rng = Rng(7);
        let rhs: Vec<T> = (0..n).map(|_| T::random(&mut rng)).collect();
        let mut x = rhs.clone();
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                lu.solve(black_box(&mut x));
                black_box(x[0])
            })
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_factor::<f64>(c, "dense", &SIZES, dense);
    bench_factor::<Complex64>(c, "dense", &SIZES, dense);
    bench_factor::<f64>(c, "grid", &GRID_SIZES, grid);
    bench_factor::<Complex64>(c, "grid", &GRID_SIZES, grid);
    bench_solve::<f64>(c);
    bench_solve::<Complex64>(c);
}

criterion_group! {
    name = lu_benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    targets = benches
}
criterion_main!(lu_benches);
