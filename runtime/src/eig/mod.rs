//! Small-signal analysis of the closed loop: the plant DAE `M y' = F(y)` linearized at the
//! equilibrium of one network stage, the algebraic unknowns eliminated exactly, and the
//! eigenvalues with frequency, damping ratio and participation factors.
//!
//! With `y = [x; z]` (differential states `x`, algebraic unknowns `z`: `E_f`, `j_d`, `j_q`,
//! `ψ`, as [`crate::plant::Layout`] places them) and the generated Jacobian
//! `J = [J_xx J_xz; J_zx J_zz]` at an equilibrium `F(y*) = 0`, the linearization is
//! `Δx' = A Δx` with the Schur complement `A = J_xx - J_xz J_zz^{-1} J_zx` (index 1:
//! `J_zz` is nonsingular). Eigenvalues and left and right eigenvectors come from faer's
//! real non-symmetric eigendecomposition; the participation of state `k` in mode `i` is
//! `|w_ik v_ki| / |w_i^T v_i|` (normalized to sum 1 over the states).
//!
//! Field-voltage limits: the equilibrium is solved with each limiter free, then every
//! machine whose law asks for a field voltage outside `[E_f,min, E_f,max]` is put on that
//! limit and the equilibrium solved again (until no mode changes); a machine on a limit
//! has `E_f` constant, so its law is out of the loop in the linearization.

pub mod export;
pub mod lq;
pub mod plot;
pub mod report;

use crate::case::Case;
use crate::error::{Error, Result};
use crate::init::Equilibrium;
use crate::models::Law;
use crate::plant::{LimitMode, Plant};
use crate::scenario::{self, Prepared, SimSpec};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// A state takes part in a mode's `dominant` list when its participation is at least
/// this fraction of the mode's largest participation.
pub const DOMINANT_SHARE: f64 = 0.5;

/// Newton iterations allowed for one equilibrium solve.
pub const NEWTON_MAX_ITER: usize = 50;

/// Convergence of the equilibrium Newton iteration: largest residual entry.
pub const NEWTON_TOL: f64 = 1e-12;

/// A Newton correction this small relative to the unknowns ends the iteration when the
/// residual is at most [`NEWTON_STALL_TOL`] (rounding level, where it may stop decreasing).
pub const NEWTON_STEP_TOL: f64 = 1e-13;

/// See [`NEWTON_STEP_TOL`].
pub const NEWTON_STALL_TOL: f64 = 1e-9;

/// Which network's equilibrium is linearized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigStage {
    /// The intact pre-fault network (the operating point's load flow).
    Pre,
    /// The network after the fault is cleared (circuit open for sequence II, the intact
    /// network again for sequence I), with the controller aiming at its equilibrium.
    Post,
}

impl EigStage {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EigStage::Pre => "pre",
            EigStage::Post => "post",
        }
    }
}

/// Failures of the small-signal analysis.
#[derive(Debug, thiserror::Error)]
pub enum EigError {
    /// Newton on `F(y) = 0` did not converge.
    #[error(
        "no equilibrium found: Newton stopped after {iterations} iterations with residual {residual:.3e} in the equation of {unknown}"
    )]
    NoEquilibrium {
        iterations: usize,
        residual: f64,
        unknown: String,
    },
    /// The Jacobian (or its algebraic block) is singular at the equilibrium.
    #[error("singular {what} at the equilibrium: {detail}")]
    Singular { what: &'static str, detail: String },
    /// The limiter modes did not settle (a machine switched back and forth).
    #[error("field-voltage limiters did not settle at the equilibrium after {rounds} rounds")]
    LimitersUnsettled { rounds: usize },
    /// faer's eigendecomposition failed.
    #[error("eigendecomposition of the {n}x{n} state matrix failed: {detail}")]
    Eigen { n: usize, detail: String },
    /// The closed loop cannot be exported as data ([`export::closed_loop`]).
    #[error("cannot export the closed loop: {0}")]
    Export(String),
}

/// Which limit a machine's field voltage sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Limit {
    Max,
    Min,
}

/// A machine whose `E_f` sits on a limit at the equilibrium.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OnLimit {
    /// Machine name (case order index is `index`).
    pub machine: String,
    #[serde(skip)]
    pub index: usize,
    pub limit: Limit,
    /// The field voltage (the limit).
    pub e_f: f64,
    /// The law's unlimited field voltage at the equilibrium.
    pub u_law: f64,
}

/// One eigenvalue of the linearized closed loop.
#[derive(Clone, Debug)]
pub struct Mode {
    pub eigenvalue: Complex64,
    /// `|Im λ| / 2π`.
    pub freq_hz: f64,
    /// `-Re λ / |λ|`; NaN (JSON null, printed n/a) for a zero eigenvalue, `|λ| <=`
    /// [`ZERO_EIGENVALUE`] times the spectral radius (at least 1), such as the common
    /// rotation of every machine of a case without an infinite bus.
    pub damping_ratio: f64,
    /// Participation factor of each state (normalized to sum 1), state order.
    pub participation: Vec<f64>,
    /// Names of the dominant states, largest participation first (see [`DOMINANT_SHARE`]).
    pub dominant: Vec<String>,
}

impl Mode {
    /// Serializable form with the contract's field names.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "re": self.eigenvalue.re,
            "im": self.eigenvalue.im,
            "freq_hz": self.freq_hz,
            "damping_ratio": self.damping_ratio,
            "dominant": self.dominant,
        })
    }
}

/// Result of the Newton solve of the equilibrium.
#[derive(Clone, Debug)]
pub struct NewtonReport {
    pub iterations: usize,
    /// Largest residual entry at the solution.
    pub residual: f64,
}

/// The linearized closed loop at one equilibrium.
pub struct Analysis {
    pub law: Law,
    /// The plant's machine models in words (`one-axis`, or `mixed (G1 classical, ...)`);
    /// per machine: `plant.models`.
    pub plant_name: String,
    pub stage: EigStage,
    /// The plant at the equilibrium (stage network, targets and limiter modes set).
    pub plant: Plant,
    /// The equilibrium unknown vector.
    pub y: Vec<f64>,
    /// Names of the differential states (rows and columns of `a`).
    pub state_names: Vec<String>,
    /// The state matrix after eliminating the algebraic unknowns.
    pub a: DMatrix<f64>,
    /// Every eigenvalue, rightmost first.
    pub modes: Vec<Mode>,
    pub on_limit: Vec<OnLimit>,
    pub newton: NewtonReport,
    /// The machine names, in the order of the per-machine vectors.
    pub machine_names: Vec<String>,
    /// Per machine, its law's own-input loop factor at the equilibrium
    /// ([`Plant::law_loop_factors`]); empty without a law.
    pub law_loop_factors: Vec<f64>,
}

impl Analysis {
    /// `{"eigenvalues": [...], "on_limit": [...], "machines": [...], "law_loop_factors":
    /// [...]}` (the command line's JSON contract).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "eigenvalues": self.modes.iter().map(Mode::to_json).collect::<Vec<_>>(),
            "on_limit": self.on_limit,
            "machines": self.machine_names,
            "law_loop_factors": self.law_loop_factors,
        })
    }

    /// The mode with the smallest damping ratio.
    pub fn least_damped(&self) -> Option<&Mode> {
        self.modes
            .iter()
            .filter(|m| !m.damping_ratio.is_nan())
            .min_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio))
    }
}

/// Linearize the closed loop of `spec` (operating point, fault, law, plant, gains) at the
/// equilibrium of `stage`.
pub fn analyze(case: &Case, spec: &SimSpec, stage: EigStage) -> Result<Analysis> {
    let prep = scenario::prepare(case, spec)?;
    analyze_prepared(&prep, spec, stage)
}

/// [`analyze`] on a prepared case.
pub fn analyze_prepared(prep: &Prepared, spec: &SimSpec, stage: EigStage) -> Result<Analysis> {
    let mut plant = scenario::build_plant(prep, spec)?;
    let (net, eq) = match stage {
        EigStage::Pre => (prep.stages.first(), &prep.pre),
        EigStage::Post => (prep.stages.last(), &prep.post),
    };
    let (_, g, b) = net.ok_or_else(|| Error::StageMismatch {
        prepared: 0,
        sequence: spec.disturbance.schedule(&prep.case).map_or(0, |s| s.len()),
    })?;
    plant.set_network(g, b);
    let targets: Vec<f64> = eq.machines.iter().map(|m| m.delta).collect();
    plant.set_targets(&targets);
    // First guess: the stage's load-flow equilibrium; then the pre-fault point.
    let guesses = [
        vector_from(eq, &plant),
        scenario::initial_vector(prep, &plant),
    ];
    let mut last_err = None;
    let mut found = None;
    for guess in guesses {
        let mut y = guess;
        plant.limiter.fill(LimitMode::Free);
        match settle_equilibrium(&mut plant, &mut y) {
            Ok(rep) => {
                found = Some((y, rep));
                break;
            }
            Err(e) => last_err = Some(e),
        }
    }
    let (y, newton) = match found {
        Some(f) => f,
        None => {
            let e = last_err.expect("at least one guess was tried");
            // Centre-of-inertia laws fix no absolute angle or frequency: with no governor
            // the closed loop rests only where the electrical powers balance the fixed
            // mechanical ones. The laws are anchored at the pre-fault operating point
            // (Plant::anchor_laws), which is such a rest point; another network's
            // load-flow point generally is not.
            let note = if plant.law_reference().is_some() {
                " (no infinite bus: the laws act on deviations from the centre of inertia, \
                 anchored at the pre-fault operating point; without governors a network \
                 other than the pre-fault one generally has no equilibrium at rest where \
                 the mechanical powers balance: the system then drifts in frequency)"
            } else {
                ""
            };
            return Err(Error::from(e).within(format!(
                "{}-fault equilibrium of operating point {}, law {}, {} plant{note}",
                stage.name(),
                spec.op,
                spec.law.name(),
                scenario::plant_name(&prep.case, None)
            )));
        }
    };
    let on_limit = limited_machines(&mut plant, &y, prep);
    // dF/dy once: the state matrix and the laws' loop factors both read it.
    let n = plant.n();
    let mut jac = DMatrix::zeros(n, n);
    plant.eval(&y, &mut vec![0.0; n], Some(&mut jac));
    let a = schur_complement(&jac, plant.n_diff())?;
    // A control component's state names its component: `v_r_3 (esst3a)`.
    let state_names: Vec<String> = (0..plant.n_diff())
        .map(|k| match plant.layout.component_of(k) {
            Some(model) => format!("{} ({model})", plant.layout.name(k)),
            None => plant.layout.name(k),
        })
        .collect();
    let modes = modes(&a, &state_names)?;
    let law_loop_factors = plant.law_loop_factors_of(&jac);
    Ok(Analysis {
        law_loop_factors,
        machine_names: prep.case.machines.iter().map(|m| m.name.clone()).collect(),
        law: spec.law,
        plant_name: scenario::plant_name(&prep.case, None),
        stage,
        plant,
        y,
        state_names,
        a,
        modes,
        on_limit,
        newton,
    })
}

/// The unknown vector of `plant` at the load-flow equilibrium `eq` (states, `E_f = E_q`,
/// the two-axis source; current rates 0).
fn vector_from(eq: &Equilibrium, plant: &Plant) -> Vec<f64> {
    let lay = &plant.layout;
    let mut y = vec![0.0; lay.n];
    for (i, mi) in eq.machines.iter().enumerate() {
        for (c, v) in mi.state.iter().enumerate() {
            y[lay.x(i, c)] = *v;
        }
        if let Some(o) = lay.ef {
            y[o + i] = mi.e_f;
        }
        if let Some(ps) = lay.machines[i].psi {
            y[ps] = mi.e_d_source;
        }
    }
    y
}

/// Machines whose limiter is not free at `y`, with the law's unlimited value.
fn limited_machines(plant: &mut Plant, y: &[f64], prep: &Prepared) -> Vec<OnLimit> {
    let mut f = vec![0.0; plant.n()];
    plant.eval(y, &mut f, None);
    let mut out = Vec::new();
    for i in 0..plant.layout.n_machines {
        let limit = match plant.limiter[i] {
            LimitMode::Free => continue,
            LimitMode::AtMax => Limit::Max,
            LimitMode::AtMin => Limit::Min,
        };
        out.push(OnLimit {
            machine: prep.case.machines[i].name.clone(),
            index: i,
            limit,
            e_f: plant.signals[i].e_f,
            u_law: plant.signals[i].u_law,
        });
    }
    out
}

/// Solve the equilibrium with limiter modes consistent with the law: Newton with the
/// current modes, then put each machine whose law leaves the limits on its limit (or free
/// a machine whose law came back inside), until no mode changes.
pub fn settle_equilibrium(plant: &mut Plant, y: &mut [f64]) -> Result<NewtonReport, EigError> {
    let rounds = 2 * plant.layout.n_machines + 2;
    for _ in 0..rounds {
        let rep = solve_equilibrium(plant, y)?;
        if !plant.settle_limiters(y) {
            return Ok(rep);
        }
    }
    Err(EigError::LimitersUnsettled { rounds })
}

/// Newton on `F(y) = 0` (every row: the states' right-hand sides and the algebraic
/// equations) with the generated Jacobian, from `y`; halves the step while the largest
/// residual does not decrease.
pub fn solve_equilibrium(plant: &mut Plant, y: &mut [f64]) -> Result<NewtonReport, EigError> {
    let n = plant.n();
    let mut f = vec![0.0; n];
    let mut jac = DMatrix::zeros(n, n);
    let mut trial = vec![0.0; n];
    let mut ft = vec![0.0; n];
    let norm = |f: &[f64]| f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = |f: &[f64]| {
        f.iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map_or(0, |(k, _)| k)
    };
    plant.eval(y, &mut f, Some(&mut jac));
    let mut r = norm(&f);
    for it in 0..NEWTON_MAX_ITER {
        if r <= NEWTON_TOL {
            return Ok(NewtonReport {
                iterations: it,
                residual: r,
            });
        }
        if !r.is_finite() {
            break;
        }
        let rhs = nalgebra::DVector::from_iterator(n, f.iter().map(|v| -v));
        let dy = if plant.law_reference().is_some() {
            // Centre-of-inertia laws without an infinite bus: a common rotation of every
            // rotor angle leaves F unchanged, so J is singular along it. The minimum-norm
            // (SVD) step leaves that rotation alone.
            let svd = jac.clone().svd(true, true);
            let tol = SVD_RANK_TOL * svd.singular_values.max();
            svd.solve(&rhs, tol).map_err(|e| EigError::Singular {
                what: "Jacobian",
                detail: format!("Newton iteration {it}: {e}"),
            })?
        } else {
            let lu = jac.clone().lu();
            let Some(dy) = lu.solve(&rhs) else {
                return Err(EigError::Singular {
                    what: "Jacobian",
                    detail: format!("Newton iteration {it}"),
                });
            };
            dy
        };
        // At rounding level the residual may no longer decrease: converged when the
        // Newton correction itself is negligible.
        let y_scale = y.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
        if dy.amax() <= NEWTON_STEP_TOL * y_scale && r <= NEWTON_STALL_TOL {
            return Ok(NewtonReport {
                iterations: it,
                residual: r,
            });
        }
        let mut step = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            for k in 0..n {
                trial[k] = y[k] + step * dy[k];
            }
            plant.eval(&trial, &mut ft, None);
            let rt = norm(&ft);
            if rt.is_finite() && rt < r {
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
        y.copy_from_slice(&trial);
        plant.eval(y, &mut f, Some(&mut jac));
        r = norm(&f);
    }
    if r <= NEWTON_TOL {
        return Ok(NewtonReport {
            iterations: NEWTON_MAX_ITER,
            residual: r,
        });
    }
    Err(EigError::NoEquilibrium {
        iterations: NEWTON_MAX_ITER,
        residual: r,
        unknown: plant.layout.name(worst(&f)),
    })
}

/// `J_xx - J_xz J_zz^{-1} J_zx` for the leading `nd` unknowns: the state matrix `A` from
/// `dF/dy` (the generated Jacobian; exact elimination of the algebraic unknowns).
pub fn schur_complement(jac: &DMatrix<f64>, nd: usize) -> Result<DMatrix<f64>, EigError> {
    let n = jac.nrows();
    let jxx = jac.view((0, 0), (nd, nd)).into_owned();
    if n == nd {
        return Ok(jxx);
    }
    let nz = n - nd;
    let jxz = jac.view((0, nd), (nd, nz));
    let jzx = jac.view((nd, 0), (nz, nd)).into_owned();
    let jzz = jac.view((nd, nd), (nz, nz)).into_owned();
    let lu = jzz.lu();
    let Some(s) = lu.solve(&jzx) else {
        return Err(EigError::Singular {
            what: "algebraic block J_zz",
            detail: "the DAE is not index 1 at this point".into(),
        });
    };
    Ok(jxx - jxz * s)
}

/// Relative size below which an eigenvalue counts as zero (no damping ratio). Without an
/// infinite bus the common rotation of the machines is a double zero eigenvalue (a Jordan
/// block with zero damping), which the eigensolver returns only to about the square root
/// of the machine precision (1e-8 here), hence 1e-6 rather than a rounding-level bound.
pub const ZERO_EIGENVALUE: f64 = 1e-6;

/// Singular values below this fraction of the largest are treated as zero in the
/// equilibrium Newton step of centre-of-inertia laws ([`solve_equilibrium`]).
const SVD_RANK_TOL: f64 = 1e-10;

/// Eigenvalues of `a` with frequency, damping and participation factors (state names
/// `names`), rightmost first.
pub fn modes(a: &DMatrix<f64>, names: &[String]) -> Result<Vec<Mode>, EigError> {
    let n = a.nrows();
    let (lambda, right, left) = eigen(a)?;
    let scale = lambda.iter().map(|l| l.norm()).fold(1.0, f64::max);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let l = lambda[i];
        let v: Vec<Complex64> = (0..n).map(|k| right[(k, i)]).collect();
        let w: Vec<Complex64> = (0..n).map(|k| left[(k, i)]).collect();
        // Left eigenvector w: w^H A = λ w^H; p_ki = conj(w_k) v_k / (w^H v).
        let dot: Complex64 = w.iter().zip(&v).map(|(wk, vk)| wk.conj() * vk).sum();
        let mut p: Vec<f64> = w
            .iter()
            .zip(&v)
            .map(|(wk, vk)| (wk.conj() * vk / dot).norm())
            .collect();
        let s: f64 = p.iter().sum();
        if s > 0.0 && s.is_finite() {
            p.iter_mut().for_each(|x| *x /= s);
        }
        let pmax = p.iter().copied().fold(0.0, f64::max);
        let mut order: Vec<usize> = (0..n)
            .filter(|&k| p[k] >= DOMINANT_SHARE * pmax && pmax > 0.0)
            .collect();
        order.sort_by(|&x, &y| p[y].total_cmp(&p[x]).then(x.cmp(&y)));
        let mag = l.norm();
        out.push(Mode {
            eigenvalue: l,
            freq_hz: l.im.abs() / (2.0 * std::f64::consts::PI),
            damping_ratio: if mag > ZERO_EIGENVALUE * scale {
                -l.re / mag
            } else {
                f64::NAN
            },
            participation: p,
            dominant: order.into_iter().map(|k| names[k].clone()).collect(),
        });
    }
    out.sort_by(|a, b| {
        b.eigenvalue
            .re
            .total_cmp(&a.eigenvalue.re)
            .then(b.eigenvalue.im.total_cmp(&a.eigenvalue.im))
    });
    Ok(out)
}

/// Eigenvalues, right eigenvectors (columns) and left eigenvectors (columns `w`,
/// `w^H A = λ w^H`) of a real matrix, by faer's real eigendecomposition.
#[allow(clippy::type_complexity)]
pub fn eigen(
    a: &DMatrix<f64>,
) -> Result<(Vec<Complex64>, DMatrix<Complex64>, DMatrix<Complex64>), EigError> {
    use faer::diag::Diag;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{self, ComputeEigenvectors};
    use faer::{Mat, Par};
    let n = a.nrows();
    if n == 0 {
        return Ok((vec![], DMatrix::zeros(0, 0), DMatrix::zeros(0, 0)));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(EigError::Eigen {
            n,
            detail: "the state matrix has a non-finite entry".into(),
        });
    }
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let mut ul = Mat::<f64>::zeros(n, n);
    let mut ur = Mat::<f64>::zeros(n, n);
    let scratch = evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    );
    evd::evd_real(
        m.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        Some(ul.as_mut()),
        Some(ur.as_mut()),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .map_err(|e| EigError::Eigen {
        n,
        detail: format!("{e:?}"),
    })?;
    let mut lambda = Vec::with_capacity(n);
    let mut right = DMatrix::<Complex64>::zeros(n, n);
    let mut left = DMatrix::<Complex64>::zeros(n, n);
    let mut i = 0;
    while i < n {
        let im = s_im[i];
        if im == 0.0 || i + 1 == n {
            lambda.push(Complex64::new(s_re[i], 0.0));
            for k in 0..n {
                right[(k, i)] = Complex64::new(ur[(k, i)], 0.0);
                left[(k, i)] = Complex64::new(ul[(k, i)], 0.0);
            }
            i += 1;
        } else {
            // A complex pair is packed as (real part, imaginary part) columns.
            lambda.push(Complex64::new(s_re[i], im));
            lambda.push(Complex64::new(s_re[i + 1], s_im[i + 1]));
            for k in 0..n {
                let v = Complex64::new(ur[(k, i)], ur[(k, i + 1)]);
                let w = Complex64::new(ul[(k, i)], ul[(k, i + 1)]);
                right[(k, i)] = v;
                right[(k, i + 1)] = v.conj();
                left[(k, i)] = w;
                left[(k, i + 1)] = w.conj();
            }
            i += 2;
        }
    }
    Ok((lambda, right, left))
}

/// Pair each eigenvalue of `a` with one of `b` (same length) so that the sum of the
/// distances is smallest (Hungarian algorithm); returns `pair[i]` = index into `b` for
/// `a[i]`.
pub fn match_eigenvalues(a: &[Complex64], b: &[Complex64]) -> Vec<usize> {
    assert_eq!(
        a.len(),
        b.len(),
        "match_eigenvalues: sets of different size"
    );
    let cost: Vec<Vec<f64>> = a
        .iter()
        .map(|x| {
            b.iter()
                .map(|y| {
                    let d = (x - y).norm();
                    if d.is_finite() { d } else { 1e300 }
                })
                .collect()
        })
        .collect();
    min_cost_assignment(&cost)
}

/// Square assignment problem by the Hungarian method with potentials (O(n^3)); costs
/// must be finite.
fn min_cost_assignment(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    let mut p = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=n {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if j0 == 0 || p[j0] == 0 {
                break;
            }
        }
        while j0 != 0 {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        }
    }
    let mut pair = vec![0; n];
    for j in 1..=n {
        if p[j] != 0 {
            pair[p[j] - 1] = j - 1;
        }
    }
    pair
}

/// The specs whose `stage` equilibria `dfl eig` (and `dfl design`) linearize, one per law
/// of `laws`, and the network's description.
#[allow(clippy::too_many_arguments)]
pub fn linearization_specs(
    case: &crate::case::Case,
    op: &str,
    laws: &[Law],
    plant: Option<crate::case::ModelKind>,
    stage: EigStage,
    line: Option<String>,
    circuit: usize,
    reclosed: bool,
    name: crate::study::Names,
) -> Result<(Vec<SimSpec>, String)> {
    // The equilibria depend only on the post-fault network: the fault location and
    // times below only satisfy the scenario's checks.
    let mut o = crate::study::RunOptions {
        plant,
        t2: reclosed.then_some(1.2),
        line: line.clone(),
        circuit,
        // The linearization reads the reduced network's plant.
        network: crate::network_dae::NetworkForm::Reduced,
        ..Default::default()
    };
    // The pre-fault equilibrium needs no faulted line: on a case without a fault
    // scenario and without --line, a bus fault cleared without opening anything stands in
    // (its post-fault network is the intact one).
    let stand_in = (stage == EigStage::Pre && line.is_none() && case.faults.is_empty())
        .then(|| case.buses.first().map(|b| b.name.clone()))
        .flatten();
    o.bus_fault = stand_in.map(|bus| crate::study::BusFaultOptions {
        bus,
        r_f: 0.0,
        x_f: 0.0,
        open: Vec::new(),
    });
    let disturbance = crate::study::disturbance_from(case, &o, Some(0.5), 0.6, name)?;
    let network = match (stage, disturbance.line_fault()) {
        (EigStage::Pre, _) | (EigStage::Post, None) => "pre-fault network (intact)".to_string(),
        (EigStage::Post, Some(f)) if reclosed => format!(
            "post-fault network (line {} circuit {} reclosed: intact)",
            f.line, f.circuit
        ),
        (EigStage::Post, Some(f)) => format!(
            "post-fault network (line {} circuit {} open)",
            f.line, f.circuit
        ),
    };
    let specs = laws
        .iter()
        .map(|law| {
            let spec = SimSpec::new(case, op, disturbance.clone(), *law, plant);
            crate::study::validate(case, &spec, name).map(|()| spec)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((specs, network))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_minimizes_the_total_distance() {
        let c = |re: f64, im: f64| Complex64::new(re, im);
        // Greedy would pair a[0] with b[0] (0.1) and leave a[1] with b[1] (2); the
        // optimum pairs crosswise (1 + 0.9).
        let a = [c(0.0, 0.0), c(1.0, 0.0)];
        let b = [c(0.1, 0.0), c(-1.0, 0.0)];
        assert_eq!(match_eigenvalues(&a, &b), vec![1, 0]);
        let a = [c(-1.0, 2.0), c(-1.0, -2.0), c(-3.0, 0.0)];
        let b = [c(-3.1, 0.0), c(-1.0, -2.1), c(-0.9, 2.0)];
        assert_eq!(match_eigenvalues(&a, &b), vec![2, 1, 0]);
    }

    #[test]
    fn eigen_of_known_matrix() {
        // Block diagonal: a damped oscillator (-1 +- 2i) and a real mode -3.
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, -2.0, -1.0, 0.0, 0.0, 0.0, -3.0]);
        let names: Vec<String> = ["x", "y", "z"].iter().map(|s| s.to_string()).collect();
        let m = modes(&a, &names).unwrap();
        assert_eq!(m.len(), 3);
        assert!((m[0].eigenvalue - Complex64::new(-1.0, 2.0)).norm() < 1e-12);
        assert!((m[1].eigenvalue - Complex64::new(-1.0, -2.0)).norm() < 1e-12);
        assert!((m[2].eigenvalue - Complex64::new(-3.0, 0.0)).norm() < 1e-12);
        assert!((m[0].damping_ratio - 1.0 / 5f64.sqrt()).abs() < 1e-12);
        assert!((m[0].freq_hz - 2.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
        assert_eq!(m[0].dominant, vec!["x".to_string(), "y".to_string()]);
        assert_eq!(m[2].dominant, vec!["z".to_string()]);
        assert!((m[2].participation[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn participation_sums_and_eigenvectors() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, -5.0, -0.3, 1.0, 0.0, 0.0, 0.0, -2.0, 1.0, 0.5, 0.0, -4.0, -1.0,
            ],
        );
        let (l, v, w) = eigen(&a).unwrap();
        let ac = a.map(|x| Complex64::new(x, 0.0));
        for (i, li) in l.iter().enumerate() {
            let vi = v.column(i).into_owned();
            let wi = w.column(i).into_owned();
            assert!((&ac * &vi - &vi * *li).norm() < 1e-12 * vi.norm());
            assert!((wi.adjoint() * &ac - wi.adjoint() * *li).norm() < 1e-12 * wi.norm());
        }
        let names: Vec<String> = (0..4).map(|k| format!("x{k}")).collect();
        for m in modes(&a, &names).unwrap() {
            assert!((m.participation.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(!m.dominant.is_empty());
        }
    }
}
