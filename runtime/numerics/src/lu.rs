//! Allocation-free dense LU factorization with partial pivoting, generic over
//! `f64` and `Complex<f64>`.
//!
//! nalgebra's `LU` consumes its matrix and allocates a permutation on every
//! factorization; the integrator refactors inside its step loop, so it uses this
//! small in-place variant operating on a preallocated column-major matrix.
//!
//! Below [`LuScalar::BLOCKED_MIN_N`] unknowns `factor` is the textbook right-looking
//! elimination. From there on it is blocked: a panel of [`NB`] columns is
//! eliminated (same pivot choice), its row swaps are applied to the trailing
//! columns, whose rows of U are then computed by a unit-lower triangular solve,
//! and the trailing matrix is updated by one packed, register-tiled product
//! `A22 -= L21 U12`; the swaps of later panels reach the columns of L in one
//! pass at the end. Rows and columns of `U12` that are entirely zero are left
//! out of the product (the Newton matrices of the simulator are about half
//! zeros, and the textbook loop's skip of zero multipliers saves more than half
//! of its work on them).

use nalgebra::DMatrix;
use num_complex::Complex64;
use std::ops::{Add, Div, Mul, Sub};

/// Scalar types the LU supports.
pub(crate) trait LuScalar:
    nalgebra::Scalar
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
{
    fn zero() -> Self;
    /// A magnitude used for pivoting (|x| for reals, |re| + |im| for complex).
    fn magnitude(self) -> f64;
    /// `f64` words per value in the packed buffers of the trailing update.
    const PARTS: usize;
    /// Smallest dimension factored by the blocked algorithm.
    const BLOCKED_MIN_N: usize;
    /// Whether the textbook elimination (below `BLOCKED_MIN_N`) runs compiled
    /// for AVX2 when the CPU has it.
    const WIDE_ELIMINATION: bool;
    /// Smallest dimension whose `solve` runs compiled for AVX-512 (or AVX2)
    /// when the CPU has it.
    const WIDE_SOLVE_MIN_N: usize;
    /// The trailing update `A22 -= L21 U12` of the blocked factorization, for
    /// the panel of columns `k0..k1` of the column-major `n x n` matrix
    /// `data`: L21 is rows `k1..n` of columns `k0 + rows[q]`, U12 is rows
    /// `rows` of `ut` (row-major, row `p` at `ut[p * stride..]`) whose
    /// columns are those of `data` listed in `cols`. Only columns `cols` of
    /// A22 are written. `rows` is increasing.
    #[allow(clippy::too_many_arguments)]
    fn trailing_update<const ISA: u8>(
        data: &mut [Self],
        n: usize,
        k0: usize,
        k1: usize,
        rows: &[usize],
        cols: &[usize],
        ut: &[Self],
        stride: usize,
        pack: &mut [f64],
    );
}

impl LuScalar for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.abs()
    }
    const PARTS: usize = 1;
    const BLOCKED_MIN_N: usize = 64;
    const WIDE_ELIMINATION: bool = false;
    const WIDE_SOLVE_MIN_N: usize = 80;
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn trailing_update<const ISA: u8>(
        data: &mut [f64],
        n: usize,
        k0: usize,
        k1: usize,
        rows: &[usize],
        cols: &[usize],
        ut: &[f64],
        stride: usize,
        pack: &mut [f64],
    ) {
        match ISA {
            ISA_AVX512 => update_real::<32>(data, n, k0, k1, rows, cols, ut, stride, pack),
            ISA_AVX2 => update_real::<8>(data, n, k0, k1, rows, cols, ut, stride, pack),
            _ => update_real::<4>(data, n, k0, k1, rows, cols, ut, stride, pack),
        }
    }
}

impl LuScalar for Complex64 {
    #[inline]
    fn zero() -> Self {
        Complex64::new(0.0, 0.0)
    }
    #[inline]
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
    const PARTS: usize = 2;
    const BLOCKED_MIN_N: usize = 32;
    const WIDE_ELIMINATION: bool = true;
    const WIDE_SOLVE_MIN_N: usize = 24;
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn trailing_update<const ISA: u8>(
        data: &mut [Complex64],
        n: usize,
        k0: usize,
        k1: usize,
        rows: &[usize],
        cols: &[usize],
        ut: &[Complex64],
        stride: usize,
        pack: &mut [f64],
    ) {
        match ISA {
            ISA_AVX512 => update_complex::<16>(data, n, k0, k1, rows, cols, ut, stride, pack),
            ISA_AVX2 => update_complex::<4>(data, n, k0, k1, rows, cols, ut, stride, pack),
            _ => update_complex::<4>(data, n, k0, k1, rows, cols, ut, stride, pack),
        }
    }
}

/// Panel width of the blocked algorithm.
const NB: usize = 32;
/// Panel width of the blocked factorization of each panel.
const NB_INNER: usize = 8;
/// Upper bound of the register-tile heights (`MR`) used by the trailing update.
const MR_MAX: usize = 32;
/// Width of the register tiles: columns of A22 updated together.
const NR: usize = 4;

/// In-place LU factorization `P A = L U` of a square matrix.
///
/// Fill [`DenseLu::a`] with the matrix, call [`DenseLu::factor`], then
/// [`DenseLu::solve`] any number of times.
#[derive(Clone, Debug)]
pub(crate) struct DenseLu<T: LuScalar> {
    /// The matrix to factor; after `factor` it holds L (unit lower, below the
    /// diagonal) and U (upper, including the diagonal).
    pub a: DMatrix<T>,
    perm: Vec<usize>,
    /// Blocked path only: packed L21 followed by packed U12 tiles.
    pack: Vec<f64>,
    /// Blocked path only: trailing columns with a nonzero U12 column.
    cols: Vec<usize>,
    /// Blocked path only: the panel's rows of U12, transposed.
    ut: Vec<T>,
}

impl<T: LuScalar> DenseLu<T> {
    pub fn new(n: usize) -> Self {
        let mut lu = Self {
            a: DMatrix::from_element(n, n, T::zero()),
            perm: vec![0; n],
            pack: Vec::new(),
            cols: Vec::new(),
            ut: Vec::new(),
        };
        if n >= T::BLOCKED_MIN_N {
            lu.allocate_blocked();
        }
        lu
    }

    /// The work buffers of the blocked path.
    fn allocate_blocked(&mut self) {
        let n = self.dim();
        let l21 = n.next_multiple_of(MR_MAX) * NB * T::PARTS;
        let u12 = NB * NR * T::PARTS;
        self.pack = vec![0.0; l21 + u12];
        self.cols = Vec::with_capacity(n);
        self.ut = vec![T::zero(); NB * n];
    }

    pub fn dim(&self) -> usize {
        self.perm.len()
    }

    /// Factor `a` in place. On a zero or non-finite pivot returns `Err(k)` with
    /// the column where elimination broke down (`a` is then unusable).
    ///
    /// Pivoting is partial, by [`LuScalar::magnitude`] (first maximum wins).
    /// Below [`LuScalar::BLOCKED_MIN_N`] unknowns this is the textbook
    /// right-looking elimination: slice loops, divisions by the pivot (not a
    /// reciprocal multiply), zero multipliers skipped. The blocked path for
    /// larger matrices chooses the same pivots and gives every element its
    /// updates `a - l * u` in the same order, without FMA, so its factors are
    /// those of the textbook elimination except possibly for the sign of zero
    /// entries (it computes some `a - l * 0` that the textbook loop skips).
    /// The test `blocked_and_unblocked_paths_agree` checks this.
    pub fn factor(&mut self) -> Result<(), usize> {
        if self.dim() >= T::BLOCKED_MIN_N {
            return self.factor_large();
        }
        #[cfg(target_arch = "x86_64")]
        if T::WIDE_ELIMINATION && isa() != Isa::Base {
            let n = self.dim();
            // SAFETY: `isa()` is not `Base` only if the running CPU has AVX2,
            // all that `eliminate_avx2` requires (calling a function compiled
            // for a runtime-detected target feature is unsafe).
            return unsafe { eliminate_avx2(self.a.as_mut_slice(), &mut self.perm, 0, n) };
        }
        // The loop of the former `factor`, kept verbatim and in place:
        // `eliminate_panel(data, perm, 0, n)` computes the same but compiles to
        // code measured 2-5 % slower at n = 9-18.
        let n = self.dim();
        let data = &mut self.a.as_mut_slice()[..n * n];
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
            self.perm[k] = p;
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
            // Divisions (not a reciprocal multiply), as in the textbook
            // elimination.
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

    /// The blocked path of [`DenseLu::factor`], out of line (and a cold-path
    /// layout hint) so that the code of `factor` for small matrices stays that
    /// of the former `factor`; for large matrices the call costs nothing
    /// measurable.
    #[cold]
    #[inline(never)]
    fn factor_large(&mut self) -> Result<(), usize> {
        let n = self.dim();
        let data = &mut self.a.as_mut_slice()[..n * n];
        let perm = &mut self.perm[..];
        let (cols, ut, pack) = (&mut self.cols, &mut self.ut[..], &mut self.pack[..]);
        match isa() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` returned `Avx512` only if the running CPU has
            // AVX-512F (see above).
            Isa::Avx512 => unsafe { factor_blocked_avx512(data, n, perm, cols, ut, pack) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` returned `Avx2` only if the CPU has AVX2.
            Isa::Avx2 => unsafe { factor_blocked_avx2(data, n, perm, cols, ut, pack) },
            _ => factor_blocked::<T, ISA_BASE>(data, n, perm, cols, ut, pack),
        }
    }

    /// Solve `A x = b` in place using the factorization.
    pub fn solve(&self, b: &mut [T]) {
        let n = self.dim();
        debug_assert_eq!(b.len(), n);
        let b = &mut b[..n];
        let data = &self.a.as_slice()[..n * n];
        if n < T::WIDE_SOLVE_MIN_N {
            return substitute(data, &self.perm, b);
        }
        match isa() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` returned `Avx512` only if the CPU has AVX-512F.
            Isa::Avx512 => unsafe { substitute_avx512(data, &self.perm, b) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `isa()` returned `Avx2` only if the CPU has AVX2.
            Isa::Avx2 => unsafe { substitute_avx2(data, &self.perm, b) },
            _ => substitute(data, &self.perm, b),
        }
    }
}

/// The vector instruction sets the code is compiled for, the wider ones
/// selected at run time (x86-64 only). None of the paths uses FMA, and the
/// vectorized loops keep each element's operation order, so all compute the
/// same numbers; they differ in vector width only. Where each is used was
/// measured with `cargo bench -p dfl-numerics --bench lu` and a min-of-runs
/// timer on a 2-core Xeon with AVX-512: AVX2 makes the textbook elimination of
/// complex matrices 10-15 % faster at n = 6-24 but not that of real ones (not
/// used there); the blocked path is 10-30 % faster with AVX-512 than with AVX2
/// at n = 300-600; `solve` compiled wide is 5-30 % slower below about n = 24
/// (complex) or 80 (real), and up to 2x faster above (complex, n >= 100).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Isa {
    Base,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

#[inline]
fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        // Both macros read a flag word that std caches after the first call.
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
    }
    Isa::Base
}

/// Forward and back substitution with the factors in `data` (see
/// [`DenseLu::solve`]).
#[inline(always)]
fn substitute<T: LuScalar>(data: &[T], perm: &[usize], b: &mut [T]) {
    let n = perm.len();
    let zero = T::zero();
    for (k, &p) in perm.iter().enumerate() {
        if p != k {
            b.swap(k, p);
        }
    }
    for (j, col) in data.chunks_exact(n).enumerate() {
        let (head, tail) = b.split_at_mut(j + 1);
        let bj = head[j];
        if bj != zero {
            for (bi, &c) in tail.iter_mut().zip(&col[j + 1..]) {
                *bi = *bi - c * bj;
            }
        }
    }
    for (j, col) in data.chunks_exact(n).enumerate().rev() {
        let (head, tail) = b.split_at_mut(j);
        let bj = tail[0] / col[j];
        tail[0] = bj;
        if bj != zero {
            for (bi, &c) in head.iter_mut().zip(&col[..j]) {
                *bi = *bi - c * bj;
            }
        }
    }
}

/// [`substitute`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn substitute_avx2<T: LuScalar>(data: &[T], perm: &[usize], b: &mut [T]) {
    substitute(data, perm, b)
}

/// [`substitute`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn substitute_avx512<T: LuScalar>(data: &[T], perm: &[usize], b: &mut [T]) {
    substitute(data, perm, b)
}

/// [`eliminate_panel`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn eliminate_avx2<T: LuScalar>(
    data: &mut [T],
    perm: &mut [usize],
    k0: usize,
    k1: usize,
) -> Result<(), usize> {
    eliminate_panel(data, perm, k0, k1)
}

/// Textbook right-looking elimination of the panel of columns `k0..k1` of the
/// column-major `n x n` matrix `data`, `n = perm.len()` (rows `k0..n`; row
/// swaps and updates within those columns only). With `(0, n)` it is the
/// textbook elimination of the whole matrix.
#[inline(always)]
fn eliminate_panel<T: LuScalar>(
    data: &mut [T],
    perm: &mut [usize],
    k0: usize,
    k1: usize,
) -> Result<(), usize> {
    let n = perm.len();
    let panel = &mut data[k0 * n..k1 * n];
    let zero = T::zero();
    for k in k0..k1 {
        let colk = &panel[(k - k0) * n..(k - k0 + 1) * n];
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
            for col in panel.chunks_exact_mut(n) {
                col.swap(k, p);
            }
        }
        let (left, right) = panel.split_at_mut((k - k0 + 1) * n);
        let colk = &mut left[(k - k0) * n..];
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

/// Register-tile selectors of [`factor_blocked`] (see [`Isa`]).
const ISA_BASE: u8 = 0;
const ISA_AVX2: u8 = 1;
const ISA_AVX512: u8 = 2;

/// [`factor_blocked`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn factor_blocked_avx2<T: LuScalar>(
    data: &mut [T],
    n: usize,
    perm: &mut [usize],
    cols: &mut Vec<usize>,
    ut: &mut [T],
    pack: &mut [f64],
) -> Result<(), usize> {
    factor_blocked::<T, ISA_AVX2>(data, n, perm, cols, ut, pack)
}

/// [`factor_blocked`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn factor_blocked_avx512<T: LuScalar>(
    data: &mut [T],
    n: usize,
    perm: &mut [usize],
    cols: &mut Vec<usize>,
    ut: &mut [T],
    pack: &mut [f64],
) -> Result<(), usize> {
    factor_blocked::<T, ISA_AVX512>(data, n, perm, cols, ut, pack)
}

/// Blocked right-looking LU (see the module documentation). `ISA` selects the
/// register tiles.
#[inline(always)]
fn factor_blocked<T: LuScalar, const ISA: u8>(
    data: &mut [T],
    n: usize,
    perm: &mut [usize],
    cols: &mut Vec<usize>,
    ut: &mut [T],
    pack: &mut [f64],
) -> Result<(), usize> {
    factor_columns::<T, ISA, false>(data, n, perm, cols, ut, pack, 0, n)
}

/// Blocked elimination of columns `c0..c1` (rows `c0..n`, updates restricted
/// to columns `c0..c1`; the caller applies the row swaps elsewhere). Outer
/// level (`INNER` false): panels of [`NB`] columns, each factored by the inner
/// level; inner level: panels of [`NB_INNER`] columns, factored by the
/// textbook elimination. Either way every element of the matrix receives the
/// updates `a = a - l * u` of the pivot columns `p` left of its own, in
/// increasing `p`, as in the textbook elimination.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn factor_columns<T: LuScalar, const ISA: u8, const INNER: bool>(
    data: &mut [T],
    n: usize,
    perm: &mut [usize],
    cols: &mut Vec<usize>,
    ut: &mut [T],
    pack: &mut [f64],
    c0: usize,
    c1: usize,
) -> Result<(), usize> {
    let zero = T::zero();
    let nb = if INNER { NB_INNER } else { NB };
    let mut k0 = c0;
    while k0 < c1 {
        let k1 = (k0 + nb).min(c1);
        let w = k1 - k0;
        // 1. Panel: columns k0..k1, rows k0..n (row swaps within the panel).
        if INNER || w <= NB_INNER {
            eliminate_panel(data, perm, k0, k1)?;
        } else {
            factor_columns::<T, ISA, true>(data, n, perm, cols, ut, pack, k0, k1)?;
        }
        if k1 == c1 {
            break;
        }
        // 2. The panel's row swaps in the trailing columns; their rows of the
        //    panel, A12, copied transposed into `ut` (row p of A12 contiguous,
        //    all-zero columns left out), then U12 = L11^-1 A12 by a unit lower
        //    forward substitution on the rows of `ut`, written back.
        let stride = c1 - k1;
        let ut = &mut ut[..w * stride];
        cols.clear();
        for (jj, col) in data[k1 * n..c1 * n].chunks_exact_mut(n).enumerate() {
            for (k, &p) in perm.iter().enumerate().take(k1).skip(k0) {
                if p != k {
                    col.swap(k, p);
                }
            }
            let a12 = &col[k0..k1];
            if a12.iter().any(|&v| v != zero) {
                let idx = cols.len();
                for (p, &v) in a12.iter().enumerate() {
                    ut[p * stride + idx] = v;
                }
                cols.push(k1 + jj);
            }
        }
        let nc = cols.len();
        if nc == 0 {
            k0 = k1;
            continue;
        }
        for p in 0..w {
            let (head, tail) = ut.split_at_mut((p + 1) * stride);
            let up = &head[p * stride..p * stride + nc];
            let l = &data[p * n + k0 * (n + 1) + p + 1..(k0 + p) * n + k1];
            for (uq, &l) in tail.chunks_mut(stride).zip(l) {
                if l != zero {
                    for (a, &u) in uq[..nc].iter_mut().zip(up) {
                        *a = *a - l * u;
                    }
                }
            }
        }
        for (idx, &j) in cols.iter().enumerate() {
            for (p, a) in data[j * n + k0..j * n + k1].iter_mut().enumerate() {
                *a = ut[p * stride + idx];
            }
        }
        // 3. A22 -= L21 U12 over the nonzero rows and columns of U12.
        let mut rows = [0usize; NB];
        let mut kc = 0;
        for p in 0..w {
            if ut[p * stride..p * stride + nc].iter().any(|&v| v != zero) {
                rows[kc] = p;
                kc += 1;
            }
        }
        if kc > 0 {
            T::trailing_update::<ISA>(data, n, k0, k1, &rows[..kc], cols, ut, stride, pack);
        }
        k0 = k1;
    }
    // 4. The row swaps of later panels in the columns left of them, in one
    //    pass at the end (on `Err` above they are not applied; the matrix is
    //    then unusable anyway).
    for (jj, col) in data[c0 * n..c1 * n].chunks_exact_mut(n).enumerate() {
        let later = c0 + (jj / nb + 1) * nb;
        for (k, &p) in perm.iter().enumerate().take(c1).skip(later) {
            if p != k {
                col.swap(k, p);
            }
        }
    }
    Ok(())
}

/// Real trailing update with `MR x NR` register tiles. L21 (rows `k1..n`, the
/// panel columns `rows`) is packed into `MR`-row strips, `[strip][q][r]`, zero
/// padded; each group of `NR` columns of U12 into `[q][c]`. Every element of
/// A22 is updated as `a = a - l * u` in increasing panel-column order, as in
/// the textbook elimination.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update_real<const MR: usize>(
    data: &mut [f64],
    n: usize,
    k0: usize,
    k1: usize,
    rows: &[usize],
    cols: &[usize],
    ut: &[f64],
    stride: usize,
    pack: &mut [f64],
) {
    let kc = rows.len();
    let strips = (n - k1).div_ceil(MR);
    let (pl, pu) = pack.split_at_mut(strips * kc * MR);
    let pu = &mut pu[..kc * NR];
    for (s, strip) in pl.chunks_exact_mut(kc * MR).enumerate() {
        let r0 = k1 + s * MR;
        let h = MR.min(n - r0);
        for (dst, &p) in strip.chunks_exact_mut(MR).zip(rows) {
            let c = (k0 + p) * n + r0;
            dst[..h].copy_from_slice(&data[c..c + h]);
            dst[h..].fill(0.0);
        }
    }
    for (g, group) in cols.chunks(NR).enumerate() {
        for (dst, &p) in pu.chunks_exact_mut(NR).zip(rows) {
            let src = &ut[p * stride + g * NR..];
            for (c, d) in dst.iter_mut().enumerate() {
                *d = if c < group.len() { src[c] } else { 0.0 };
            }
        }
        for (s, strip) in pl.chunks_exact(kc * MR).enumerate() {
            let r0 = k1 + s * MR;
            let h = MR.min(n - r0);
            let mut acc = [[0.0; MR]; NR];
            for (a, &j) in acc.iter_mut().zip(group) {
                if h == MR {
                    a.copy_from_slice(&data[j * n + r0..j * n + r0 + MR]);
                } else {
                    a[..h].copy_from_slice(&data[j * n + r0..j * n + r0 + h]);
                }
            }
            tile_real(strip, pu, &mut acc);
            for (a, &j) in acc.iter().zip(group) {
                if h == MR {
                    data[j * n + r0..j * n + r0 + MR].copy_from_slice(a);
                } else {
                    data[j * n + r0..j * n + r0 + h].copy_from_slice(&a[..h]);
                }
            }
        }
    }
}

/// Complex trailing update, as [`update_real`] with real and imaginary parts
/// packed in separate `MR`-vectors (`[strip][q][re r.., im r..]`, U12 as
/// `[q][re c.., im c..]`) so that the tile arithmetic is plain vector
/// arithmetic. Each element is updated as `a - l * u` with the products and
/// sums of `Complex64`'s `Mul` and `Sub`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update_complex<const MR: usize>(
    data: &mut [Complex64],
    n: usize,
    k0: usize,
    k1: usize,
    rows: &[usize],
    cols: &[usize],
    ut: &[Complex64],
    stride: usize,
    pack: &mut [f64],
) {
    let kc = rows.len();
    let strips = (n - k1).div_ceil(MR);
    let (pl, pu) = pack.split_at_mut(strips * kc * 2 * MR);
    let pu = &mut pu[..kc * 2 * NR];
    for (s, strip) in pl.chunks_exact_mut(kc * 2 * MR).enumerate() {
        let r0 = k1 + s * MR;
        let h = MR.min(n - r0);
        for (dst, &p) in strip.chunks_exact_mut(2 * MR).zip(rows) {
            let c = (k0 + p) * n + r0;
            let src = &data[c..c + h];
            let (re, im) = dst.split_at_mut(MR);
            for r in 0..MR {
                let v = src.get(r).copied().unwrap_or_default();
                re[r] = v.re;
                im[r] = v.im;
            }
        }
    }
    for (g, group) in cols.chunks(NR).enumerate() {
        for (dst, &p) in pu.chunks_exact_mut(2 * NR).zip(rows) {
            let src = &ut[p * stride + g * NR..];
            let (re, im) = dst.split_at_mut(NR);
            for c in 0..NR {
                let v = if c < group.len() {
                    src[c]
                } else {
                    Complex64::default()
                };
                re[c] = v.re;
                im[c] = v.im;
            }
        }
        for (s, strip) in pl.chunks_exact(kc * 2 * MR).enumerate() {
            let r0 = k1 + s * MR;
            let h = MR.min(n - r0);
            let mut acc_re = [[0.0; MR]; NR];
            let mut acc_im = [[0.0; MR]; NR];
            for ((are, aim), &j) in acc_re.iter_mut().zip(acc_im.iter_mut()).zip(group) {
                let src = &data[j * n + r0..j * n + r0 + h];
                for r in 0..MR.min(h) {
                    are[r] = src[r].re;
                    aim[r] = src[r].im;
                }
            }
            tile_complex(strip, pu, &mut acc_re, &mut acc_im);
            for ((are, aim), &j) in acc_re.iter().zip(acc_im.iter()).zip(group) {
                let dst = &mut data[j * n + r0..j * n + r0 + h];
                for r in 0..MR.min(h) {
                    dst[r] = Complex64::new(are[r], aim[r]);
                }
            }
        }
    }
}

/// `acc[c] -= l * u[c]` for each packed step (`l` an `MR`-vector, `u` the
/// step's `NR` = 4 values), element by element in step order.
#[inline(always)]
fn tile_real<const MR: usize>(strip: &[f64], pu: &[f64], acc: &mut [[f64; MR]; NR]) {
    let [mut c0, mut c1, mut c2, mut c3] = *acc;
    for (l, u) in strip.chunks_exact(MR).zip(pu.chunks_exact(NR)) {
        let l: &[f64; MR] = l.try_into().unwrap();
        sub_scaled(&mut c0, l, u[0]);
        sub_scaled(&mut c1, l, u[1]);
        sub_scaled(&mut c2, l, u[2]);
        sub_scaled(&mut c3, l, u[3]);
    }
    *acc = [c0, c1, c2, c3];
}

#[inline(always)]
fn sub_scaled<const MR: usize>(c: &mut [f64; MR], l: &[f64; MR], u: f64) {
    for (c, &l) in c.iter_mut().zip(l) {
        *c -= l * u;
    }
}

/// Complex [`tile_real`]: `acc[c] -= l * u[c]` with `Complex64`'s product
/// `(lr ur - li ui) + i (lr ui + li ur)`, real and imaginary parts in separate
/// vectors.
#[inline(always)]
fn tile_complex<const MR: usize>(
    strip: &[f64],
    pu: &[f64],
    acc_re: &mut [[f64; MR]; NR],
    acc_im: &mut [[f64; MR]; NR],
) {
    let [mut r0, mut r1, mut r2, mut r3] = *acc_re;
    let [mut i0, mut i1, mut i2, mut i3] = *acc_im;
    for (l, u) in strip.chunks_exact(2 * MR).zip(pu.chunks_exact(2 * NR)) {
        let lr: &[f64; MR] = l[..MR].try_into().unwrap();
        let li: &[f64; MR] = l[MR..].try_into().unwrap();
        sub_product(&mut r0, &mut i0, lr, li, u[0], u[NR]);
        sub_product(&mut r1, &mut i1, lr, li, u[1], u[NR + 1]);
        sub_product(&mut r2, &mut i2, lr, li, u[2], u[NR + 2]);
        sub_product(&mut r3, &mut i3, lr, li, u[3], u[NR + 3]);
    }
    *acc_re = [r0, r1, r2, r3];
    *acc_im = [i0, i1, i2, i3];
}

#[inline(always)]
fn sub_product<const MR: usize>(
    cr: &mut [f64; MR],
    ci: &mut [f64; MR],
    lr: &[f64; MR],
    li: &[f64; MR],
    ur: f64,
    ui: f64,
) {
    for r in 0..MR {
        cr[r] -= lr[r] * ur - li[r] * ui;
        ci[r] -= lr[r] * ui + li[r] * ur;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_solve_matches() {
        let mut lu = DenseLu::<f64>::new(3);
        let m = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        lu.a.copy_from(&m);
        lu.factor().unwrap();
        let x = [1.0, -2.0, 0.5];
        let b = &m * nalgebra::DVector::from_column_slice(&x);
        let mut bb: Vec<f64> = b.iter().copied().collect();
        lu.solve(&mut bb);
        for i in 0..3 {
            assert!((bb[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn complex_solve_matches() {
        let n = 4;
        let mut lu = DenseLu::<Complex64>::new(n);
        let m = DMatrix::from_fn(n, n, |i, j| {
            Complex64::new(
                ((i * 7 + j * 3) % 5) as f64 - 2.0,
                (i as f64) - (j as f64) * 0.5,
            )
        }) + DMatrix::from_diagonal_element(n, n, Complex64::new(3.0, 1.0));
        lu.a.copy_from(&m);
        lu.factor().unwrap();
        let x: Vec<Complex64> = (0..n)
            .map(|i| Complex64::new(i as f64, 1.0 - i as f64))
            .collect();
        let b = &m * nalgebra::DVector::from_column_slice(&x);
        let mut bb: Vec<Complex64> = b.iter().copied().collect();
        lu.solve(&mut bb);
        for i in 0..n {
            assert!((bb[i] - x[i]).norm() < 1e-13);
        }
    }

    use crate::test_rng::Rng;

    trait TestScalar: LuScalar + nalgebra::ComplexField<RealField = f64> {
        fn random(rng: &mut Rng) -> Self;
    }

    impl TestScalar for f64 {
        fn random(rng: &mut Rng) -> Self {
            rng.next()
        }
    }

    impl TestScalar for Complex64 {
        fn random(rng: &mut Rng) -> Self {
            Complex64::new(rng.next(), rng.next())
        }
    }

    fn random_matrix<T: TestScalar>(n: usize, seed: u64) -> DMatrix<T> {
        let mut rng = Rng(seed);
        DMatrix::from_fn(n, n, |_, _| T::random(&mut rng))
    }

    fn norm<T: TestScalar>(v: impl IntoIterator<Item = T>) -> f64 {
        v.into_iter()
            .map(|x| x.modulus().powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Factors `m`, solves `m x = m x_true` and returns
    /// `||m x - b|| / (||m||_F ||x||)`.
    fn relative_residual<T: TestScalar>(m: &DMatrix<T>, seed: u64) -> f64 {
        let n = m.nrows();
        let mut lu = DenseLu::<T>::new(n);
        lu.a.copy_from(m);
        lu.factor().unwrap();
        let mut rng = Rng(seed ^ 0xb);
        let x_true = nalgebra::DVector::from_fn(n, |_, _| T::random(&mut rng));
        let b = m * &x_true;
        let mut x: Vec<T> = b.iter().copied().collect();
        lu.solve(&mut x);
        let r = m * nalgebra::DVector::from_column_slice(&x) - &b;
        norm(r.iter().copied()) / (norm(m.iter().copied()) * norm(x.iter().copied()))
    }

    const SIZES: [usize; 9] = [1, 2, 5, 17, 31, 64, 65, 100, 257];

    #[test]
    fn random_matrices_solve_to_backward_error() {
        for n in SIZES {
            let m = random_matrix::<f64>(n, n as u64);
            let r = relative_residual(&m, 1);
            assert!(r < 1e-12, "f64 n = {n}: relative residual {r:e}");
            let m = random_matrix::<Complex64>(n, n as u64 + 1000);
            let r = relative_residual(&m, 2);
            assert!(r < 1e-12, "c64 n = {n}: relative residual {r:e}");
        }
    }

    /// `P (L U)` with `L` unit lower (entries in {0, +-1/4, +-1/2}), `U` upper
    /// with diagonal in {1, 2, 4} (or `u_diag` where given) and small-integer
    /// entries, and `P` moving row `(i + 1) % n` to row `i`. All elimination
    /// arithmetic on it is exact and the multipliers are below 1 in magnitude,
    /// so partial pivoting recovers `P`: every column `k < n - 1` takes its
    /// pivot from row `n - 1`.
    fn shifted_lu<T: TestScalar>(
        n: usize,
        seed: u64,
        u_cols: &dyn Fn(usize) -> usize,
    ) -> DMatrix<T> {
        let mut rng = Rng(seed);
        let mut pick = |choices: &[f64]| {
            let k = ((rng.next() + 1.0) * 0.5 * choices.len() as f64) as usize;
            choices[k.min(choices.len() - 1)]
        };
        let l = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Greater => T::from_real(pick(&[0.0, 0.25, -0.25, 0.5, -0.5])),
            std::cmp::Ordering::Equal => T::from_real(1.0),
            std::cmp::Ordering::Less => <T as LuScalar>::zero(),
        });
        let mut u = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Less => T::from_real(pick(&[0.0, 1.0, -1.0, 2.0, -3.0])),
            std::cmp::Ordering::Equal => T::from_real(pick(&[1.0, 2.0, 4.0])),
            std::cmp::Ordering::Greater => <T as LuScalar>::zero(),
        });
        for j in 0..n {
            let src = u_cols(j);
            if src != j {
                let c = u.column(src).into_owned();
                u.set_column(j, &c);
            }
        }
        let a = l * u;
        DMatrix::from_fn(n, n, |i, j| a[((i + 1) % n, j)])
    }

    #[test]
    fn pivots_in_every_column() {
        fn check<T: TestScalar>(n: usize) {
            let m = shifted_lu::<T>(n, 3 + n as u64, &|j| j);
            let mut lu = DenseLu::<T>::new(n);
            lu.a.copy_from(&m);
            lu.factor().unwrap();
            for k in 0..n - 1 {
                assert_eq!(lu.perm[k], n - 1, "n = {n}: pivot row of column {k}");
            }
            let r = relative_residual(&m, 4);
            assert!(r < 1e-15, "n = {n}: relative residual {r:e}");
        }
        for n in [7, 40, 100] {
            check::<f64>(n);
            check::<Complex64>(n);
        }
    }

    #[test]
    fn small_diagonal_pivots_in_every_column() {
        for n in [17, 100] {
            let mut m = random_matrix::<f64>(n, 77);
            for i in 0..n {
                for j in 0..n {
                    // Large entries just below the diagonal and in the corner:
                    // the cyclic pattern of `shifted_lu`, with random noise.
                    if (i + n - 1) % n == j {
                        m[(i, j)] += 10.0;
                    } else {
                        m[(i, j)] *= 1e-3;
                    }
                }
            }
            let mut lu = DenseLu::<f64>::new(n);
            lu.a.copy_from(&m);
            lu.factor().unwrap();
            assert!(
                (0..n - 1).all(|k| lu.perm[k] != k),
                "n = {n}: {:?}",
                lu.perm
            );
            let r = relative_residual(&m, 5);
            assert!(r < 1e-12, "n = {n}: relative residual {r:e}");
        }
    }

    #[test]
    fn singular_in_a_later_block_reports_column() {
        // Column 70 of U (and so of A) is a copy of column 3: the pivot of
        // column 70 is exactly zero (block 64..96 of the blocked path).
        let n = 100;
        let copy = |j: usize| if j == 70 { 3 } else { j };
        let m = shifted_lu::<f64>(n, 11, &copy);
        assert_eq!(m.column(70), m.column(3));
        let mut lu = DenseLu::<f64>::new(n);
        lu.a.copy_from(&m);
        assert_eq!(lu.factor(), Err(70));
        let m = shifted_lu::<Complex64>(n, 12, &copy);
        let mut lu = DenseLu::<Complex64>::new(n);
        lu.a.copy_from(&m);
        assert_eq!(lu.factor(), Err(70));
        // Unblocked path: same matrix, textbook elimination.
        lu.a.copy_from(&m);
        assert_eq!(
            eliminate_panel(lu.a.as_mut_slice(), &mut lu.perm, 0, n),
            Err(70)
        );
    }

    /// Factors `m` with the textbook elimination and with every blocked
    /// variant; asserts the same pivots and factors within `1e-12` relative
    /// (in fact they agree exactly, see `DenseLu::factor`), whichever path
    /// `factor` takes for this size.
    fn compare_paths<T: TestScalar>(m: &DMatrix<T>) {
        let n = m.nrows();
        let mut lu = DenseLu::<T>::new(n);
        lu.a.copy_from(m);
        eliminate_panel(lu.a.as_mut_slice(), &mut lu.perm, 0, n).unwrap();
        let (a0, perm0) = (lu.a.clone(), lu.perm.clone());
        let scale = a0.iter().map(|v| v.modulus()).fold(0.0, f64::max);
        let check = |name: &str, lu: &DenseLu<T>| {
            assert_eq!(lu.perm, perm0, "{name}, n = {n}: pivots");
            let diff =
                lu.a.iter()
                    .zip(a0.iter())
                    .map(|(&x, &y)| (x - y).modulus())
                    .fold(0.0, f64::max);
            assert!(
                diff <= 1e-12 * scale,
                "{name}, n = {n}: max difference {diff:e}"
            );
            assert!(lu.a == a0, "{name}, n = {n}: factors not identical");
        };
        lu.a.copy_from(m);
        lu.factor().unwrap();
        check("factor", &lu);
        lu.allocate_blocked();
        lu.a.copy_from(m);
        let DenseLu {
            a,
            perm,
            pack,
            cols,
            ut,
        } = &mut lu;
        factor_blocked::<T, ISA_BASE>(a.as_mut_slice(), n, perm, cols, ut, pack).unwrap();
        check("blocked", &lu);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            lu.a.copy_from(m);
            let DenseLu {
                a,
                perm,
                pack,
                cols,
                ut,
            } = &mut lu;
            // SAFETY: AVX2 is available (checked above).
            unsafe { factor_blocked_avx2(a.as_mut_slice(), n, perm, cols, ut, pack) }.unwrap();
            check("blocked avx2", &lu);
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            lu.a.copy_from(m);
            let DenseLu {
                a,
                perm,
                pack,
                cols,
                ut,
            } = &mut lu;
            // SAFETY: AVX-512F is available (checked above).
            unsafe { factor_blocked_avx512(a.as_mut_slice(), n, perm, cols, ut, pack) }.unwrap();
            check("blocked avx512", &lu);
        }
        // `solve`, whichever path it takes, against the baseline substitution.
        let mut rng = Rng(n as u64);
        let b: Vec<T> = (0..n).map(|_| T::random(&mut rng)).collect();
        let mut x0 = b.clone();
        substitute(lu.a.as_slice(), &lu.perm, &mut x0);
        let mut x = b.clone();
        lu.solve(&mut x);
        assert!(
            x == x0,
            "n = {n}: solve differs from the baseline substitution"
        );
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            let mut x = b.clone();
            // SAFETY: AVX-512F is available (checked above).
            unsafe { substitute_avx512(lu.a.as_slice(), &lu.perm, &mut x) };
            assert!(x == x0, "n = {n}: AVX-512 substitution differs");
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut x = b.clone();
            // SAFETY: AVX2 is available (checked above).
            unsafe { substitute_avx2(lu.a.as_slice(), &lu.perm, &mut x) };
            assert!(x == x0, "n = {n}: AVX2 substitution differs");
        }
    }

    /// The pattern of the simulator's Newton matrices (see the `grid` matrices
    /// of `benches/lu.rs`): many all-zero rows and columns of U12.
    fn grid_matrix<T: TestScalar>(machines: usize, seed: u64) -> DMatrix<T> {
        let n = 3 * machines;
        let mut rng = Rng(seed);
        let mut m = DMatrix::from_element(n, n, <T as LuScalar>::zero());
        for i in 0..machines {
            let (d, w, e) = (3 * i, 3 * i + 1, 3 * i + 2);
            m[(d, w)] = T::from_real(-1.0);
            for j in 0..machines {
                let local = if i == j { 100.0 } else { 1.0 };
                m[(w, 3 * j)] = T::from_real(0.4 * local * rng.next());
                m[(w, 3 * j + 2)] = T::from_real(0.1 * local * rng.next());
                m[(e, 3 * j)] = T::from_real(1e-3 * local * rng.next());
                m[(e, 3 * j + 2)] = T::from_real(3e-3 * local * rng.next());
            }
        }
        for k in 0..n {
            m[(k, k)] += T::from_real(111.0);
        }
        m
    }

    #[test]
    fn blocked_and_unblocked_paths_agree() {
        for n in [9, 32, 33, 64, 65, 100, 257] {
            compare_paths(&random_matrix::<f64>(n, 21 + n as u64));
            compare_paths(&random_matrix::<Complex64>(n, 22 + n as u64));
        }
        for machines in [22, 33, 100] {
            compare_paths(&grid_matrix::<f64>(machines, 23));
            compare_paths(&grid_matrix::<Complex64>(machines, 24));
            let r = relative_residual(&grid_matrix::<Complex64>(machines, 25), 6);
            assert!(r < 1e-12, "grid {machines}: relative residual {r:e}");
        }
    }

    #[test]
    fn singular_reports_column() {
        let mut lu = DenseLu::<f64>::new(2);
        lu.a.copy_from(&DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]));
        assert_eq!(lu.factor(), Err(1));
        lu.a.copy_from(&DMatrix::from_row_slice(2, 2, &[f64::NAN, 2.0, 2.0, 4.0]));
        assert!(lu.factor().is_err());
    }
}
