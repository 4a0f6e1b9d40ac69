//! Newton–Raphson load flow in polar form on the full bus network (no machine internal
//! nodes).
//!
//! Machine terminal buses are PV (`P = P_m`, `|V| = |V_t|`), the infinite bus is the
//! slack (magnitude and angle fixed), every other bus is PQ with zero injection
//! (constant-impedance loads are part of the admittance matrix). Grounded nodes (a
//! fault stage) have voltage 0 and are left out. The Newton steps are dense (Jacobian
//! and LU) for small networks and sparse from [`SPARSE_MIN_NODES`] nodes on (the
//! Jacobian on the bus admittance's pattern, the refactoring sparse LU of
//! [`dfl_numerics::refactor_lu`]): [`LinearForm`].

pub mod q_limits;
pub mod report;

use crate::case::{Case, CaseError, LoadModel, OperatingPoint};
use crate::network::{Network, NetworkError, Stage};
use dfl_numerics::refactor_lu::{Ordering, RefactorLu};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// What is specified at a bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BusSpec {
    /// Voltage magnitude and angle (rad) fixed.
    Slack {
        /// `|V|`.
        v: f64,
        /// Angle, rad.
        angle: f64,
    },
    /// Active injection and voltage magnitude fixed.
    Pv {
        /// Injected `P`.
        p: f64,
        /// `|V|`.
        v: f64,
    },
    /// Active and reactive injection fixed.
    Pq {
        /// Injected `P`.
        p: f64,
        /// Injected `Q`.
        q: f64,
    },
}

/// The linear algebra of the Newton steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearForm {
    /// Dense Jacobian (O(n²) to assemble) and dense LU (O(n³)): small cases.
    Dense,
    /// Jacobian on the bus admittance's sparsity pattern and the refactoring sparse LU
    /// ([`dfl_numerics::refactor_lu`]: the pattern's AMD ordering, shared process-wide,
    /// and the first step's pivot sequence reused by the later steps).
    Sparse,
    /// Dense below [`SPARSE_MIN_NODES`] non-grounded nodes, sparse from there on.
    #[default]
    Auto,
}

/// Non-grounded node count from which [`LinearForm::Auto`] solves sparse. Every case
/// in `runtime/cases/` (IEEE 39 the largest) and the seed's study stay below it, so
/// their load flows are the dense ones they always were.
pub const SPARSE_MIN_NODES: usize = 100;

impl LinearForm {
    /// Whether a load flow over `n_active` non-grounded nodes solves sparse.
    pub fn is_sparse(self, n_active: usize) -> bool {
        match self {
            LinearForm::Dense => false,
            LinearForm::Sparse => true,
            LinearForm::Auto => n_active >= SPARSE_MIN_NODES,
        }
    }
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Convergence: largest absolute power mismatch, p.u. (default 1e-12).
    pub tolerance: f64,
    /// Newton iterations allowed (default 30).
    pub max_iterations: usize,
    /// Dense or sparse Newton steps (default [`LinearForm::Auto`]).
    pub linear: LinearForm,
    /// Enforce the machines' reactive limits (`q_max_mvar`, `q_min_mvar`) in
    /// [`solve_case`]: PV to PQ at a limit and back ([`q_limits`]); default on. Machines
    /// without limits are unlimited either way.
    pub q_limits: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            tolerance: 1e-12,
            max_iterations: 30,
            linear: LinearForm::Auto,
            q_limits: true,
        }
    }
}

/// A converged load flow.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Voltage phasor of every node (indexed like [`Network::nodes`]; grounded nodes 0).
    pub voltages: Vec<Complex64>,
    /// Complex power `V conj(I)` injected at every node.
    pub injections: Vec<Complex64>,
    /// Newton steps taken.
    pub iterations: usize,
    /// Largest absolute mismatch at the solution.
    pub max_mismatch: f64,
}

/// Load-flow failures.
#[derive(Debug, thiserror::Error)]
pub enum LoadFlowError {
    /// No convergence within the iteration limit (or divergence to non-finite values).
    #[error(
        "load flow did not converge: mismatch {mismatch:e} p.u. at bus `{bus}` after {iterations} iterations"
    )]
    NotConverged {
        /// Steps taken.
        iterations: usize,
        /// Largest mismatch at the last iterate.
        mismatch: f64,
        /// Bus with the largest mismatch.
        bus: String,
    },
    /// The Jacobian could not be factorized.
    #[error("load flow Jacobian is singular at iteration {iteration} (mismatch {mismatch:e} p.u.)")]
    SingularJacobian {
        /// Iteration at which it happened.
        iteration: usize,
        /// Mismatch then.
        mismatch: f64,
    },
    /// An island without the slack bus.
    #[error("bus `{bus}` is not connected to the slack bus (island: {island})")]
    NoSlack {
        /// A bus of the island.
        bus: String,
        /// Its buses.
        island: String,
    },
    /// Specification inconsistent with the network (e.g. a PV bus grounded by a fault,
    /// wrong number of specifications, no or several slack buses).
    #[error("bad load-flow specification at bus `{bus}`: {message}")]
    BadSpec {
        /// The bus.
        bus: String,
        /// What is wrong.
        message: String,
    },
    /// PV/PQ switching at the reactive limits did not settle.
    #[error(
        "the reactive limits did not settle: buses still switched between PV and PQ after {rounds} load flows"
    )]
    QLimitsUnsettled {
        /// Load flows solved.
        rounds: usize,
    },
    /// The slack bus reached a reactive limit with no bus left that holds its voltage
    /// to take the slack ([`q_limits`]).
    #[error(
        "the slack bus `{bus}` reached its {limit} limit and no other bus holds its voltage to take the slack: every machine bus is on a reactive limit (--no-q-limits lifts them)"
    )]
    NoSlackLeft {
        /// The given slack bus.
        bus: String,
        /// `q_max` or `q_min`.
        limit: &'static str,
    },
    /// Building the network failed.
    #[error(transparent)]
    Network(#[from] NetworkError),
    /// A case lookup failed.
    #[error(transparent)]
    Case(#[from] CaseError),
}

/// Solves the load flow of `net` with one [`BusSpec`] per node (specifications of
/// grounded nodes must be `Pq` and are ignored).
pub fn solve(net: &Network, specs: &[BusSpec], opts: &Options) -> Result<Solution, LoadFlowError> {
    solve_from(net, specs, opts, None)
}

/// [`solve`] starting from the voltages `start` (indexed like [`Network::nodes`]; the
/// specified magnitudes and the slack's angle are kept), or from a flat start.
pub fn solve_from(
    net: &Network,
    specs: &[BusSpec],
    opts: &Options,
    start: Option<&[Complex64]>,
) -> Result<Solution, LoadFlowError> {
    let nodes = net.nodes();
    if specs.len() != nodes.len() {
        return Err(LoadFlowError::BadSpec {
            bus: String::new(),
            message: format!("{} specifications for {} nodes", specs.len(), nodes.len()),
        });
    }
    let active: Vec<usize> = (0..nodes.len()).filter(|&k| !nodes[k].grounded).collect();
    for (k, n) in nodes.iter().enumerate() {
        if n.grounded && !matches!(specs[k], BusSpec::Pq { .. }) {
            return Err(LoadFlowError::BadSpec {
                bus: n.name.clone(),
                message: "a grounded bus cannot hold a voltage".into(),
            });
        }
    }
    let slacks: Vec<usize> = active
        .iter()
        .copied()
        .filter(|&k| matches!(specs[k], BusSpec::Slack { .. }))
        .collect();
    if slacks.len() != 1 {
        return Err(LoadFlowError::BadSpec {
            bus: slacks
                .first()
                .map(|&k| nodes[k].name.clone())
                .unwrap_or_default(),
            message: format!("exactly one slack bus needed, found {}", slacks.len()),
        });
    }
    let slack = slacks[0];
    for island in net.islands() {
        if !island.contains(&slack) {
            let names: Vec<&str> = island.iter().map(|&k| nodes[k].name.as_str()).collect();
            return Err(LoadFlowError::NoSlack {
                bus: names[0].to_string(),
                island: names.join(", "),
            });
        }
    }

    let na = active.len();
    let spec: Vec<BusSpec> = active.iter().map(|&k| specs[k]).collect();
    let slack_angle = match spec[active.iter().position(|&k| k == slack).unwrap_or(0)] {
        BusSpec::Slack { angle, .. } => angle,
        _ => 0.0,
    };
    let begin = |i: usize| start.map(|v| v[active[i]]).filter(|v| v.norm() > 0.0);
    let mut vm: Vec<f64> = spec
        .iter()
        .enumerate()
        .map(|(i, s)| match *s {
            BusSpec::Slack { v, .. } | BusSpec::Pv { v, .. } => v,
            BusSpec::Pq { .. } => begin(i).map_or(1.0, |v| v.norm()),
        })
        .collect();
    let mut va: Vec<f64> = spec
        .iter()
        .enumerate()
        .map(|(i, s)| match *s {
            BusSpec::Slack { angle, .. } => angle,
            _ => begin(i).map_or(slack_angle, |v| v.arg()),
        })
        .collect();
    // Unknown ordering: angles of non-slack buses, then magnitudes of PQ buses.
    let ang_idx: Vec<usize> = (0..na)
        .filter(|&i| !matches!(spec[i], BusSpec::Slack { .. }))
        .collect();
    let mag_idx: Vec<usize> = (0..na)
        .filter(|&i| matches!(spec[i], BusSpec::Pq { .. }))
        .collect();
    let nu = ang_idx.len() + mag_idx.len();
    if opts.linear.is_sparse(na) {
        let p = Problem {
            nodes,
            active: &active,
            spec: &spec,
            ang_idx: &ang_idx,
            mag_idx: &mag_idx,
        };
        // A large system starts from the DC load flow's angles (its angles spread over
        // tens of degrees, phase shifters among its branches: a flat start can be too
        // far); a smaller one from the flat start, and from the DC angles if that fails.
        if start.is_none()
            && na >= DC_START_MIN_NODES
            && let Some(va) = dc_angles(net, &p, slack_angle)
        {
            return newton_sparse(net, &p, vm, va, opts);
        }
        return match newton_sparse(net, &p, vm.clone(), va, opts) {
            Err(
                e @ (LoadFlowError::NotConverged { .. } | LoadFlowError::SingularJacobian { .. }),
            ) if start.is_none() => match dc_angles(net, &p, slack_angle) {
                Some(va) => newton_sparse(net, &p, vm, va, opts),
                None => Err(e),
            },
            r => r,
        };
    }
    let ybus_full = net.ybus();
    let y = DMatrix::from_fn(na, na, |r, c| ybus_full[(active[r], active[c])]);

    let power = |vm: &[f64], va: &[f64]| {
        let v: Vec<Complex64> = (0..na)
            .map(|i| Complex64::from_polar(vm[i], va[i]))
            .collect();
        let cur: Vec<Complex64> = (0..na)
            .map(|i| (0..na).map(|k| y[(i, k)] * v[k]).sum())
            .collect();
        let s: Vec<Complex64> = (0..na).map(|i| v[i] * cur[i].conj()).collect();
        (v, cur, s)
    };
    let mismatch = |s: &[Complex64]| {
        let mut f = DVector::zeros(nu);
        for (r, &i) in ang_idx.iter().enumerate() {
            let p = match spec[i] {
                BusSpec::Pv { p, .. } | BusSpec::Pq { p, .. } => p,
                BusSpec::Slack { .. } => 0.0,
            };
            f[r] = p - s[i].re;
        }
        for (r, &i) in mag_idx.iter().enumerate() {
            if let BusSpec::Pq { q, .. } = spec[i] {
                f[ang_idx.len() + r] = q - s[i].im;
            }
        }
        f
    };
    let worst = |f: &DVector<f64>| {
        let (mut r, mut m) = (0, 0.0_f64);
        for (k, x) in f.iter().enumerate() {
            if x.is_nan() || x.abs() > m {
                r = k;
                m = x.abs();
            }
        }
        let bus = if r < ang_idx.len() {
            ang_idx.get(r)
        } else {
            mag_idx.get(r - ang_idx.len())
        };
        let name = bus
            .map(|&i| nodes[active[i]].name.clone())
            .unwrap_or_default();
        (m, name)
    };

    let mut iterations = 0;
    loop {
        let (v, cur, s) = power(&vm, &va);
        let f = mismatch(&s);
        let (m, bus) = worst(&f);
        if m < opts.tolerance {
            let mut voltages = vec![Complex64::new(0.0, 0.0); nodes.len()];
            let mut injections = voltages.clone();
            for (r, &k) in active.iter().enumerate() {
                voltages[k] = v[r];
                injections[k] = s[r];
            }
            return Ok(Solution {
                voltages,
                injections,
                iterations,
                max_mismatch: m,
            });
        }
        if iterations >= opts.max_iterations || !m.is_finite() {
            return Err(LoadFlowError::NotConverged {
                iterations,
                mismatch: m,
                bus,
            });
        }
        // dS/dVa = j diag(V) conj(diag(I) - Y diag(V)),
        // dS/dVm = diag(V) conj(Y diag(V/|V|)) + conj(diag(I)) diag(V/|V|).
        let j = Complex64::new(0.0, 1.0);
        let ds_dva = |i: usize, k: usize| {
            let d = if i == k {
                cur[i]
            } else {
                Complex64::new(0.0, 0.0)
            };
            j * v[i] * (d - y[(i, k)] * v[k]).conj()
        };
        let ds_dvm = |i: usize, k: usize| {
            let uk = v[k] / vm[k];
            let mut t = v[i] * (y[(i, k)] * uk).conj();
            if i == k {
                t += cur[i].conj() * uk;
            }
            t
        };
        let mut jac = DMatrix::zeros(nu, nu);
        let rows = ang_idx
            .iter()
            .map(|&i| (i, true))
            .chain(mag_idx.iter().map(|&i| (i, false)));
        for (r, (i, is_p)) in rows.enumerate() {
            let part = |z: Complex64| if is_p { z.re } else { z.im };
            for (c, &k) in ang_idx.iter().enumerate() {
                jac[(r, c)] = part(ds_dva(i, k));
            }
            for (c, &k) in mag_idx.iter().enumerate() {
                jac[(r, ang_idx.len() + c)] = part(ds_dvm(i, k));
            }
        }
        let dx = jac
            .lu()
            .solve(&f)
            .filter(|dx| dx.iter().all(|x| x.is_finite()))
            .ok_or(LoadFlowError::SingularJacobian {
                iteration: iterations,
                mismatch: m,
            })?;
        for (r, &i) in ang_idx.iter().enumerate() {
            va[i] += dx[r];
        }
        for (r, &i) in mag_idx.iter().enumerate() {
            vm[i] += dx[ang_idx.len() + r];
        }
        iterations += 1;
    }
}

/// The unknowns of a load flow over the non-grounded nodes `active`: the angles of
/// `ang_idx` (every bus but the slack), then the magnitudes of `mag_idx` (PQ buses);
/// equations in the same order (`P` of `ang_idx`, `Q` of `mag_idx`).
struct Problem<'a> {
    nodes: &'a [crate::network::Node],
    active: &'a [usize],
    spec: &'a [BusSpec],
    ang_idx: &'a [usize],
    mag_idx: &'a [usize],
}

impl Problem<'_> {
    /// Mismatch `spec - S` in equation order.
    fn mismatch(&self, s: &[Complex64]) -> Vec<f64> {
        let mut f = vec![0.0; self.ang_idx.len() + self.mag_idx.len()];
        for (r, &i) in self.ang_idx.iter().enumerate() {
            if let BusSpec::Pv { p, .. } | BusSpec::Pq { p, .. } = self.spec[i] {
                f[r] = p - s[i].re;
            }
        }
        for (r, &i) in self.mag_idx.iter().enumerate() {
            if let BusSpec::Pq { q, .. } = self.spec[i] {
                f[self.ang_idx.len() + r] = q - s[i].im;
            }
        }
        f
    }

    /// Largest mismatch (NaN first) and the name of its bus.
    fn worst(&self, f: &[f64]) -> (f64, String) {
        let (mut r, mut m) = (0, 0.0_f64);
        for (k, x) in f.iter().enumerate() {
            if x.is_nan() || x.abs() > m {
                r = k;
                m = x.abs();
            }
        }
        let bus = if r < self.ang_idx.len() {
            self.ang_idx.get(r)
        } else {
            self.mag_idx.get(r - self.ang_idx.len())
        };
        let name = bus
            .map(|&i| self.nodes[self.active[i]].name.clone())
            .unwrap_or_default();
        (m, name)
    }
}

/// Active nodes from which a load flow without a given start starts from the DC load
/// flow's angles ([`dc_angles`]).
pub const DC_START_MIN_NODES: usize = 1000;

/// The angles of the DC load flow over the active nodes, the start from which a large
/// system's Newton iteration converges: each branch carries `b (theta_from - theta_to -
/// phi)` with `b = 1 / (x |t|)` (its series reactance and tap ratio, phase shift `phi`
/// = arg `t`, as MATPOWER's DC model), the buses inject what they are specified to less
/// their shunts' conductance (constant-impedance loads at 1 p.u.), the slack sits at
/// `slack_angle`. `None` when its matrix is singular.
fn dc_angles(net: &Network, p: &Problem<'_>, slack_angle: f64) -> Option<Vec<f64>> {
    let na = p.active.len();
    let mut local = vec![usize::MAX; p.nodes.len()];
    for (r, &k) in p.active.iter().enumerate() {
        local[k] = r;
    }
    // Unknown of each active node's angle (the slack has none).
    let mut unknown = vec![usize::MAX; na];
    for (u, &i) in p.ang_idx.iter().enumerate() {
        unknown[i] = u;
    }
    let n = p.ang_idx.len();
    let mut rhs: Vec<f64> = p
        .ang_idx
        .iter()
        .map(|&i| match p.spec[i] {
            BusSpec::Pv { p, .. } | BusSpec::Pq { p, .. } => p,
            BusSpec::Slack { .. } => 0.0,
        })
        .collect();
    // Shunt admittances (constant-impedance loads among them) draw their conductance at
    // about 1 p.u.
    for (k, y) in net.shunts().iter().enumerate() {
        if local[k] != usize::MAX && unknown[local[k]] != usize::MAX {
            rhs[unknown[local[k]]] -= y.re;
        }
    }
    let mut terms: Vec<(usize, usize, f64)> = (0..n).map(|u| (u, u, 0.0)).collect();
    for br in net.branches() {
        let (f, t) = (local[br.from], local[br.to]);
        if f == usize::MAX || t == usize::MAX || f == t || br.y_series.norm() == 0.0 {
            continue;
        }
        let z = 1.0 / br.y_series;
        let x = if z.im != 0.0 { z.im } else { z.norm() };
        let b = 1.0 / (x * br.tap.norm());
        let phi = br.tap.arg();
        for (a, c, sign) in [(f, t, 1.0), (t, f, -1.0)] {
            let ua = unknown[a];
            if ua == usize::MAX {
                continue;
            }
            terms.push((ua, ua, b));
            if unknown[c] != usize::MAX {
                terms.push((ua, unknown[c], -b));
            }
            rhs[ua] += sign * b * phi;
        }
    }
    let mut entries: Vec<(usize, usize)> = terms.iter().map(|&(r, c, _)| (r, c)).collect();
    entries.sort_unstable();
    entries.dedup();
    let pattern = dfl_numerics::sparse::SparsePattern::from_entries(n, &entries)?;
    let mut values = vec![0.0; pattern.nnz()];
    for &(r, c, v) in &terms {
        values[pattern.position(r, c)?] += v;
    }
    let mut lu = dfl_numerics::sparse_lu::SparseLu::new(&pattern).ok()?;
    lu.factor(&values).ok()?;
    lu.solve_in_place(&mut rhs);
    if rhs.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let mut va = vec![slack_angle; na];
    for (u, &i) in p.ang_idx.iter().enumerate() {
        va[i] = slack_angle + rhs[u];
    }
    Some(va)
}

/// One Jacobian entry of [`newton_sparse`]: `d(P or Q of bus i)/d(angle or magnitude of
/// the bus in row i's admittance entry e)`, accumulated at `pos` of the values.
struct JacSlot {
    i: usize,
    /// Index into the admittance rows' entries (`row_ptr` order).
    e: usize,
    is_p: bool,
    is_angle: bool,
    pos: usize,
}

/// The Jacobian of [`newton_sparse`]: the slot of each term, the values on its pattern
/// and their factors.
struct SparseJacobian {
    slots: Vec<JacSlot>,
    values: Vec<f64>,
    lu: RefactorLu<f64>,
}

/// The Newton iteration of [`solve`] with the Jacobian on the sparsity pattern of the
/// bus admittance (each bus's `P`, `Q` depend on its neighbours' angles and magnitudes
/// only) and [`RefactorLu`]: the pattern's shared ordering ([`Ordering::shared`]), made
/// at the first step (none when the start meets the tolerance), pivoting at the first
/// factorization and refactoring on its pivot sequence at the later ones (pivoting again
/// when a kept pivot fails its check). The same equations, unknowns, start and
/// convergence test as the dense iteration, so both converge to the same solution.
fn newton_sparse(
    net: &Network,
    p: &Problem<'_>,
    mut vm: Vec<f64>,
    mut va: Vec<f64>,
    opts: &Options,
) -> Result<Solution, LoadFlowError> {
    let nodes = p.nodes;
    let na = p.active.len();
    // Admittance rows over the active nodes (CSR, columns sorted, duplicates summed).
    let mut local = vec![usize::MAX; nodes.len()];
    for (r, &k) in p.active.iter().enumerate() {
        local[k] = r;
    }
    let mut terms: Vec<(usize, usize, Complex64)> = net
        .ybus_entries()
        .into_iter()
        .filter(|&(r, c, _)| local[r] != usize::MAX && local[c] != usize::MAX)
        .map(|(r, c, v)| (local[r], local[c], v))
        .collect();
    terms.sort_by_key(|&(r, c, _)| (r, c));
    let mut row_ptr = vec![0usize; na + 1];
    let mut col: Vec<usize> = Vec::with_capacity(terms.len());
    let mut val: Vec<Complex64> = Vec::with_capacity(terms.len());
    let mut last = None;
    for &(r, c, v) in &terms {
        if last == Some((r, c)) {
            *val.last_mut().expect("a previous term") += v;
        } else {
            col.push(c);
            val.push(v);
            row_ptr[r + 1] = col.len();
            last = Some((r, c));
        }
    }
    for r in 0..na {
        row_ptr[r + 1] = row_ptr[r + 1].max(row_ptr[r]);
    }
    drop(terms);

    // Equation / unknown index of each active bus's angle and magnitude.
    let nang = p.ang_idx.len();
    let nu = nang + p.mag_idx.len();
    let mut ang_of = vec![usize::MAX; na];
    let mut mag_of = vec![usize::MAX; na];
    for (r, &i) in p.ang_idx.iter().enumerate() {
        ang_of[i] = r;
    }
    for (r, &i) in p.mag_idx.iter().enumerate() {
        mag_of[i] = nang + r;
    }
    // The Jacobian's pattern, the slot of each of its terms and the factors, made at the
    // first Newton step (a start that already meets the tolerance does no symbolic
    // work): one pattern, ordering and pivot sequence for every step.
    let structure = || {
        let mut entries = Vec::new();
        let mut slot_keys = Vec::new();
        for i in 0..na {
            for (e, &k) in col.iter().enumerate().take(row_ptr[i + 1]).skip(row_ptr[i]) {
                for (row, is_p) in [(ang_of[i], true), (mag_of[i], false)] {
                    if row == usize::MAX {
                        continue;
                    }
                    for (c, is_angle) in [(ang_of[k], true), (mag_of[k], false)] {
                        if c == usize::MAX {
                            continue;
                        }
                        entries.push((row, c));
                        slot_keys.push((i, e, is_p, is_angle, row, c));
                    }
                }
            }
        }
        let pattern = dfl_numerics::SparsePattern::from_entries(nu, &entries)
            .expect("load-flow Jacobian entries are in range");
        drop(entries);
        let slots: Vec<JacSlot> = slot_keys
            .into_iter()
            .map(|(i, e, is_p, is_angle, row, c)| JacSlot {
                i,
                e,
                is_p,
                is_angle,
                pos: pattern
                    .position(row, c)
                    .expect("the entry is in the pattern"),
            })
            .collect();
        (pattern, slots)
    };
    let mut jacobian: Option<SparseJacobian> = None;

    let zero = Complex64::new(0.0, 0.0);
    // The smallest mismatch the arithmetic can resolve: a bus's power is a sum over its
    // admittance row, exact to about `16 eps sum_k |Y_ik|` (1e-9 p.u. beside a 1e-5 p.u.
    // branch, as ACTIVSg10k has; below the tolerance for ordinary rows).
    let floor = (0..na)
        .map(|i| {
            (row_ptr[i]..row_ptr[i + 1])
                .map(|e| val[e].norm())
                .sum::<f64>()
        })
        .fold(0.0_f64, f64::max)
        * 16.0
        * f64::EPSILON;
    let mut v = vec![zero; na];
    let mut cur = vec![zero; na];
    let mut s = vec![zero; na];
    let mut iterations = 0;
    loop {
        for i in 0..na {
            v[i] = Complex64::from_polar(vm[i], va[i]);
        }
        for i in 0..na {
            cur[i] = (row_ptr[i]..row_ptr[i + 1])
                .map(|e| val[e] * v[col[e]])
                .sum();
            s[i] = v[i] * cur[i].conj();
        }
        let mut f = p.mismatch(&s);
        let (m, bus) = p.worst(&f);
        if m < opts.tolerance.max(floor) {
            let mut voltages = vec![zero; nodes.len()];
            let mut injections = voltages.clone();
            for (r, &k) in p.active.iter().enumerate() {
                voltages[k] = v[r];
                injections[k] = s[r];
            }
            return Ok(Solution {
                voltages,
                injections,
                iterations,
                max_mismatch: m,
            });
        }
        if iterations >= opts.max_iterations || !m.is_finite() {
            return Err(LoadFlowError::NotConverged {
                iterations,
                mismatch: m,
                bus,
            });
        }
        // The dense iteration's dS/dVa and dS/dVm, entry by entry.
        let singular = || LoadFlowError::SingularJacobian {
            iteration: iterations,
            mismatch: m,
        };
        let SparseJacobian { slots, values, lu } = match &mut jacobian {
            Some(jac) => jac,
            None => {
                let (pattern, slots) = structure();
                let ordering = Ordering::shared(&pattern).map_err(|_| singular())?;
                jacobian.insert(SparseJacobian {
                    slots,
                    values: vec![0.0; pattern.nnz()],
                    lu: RefactorLu::new(ordering),
                })
            }
        };
        let j = Complex64::new(0.0, 1.0);
        values.fill(0.0);
        for sl in slots.iter() {
            let (i, k) = (sl.i, col[sl.e]);
            let y = val[sl.e];
            let z = if sl.is_angle {
                let d = if i == k { cur[i] } else { zero };
                j * v[i] * (d - y * v[k]).conj()
            } else {
                let uk = v[k] / vm[k];
                let mut t = v[i] * (y * uk).conj();
                if i == k {
                    t += cur[i].conj() * uk;
                }
                t
            };
            values[sl.pos] += if sl.is_p { z.re } else { z.im };
        }
        if lu.factor(values).is_err() {
            return Err(singular());
        }
        lu.solve_in_place(&mut f);
        if !f.iter().all(|x| x.is_finite()) {
            return Err(singular());
        }
        for (r, &i) in p.ang_idx.iter().enumerate() {
            va[i] += f[r];
        }
        for (r, &i) in p.mag_idx.iter().enumerate() {
            vm[i] += f[nang + r];
        }
        iterations += 1;
    }
}

/// Terminal quantities of one machine from a load flow (network frame).
#[derive(Debug, Clone, PartialEq)]
pub struct MachineTerminal {
    /// Machine name.
    pub name: String,
    /// Node index of its terminal bus.
    pub node: usize,
    /// Terminal voltage phasor `V_t`.
    pub v: Complex64,
    /// Power delivered at the terminal, `P + jQ = V_t conj(I_t)` (zero for a tripped
    /// machine).
    pub s: Complex64,
    /// Terminal current out of the machine, `I_t = conj(S / V_t)`.
    pub i: Complex64,
}

/// Solved voltage of one case bus.
#[derive(Debug, Clone, PartialEq)]
pub struct BusVoltage {
    /// Bus name.
    pub name: String,
    /// `|V|`, p.u.
    pub v_pu: f64,
    /// Angle, degrees, in the frame of the slack's given angle.
    pub angle_deg: f64,
}

/// A load flow of a case at an operating point in one stage.
#[derive(Debug, Clone)]
pub struct CaseLoadFlow {
    /// The network it was solved on.
    pub network: Network,
    /// The solution.
    pub solution: Solution,
    /// Per machine, case order.
    pub machines: Vec<MachineTerminal>,
    /// Complex power injected into the network at the bus holding the slack (the
    /// infinite bus, the slack machine's terminal bus, or the bus the slack moved to:
    /// [`CaseLoadFlow::slack_moved`]).
    pub slack_power: Complex64,
    /// The machines that ended on a reactive limit (their bus then holds `Q`, not
    /// `|V|`), case order; empty without limits or with [`Options::q_limits`] off.
    pub q_limited: Vec<QLimited>,
    /// Where the slack went when the slack machine's bus ended on a reactive limit (the
    /// slack machine then among [`CaseLoadFlow::q_limited`]); `None` when it stayed.
    pub slack_moved: Option<SlackMoved>,
}

/// The bus and machine that took the slack from the slack machine's bus when it ended
/// on a reactive limit ([`q_limits`]): the bus's `P` floats, the machine takes the
/// bus's active power less the set points of the other machines there.
#[derive(Debug, Clone, PartialEq)]
pub struct SlackMoved {
    /// The bus holding the slack.
    pub bus: String,
    /// Its first machine in service (case order).
    pub machine: String,
    /// Its node index.
    pub node: usize,
    /// The machine's index in the case.
    pub machine_index: usize,
}

/// A machine on a reactive limit after the load flow.
#[derive(Debug, Clone, PartialEq)]
pub struct QLimited {
    /// Machine name.
    pub machine: String,
    /// Its bus.
    pub bus: String,
    /// The limit.
    pub limit: q_limits::Limit,
    /// Its reactive power there, MVAr.
    pub q_mvar: f64,
    /// The voltage its bus reached, p.u., and the set point it could not hold.
    pub v_pu: f64,
    /// The set point, p.u.
    pub v_set_pu: f64,
}

impl CaseLoadFlow {
    /// Voltage of every case bus (fault nodes left out), case order.
    pub fn bus_voltages(&self) -> Vec<BusVoltage> {
        self.network
            .nodes()
            .iter()
            .zip(&self.solution.voltages)
            .filter(|(n, _)| n.bus.is_some())
            .map(|(n, v)| BusVoltage {
                name: n.name.clone(),
                v_pu: v.norm(),
                angle_deg: v.arg().to_degrees(),
            })
            .collect()
    }
}

/// Solves the load flow of `case` at operating point `op` in configuration `stage`.
///
/// Slack: the infinite bus, or the slack machine's terminal bus (`|V| = v_t_pu`, the
/// case's `slack.angle_deg`). Every other bus with connected machines is PV
/// (`P` = the sum of their `p_m_pu` less the bus's constant-power load, `|V| = v_t_pu`);
/// every other bus is PQ with its constant-power loads (`model = "power"`) as
/// specification. Constant-impedance loads, bus shunts, line charging and transformer
/// taps are in the admittance matrix. With [`Options::q_limits`] the PV buses and the
/// slack machine's bus are held to their machines' reactive limits ([`q_limits`]); the
/// slack may then move to another machine's bus ([`CaseLoadFlow::slack_moved`]).
///
/// Per machine, `S` is the bus's injection plus its constant-power load: a machine
/// alone on its bus takes all of it; machines sharing a bus take `P = p_m_pu` (the
/// slack machine, and the machine the slack moved to: the rest of the bus's `P`) and
/// shares of `Q` in proportion to their MVA bases (`mva_base`, the system base when
/// absent).
pub fn solve_case(
    case: &Case,
    op: &OperatingPoint,
    stage: &Stage,
    opts: &Options,
) -> Result<CaseLoadFlow, LoadFlowError> {
    solve_case_from(case, op, stage, opts, None)
}

/// [`solve_case`] started from `warm`, a load flow of the same case and operating point
/// (another stage, or the case before its loads became admittances): its bus voltages
/// and the reactive limits its machines ended on. A large system's equilibria after the
/// first then take a round or two, not a solve from the flat start (a system below
/// [`DC_START_MIN_NODES`] nodes ignores `warm`: its results stay those of the flat
/// start, to the bit).
pub fn solve_case_from(
    case: &Case,
    op: &OperatingPoint,
    stage: &Stage,
    opts: &Options,
    warm: Option<&CaseLoadFlow>,
) -> Result<CaseLoadFlow, LoadFlowError> {
    let network = Network::new(case, stage)?;
    let n_nodes = network.nodes().len();
    let mut load_s = vec![Complex64::new(0.0, 0.0); n_nodes];
    for l in case.loads.iter().filter(|l| l.model == LoadModel::Power) {
        if let Some(k) = network.node_index(&l.bus) {
            load_s[k] += Complex64::new(l.p_pu, l.q_pu);
        }
    }
    let mut specs: Vec<BusSpec> = load_s
        .iter()
        .map(|s| BusSpec::Pq { p: -s.re, q: -s.im })
        .collect();
    if let (Some(k), Some((v, angle))) = (network.infinite_node(), network.infinite_spec()) {
        specs[k] = BusSpec::Slack { v, angle };
    }
    let slack_machine = case
        .slack
        .as_ref()
        .map(|s| {
            case.machine_index(&s.machine)
                .map(|k| (k, s.angle_deg.to_radians()))
                .ok_or_else(|| LoadFlowError::BadSpec {
                    bus: String::new(),
                    message: format!("slack machine `{}` is not in the case", s.machine),
                })
        })
        .transpose()?;
    let in_service = network.machine_in_service().to_vec();
    let mut setpoints = Vec::with_capacity(case.machines.len());
    for (k, (m, &node)) in case
        .machines
        .iter()
        .zip(network.machine_nodes())
        .enumerate()
    {
        let sp = op.setpoint(&m.name).ok_or_else(|| LoadFlowError::BadSpec {
            bus: network.nodes()[node].name.clone(),
            message: format!(
                "operating point `{}` has no set point for machine `{}`",
                op.name, m.name
            ),
        })?;
        setpoints.push(sp);
        if !in_service[k] {
            if slack_machine.is_some_and(|(s, _)| s == k) {
                return Err(LoadFlowError::BadSpec {
                    bus: network.nodes()[node].name.clone(),
                    message: format!("the slack machine `{}` is tripped", m.name),
                });
            }
            continue;
        }
        if network.nodes()[node].grounded {
            return Err(LoadFlowError::BadSpec {
                bus: network.nodes()[node].name.clone(),
                message: format!("terminal of machine `{}` is grounded", m.name),
            });
        }
        let is_slack = slack_machine.is_some_and(|(s, _)| s == k);
        specs[node] = match (specs[node], is_slack) {
            (_, true) => BusSpec::Slack {
                v: sp.v_t_pu,
                angle: slack_machine.map_or(0.0, |(_, a)| a),
            },
            (s @ BusSpec::Slack { .. }, false) => s,
            (BusSpec::Pv { p, v }, false) => BusSpec::Pv {
                p: p + sp.p_m_pu,
                v,
            },
            (BusSpec::Pq { p, .. }, false) => BusSpec::Pv {
                p: if p == 0.0 { sp.p_m_pu } else { p + sp.p_m_pu },
                v: sp.v_t_pu,
            },
        };
    }
    // Reactive limits of the PV buses and of the slack machine's bus: their machines'
    // limits summed (unlimited where one has none), less the bus's constant-power load.
    let sys = case.base_mva;
    let slack_node = slack_machine.map(|(k, _)| network.machine_nodes()[k]);
    let mut bus_limits: Vec<q_limits::BusLimits> = Vec::new();
    if opts.q_limits {
        for (node, spec) in specs.iter().enumerate() {
            let limited = match spec {
                BusSpec::Pv { .. } => true,
                BusSpec::Slack { .. } => {
                    slack_node == Some(node) && network.infinite_node() != Some(node)
                }
                BusSpec::Pq { .. } => false,
            };
            if !limited {
                continue;
            }
            let on_bus: Vec<&crate::case::Machine> = case
                .machines
                .iter()
                .enumerate()
                .filter(|&(k, _)| in_service[k] && network.machine_nodes()[k] == node)
                .map(|(_, m)| m)
                .collect();
            let sum = |f: fn(&crate::case::Machine) -> Option<f64>, none: f64| {
                on_bus
                    .iter()
                    .map(|m| f(m).map_or(none, |q| q / sys))
                    .sum::<f64>()
            };
            let q_max = sum(|m| m.q_max_mvar, f64::INFINITY);
            let q_min = sum(|m| m.q_min_mvar, f64::NEG_INFINITY);
            if q_max.is_finite() || q_min.is_finite() {
                bus_limits.push(q_limits::BusLimits {
                    node,
                    q_min: q_min - load_s[node].im,
                    q_max: q_max - load_s[node].im,
                    p_on_limit: None,
                });
            }
        }
    }
    let v_set: Vec<f64> = bus_limits
        .iter()
        .map(|b| match specs[b.node] {
            BusSpec::Pv { v, .. } | BusSpec::Slack { v, .. } => v,
            BusSpec::Pq { .. } => f64::NAN,
        })
        .collect();
    // Only a large system takes the warm start (where a flat or DC start costs rounds of
    // Newton steps); a smaller one solves from its flat start, the same to the bit.
    let warm = warm.filter(|_| network.nodes().len() >= DC_START_MIN_NODES);
    let (start, initial) = match warm {
        None => (None, None),
        Some(w) => {
            let nodes = network.nodes();
            let mut v = vec![Complex64::new(0.0, 0.0); nodes.len()];
            for (k, n) in w.network.nodes().iter().enumerate() {
                if let Some(j) = network.node_index(&n.name)
                    && !nodes[j].grounded
                {
                    v[j] = w.solution.voltages[k];
                }
            }
            let limited: std::collections::HashMap<&str, q_limits::Limit> = w
                .q_limited
                .iter()
                .map(|q| (q.bus.as_str(), q.limit))
                .collect();
            let initial = bus_limits
                .iter()
                .map(|b| limited.get(nodes[b.node].name.as_str()).copied())
                .collect();
            // The slack bus on a limit holds the active power its machines delivered
            // there.
            for b in bus_limits.iter_mut().filter(|b| slack_node == Some(b.node)) {
                let p: f64 = network
                    .machine_nodes()
                    .iter()
                    .zip(&w.machines)
                    .enumerate()
                    .filter(|&(k, (&n, _))| n == b.node && in_service[k])
                    .map(|(_, (_, t))| t.s.re)
                    .sum();
                b.p_on_limit = Some(p - load_s[b.node].re);
            }
            (Some(v), Some(initial))
        }
    };
    let q_limits::Limited {
        solution,
        ended,
        slack_moved_to,
    } = q_limits::solve_limited_from(&network, &specs, &bus_limits, opts, start, initial)?;
    // The machine taking the moved slack: the first in service on its bus.
    let slack_moved = slack_moved_to.and_then(|node| {
        let k = (0..case.machines.len())
            .find(|&k| in_service[k] && network.machine_nodes()[k] == node)?;
        Some(SlackMoved {
            bus: network.nodes()[node].name.clone(),
            machine: case.machines[k].name.clone(),
            node,
            machine_index: k,
        })
    });
    let mut limit_of: Vec<Option<q_limits::Limit>> = vec![None; n_nodes];
    for (b, l) in bus_limits.iter().zip(&ended) {
        limit_of[b.node] = *l;
    }

    let base = |m: &crate::case::Machine| m.mva_base.unwrap_or(case.base_mva);
    let machines: Vec<MachineTerminal> = case
        .machines
        .iter()
        .zip(network.machine_nodes())
        .enumerate()
        .map(|(k, (m, &node))| {
            let v = solution.voltages[node];
            if !in_service[k] {
                let z = Complex64::new(0.0, 0.0);
                return MachineTerminal {
                    name: m.name.clone(),
                    node,
                    v,
                    s: z,
                    i: z,
                };
            }
            let mut total = solution.injections[node];
            if load_s[node] != Complex64::new(0.0, 0.0) {
                total += load_s[node];
            }
            let peers: Vec<usize> = (0..case.machines.len())
                .filter(|&j| j != k && in_service[j] && network.machine_nodes()[j] == node)
                .collect();
            let s = if peers.is_empty() {
                total
            } else {
                let is_slack = |j: usize| {
                    slack_machine.is_some_and(|(s, _)| s == j)
                        || slack_moved.as_ref().is_some_and(|m| m.machine_index == j)
                };
                let p = if is_slack(k) {
                    total.re - peers.iter().map(|&j| setpoints[j].p_m_pu).sum::<f64>()
                } else {
                    setpoints[k].p_m_pu
                };
                let q = match limit_of[node] {
                    // On the bus's limit, each machine is on its own.
                    Some(q_limits::Limit::Max) => m.q_max_mvar.unwrap_or(f64::NAN) / sys,
                    Some(q_limits::Limit::Min) => m.q_min_mvar.unwrap_or(f64::NAN) / sys,
                    None => share_q(
                        total.im,
                        (base(m), setpoints[k].q_pu),
                        peers
                            .iter()
                            .map(|&j| (base(&case.machines[j]), setpoints[j].q_pu)),
                    ),
                };
                Complex64::new(p, q)
            };
            MachineTerminal {
                name: m.name.clone(),
                node,
                v,
                s,
                i: (s / v).conj(),
            }
        })
        .collect();
    let slack_holder = network
        .infinite_node()
        .or(slack_moved.as_ref().map(|m| m.node))
        .or(slack_node);
    let slack_power = slack_holder.map_or(Complex64::new(0.0, 0.0), |k| solution.injections[k]);
    let mut q_limited = Vec::new();
    for (b, (l, &v_set_pu)) in bus_limits.iter().zip(ended.iter().zip(&v_set)) {
        let Some(limit) = *l else { continue };
        for (k, t) in machines.iter().enumerate() {
            if t.node == b.node && in_service[k] {
                q_limited.push((
                    k,
                    QLimited {
                        machine: t.name.clone(),
                        bus: case.machines[k].bus.clone(),
                        limit,
                        q_mvar: t.s.im * sys,
                        v_pu: t.v.norm(),
                        v_set_pu,
                    },
                ));
            }
        }
    }
    q_limited.sort_by_key(|(k, _)| *k);
    Ok(CaseLoadFlow {
        network,
        solution,
        machines,
        slack_power,
        q_limited: q_limited.into_iter().map(|(_, q)| q).collect(),
        slack_moved,
    })
}

/// The reactive power `q_total` of a bus shared among its machines, `(MVA base, the
/// file's Q)` of this one first: each takes its file's `Q` and a share of the rest in
/// proportion to its MVA base when every machine on the bus has a file `Q`; by MVA base
/// alone otherwise.
fn share_q(
    q_total: f64,
    this: (f64, Option<f64>),
    peers: impl Iterator<Item = (f64, Option<f64>)> + Clone,
) -> f64 {
    let w_all: f64 = this.0 + peers.clone().map(|p| p.0).sum::<f64>();
    let given: Option<f64> = std::iter::once(this)
        .chain(peers)
        .map(|p| p.1)
        .sum::<Option<f64>>();
    match (this.1, given) {
        (Some(q), Some(q_file)) => q + (q_total - q_file) * this.0 / w_all,
        _ => q_total * this.0 / w_all,
    }
}

/// Whether [`transient_case`] changes `case`: it has a slack machine, a `power` load
/// or a machine with its own `mva_base`.
pub fn needs_transient_conversion(case: &Case) -> bool {
    case.slack.is_some()
        || case.loads.iter().any(|l| l.model == LoadModel::Power)
        || case.machines.iter().any(|m| m.mva_base.is_some())
}

/// The case the transient simulation runs on, after the intact load flow at
/// operating point `op_name`: machine data on the system base, every `power` load
/// replaced by the constant-impedance load that draws the same power at its solved
/// voltage (`p + jq` at 1 p.u. becomes `(p + jq)/|V_0|²`), and the `p_m_pu` at that
/// operating point of the slack machine and of the machine the slack moved to
/// ([`CaseLoadFlow::slack_moved`]) set to their solved active power; a slack that
/// moved is the transient case's slack machine (at its bus's solved angle), the slack
/// machine a PV machine there, so that the transient case's own load flows need not
/// move it again (its solution is the same). A case with neither (the seed's study)
/// comes back equal.
pub fn transient_case(case: &Case, op_name: &str) -> Result<Case, LoadFlowError> {
    transient_case_with(case, op_name, &Options::default())
}

/// [`transient_case`] with load-flow options `opts`.
pub fn transient_case_with(
    case: &Case,
    op_name: &str,
    opts: &Options,
) -> Result<Case, LoadFlowError> {
    transient_case_and_flow(case, op_name, opts).map(|(c, _)| c)
}

/// [`transient_case_with`] and the load flow it was made from (`None` where the case
/// needs no conversion), the warm start of the transient case's own load flows
/// ([`solve_case_from`]).
pub fn transient_case_and_flow(
    case: &Case,
    op_name: &str,
    opts: &Options,
) -> Result<(Case, Option<CaseLoadFlow>), LoadFlowError> {
    if !needs_transient_conversion(case) {
        return Ok((case.clone(), None));
    }
    let mut out = case.on_system_base();
    let op = out.operating_point(op_name)?.clone();
    let lf = solve_case(&out, &op, &Stage::Intact, opts)?;
    for l in out.loads.iter_mut().filter(|l| l.model == LoadModel::Power) {
        let k = lf
            .network
            .node_index(&l.bus)
            .ok_or_else(|| LoadFlowError::BadSpec {
                bus: l.bus.clone(),
                message: "no such bus".into(),
            })?;
        let v2 = lf.solution.voltages[k].norm_sqr();
        l.p_pu /= v2;
        l.q_pu /= v2;
        l.model = LoadModel::Impedance;
    }
    // The machines whose P the load flow solved: the slack machine and the one the
    // slack moved to (the slack machine then holds the P it reached its limit with).
    let solved_p = out
        .slack
        .as_ref()
        .and_then(|s| out.machine_index(&s.machine))
        .into_iter()
        .chain(lf.slack_moved.as_ref().map(|m| m.machine_index));
    for k in solved_p.collect::<Vec<_>>() {
        let p = lf.machines[k].s.re;
        let name = out.machines[k].name.clone();
        if let Some(o) = out.operating_points.iter_mut().find(|o| o.name == op_name)
            && let Some(sp) = o.machines.iter_mut().find(|m| m.machine == name)
        {
            sp.p_m_pu = p;
        }
    }
    // The slack moved: the transient case has it where it went, at the bus's solved
    // angle (the frame stays the given slack's), and the slack machine is a PV machine
    // at its solved P, which its reactive limit holds as the load flow left it.
    if let (Some(m), Some(s)) = (&lf.slack_moved, out.slack.as_mut()) {
        s.machine = m.machine.clone();
        s.angle_deg = lf.solution.voltages[m.node].arg().to_degrees();
    }
    Ok((out, Some(lf)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A machine on T behind `x_t = 0.1` to H, line `x = 0.4` to INF (1∠0).
    pub(crate) fn two_bus() -> Case {
        Case::from_toml_str(
            r#"
name = "two-bus"
omega_0_rad_s = 314.159
buses = [ { name = "T", kind = "terminal" }, { name = "H", kind = "ht" }, { name = "INF", kind = "infinite" } ]
transformers = [ { name = "TR", from = "T", to = "H", x_pu = 0.1 } ]
lines = [ { name = "L", from = "H", to = "INF", x_pu = 0.4 } ]
infinite_bus = { bus = "INF", v_pu = 1.0 }

[[machines]]
name = "G"
bus = "T"
model = "one-axis"
x_d_pu = 1.8
x_d_prime_pu = 0.3
t_do_prime_s = 8.0
h_s = 4.0
d_pu = 1.0

[[operating_points]]
name = "A"
machines = [ { machine = "G", p_m_pu = 0.8, v_t_pu = 1.05 } ]
"#,
        )
        .unwrap()
    }

    fn independent_mismatch(net: &Network, sol: &Solution, specs: &[BusSpec]) -> f64 {
        let y = net.ybus();
        let mut worst = 0.0_f64;
        for (i, n) in net.nodes().iter().enumerate() {
            if n.grounded {
                continue;
            }
            let cur: Complex64 = (0..y.ncols()).map(|k| y[(i, k)] * sol.voltages[k]).sum();
            let s = sol.voltages[i] * cur.conj();
            match specs[i] {
                BusSpec::Pv { p, v } => {
                    worst = worst
                        .max((s.re - p).abs())
                        .max((sol.voltages[i].norm() - v).abs())
                }
                BusSpec::Pq { p, q } => worst = worst.max((s.re - p).abs()).max((s.im - q).abs()),
                BusSpec::Slack { v, angle } => {
                    worst = worst.max((sol.voltages[i] - Complex64::from_polar(v, angle)).norm())
                }
            }
        }
        worst
    }

    /// Complex power absorbed by branches and shunts, computed branch by branch.
    fn branch_losses(case: &Case, net: &Network, v: &[Complex64]) -> Complex64 {
        let _ = case;
        let mut total = Complex64::new(0.0, 0.0);
        for b in net.branches() {
            let dv = v[b.from] - v[b.to];
            let i = b.y_series * dv;
            total += dv * i.conj();
            total += v[b.from] * (b.y_from * v[b.from]).conj();
            total += v[b.to] * (b.y_to * v[b.to]).conj();
        }
        for l in &case.loads {
            let k = net.node_index(&l.bus).unwrap();
            total += Complex64::new(l.p_pu, l.q_pu) * v[k].norm_sqr();
        }
        total
    }

    #[test]
    fn study_case_both_operating_points() {
        let case = Case::default_study();
        for op_name in ["I", "II"] {
            let op = case.operating_point(op_name).unwrap();
            let lf = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
            let mut specs = vec![BusSpec::Pq { p: 0.0, q: 0.0 }; lf.network.nodes().len()];
            specs[lf.network.infinite_node().unwrap()] = BusSpec::Slack { v: 1.0, angle: 0.0 };
            for m in &lf.machines {
                let sp = op.setpoint(&m.name).unwrap();
                specs[m.node] = BusSpec::Pv {
                    p: sp.p_m_pu,
                    v: sp.v_t_pu,
                };
                assert_relative_eq!(m.s.re, sp.p_m_pu, epsilon = 1e-10);
                assert_relative_eq!(m.v.norm(), sp.v_t_pu, epsilon = 1e-12);
            }
            let mm = independent_mismatch(&lf.network, &lf.solution, &specs);
            assert!(mm < 1e-10, "op {op_name}: mismatch {mm}");
            // Power balance: injections = branch absorption; lossless: sum P = 0.
            let total: Complex64 = lf.solution.injections.iter().sum();
            let losses = branch_losses(&case, &lf.network, &lf.solution.voltages);
            assert_relative_eq!((total - losses).norm(), 0.0, epsilon = 1e-10);
            assert!(total.re.abs() < 1e-10);
            let p_gen: f64 = lf.machines.iter().map(|m| m.s.re).sum();
            assert_relative_eq!(lf.slack_power.re, -p_gen, epsilon = 1e-10);
            println!(
                "op {op_name}: {} iterations, mismatch {:e}, slack S = {:.6}",
                lf.solution.iterations, lf.solution.max_mismatch, lf.slack_power
            );
            for m in &lf.machines {
                println!(
                    "  {}: V_t = {:.6} ∠ {:.4}°, P = {:.6}, Q = {:.6}",
                    m.name,
                    m.v.norm(),
                    m.v.arg().to_degrees(),
                    m.s.re,
                    m.s.im
                );
            }
        }
    }

    #[test]
    fn lossy_case_with_loads_balances() {
        let mut case = Case::default_study();
        case.lines[1].r_pu = 0.04;
        case.lines[2].r_pu = 0.03;
        case.lines[0].b_shunt_pu = 0.2;
        case.transformers[0].r_pu = 0.005;
        case.loads.push(crate::case::Load {
            name: Some("L".into()),
            bus: "H2".into(),
            p_pu: 0.5,
            q_pu: 0.2,
            model: Default::default(),
        });
        let op = case.operating_point("I").unwrap();
        let lf = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
        let total: Complex64 = lf.solution.injections.iter().sum();
        let losses = branch_losses(&case, &lf.network, &lf.solution.voltages);
        assert_relative_eq!((total - losses).norm(), 0.0, epsilon = 1e-10);
        assert!(total.re > 0.0);
        assert!(lf.solution.max_mismatch < 1e-12);
    }

    #[test]
    fn two_bus_analytic() {
        let case = two_bus();
        let op = case.operating_point("A").unwrap();
        let lf = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
        let (p, vt, x): (f64, f64, f64) = (0.8, 1.05, 0.5);
        let theta = (p * x / vt).asin();
        let q = (vt * vt - vt * theta.cos()) / x;
        let m = &lf.machines[0];
        assert_relative_eq!(m.v.arg(), theta, epsilon = 1e-13);
        assert_relative_eq!(m.s.re, p, epsilon = 1e-12);
        assert_relative_eq!(m.s.im, q, epsilon = 1e-12);
        // HT bus: on the straight line between T and INF (series reactances).
        let h = lf.solution.voltages[lf.network.node_index("H").unwrap()];
        let expect = m.v - Complex64::new(0.0, 0.1) * m.i;
        assert_relative_eq!((h - expect).norm(), 0.0, epsilon = 1e-12);
        assert!(lf.solution.iterations <= 8);
    }

    #[test]
    fn infeasible_transfer_reports_mismatch_and_iterations() {
        let mut case = two_bus();
        case.operating_points[0].machines[0].p_m_pu = 5.0; // above V V / x = 2.1
        let op = case.operating_point("A").unwrap();
        let e = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap_err();
        match &e {
            LoadFlowError::NotConverged {
                iterations,
                mismatch,
                ..
            } => assert!(*iterations > 0 && *mismatch > 1e-6, "{e}"),
            LoadFlowError::SingularJacobian { mismatch, .. } => assert!(*mismatch > 1e-6),
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("mismatch"), "{e}");
    }

    #[test]
    fn island_without_slack_is_an_error() {
        let mut case = Case::default_study();
        // Cut G2's area off from INF: remove H2-INF and open the whole corridor.
        case.lines.retain(|l| l.name != "H2-INF");
        case.lines[0].circuits = 1;
        let op = case.operating_point("I").unwrap();
        let stage = Stage::CircuitOpen(crate::network::CircuitRef {
            line: "H1-H2".into(),
            circuit: 1,
        });
        let e = solve_case(&case, op, &stage, &Options::default()).unwrap_err();
        assert!(
            matches!(&e, LoadFlowError::NoSlack { bus, .. } if bus == "T2" || bus == "H2"),
            "{e}"
        );
    }

    /// The sparse Newton steps converge to the dense ones' solution, in as many
    /// iterations, on the lossy study case with a load and on a synthetic 30-machine
    /// case (with a fault stage: a grounded fault node left out), and an infeasible
    /// transfer is reported as such.
    #[test]
    fn sparse_and_dense_newton_agree() {
        let mut study = Case::default_study();
        study.lines[1].r_pu = 0.04;
        study.lines[0].b_shunt_pu = 0.2;
        study.loads.push(crate::case::Load {
            name: None,
            bus: "H2".into(),
            p_pu: 0.5,
            q_pu: 0.2,
            model: LoadModel::Power,
        });
        let synth = crate::synthetic::synthetic_case(30, crate::synthetic::DEFAULT_SEED);
        let fault = synth.faults[0].clone();
        let stages = [Stage::Intact, fault.post_fault_stage()];
        let with = |linear| Options {
            linear,
            ..Default::default()
        };
        for (case, op) in [(&study, "I"), (&synth, "I")] {
            let op = case.operating_point(op).unwrap();
            for st in &stages[..if std::ptr::eq(case, &synth) { 2 } else { 1 }] {
                let d = solve_case(case, op, st, &with(LinearForm::Dense)).unwrap();
                let s = solve_case(case, op, st, &with(LinearForm::Sparse)).unwrap();
                assert_eq!(d.solution.iterations, s.solution.iterations);
                for (a, b) in d.solution.voltages.iter().zip(&s.solution.voltages) {
                    assert!((a - b).norm() < 1e-12, "{a} vs {b}");
                }
                assert!((d.slack_power - s.slack_power).norm() < 1e-10);
            }
        }
        let mut bad = two_bus();
        bad.operating_points[0].machines[0].p_m_pu = 5.0;
        let op = bad.operating_point("A").unwrap();
        let e = solve_case(&bad, op, &Stage::Intact, &with(LinearForm::Sparse)).unwrap_err();
        assert!(
            matches!(
                e,
                LoadFlowError::NotConverged { .. } | LoadFlowError::SingularJacobian { .. }
            ),
            "{e}"
        );
        assert!(LinearForm::Auto.is_sparse(SPARSE_MIN_NODES));
        assert!(!LinearForm::Auto.is_sparse(SPARSE_MIN_NODES - 1));
    }

    /// Two machines close together, B holding a high voltage with little reactive
    /// power to give, A a lower one: without limits A absorbs more than its `q_min`
    /// allows and B gives more than its `q_max`. Both switch to PQ; with B on its limit
    /// A's voltage falls below its set point, so A goes back to PV: only B ends on a
    /// limit, A holds its voltage inside its limits.
    #[test]
    fn q_limits_switch_to_pq_and_back() {
        let case = Case::from_toml_str(
            r#"
name = "q-limits"
omega_0_rad_s = 314.159
buses = [ { name = "B", kind = "terminal" }, { name = "A", kind = "terminal" }, { name = "INF", kind = "infinite" } ]
lines = [ { name = "INF-B", from = "INF", to = "B", x_pu = 0.2 }, { name = "B-A", from = "B", to = "A", x_pu = 0.05 } ]
infinite_bus = { bus = "INF", v_pu = 1.0 }

[[machines]]
name = "GB"
bus = "B"
model = "classical"
q_max_mvar = 50.0

[[machines]]
name = "GA"
bus = "A"
model = "classical"
q_min_mvar = -100.0

[[operating_points]]
name = "A"
machines = [ { machine = "GB", p_m_pu = 0.5, v_t_pu = 1.1 }, { machine = "GA", p_m_pu = 0.2, v_t_pu = 1.0 } ]
"#,
        )
        .unwrap();
        case.validate().unwrap();
        let op = case.operating_point("A").unwrap();
        let free = Options {
            q_limits: false,
            ..Options::default()
        };
        let lf = solve_case(&case, op, &Stage::Intact, &free).unwrap();
        assert!(
            lf.machines[0].s.im > 0.5 && lf.machines[1].s.im < -1.0,
            "{:?}",
            lf.machines
        );
        let lf = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
        assert_eq!(lf.q_limited.len(), 1, "{:?}", lf.q_limited);
        assert_eq!(lf.q_limited[0].machine, "GB");
        assert_relative_eq!(lf.machines[0].s.im, 0.5, epsilon = 1e-10);
        assert!(lf.machines[0].v.norm() < 1.1);
        assert_relative_eq!(lf.machines[1].v.norm(), 1.0, epsilon = 1e-12);
        assert!(lf.machines[1].s.im > -1.0, "{:?}", lf.machines[1]);
        assert!(lf.solution.max_mismatch < 1e-12);
    }

    /// The two machines of `q_limits_switch_to_pq_and_back` with the slack machine GA at
    /// A and a machine GC at C, where the infinite bus was, taking its power (lossless
    /// lines: the same flows). Without limits GB gives more than its `q_max` and the slack
    /// GA absorbs more than its `q_min` allows: both switch, the slack moves to C; with GB
    /// on its limit A's voltage falls below its set point, so A takes the slack back. The
    /// solution is the infinite-bus case's.
    #[test]
    fn the_slack_returns_when_its_voltage_recovers() {
        let text = |slack: &str| {
            format!(
                r#"
name = "q-limits"
omega_0_rad_s = 314.159
buses = [ {{ name = "B", kind = "terminal" }}, {{ name = "A", kind = "terminal" }}, {{ name = "C", kind = "terminal" }} ]
lines = [ {{ name = "C-B", from = "C", to = "B", x_pu = 0.2 }}, {{ name = "B-A", from = "B", to = "A", x_pu = 0.05 }} ]
{slack}

[[machines]]
name = "GB"
bus = "B"
model = "classical"
q_max_mvar = 50.0

[[machines]]
name = "GA"
bus = "A"
model = "classical"
q_min_mvar = -100.0

[[machines]]
name = "GC"
bus = "C"
model = "classical"

[[operating_points]]
name = "A"
machines = [ {{ machine = "GB", p_m_pu = 0.5, v_t_pu = 1.1 }}, {{ machine = "GA", p_m_pu = 0.2, v_t_pu = 1.0 }}, {{ machine = "GC", p_m_pu = -0.7, v_t_pu = 1.0 }} ]
"#
            )
        };
        let case =
            Case::from_toml_str(&text("slack = { machine = \"GA\", angle_deg = 5.0 }")).unwrap();
        case.validate().unwrap();
        let op = case.operating_point("A").unwrap();
        let free = Options {
            q_limits: false,
            ..Options::default()
        };
        let lf = solve_case(&case, op, &Stage::Intact, &free).unwrap();
        assert!(
            lf.machines[0].s.im > 0.5 && lf.machines[1].s.im < -1.0,
            "{:?}",
            lf.machines
        );
        let lf = solve_case(&case, op, &Stage::Intact, &Options::default()).unwrap();
        let names: Vec<&str> = lf.q_limited.iter().map(|q| q.machine.as_str()).collect();
        assert_eq!(names, ["GB"]);
        assert!(lf.slack_moved.is_none(), "{:?}", lf.slack_moved);
        let a = lf.machines[1].v;
        assert_relative_eq!(a.norm(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(a.arg(), 5.0_f64.to_radians(), epsilon = 1e-12);
        assert_relative_eq!(lf.machines[2].s.re, -0.7, epsilon = 1e-10);
        // The same system with a PV bus at A and the slack at C.
        let inf = Case::from_toml_str(
            &text("slack = { machine = \"GC\", angle_deg = 0.0 }").replace(
                "name = \"GA\"\nbus = \"A\"\nmodel = \"classical\"\nq_min_mvar = -100.0",
                "name = \"GA\"\nbus = \"A\"\nmodel = \"classical\"",
            ),
        )
        .unwrap();
        let other = solve_case(&inf, op, &Stage::Intact, &Options::default()).unwrap();
        assert_eq!(other.q_limited.len(), 1);
        let turn = Complex64::from_polar(1.0, a.arg() - other.machines[1].v.arg());
        for (x, y) in lf.solution.voltages.iter().zip(&other.solution.voltages) {
            assert!((x - y * turn).norm() < 1e-10, "{x} vs {}", y * turn);
        }
    }

    /// IEEE 39 with its slack machine G39 (bus 39) given a `q_min` above the reactive
    /// power it delivers: the slack bus becomes PQ at that limit holding the active power
    /// of the first round (the load flow without limits: no machine is limited there),
    /// the slack moves to the first machine bus in bus order (30), and the angles stay
    /// in the frame of bus 39 at its given angle. Checked against the same system solved
    /// directly with those specifications, dense and sparse.
    #[test]
    fn slack_on_a_reactive_limit_moves_the_slack_to_the_first_pv_bus() {
        let mut case = Case::from_toml_str(include_str!("../cases/ieee39/ieee39.toml")).unwrap();
        let op = case.operating_point("base").unwrap().clone();
        let free = Options {
            q_limits: false,
            ..Options::default()
        };
        let g39 = case.machine_index("G39").unwrap();
        let g30 = case.machine_index("G30").unwrap();
        let lf_free = solve_case(&case, &op, &Stage::Intact, &free).unwrap();
        let q_free_mvar = lf_free.machines[g39].s.im * case.base_mva;
        assert!(q_free_mvar < 0.0, "G39 delivers {q_free_mvar} MVAr");
        // Within its limits as shipped: the slack stays.
        let lf = solve_case(&case, &op, &Stage::Intact, &Options::default()).unwrap();
        assert!(lf.slack_moved.is_none() && lf.q_limited.is_empty());
        case.machines[g39].q_min_mvar = Some(50.0);
        case.validate().unwrap();

        let lf = solve_case(&case, &op, &Stage::Intact, &Options::default()).unwrap();
        let names: Vec<&str> = lf.q_limited.iter().map(|q| q.machine.as_str()).collect();
        assert_eq!(names, ["G39"], "{:?}", lf.q_limited);
        assert_eq!(lf.q_limited[0].limit, q_limits::Limit::Min);
        assert_relative_eq!(lf.q_limited[0].q_mvar, 50.0, epsilon = 1e-9);
        let moved = lf.slack_moved.clone().expect("the slack moved");
        assert_eq!((moved.bus.as_str(), moved.machine.as_str()), ("30", "G30"));
        let net = &lf.network;
        let (n39, n30) = (net.node_index("39").unwrap(), net.node_index("30").unwrap());
        let given = case.slack.as_ref().unwrap().angle_deg.to_radians();
        assert_relative_eq!(lf.solution.voltages[n39].arg(), given, epsilon = 1e-12);
        // Bus 39 holds the active power of the first round, bus 30 its voltage.
        let p_held = lf_free.machines[g39].s.re;
        assert_relative_eq!(lf.machines[g39].s.re, p_held, epsilon = 1e-10);
        let sp30 = op.setpoint("G30").unwrap();
        assert_relative_eq!(
            lf.solution.voltages[n30].norm(),
            sp30.v_t_pu,
            epsilon = 1e-12
        );
        // G30's P floats: it takes the change of the losses.
        assert!(
            (lf.machines[g30].s.re - sp30.p_m_pu).abs() > 1e-4,
            "G30 P {} vs set point {}",
            lf.machines[g30].s.re,
            sp30.p_m_pu
        );
        assert_relative_eq!(lf.slack_power.re, lf.solution.injections[n30].re);

        // The same system with bus 39 given as PQ and bus 30 as the slack.
        let mut load = vec![Complex64::new(0.0, 0.0); net.nodes().len()];
        for l in &case.loads {
            load[net.node_index(&l.bus).unwrap()] += Complex64::new(l.p_pu, l.q_pu);
        }
        let mut specs: Vec<BusSpec> = load
            .iter()
            .map(|s| BusSpec::Pq { p: -s.re, q: -s.im })
            .collect();
        for (m, &k) in case.machines.iter().zip(net.machine_nodes()) {
            let sp = op.setpoint(&m.name).unwrap();
            specs[k] = BusSpec::Pv {
                p: sp.p_m_pu - load[k].re,
                v: sp.v_t_pu,
            };
        }
        specs[n39] = BusSpec::Pq {
            p: p_held - load[n39].re,
            q: 50.0 / case.base_mva - load[n39].im,
        };
        specs[n30] = BusSpec::Slack {
            v: sp30.v_t_pu,
            angle: 0.0,
        };
        for linear in [LinearForm::Dense, LinearForm::Sparse] {
            let opts = Options {
                linear,
                ..Options::default()
            };
            let direct = solve(net, &specs, &opts).unwrap();
            let turn = Complex64::from_polar(1.0, given - direct.voltages[n39].arg());
            let worst = direct
                .voltages
                .iter()
                .zip(&lf.solution.voltages)
                .map(|(d, v)| (d * turn - v).norm())
                .fold(0.0_f64, f64::max);
            assert!(worst < 1e-10, "{linear:?}: voltages differ by {worst}");
            let sparse = solve_case(&case, &op, &Stage::Intact, &opts).unwrap();
            assert_eq!(sparse.slack_moved, lf.slack_moved);
            let worst = sparse
                .solution
                .voltages
                .iter()
                .zip(&lf.solution.voltages)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0_f64, f64::max);
            assert!(
                worst < 1e-10,
                "{linear:?} case load flow differs by {worst}"
            );
        }

        // Without limits nothing moves.
        let lf = solve_case(&case, &op, &Stage::Intact, &free).unwrap();
        assert!(lf.slack_moved.is_none() && lf.q_limited.is_empty());
    }

    /// The initial state of the case above is an equilibrium: every machine's air-gap
    /// power equals its `P_m` (the transient case's set point plus the stator loss), G30
    /// (which took the slack, its `P` solved) and G39 (on its limit, at the `P` it
    /// reached it with) among them.
    #[test]
    fn the_machine_taking_the_slack_starts_at_its_solved_power() {
        let mut case = Case::from_toml_str(include_str!("../cases/ieee39/ieee39.toml")).unwrap();
        let g39 = case.machine_index("G39").unwrap();
        case.machines[g39].q_min_mvar = Some(50.0);
        let op = case.operating_point("base").unwrap().clone();
        let file_p30 = op.setpoint("G30").unwrap().p_m_pu;
        let lf = solve_case(&case, &op, &Stage::Intact, &Options::default()).unwrap();
        assert_eq!(lf.slack_moved.as_ref().unwrap().machine, "G30");
        let eq = crate::init::equilibrium(&case, &op, &Stage::Intact).unwrap();
        assert_eq!(eq.load_flow.slack_moved, lf.slack_moved);
        // The transient case holds the slack where it went; its load flow is the case's.
        let tc = transient_case(&case, "base").unwrap();
        assert_eq!(tc.slack.as_ref().unwrap().machine, "G30");
        let direct = solve_case(
            &tc,
            tc.operating_point("base").unwrap(),
            &Stage::Intact,
            &Options::default(),
        )
        .unwrap();
        assert!(direct.slack_moved.is_none());
        let limited: Vec<&str> = eq
            .load_flow
            .q_limited
            .iter()
            .map(|q| q.machine.as_str())
            .collect();
        assert_eq!(limited, ["G39"]);
        let worst = eq
            .load_flow
            .solution
            .voltages
            .iter()
            .zip(&lf.solution.voltages)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0_f64, f64::max);
        assert!(
            worst < 1e-9,
            "transient case's load flow differs by {worst}"
        );
        let top = tc.operating_point("base").unwrap();
        let p30 = top.setpoint("G30").unwrap().p_m_pu;
        assert!((p30 - file_p30).abs() > 1e-4, "{p30} vs {file_p30}");
        for (m, mi) in tc.machines.iter().zip(&eq.machines) {
            let p_m = top.setpoint(&m.name).unwrap().p_m_pu + m.r_a_pu * mi.i_t.norm_sqr();
            assert!(
                (mi.p_e - p_m).abs() < 1e-9,
                "{}: P_e {} vs P_m {p_m}",
                m.name,
                mi.p_e
            );
        }
    }

    /// Every machine asked to absorb more than the network can take: the slack bus
    /// reaches its limit with no bus left to take the slack.
    #[test]
    fn no_bus_left_for_the_slack_is_an_error() {
        let mut case = Case::from_toml_str(include_str!("../cases/ieee39/ieee39.toml")).unwrap();
        for m in &mut case.machines {
            m.q_max_mvar = Some(-2000.0);
            m.q_min_mvar = Some(-3000.0);
        }
        let op = case.operating_point("base").unwrap().clone();
        let e = solve_case(&case, &op, &Stage::Intact, &Options::default()).unwrap_err();
        assert!(
            matches!(&e, LoadFlowError::NoSlackLeft { bus, limit: "q_max" } if bus == "39"),
            "{e}"
        );
    }

    #[test]
    fn post_fault_network_solves() {
        let case = Case::default_study();
        let op = case.operating_point("II").unwrap();
        let f = case.fault("near-h1-0.66").unwrap();
        let lf = solve_case(&case, op, &f.post_fault_stage(), &Options::default()).unwrap();
        assert!(lf.solution.max_mismatch < 1e-12);
    }
}
