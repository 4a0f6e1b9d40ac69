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
//!   `J` as values on that fixed CSC pattern and faer's sparse LU (COLAMD column
//!   ordering, partial pivoting by rows). The symbolic analysis is done once per pattern
//!   and reused across steps and `integrate` calls while the pattern is unchanged; each
//!   factorization is numeric only. The consistency solve factors the full pattern with
//!   the differential rows replaced by identity rows (the same symbolic analysis), whose
//!   solution with zero differential right-hand side is `J_zz⁻¹ b_z`.
//!
//! The sparse LU does not detect a numerically zero pivot (only a structurally singular
//! matrix, reported like the dense form's zero pivot): such a factorization gives a
//! non-finite solution, which the Newton iteration treats as a failed step (the step is
//! shrunk) and the consistency solve reports as non-finite.

use crate::lu::DenseLu;
use crate::radau5::{DaeSystem, SystemError};
use crate::reduced::{ShiftedLu, Singletons};
use crate::sparse::SparsePattern;
use crate::timing::{Part, Timings, tick};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};
use nalgebra::DMatrix;
use num_complex::Complex64;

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

/// faer's scratch memory (re-created on clone: it holds no state between calls).
struct Scratch {
    req: StackReq,
    mem: MemBuffer,
}

impl Scratch {
    fn new(req: StackReq) -> Self {
        Scratch {
            req,
            mem: MemBuffer::new(req),
        }
    }
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::new(self.req)
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scratch").field("req", &self.req).finish()
    }
}

/// The sparse form's buffers.
#[derive(Clone, Debug)]
struct Sparse {
    pattern: SparsePattern,
    /// `J` on the pattern.
    jac: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    real: NumericLu<usize, f64>,
    complex: NumericLu<usize, Complex64>,
    alg: NumericLu<usize, f64>,
    vals_r: Vec<f64>,
    vals_c: Vec<Complex64>,
    vals_a: Vec<f64>,
    scratch: Scratch,
}

impl Sparse {
    fn new(pattern: &SparsePattern) -> Result<Self, String> {
        let sym = Self::symbolic_ref(pattern);
        let symbolic = factorize_symbolic_lu(sym, Default::default())
            .map_err(|e| format!("sparse LU symbolic analysis failed: {e:?}"))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.factorize_numeric_lu_scratch::<Complex64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
            symbolic.solve_in_place_scratch::<Complex64>(1, Par::Seq),
        ]);
        let nnz = pattern.nnz();
        Ok(Sparse {
            pattern: pattern.clone(),
            jac: vec![0.0; nnz],
            symbolic,
            real: NumericLu::new(),
            complex: NumericLu::new(),
            alg: NumericLu::new(),
            vals_r: vec![0.0; nnz],
            vals_c: vec![Complex64::new(0.0, 0.0); nnz],
            vals_a: vec![0.0; nnz],
            scratch: Scratch::new(req),
        })
    }

    fn symbolic_ref(p: &SparsePattern) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(p.n(), p.n(), p.col_ptr(), None, p.row_idx())
    }

    /// Fill `vals` with `S - J` (`shift` on the diagonal of the first `nd` columns).
    fn shifted<T: Copy + std::ops::Add<Output = T>>(
        pattern: &SparsePattern,
        jac: &[f64],
        nd: usize,
        shift: T,
        real: impl Fn(f64) -> T,
        vals: &mut [T],
    ) {
        for (v, &j) in vals.iter_mut().zip(jac) {
            *v = real(-j);
        }
        for j in 0..nd {
            let d = pattern.diag(j);
            vals[d] = vals[d] + shift;
        }
    }

    /// Map faer's failure to the unknown (column) where it broke down.
    fn failed_column(&self, e: faer::sparse::linalg::LuError) -> usize {
        match e {
            faer::sparse::linalg::LuError::SymbolicSingular { index } => {
                self.symbolic.col_perm().arrays().0[index.min(self.pattern.n() - 1)]
            }
            faer::sparse::linalg::LuError::Generic(_) => 0,
        }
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
        }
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

    /// Factor `fac1 M - J` and `shift M - J`. `Err(k)`: singular at unknown `k`.
    pub fn factor(&mut self, fac1: f64, shift: Complex64) -> Result<(), usize> {
        let t = tick(self.timing);
        let r = self.factor_untimed(fac1, shift);
        self.timings.add(t, Part::Factor);
        r
    }

    fn factor_untimed(&mut self, fac1: f64, shift: Complex64) -> Result<(), usize> {
        let nd = self.nd;
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => {
                d.e1.factor(&d.jac, nd, fac1, &d.pattern)
                    .and_then(|_| d.e2.factor(&d.jac, nd, shift, &d.pattern))
            }
            Form::Sparse(s) => {
                let s = &mut **s;
                Sparse::shifted(&s.pattern, &s.jac, nd, fac1, |v| v, &mut s.vals_r);
                Sparse::shifted(
                    &s.pattern,
                    &s.jac,
                    nd,
                    shift,
                    |v| Complex64::new(v, 0.0),
                    &mut s.vals_c,
                );
                let sym = Sparse::symbolic_ref(&s.pattern);
                let stack = MemStack::new(&mut s.scratch.mem);
                let r = s.symbolic.factorize_numeric_lu(
                    &mut s.real,
                    SparseColMatRef::new(sym, &s.vals_r),
                    Par::Seq,
                    stack,
                    Default::default(),
                );
                if let Err(e) = r {
                    return Err(s.failed_column(e));
                }
                let stack = MemStack::new(&mut s.scratch.mem);
                let r = s.symbolic.factorize_numeric_lu(
                    &mut s.complex,
                    SparseColMatRef::new(sym, &s.vals_c),
                    Par::Seq,
                    stack,
                    Default::default(),
                );
                r.map(|_| ()).map_err(|e| s.failed_column(e))
            }
        }
    }

    /// Factor `fac1 M - J` only (the real matrix of a one-matrix method such as
    /// [`crate::bdf::Bdf`]; [`LinearSolver::solve_real`] then solves with it). `Err(k)`:
    /// singular at unknown `k`.
    pub fn factor_real(&mut self, fac1: f64) -> Result<(), usize> {
        let nd = self.nd;
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => d.e1.factor(&d.jac, nd, fac1, &d.pattern),
            Form::Sparse(s) => {
                let s = &mut **s;
                Sparse::shifted(&s.pattern, &s.jac, nd, fac1, |v| v, &mut s.vals_r);
                let sym = Sparse::symbolic_ref(&s.pattern);
                let stack = MemStack::new(&mut s.scratch.mem);
                let r = s.symbolic.factorize_numeric_lu(
                    &mut s.real,
                    SparseColMatRef::new(sym, &s.vals_r),
                    Par::Seq,
                    stack,
                    Default::default(),
                );
                r.map(|_| ()).map_err(|e| s.failed_column(e))
            }
        }
    }

    /// Solve `(fac1 M - J) x = b` in place.
    pub fn solve_real(&mut self, b: &mut [f64]) {
        let t = tick(self.timing);
        self.solve_real_untimed(b);
        self.timings.add(t, Part::Solve);
    }

    fn solve_real_untimed(&mut self, b: &mut [f64]) {
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => d.e1.solve(b),
            Form::Sparse(s) => {
                let lu = LuRef::new_unchecked(&s.symbolic, &s.real);
                let n = b.len();
                lu.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    Par::Seq,
                    MemStack::new(&mut s.scratch.mem),
                );
            }
        }
    }

    /// Solve `(shift M - J) x = b` in place.
    pub fn solve_complex(&mut self, b: &mut [Complex64]) {
        let t = tick(self.timing);
        self.solve_complex_untimed(b);
        self.timings.add(t, Part::Solve);
    }

    fn solve_complex_untimed(&mut self, b: &mut [Complex64]) {
        match &mut self.form {
            Form::Unset => unreachable!("LinearSolver::prepare runs first"),
            Form::Dense(d) => d.e2.solve(b),
            Form::Sparse(s) => {
                let lu = LuRef::new_unchecked(&s.symbolic, &s.complex);
                let n = b.len();
                lu.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    Par::Seq,
                    MemStack::new(&mut s.scratch.mem),
                );
            }
        }
    }

    /// Factor the algebraic block `J_zz` of the last Jacobian. `Err(k)`: singular at
    /// unknown `k`.
    pub fn factor_algebraic(&mut self) -> Result<(), usize> {
        let t = tick(self.timing);
        let r = self.factor_algebraic_untimed();
        self.timings.add(t, Part::Factor);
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
                let sym = Sparse::symbolic_ref(&s.pattern);
                let stack = MemStack::new(&mut s.scratch.mem);
                let r = s.symbolic.factorize_numeric_lu(
                    &mut s.alg,
                    SparseColMatRef::new(sym, &s.vals_a),
                    Par::Seq,
                    stack,
                    Default::default(),
                );
                r.map(|_| ()).map_err(|e| s.failed_column(e))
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
                let lu = LuRef::new_unchecked(&s.symbolic, &s.alg);
                let n = b.len();
                lu.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    Par::Seq,
                    MemStack::new(&mut s.scratch.mem),
                );
            }
        }
    }
}
