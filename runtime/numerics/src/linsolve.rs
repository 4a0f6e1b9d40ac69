//! The integrator's linear algebra: the Jacobian `J = ∂F/∂y`, the Radau IIA iteration
//! matrices `(γ/h) M - J` (real) and `((α + iβ)/h) M - J` (complex), and the algebraic
//! block `J_zz` of the consistency solve, each factored and solved.
//!
//! Two forms behind one interface ([`LinearSolver`]), chosen per system at the start of
//! each `integrate` / `solve_algebraic` call:
//!
//! * **dense** (default): `J` as a dense matrix, singleton rows eliminated before a dense
//!   LU ([`crate::reduced`]); O(n³) per factorization;
//! * **sparse**: for a system that offers a pattern ([`DaeSystem::jacobian_pattern`]),
//!   `J` as values on that fixed CSC pattern and the LU of [`crate::refactor_lu`]: the
//!   AMD column ordering once per pattern (shared by every solver on it, so also
//!   across the runs of a process), a factorization with threshold partial pivoting the
//!   first time, and after that refactorizations on the kept pivot sequence and
//!   structure of the factors (values only) while every kept pivot passes its check.
//!   Each of the three matrices (real, complex, algebraic) keeps its own pivot sequence,
//!   across steps and `integrate` calls while the pattern is unchanged. The consistency
//!   solve factors the full pattern with the differential rows replaced by identity
//!   rows, whose solution with zero differential right-hand side is `J_zz⁻¹ b_z`.
//!
//! A matrix without a usable pivot in some column (structurally, or numerically zero
//! there) is reported like the dense form's zero pivot; a nearly singular one gives
//! large or non-finite solutions, which the Newton iteration treats as a failed step
//! (the step is shrunk) and the consistency solve reports as non-finite.

use crate::lu::DenseLu;
use crate::problem::{DaeSystem, SystemError};
use crate::reduced::{ShiftScalar, ShiftedLu, Singletons};
use crate::refactor_lu::{FactorScalar, Ordering, RefactorLu};
use crate::sparse::SparsePattern;
use crate::timing::{Part, Timings, tick};
use nalgebra::DMatrix;
use num_complex::Complex64;
use std::sync::Arc;

/// Why a Jacobian evaluation failed.
pub(crate) enum JacobianError {
    System(SystemError),
    /// A non-finite entry in this row.
    NonFinite(usize),
}

/// The dense form's buffers.
#[derive(Clone, Debug)]
struct Dense {
    jac: DMatrix<f64>,
    e1: ShiftedLu<f64>,
    e2: ShiftedLu<Complex64>,
    /// Rows eliminated before the dense LU (from the last Jacobian).
    pattern: Singletons,
    alg: DenseLu<f64>,
}

impl Dense {
    fn new(n: usize, nd: usize) -> Self {
        Dense {
            jac: DMatrix::zeros(n, n),
            e1: ShiftedLu::new(n),
            e2: ShiftedLu::new(n),
            pattern: Singletons::new(n),
            alg: DenseLu::new(n - nd),
        }
    }
}

/// The sparse form's buffers.
#[derive(Clone, Debug)]
struct Sparse {
    pattern: SparsePattern,
    /// `J` on the pattern.
    jac: Vec<f64>,
    real: RefactorLu<f64>,
    complex: RefactorLu<Complex64>,
    alg: RefactorLu<f64>,
    vals_r: Vec<f64>,
    vals_c: Vec<Complex64>,
    vals_a: Vec<f64>,
}

impl Sparse {
    fn new(pattern: &SparsePattern) -> Result<Self, String> {
        let ordering = Ordering::shared(pattern)?;
        let nnz = pattern.nnz();
        Ok(Sparse {
            pattern: pattern.clone(),
            jac: vec![0.0; nnz],
            real: RefactorLu::new(Arc::clone(&ordering)),
            complex: RefactorLu::new(Arc::clone(&ordering)),
            alg: RefactorLu::new(ordering),
            vals_r: vec![0.0; nnz],
            vals_c: vec![Complex64::new(0.0, 0.0); nnz],
            vals_a: vec![0.0; nnz],
        })
    }

    /// Fill `vals` with `S - J` (`shift` on the diagonal of the first `nd` columns).
    fn shifted<T: ShiftScalar>(
        pattern: &SparsePattern,
        jac: &[f64],
        nd: usize,
        shift: T,
        vals: &mut [T],
    ) {
        for (v, &j) in vals.iter_mut().zip(jac) {
            *v = T::real(-j);
        }
        for j in 0..nd {
            let d = pattern.diag(j);
            vals[d] = vals[d] + shift;
        }
    }
}

/// The scalars of the iteration matrices: `f64` for the real matrix `fac1 M - J` (every
/// method's), `Complex64` for Radau IIA's complex one. Each selects its own factors.
trait IterationScalar: ShiftScalar + FactorScalar {
    /// The dense Jacobian, singleton pattern and this scalar's factors.
    fn dense(d: &mut Dense) -> (&DMatrix<f64>, &Singletons, &mut ShiftedLu<Self>);
    /// The pattern, the Jacobian, this scalar's factors and its values buffer.
    fn sparse(s: &mut Sparse) -> (&SparsePattern, &[f64], &mut RefactorLu<Self>, &mut [Self]);
}

impl IterationScalar for f64 {
    fn dense(d: &mut Dense) -> (&DMatrix<f64>, &Singletons, &mut ShiftedLu<f64>) {
        (&d.jac, &d.pattern, &mut d.e1)
    }
    fn sparse(s: &mut Sparse) -> (&SparsePattern, &[f64], &mut RefactorLu<f64>, &mut [f64]) {
        (&s.pattern, &s.jac, &mut s.real, &mut s.vals_r)
    }
}

impl IterationScalar for Complex64 {
    fn dense(d: &mut Dense) -> (&DMatrix<f64>, &Singletons, &mut ShiftedLu<Complex64>) {
        (&d.jac, &d.pattern, &mut d.e2)
    }
    fn sparse(
        s: &mut Sparse,
    ) -> (
        &SparsePattern,
        &[f64],
        &mut RefactorLu<Complex64>,
        &mut [Complex64],
    ) {
        (&s.pattern, &s.jac, &mut s.complex, &mut s.vals_c)
    }
}

#[derive(Clone, Debug)]
enum Form {
    /// Nothing allocated yet.
    Unset,
    Dense(Box<Dense>),
    Sparse(Box<Sparse>),
}

/// Jacobian, iteration matrices and their factorizations, dense or sparse.
#[derive(Clone, Debug)]
pub(crate) struct LinearSolver {
    n: usize,
    nd: usize,
    form: Form,
    /// Eliminate singleton rows before the dense LU.
    pub eliminate_singletons: bool,
    /// Time the factorizations and solves into `timings`.
    pub timing: bool,
    pub timings: Timings,
    /// The algebraic block's LU is that of the Jacobian held (factored since the last
    /// [`LinearSolver::jacobian`]; cleared by the consistency solve at its start).
    pub algebraic_current: bool,
}

impl LinearSolver {
    pub fn new(n: usize, nd: usize) -> Self {
        LinearSolver {
            n,
            nd,
            form: Form::Unset,
            eliminate_singletons: true,
            timing: false,
            timings: Timings::default(),
            algebraic_current: false,
        }
    }

    /// Unknowns.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Differential unknowns (the first ones).
    pub fn n_diff(&self) -> usize {
        self.nd
    }

    /// Choose the form for `sys`: sparse when it offers a pattern (re-analyzed only when
    /// the pattern changed), dense otherwise. Called outside the step loop; allocates
    /// only when the form or the pattern changes.
    pub fn prepare<S: DaeSystem + ?Sized>(&mut self, sys: &S) -> Result<(), String> {
        match sys.jacobian_pattern() {
            Some(p) => {
                if p.n() != self.n {
                    return Err(format!(
                        "the Jacobian pattern is {0} x {0}, the system has {1} unknowns",
                        p.n(),
                        self.n
                    ));
                }
                let same = matches!(&self.form, Form::Sparse(s) if s.pattern == *p);
                if !same {
                    self.form = Form::Sparse(Box::new(Sparse::new(p)?));
                }
            }
            None => {
                if !matches!(self.form, Form::Dense(_)) {
                    self.form = Form::Dense(Box::new(Dense::new(self.n, self.nd)));
                }
            }
        }
        Ok(())
    }

    /// Forget the singleton pattern (the full matrices are factored).
    pub fn reset_singletons(&mut self) {
        if let Form::Dense(d) = &mut self.form {
            d.pattern = Singletons::new(self.n);
        }
    }

    /// Evaluate `J` at `(t, y)` (and, dense, read the singleton pattern from it).
    pub fn jacobian<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
    ) -> Result<(), JacobianError> {
        let (n, nd) = (self.n, self.nd);
        self.algebraic_current = false;
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => {
                d.jac.fill(0.0);
                sys.jacobian(t, y, &mut d.jac)
                    .map_err(JacobianError::System)?;
                if let Some(k) = d.jac.iter().position(|v| !v.is_finite()) {
                    return Err(JacobianError::NonFinite(k % n));
                }
                if self.eliminate_singletons {
                    d.pattern.analyze(&d.jac, nd);
                }
            }
            Form::Sparse(s) => {
                s.jac.fill(0.0);
                sys.sparse_jacobian(t, y, &mut s.jac)
                    .map_err(JacobianError::System)?;
                if let Some(k) = s.jac.iter().position(|v| !v.is_finite()) {
                    return Err(JacobianError::NonFinite(s.pattern.row_idx()[k]));
                }
            }
        }
        Ok(())
    }

    /// Factor `fac1 M - J` and `shift M - J` (the two matrices of Radau IIA). `Err(k)`:
    /// singular at unknown `k`.
    pub fn factor(&mut self, fac1: f64, shift: Complex64) -> Result<(), usize> {
        let t = tick(self.timing);
        let r = self
            .factor_untimed(fac1)
            .and_then(|_| self.factor_untimed(shift));
        self.timings.add(t, Part::Factor);
        r
    }

    /// Factor `fac1 M - J` only (the matrix of a one-matrix method such as
    /// [`crate::bdf::Bdf`] or [`crate::rodas::Rodas5P`]; [`LinearSolver::solve_real`]
    /// then solves with it). `Err(k)`: singular at unknown `k`.
    pub fn factor_real(&mut self, fac1: f64) -> Result<(), usize> {
        let t = tick(self.timing);
        let r = self.factor_untimed(fac1);
        self.timings.add(t, Part::Factor);
        r
    }

    /// Factor `shift M - J` into the factors of `T`'s iteration matrix.
    fn factor_untimed<T: IterationScalar>(&mut self, shift: T) -> Result<(), usize> {
        let nd = self.nd;
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => {
                let (jac, pattern, lu) = T::dense(d);
                lu.factor(jac, nd, shift, pattern)
            }
            Form::Sparse(s) => {
                let (pattern, jac, lu, vals) = T::sparse(s);
                Sparse::shifted(pattern, jac, nd, shift, vals);
                lu.factor(vals).map(|_| ())
            }
        }
    }

    /// Solve `(fac1 M - J) x = b` in place.
    pub fn solve_real(&mut self, b: &mut [f64]) {
        self.solve(b)
    }

    /// Solve `(shift M - J) x = b` in place.
    pub fn solve_complex(&mut self, b: &mut [Complex64]) {
        self.solve(b)
    }

    /// Solve with `T`'s iteration matrix in place (timed).
    fn solve<T: IterationScalar>(&mut self, b: &mut [T]) {
        let t = tick(self.timing);
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => T::dense(d).2.solve(b),
            Form::Sparse(s) => {
                T::sparse(s).2.solve_in_place(b);
            }
        }
        self.timings.add(t, Part::Solve);
    }

    /// Factor the algebraic block `J_zz` of the last Jacobian. `Err(k)`: singular at
    /// unknown `k`.
    pub fn factor_algebraic(&mut self) -> Result<(), usize> {
        let t = tick(self.timing);
        let r = self.factor_algebraic_untimed();
        self.timings.add(t, Part::Factor);
        self.algebraic_current = r.is_ok();
        r
    }

    fn factor_algebraic_untimed(&mut self) -> Result<(), usize> {
        let (n, nd) = (self.n, self.nd);
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => {
                for j in nd..n {
                    for i in nd..n {
                        d.alg.a[(i - nd, j - nd)] = d.jac[(i, j)];
                    }
                }
                d.alg.factor().map_err(|k| nd + k)
            }
            Form::Sparse(s) => {
                let s = &mut **s;
                let (cp, ri) = (s.pattern.col_ptr(), s.pattern.row_idx());
                for j in 0..n {
                    let col = cp[j]..cp[j + 1];
                    let (rows, vals, jac) =
                        (&ri[col.clone()], &mut s.vals_a[col.clone()], &s.jac[col]);
                    for ((v, &i), &jv) in vals.iter_mut().zip(rows).zip(jac) {
                        *v = if i >= nd {
                            jv
                        } else if i == j {
                            1.0
                        } else {
                            0.0
                        };
                    }
                }
                s.alg.factor(&s.vals_a).map(|_| ())
            }
        }
    }

    /// `out[i] = sum_{k < nd} J[i][k] x[k]` for the algebraic rows `i >= nd` of the last
    /// Jacobian (`out[..nd]` is left alone; `x.len() == out.len() == n`).
    pub fn mul_alg_diff(&self, x: &[f64], out: &mut [f64]) {
        let (n, nd) = (self.n, self.nd);
        out[nd..n].fill(0.0);
        match &self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => {
                for (k, &xk) in x.iter().enumerate().take(nd) {
                    for (i, o) in out.iter_mut().enumerate().take(n).skip(nd) {
                        *o += d.jac[(i, k)] * xk;
                    }
                }
            }
            Form::Sparse(s) => {
                let (cp, ri) = (s.pattern.col_ptr(), s.pattern.row_idx());
                for (k, &xk) in x.iter().enumerate().take(nd) {
                    for e in cp[k]..cp[k + 1] {
                        if ri[e] >= nd {
                            out[ri[e]] += s.jac[e] * xk;
                        }
                    }
                }
            }
        }
    }

    /// Solve `J_zz x_z = b_z` in place in `b[nd..]` (`b.len() == n`; `b[..nd]` is
    /// overwritten with zeros by the sparse form).
    pub fn solve_algebraic(&mut self, b: &mut [f64]) {
        let t = tick(self.timing);
        self.solve_algebraic_untimed(b);
        self.timings.add(t, Part::Solve);
    }

    fn solve_algebraic_untimed(&mut self, b: &mut [f64]) {
        let nd = self.nd;
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => d.alg.solve(&mut b[nd..]),
            Form::Sparse(s) => {
                b[..nd].fill(0.0);
                s.alg.solve_in_place(b);
            }
        }
    }
}
