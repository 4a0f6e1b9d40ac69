//! The sparse linear algebra of the integrators: a system that offers a Jacobian pattern
//! ([`DaeSystem::jacobian_pattern`]) is integrated by every method with faer's sparse LU
//! (its dense Jacobian is refused, so a method on the dense path fails) and gives the
//! same solution as the dense path; the consistency solve works on the sparse form; a
//! structurally singular iteration matrix is reported.

use dfl_numerics::Stepper;
use dfl_numerics::bdf::Bdf;
use dfl_numerics::radau5::*;
use dfl_numerics::rodas::Rodas5P;
use nalgebra::DMatrix;

/// A ring of `m` damped oscillators `x_k' = v_k`, `v_k' = -x_k - 0.1 v_k + z_k`, each
/// driven by an algebraic coupling `0 = z_k - 0.5 (x_{k-1} - 2 x_k + x_{k+1}) - sin(t) /
/// (k + 1) - 0.1 z_{k+1}` (neighbours on the ring). Unknowns: `x`, `v`, then `z`.
struct Ring {
    m: usize,
    sparse: bool,
    pattern: SparsePattern,
    /// Set to break the algebraic block: row z_0 without any z (its entries stay in the
    /// pattern as explicit zeros), so `J_zz` is numerically singular.
    broken: bool,
}

impl Ring {
    fn new(m: usize, sparse: bool) -> Self {
        let mut r = Ring {
            m,
            sparse,
            pattern: SparsePattern::default(),
            broken: false,
        };
        let mut e = Vec::new();
        r.entries(&mut |i, j, _| e.push((i, j)), &vec![0.0; 3 * m], true);
        r.pattern = SparsePattern::from_entries(3 * m, &e).unwrap();
        r
    }

    /// Every Jacobian entry `(row, col, value)` at `y` (with `all`, also those whose value
    /// is zero: the pattern).
    fn entries(&self, put: &mut dyn FnMut(usize, usize, f64), _y: &[f64], all: bool) {
        let m = self.m;
        let (x, v, z) = (0, m, 2 * m);
        for k in 0..m {
            let (l, r) = ((k + m - 1) % m, (k + 1) % m);
            put(x + k, v + k, 1.0);
            put(v + k, x + k, -1.0);
            put(v + k, v + k, -0.1);
            put(v + k, z + k, 1.0);
            let zz = if self.broken && k == 0 { 0.0 } else { 1.0 };
            if zz != 0.0 || all {
                put(z + k, z + k, zz);
            }
            put(z + k, x + l, -0.5);
            put(z + k, x + k, 1.0);
            put(z + k, x + r, -0.5);
            let zr = if self.broken && k == 0 { 0.0 } else { -0.1 };
            if zr != 0.0 || all {
                put(z + k, z + r, zr);
            }
        }
    }
}

impl DaeSystem for Ring {
    fn n(&self) -> usize {
        3 * self.m
    }
    fn n_diff(&self) -> usize {
        2 * self.m
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        let m = self.m;
        for k in 0..m {
            let (l, r) = ((k + m - 1) % m, (k + 1) % m);
            let (xk, vk, zk) = (y[k], y[m + k], y[2 * m + k]);
            f[k] = vk;
            f[m + k] = -xk - 0.1 * vk + zk;
            let (zz, zr) = if self.broken && k == 0 {
                (0.0, 0.0)
            } else {
                (zk, 0.1 * y[2 * m + r])
            };
            f[2 * m + k] = zz - 0.5 * (y[l] - 2.0 * xk + y[r]) - t.sin() / (k + 1) as f64 - zr;
        }
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        if self.sparse {
            return Err(SystemError::new(
                "dense Jacobian asked of the sparse system",
            ));
        }
        self.entries(&mut |i, j, v| jac[(i, j)] += v, y, false);
        Ok(())
    }
    fn time_derivative(
        &mut self,
        t: f64,
        _y: &[f64],
        dfdt: &mut [f64],
    ) -> Result<bool, SystemError> {
        let m = self.m;
        dfdt[..2 * m].fill(0.0);
        for k in 0..m {
            dfdt[2 * m + k] = -t.cos() / (k + 1) as f64;
        }
        Ok(true)
    }
    fn jacobian_pattern(&self) -> Option<&SparsePattern> {
        self.sparse.then_some(&self.pattern)
    }
    fn sparse_jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        values: &mut [f64],
    ) -> Result<(), SystemError> {
        let p = &self.pattern;
        self.entries(
            &mut |i, j, v| values[p.position(i, j).unwrap()] += v,
            y,
            false,
        );
        Ok(())
    }
}

/// A workspace of each method for `sys`, at rtol 1e-8, atol 1e-10.
fn methods(sys: &Ring) -> Vec<(&'static str, Box<dyn Stepper>)> {
    let (n, nd) = (sys.n(), sys.n_diff());
    let opts = Options {
        rtol: 1e-8,
        atol: 1e-10.into(),
        ..Options::default()
    };
    vec![
        (
            "radau5",
            Box::new(Radau5::new(n, nd, opts.clone()).unwrap()),
        ),
        (
            "rodas5p",
            Box::new(Rodas5P::new(n, nd, opts.clone()).unwrap()),
        ),
        ("bdf", Box::new(Bdf::new(n, nd, opts).unwrap())),
    ]
}

/// The consistent start and the state at t = 10 by `s`.
fn solve(s: &mut dyn Stepper, sys: &mut Ring) -> (Vec<f64>, Stats, usize) {
    let n = sys.n();
    let mut y: Vec<f64> = (0..n)
        .map(|i| if i < sys.m { 0.1 * i as f64 } else { 0.0 })
        .collect();
    let iters = s
        .solve_algebraic(sys, 0.0, &mut y, &ConsistencyOptions::default())
        .unwrap();
    let mut grid = OutputGrid::empty();
    s.integrate(sys, 0.0, &mut y, 10.0, &mut grid, &mut |_, _| {
        Control::Continue
    })
    .unwrap();
    (y, s.stats(), iters)
}

#[test]
fn sparse_and_dense_paths_agree() {
    let m = 40;
    let (dense, sparse) = (Ring::new(m, false), Ring::new(m, true));
    for ((name, mut sd), (_, mut ss)) in methods(&dense).into_iter().zip(methods(&sparse)) {
        let (yd, std, _) = solve(&mut *sd, &mut Ring::new(m, false));
        let (ys, sts, iters) = solve(&mut *ss, &mut Ring::new(m, true));
        // The algebraic part is linear: one Newton step, then the check.
        assert!(iters <= 2, "{name}: {iters} consistency iterations");
        let dev = yd
            .iter()
            .zip(&ys)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let size = yd.iter().map(|a| a.abs()).fold(0.0, f64::max);
        assert!(size > 0.1, "{name}: a solution that moves: {size}");
        // Same method, same steps up to rounding of the two LUs.
        eprintln!(
            "{name}: sparse vs dense {dev:.2e}, {} / {} steps",
            sts.steps, std.steps
        );
        assert!(dev < 1e-9, "{name}: sparse vs dense: {dev}");
        assert!(
            sts.steps.abs_diff(std.steps) <= 2,
            "{name}: {sts:?} vs {std:?}"
        );
        assert!(sts.lu_factorizations > 0 && sts.jacobian_evals > 0);
    }
}

#[test]
fn singular_sparse_matrix_is_reported() {
    let mut sys = Ring::new(5, true);
    sys.broken = true;
    // The sparse LU sees no structural singularity (the zeros are stored): its zero
    // pivot gives a non-finite step, reported as such.
    let n = sys.n();
    let mut s = Radau5::new(n, sys.n_diff(), Options::default()).unwrap();
    // x with a nonzero second difference at k = 0: row z_0 has a residual to remove.
    let mut y: Vec<f64> = (0..n)
        .map(|i| if i < 5 { 0.1 * (i * i) as f64 } else { 0.0 })
        .collect();
    let r = s.solve_algebraic(&mut sys, 0.0, &mut y, &ConsistencyOptions::default());
    assert!(
        matches!(
            r,
            Err(IntegratorError::SingularMatrix { .. } | IntegratorError::NonFinite { .. })
        ),
        "{r:?}"
    );
}
