//! Initialization of a component at rest: the generated initial guess refined by a Newton
//! solve of `f = 0`, `g = 0` and `output = out0` in the states, the algebraic variables and
//! the setpoint (`v_ref`, `p_ref`; a stabilizer has none and rests with its own output),
//! then the check that every limited quantity sits inside its limits. A state whose `f`
//! vanishes identically at rest has its row from the model's rest equations instead
//! ([`ComponentModel::rest_equations`]).

use dfl_model_api::{ComponentModel, LimitKind, VarRef};
use nalgebra::{DMatrix, DVector};

/// Largest residual (max norm) of an initialized component.
pub const INIT_TOL: f64 = 1e-11;

/// Why a component cannot rest at the operating point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InitError {
    /// The Newton iteration did not converge.
    #[error(
        "{model}: no rest point found (largest residual {residual:.3e} in the equation of {variable} after {iterations} Newton iterations)"
    )]
    NoConvergence {
        model: &'static str,
        variable: &'static str,
        residual: f64,
        iterations: usize,
    },
    /// The rest point is not determined by the data (a singular Jacobian).
    #[error(
        "{model}: the rest point is not determined by the data (singular equations; the variable {variable} is free: a zero gain or time constant where the model needs one?)"
    )]
    Singular {
        model: &'static str,
        variable: &'static str,
    },
    /// A limited quantity lies outside its limits at rest.
    #[error(
        "{model}: at rest {quantity} = {value} lies {side} its limit {bound} = {limit} (limit {limit_name}): the operating point needs a value the limits forbid"
    )]
    LimitViolated {
        model: &'static str,
        limit_name: &'static str,
        quantity: &'static str,
        value: f64,
        side: &'static str,
        bound: &'static str,
        limit: f64,
    },
}

/// The rest point of one component.
#[derive(Debug, Clone, PartialEq)]
pub struct Rest {
    /// States, then algebraic variables.
    pub vars: Vec<f64>,
    /// The setpoint (`None` for a model without one).
    pub setpoint: Option<f64>,
    /// Newton iterations used.
    pub iterations: usize,
}

/// The rest point of `model` with parameters `p` and signals `s` (the setpoint's entry is
/// ignored), its output at `out0` (a stabilizer's output is not prescribed: `out0` only
/// feeds the guess).
pub fn rest(
    model: &'static ComponentModel,
    p: &[f64],
    s: &[f64],
    out0: f64,
) -> Result<Rest, InitError> {
    let (nx, nz, ns) = (model.n_x(), model.n_z(), model.n_s());
    let sp = model.setpoint;
    let n = nx + nz + usize::from(sp.is_some());
    let mut v = vec![0.0; n];
    let mut s = s.to_vec();
    if let Some(k) = sp {
        s[k] = 0.0;
    }
    (model.init_guess)(&s, p, &[out0], &mut v);
    if let Some(k) = sp {
        s[k] = v[nx + nz];
    }
    let out_at = match model.output {
        VarRef::State(i) => i,
        VarRef::Alg(j) => nx + j,
    };
    let mut f = vec![0.0; nx];
    let mut g = vec![0.0; nz];
    let mut je: [Vec<f64>; 6] = [
        vec![0.0; nx * nx],
        vec![0.0; nx * nz],
        vec![0.0; nx * ns],
        vec![0.0; nz * nx],
        vec![0.0; nz * nz],
        vec![0.0; nz * ns],
    ];
    let var_name = |r: usize| -> &'static str {
        if r < nx {
            model.states[r]
        } else if r < nx + nz {
            model.algebraics[r - nx]
        } else {
            model.var_name(model.output)
        }
    };
    let mut r = DVector::zeros(n);
    let mut iterations = 0;
    loop {
        let (x, z) = v[..nx + nz].split_at(nx);
        (model.equations)(x, z, &s, p, &mut f, &mut g);
        if let Some(rest_f) = model.rest_equations {
            rest_f(x, z, &s, p, &mut f);
        }
        for i in 0..nx {
            r[i] = f[i];
        }
        for j in 0..nz {
            r[nx + j] = g[j];
        }
        if sp.is_some() {
            r[nx + nz] = v[out_at] - out0;
        }
        let (worst, res) = r.iter().enumerate().fold((0, 0.0_f64), |(wi, wv), (i, x)| {
            if !(x.abs() <= wv) {
                (i, x.abs())
            } else {
                (wi, wv)
            }
        });
        if res <= INIT_TOL {
            break;
        }
        if iterations >= 40 || !res.is_finite() {
            return Err(InitError::NoConvergence {
                model: model.name,
                variable: var_name(worst),
                residual: res,
                iterations,
            });
        }
        iterations += 1;
        for j in &mut je {
            j.fill(0.0);
        }
        {
            let [a, b, c, d, e, ff] = &mut je;
            let mut js: [&mut [f64]; 6] = [a, b, c, d, e, ff];
            (model.equations_jacobian)(x, z, &s, p, &mut js);
        }
        if let Some(rest_j) = model.rest_equations_jacobian {
            let [a, b, c, ..] = &mut je;
            for j in [&mut *a, &mut *b, &mut *c] {
                j.fill(0.0);
            }
            let mut js: [&mut [f64]; 3] = [a, b, c];
            rest_j(x, z, &s, p, &mut js);
        }
        let mut jm = DMatrix::zeros(n, n);
        for i in 0..nx {
            for c in 0..nx {
                jm[(i, c)] = je[0][c * nx + i];
            }
            for c in 0..nz {
                jm[(i, nx + c)] = je[1][c * nx + i];
            }
            if let Some(k) = sp {
                jm[(i, nx + nz)] = je[2][k * nx + i];
            }
        }
        for j in 0..nz {
            for c in 0..nx {
                jm[(nx + j, c)] = je[3][c * nz + j];
            }
            for c in 0..nz {
                jm[(nx + j, nx + c)] = je[4][c * nz + j];
            }
            if let Some(k) = sp {
                jm[(nx + j, nx + nz)] = je[5][k * nz + j];
            }
        }
        if sp.is_some() {
            jm[(nx + nz, out_at)] = 1.0;
        }
        let Some(dv) = jm.clone().full_piv_lu().solve(&r) else {
            return Err(InitError::Singular {
                model: model.name,
                variable: var_name(free_variable(jm)),
            });
        };
        for k in 0..n {
            v[k] -= dv[k];
        }
        if let Some(k) = sp {
            s[k] = v[nx + nz];
        }
    }
    // Limits at rest.
    let n_l = model.limiters.len();
    if n_l > 0 {
        let (x, z) = v[..nx + nz].split_at(nx);
        let (mut u, mut lo, mut hi) = (vec![0.0; n_l], vec![0.0; n_l], vec![0.0; n_l]);
        (model.limits)(x, z, &s, p, &mut u, &mut lo, &mut hi);
        for (l, lim) in model.limiters.iter().enumerate() {
            let tol = 1e-9 * (1.0 + hi[l].abs().max(lo[l].abs()));
            let (val, quantity) = match lim.kind {
                LimitKind::Rate => (0.0, "the rate of change"),
                LimitKind::AntiWindup | LimitKind::AntiWindupMoving => {
                    (u[l], model.var_name(lim.var))
                }
                LimitKind::Clip | LimitKind::Cutoff => (u[l], model.var_name(lim.var)),
            };
            // A cut-off output outside its window at rest simply starts cut off.
            if lim.kind == LimitKind::Cutoff {
                continue;
            }
            let viol = if val > hi[l] + tol {
                Some(("above", lim.hi, hi[l]))
            } else if val < lo[l] - tol {
                Some(("below", lim.lo, lo[l]))
            } else {
                None
            };
            if let Some((side, bound, limit)) = viol {
                return Err(InitError::LimitViolated {
                    model: model.name,
                    limit_name: lim.name,
                    quantity,
                    value: val,
                    side,
                    bound,
                    limit,
                });
            }
        }
    }
    Ok(Rest {
        setpoint: sp.map(|_| v[nx + nz]),
        vars: v[..nx + nz].to_vec(),
        iterations,
    })
}

/// The unknown a singular Jacobian leaves most free: the largest entry of the right
/// singular vector of its smallest singular value.
fn free_variable(jm: DMatrix<f64>) -> usize {
    let svd = jm.svd(false, true);
    let Some(v_t) = svd.v_t else { return 0 };
    let k = svd
        .singular_values
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |(bi, bv), (i, s)| if *s < bv { (i, *s) } else { (bi, bv) },
        )
        .0;
    v_t.row(k)
        .iter()
        .enumerate()
        .fold((0, -1.0_f64), |(bi, bv), (i, x)| {
            if x.abs() > bv { (i, x.abs()) } else { (bi, bv) }
        })
        .0
}
