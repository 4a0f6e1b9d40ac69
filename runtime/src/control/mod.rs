//! Control components (exciters, governors, stabilizers) in a DAE: the generated
//! [`ComponentModel`]s (`dfl_generated::COMPONENTS`) laid out as unknowns of a semi-explicit
//! DAE `M y' = F(y)`, with their limits as events of the exact switching machinery.
//!
//! A [`Bank`] holds component [`Instance`]s. Each instance owns some unknowns of `y`: its
//! states (differential where the state's time constant `T > 0`, with `F = f / T`;
//! algebraic where `T = 0`, with `F = f`) and its algebraic variables (`F = g`). Its
//! signals come from [`SignalSrc`]: a constant (the setpoint, a missing stabilizer's zero),
//! an unknown of `y` (another component's output), or an *external* signal that the owner
//! of the bank (the plant, or a test driver) evaluates with its derivative row.
//!
//! Limits ([`dfl_model_api::LimitKind`]) change the rows of `F` by [`Mode`]; each limit has
//! two event functions (upper side, lower side). [`Bank::settle`] at a restart puts every
//! limit in the mode its values call for and arms each event function so that it starts
//! strictly on its side (a knife-edge restart cannot leave it blind).

pub mod driven;
pub mod init;

pub use dfl_model_api::{ComponentModel, LimitKind, Role, VarRef};
use nalgebra::DMatrix;

/// The generated component model `name` (a case file's `model`), if any.
pub fn model(name: &str) -> Option<&'static ComponentModel> {
    dfl_generated::COMPONENTS
        .iter()
        .find(|m| m.name == name)
        .copied()
}

/// The generated component model implementing PSS/E record `record` (e.g. `EXDC2`).
pub fn model_for_record(record: &str) -> Option<&'static ComponentModel> {
    dfl_generated::COMPONENTS
        .iter()
        .find(|m| m.records.iter().any(|r| r.eq_ignore_ascii_case(record)))
        .copied()
}

/// Mode of one limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Inside its bounds: the declared equation holds.
    Free,
    /// On (clip, anti-windup, rate) or beyond (cutoff) the upper bound.
    AtMax,
    /// On or beyond the lower bound.
    AtMin,
}

/// Where a component signal comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SignalSrc {
    /// A constant (a setpoint, the zero of a missing stabilizer, a constant `P_m`).
    Const(f64),
    /// The unknown `y[k]` (another component's output).
    Unknown(usize),
    /// External signal `k` of the bank's owner (value and derivative row given to each
    /// evaluation).
    External(usize),
}

/// External signals of one evaluation: values and their derivative rows `d s / d y`
/// (`None` when only values are needed).
pub struct External<'a> {
    pub values: &'a [f64],
    pub rows: Option<ExtRows<'a>>,
}

/// The derivative rows `d s / d y` of the external signals.
#[derive(Clone, Copy)]
pub enum ExtRows<'a> {
    /// Dense, `n_external x n` (a plant with a small dense Jacobian, a test driver).
    Dense(&'a DMatrix<f64>),
    /// Sparse: signal `e`'s derivatives `vals[e][k]` by the unknowns `cols[e / group][k]`
    /// (the signals of one group, e.g. one machine's measurements, share their columns).
    Sparse {
        cols: &'a [Vec<usize>],
        group: usize,
        vals: &'a [Vec<f64>],
    },
}

impl ExtRows<'_> {
    /// Add `d * d s_e / d y` to row `r` of `jac`.
    fn add_scaled<J: JacobianSink + ?Sized>(&self, jac: &mut J, r: usize, e: usize, d: f64) {
        match *self {
            ExtRows::Dense(rows) => {
                for col in 0..rows.ncols() {
                    let v = rows[(e, col)];
                    if v != 0.0 {
                        jac.add(r, col, d * v);
                    }
                }
            }
            ExtRows::Sparse { cols, group, vals } => {
                for (&col, &v) in cols[e / group].iter().zip(&vals[e]) {
                    if v != 0.0 {
                        jac.add(r, col, d * v);
                    }
                }
            }
        }
    }
}

/// Where Jacobian entries go: a dense matrix, or the values of a sparse pattern.
pub trait JacobianSink {
    /// `J[r, c] += v`.
    fn add(&mut self, r: usize, c: usize, v: f64);
}

impl JacobianSink for DMatrix<f64> {
    #[inline]
    fn add(&mut self, r: usize, c: usize, v: f64) {
        self[(r, c)] += v;
    }
}

/// The values of a sparse Jacobian on `pattern` (one per stored entry, column by column).
pub struct PatternSink<'a> {
    pub pattern: &'a dfl_numerics::SparsePattern,
    pub values: &'a mut [f64],
}

impl JacobianSink for PatternSink<'_> {
    #[inline]
    fn add(&mut self, r: usize, c: usize, v: f64) {
        let k = self
            .pattern
            .position(r, c)
            .expect("a component's Jacobian entry is in the pattern (Bank::pattern_entries)");
        self.values[k] += v;
    }
}

/// A value within this much (relative to `1 + |bound|`) of a bound at a restart is on
/// it: the restart point of an event sits within the event location's and the
/// consistent solve's error of the bound it just crossed.
pub const KNIFE_EDGE: f64 = 1e-9;

/// One component on one machine.
#[derive(Clone, Debug)]
pub struct Instance {
    pub model: &'static ComponentModel,
    /// Parameters, in the model's order.
    pub p: Vec<f64>,
    /// Time constant of each state.
    pub t: Vec<f64>,
    /// Index in `y` of each state, then of each algebraic variable.
    pub vars: Vec<usize>,
    /// Source of each signal.
    pub signals: Vec<SignalSrc>,
    /// Mode of each limit.
    pub modes: Vec<Mode>,
    /// Per limit, the outward shift of the upper- and lower-side event thresholds set
    /// at the last restart ([`Bank::settle`]); zero unless a value sat on a bound.
    arm: Vec<[f64; 2]>,
    /// Per limit, whether a moving non-windup limit was just released: its held state
    /// restarts from the output ([`Bank::apply_resets`]).
    reset: Vec<bool>,
    scratch: Scratch,
}

#[derive(Clone, Debug, Default)]
struct Scratch {
    x: Vec<f64>,
    z: Vec<f64>,
    s: Vec<f64>,
    f: Vec<f64>,
    g: Vec<f64>,
    /// `df/dx, df/dz, df/ds, dg/dx, dg/dz, dg/ds`.
    je: [Vec<f64>; 6],
    u: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// `du/dx, du/dz, du/ds, dlo/dx, ..., dhi/ds`.
    jl: [Vec<f64>; 9],
    /// One residual row's derivative with respect to the instance's own `x`, `z`, `s`.
    row_x: Vec<f64>,
    row_z: Vec<f64>,
    row_s: Vec<f64>,
}

/// What the rows of one state or algebraic variable are under the current modes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Row {
    /// The declared equation (`f / T` for a differential state, `f` or `g` otherwise).
    Declared,
    /// `dx/dt = 0` (a differential state held by a non-windup limit).
    Held,
    /// `bound - v = 0` for limit `l` upper (`true`) or lower bound (an algebraic variable
    /// or an algebraic state on a clip or non-windup limit).
    Bound(usize, bool),
    /// `dx/dt = bound` of rate limit `l` (upper: `true`).
    Rate(usize, bool),
    /// `-z = 0` (a cut-off output).
    Zero,
}

impl Instance {
    /// An instance of `model` with parameters `p` (in the model's order) and signal
    /// sources; its unknowns are placed by [`Bank::place`].
    pub fn new(model: &'static ComponentModel, p: Vec<f64>, signals: Vec<SignalSrc>) -> Self {
        let mut t = vec![0.0; model.n_x()];
        (model.time_constants)(&p, &mut t);
        let n_l = model.limiters.len();
        let sc = Scratch {
            x: vec![0.0; model.n_x()],
            z: vec![0.0; model.n_z()],
            s: vec![0.0; model.n_s()],
            f: vec![0.0; model.n_x()],
            g: vec![0.0; model.n_z()],
            je: [
                vec![0.0; model.n_x() * model.n_x()],
                vec![0.0; model.n_x() * model.n_z()],
                vec![0.0; model.n_x() * model.n_s()],
                vec![0.0; model.n_z() * model.n_x()],
                vec![0.0; model.n_z() * model.n_z()],
                vec![0.0; model.n_z() * model.n_s()],
            ],
            u: vec![0.0; n_l],
            lo: vec![0.0; n_l],
            hi: vec![0.0; n_l],
            jl: std::array::from_fn(|k| {
                let cols = [model.n_x(), model.n_z(), model.n_s()][k % 3];
                vec![0.0; n_l * cols]
            }),
            row_x: vec![0.0; model.n_x()],
            row_z: vec![0.0; model.n_z()],
            row_s: vec![0.0; model.n_s()],
        };
        Instance {
            model,
            p,
            t,
            vars: Vec::new(),
            signals,
            modes: vec![Mode::Free; n_l],
            arm: vec![[0.0; 2]; n_l],
            reset: vec![false; n_l],
            scratch: sc,
        }
    }

    /// Whether state `i` is differential (its time constant is positive).
    pub fn is_differential(&self, i: usize) -> bool {
        self.t[i] > 0.0
    }

    /// Number of unknowns (states and algebraic variables).
    pub fn n_vars(&self) -> usize {
        self.model.n_x() + self.model.n_z()
    }

    /// Index in `y` of variable `v`.
    pub fn index(&self, v: VarRef) -> usize {
        match v {
            VarRef::State(i) => self.vars[i],
            VarRef::Alg(j) => self.vars[self.model.n_x() + j],
        }
    }

    /// Index in `y` of the output.
    pub fn output_index(&self) -> usize {
        self.index(self.model.output)
    }

    fn load(&mut self, y: &[f64], ext: &External) {
        let nx = self.model.n_x();
        let sc = &mut self.scratch;
        for (i, x) in sc.x.iter_mut().enumerate() {
            *x = y[self.vars[i]];
        }
        for (j, z) in sc.z.iter_mut().enumerate() {
            *z = y[self.vars[nx + j]];
        }
        for (k, s) in sc.s.iter_mut().enumerate() {
            *s = match self.signals[k] {
                SignalSrc::Const(c) => c,
                SignalSrc::Unknown(i) => y[i],
                SignalSrc::External(e) => ext.values[e],
            };
        }
    }

    fn eval_equations(&mut self) {
        let sc = &mut self.scratch;
        (self.model.equations)(&sc.x, &sc.z, &sc.s, &self.p, &mut sc.f, &mut sc.g);
        if !self.model.limiters.is_empty() {
            (self.model.limits)(
                &sc.x, &sc.z, &sc.s, &self.p, &mut sc.u, &mut sc.lo, &mut sc.hi,
            );
        }
    }

    fn eval_jacobians(&mut self) {
        let sc = &mut self.scratch;
        for j in &mut sc.je {
            j.fill(0.0);
        }
        {
            let [a, b, c, d, e, f] = &mut sc.je;
            let mut js: [&mut [f64]; 6] = [a, b, c, d, e, f];
            (self.model.equations_jacobian)(&sc.x, &sc.z, &sc.s, &self.p, &mut js);
        }
        if !self.model.limiters.is_empty() {
            for j in &mut sc.jl {
                j.fill(0.0);
            }
            let [a, b, c, d, e, f, g, h, i] = &mut sc.jl;
            let mut js: [&mut [f64]; 9] = [a, b, c, d, e, f, g, h, i];
            (self.model.limits_jacobian)(&sc.x, &sc.z, &sc.s, &self.p, &mut js);
        }
    }

    /// The row kind of state `i` (`alg = false`) or algebraic variable `i`.
    fn row(&self, i: usize, alg: bool) -> Row {
        let target = if alg {
            VarRef::Alg(i)
        } else {
            VarRef::State(i)
        };
        let mut rate = None;
        for (l, lim) in self.model.limiters.iter().enumerate() {
            let m = self.modes[l];
            // A state held on a bound: its own non-windup limit's, or a moving limit's
            // whose output (`lim.var`) follows it. An algebraic state sits on the bound.
            let held = || {
                if self.is_differential(i) {
                    Row::Held
                } else {
                    Row::Bound(l, m == Mode::AtMax)
                }
            };
            if lim.held == Some(target) {
                if m != Mode::Free {
                    return held();
                }
                continue;
            }
            if lim.var != target {
                continue;
            }
            match (lim.kind, m) {
                (_, Mode::Free) => {}
                (LimitKind::Clip | LimitKind::AntiWindupMoving, _) => {
                    return Row::Bound(l, m == Mode::AtMax);
                }
                (LimitKind::Cutoff, _) => return Row::Zero,
                (LimitKind::AntiWindup, _) => return held(),
                (LimitKind::Rate, _) => rate = Some(Row::Rate(l, m == Mode::AtMax)),
            }
        }
        rate.unwrap_or(Row::Declared)
    }

    /// Residual rows into `out` (indexed like `y`).
    fn residual(&mut self, y: &[f64], ext: &External, out: &mut [f64]) {
        self.load(y, ext);
        self.eval_equations();
        let nx = self.model.n_x();
        for i in 0..nx {
            let v = self.scratch.x[i];
            let r = match self.row(i, false) {
                Row::Declared => {
                    let f = self.scratch.f[i];
                    if self.is_differential(i) {
                        f / self.t[i]
                    } else {
                        f
                    }
                }
                Row::Held => 0.0,
                Row::Bound(l, up) => self.bound(l, up) - v,
                Row::Rate(l, up) => self.bound(l, up),
                Row::Zero => -v,
            };
            out[self.vars[i]] = r;
        }
        for j in 0..self.model.n_z() {
            let v = self.scratch.z[j];
            let r = match self.row(j, true) {
                Row::Declared => self.scratch.g[j],
                Row::Bound(l, up) => self.bound(l, up) - v,
                Row::Zero => -v,
                Row::Held | Row::Rate(..) => unreachable!("a state's row on an algebraic"),
            };
            out[self.vars[nx + j]] = r;
        }
    }

    fn bound(&self, l: usize, up: bool) -> f64 {
        if up {
            self.scratch.hi[l]
        } else {
            self.scratch.lo[l]
        }
    }

    /// Jacobian rows (after [`Instance::residual`] at the same point).
    fn jacobian<J: JacobianSink + ?Sized>(&mut self, ext: &External, jac: &mut J) {
        self.eval_jacobians();
        let (nx, nz, ns) = (self.model.n_x(), self.model.n_z(), self.model.n_s());
        for r in 0..nx + nz {
            let alg = r >= nx;
            let i = if alg { r - nx } else { r };
            let row = self.row(i, alg);
            let sc = &mut self.scratch;
            sc.row_x.fill(0.0);
            sc.row_z.fill(0.0);
            sc.row_s.fill(0.0);
            // d(row)/d(x, z, s) from the kernel Jacobians (column-major, `rows` rows).
            let take = |dst: &mut [f64], src: &[f64], rows: usize, k: usize, c: f64| {
                for (col, d) in dst.iter_mut().enumerate() {
                    *d += c * src[col * rows + k];
                }
            };
            match row {
                Row::Declared => {
                    let (base, rows, k, c) = if alg {
                        (3, nz, i, 1.0)
                    } else if self.t[i] > 0.0 {
                        (0, nx, i, 1.0 / self.t[i])
                    } else {
                        (0, nx, i, 1.0)
                    };
                    take(&mut sc.row_x, &sc.je[base], rows, k, c);
                    take(&mut sc.row_z, &sc.je[base + 1], rows, k, c);
                    take(&mut sc.row_s, &sc.je[base + 2], rows, k, c);
                }
                Row::Held => {}
                Row::Bound(l, up) | Row::Rate(l, up) => {
                    let base = if up { 6 } else { 3 };
                    let n_l = self.model.limiters.len();
                    take(&mut sc.row_x, &sc.jl[base], n_l, l, 1.0);
                    take(&mut sc.row_z, &sc.jl[base + 1], n_l, l, 1.0);
                    take(&mut sc.row_s, &sc.jl[base + 2], n_l, l, 1.0);
                    if matches!(row, Row::Bound(..)) {
                        if alg {
                            sc.row_z[i] -= 1.0;
                        } else {
                            sc.row_x[i] -= 1.0;
                        }
                    }
                }
                Row::Zero => {
                    if alg {
                        sc.row_z[i] -= 1.0;
                    } else {
                        sc.row_x[i] -= 1.0;
                    }
                }
            }
            let yr = self.vars[r];
            for (c, d) in sc.row_x.iter().enumerate() {
                if *d != 0.0 {
                    jac.add(yr, self.vars[c], *d);
                }
            }
            for (c, d) in sc.row_z.iter().enumerate() {
                if *d != 0.0 {
                    jac.add(yr, self.vars[nx + c], *d);
                }
            }
            for k in 0..ns {
                let d = sc.row_s[k];
                if d == 0.0 {
                    continue;
                }
                match self.signals[k] {
                    SignalSrc::Const(_) => {}
                    SignalSrc::Unknown(u) => jac.add(yr, u, d),
                    SignalSrc::External(e) => {
                        if let Some(rows) = &ext.rows {
                            rows.add_scaled(jac, yr, e, d);
                        }
                    }
                }
            }
        }
    }

    /// Raw event values `[upper, lower]` of limit `l` at the last evaluation (no arming
    /// shift): where the active side's function crosses zero in its direction, the mode
    /// changes.
    fn raw_events(&self, l: usize) -> [f64; 2] {
        let sc = &self.scratch;
        let lim = &self.model.limiters[l];
        let (lo, hi) = (sc.lo[l], sc.hi[l]);
        match lim.kind {
            LimitKind::AntiWindup | LimitKind::AntiWindupMoving => {
                // The state held on a bound: the limited state itself, or the one a moving
                // limit's output follows.
                let moving = lim.kind == LimitKind::AntiWindupMoving;
                let held = if moving { lim.held } else { Some(lim.var) };
                let Some(VarRef::State(i)) = held else {
                    unreachable!("a non-windup limit holds a state (checked by xtask)")
                };
                let (x, f) = (sc.x[i], sc.f[i]);
                match self.modes[l] {
                    // Free: the state against its bounds. A moving limit's output goes onto
                    // a bound only when the held state (equal to the output) is beyond it
                    // *and* its rate points outward, as ANDES's anti-windup decides: a bound
                    // that falls faster than a just-released output leaves the output free
                    // above it (no chattering).
                    Mode::Free if moving => [(x - hi).min(f), (x - lo).max(f)],
                    Mode::Free => [x - hi, x - lo],
                    // On a bound: the unlimited rate's sign (f points inside: release).
                    Mode::AtMax => [f, 1.0],
                    Mode::AtMin => [-1.0, f],
                }
            }
            LimitKind::Clip | LimitKind::Rate | LimitKind::Cutoff => {
                let u = sc.u[l];
                [u - hi, u - lo]
            }
        }
    }

    /// After limit `l` left mode `old`: a moving non-windup limit just released marks its
    /// held state for a restart from the output ([`Bank::apply_resets`]).
    fn mark_release(&mut self, l: usize, old: Mode) {
        let lim = &self.model.limiters[l];
        if lim.kind == LimitKind::AntiWindupMoving
            && old != Mode::Free
            && self.modes[l] == Mode::Free
        {
            self.reset[l] = true;
        }
    }

    /// Scale of limit `l`'s event values (for the knife-edge tolerance).
    fn scale(&self, l: usize) -> f64 {
        1.0 + self.scratch.hi[l].abs().max(self.scratch.lo[l].abs())
    }
}

/// The components of one DAE.
#[derive(Clone, Debug, Default)]
pub struct Bank {
    pub instances: Vec<Instance>,
}

impl Bank {
    /// Place every instance's unknowns: differential states from `*next_diff`,
    /// algebraic states and variables from `*next_alg` (both advanced).
    pub fn place(&mut self, next_diff: &mut usize, next_alg: &mut usize) {
        for inst in &mut self.instances {
            inst.vars.clear();
            for i in 0..inst.model.n_x() {
                if inst.t[i] > 0.0 {
                    inst.vars.push(*next_diff);
                    *next_diff += 1;
                } else {
                    inst.vars.push(*next_alg);
                    *next_alg += 1;
                }
            }
            for _ in 0..inst.model.n_z() {
                inst.vars.push(*next_alg);
                *next_alg += 1;
            }
        }
    }

    /// Number of differential unknowns the instances need.
    pub fn n_diff(&self) -> usize {
        self.instances
            .iter()
            .map(|i| i.t.iter().filter(|t| **t > 0.0).count())
            .sum()
    }

    /// Number of algebraic unknowns the instances need.
    pub fn n_alg(&self) -> usize {
        self.instances.iter().map(|i| i.n_vars()).sum::<usize>() - self.n_diff()
    }

    /// Residual rows of every instance into `f`.
    pub fn residual(&mut self, y: &[f64], ext: &External, f: &mut [f64]) {
        for inst in &mut self.instances {
            inst.residual(y, ext, f);
        }
    }

    /// Residual and Jacobian rows of every instance (the Jacobian entries are added).
    pub fn residual_jacobian<J: JacobianSink + ?Sized>(
        &mut self,
        y: &[f64],
        ext: &External,
        f: &mut [f64],
        jac: &mut J,
    ) {
        for inst in &mut self.instances {
            inst.residual(y, ext, f);
            inst.jacobian(ext, jac);
        }
    }

    /// The Jacobian entries `(row, column)` the instances can write, whatever their
    /// limits' modes: each row of an instance's unknowns by its own unknowns, by the
    /// unknowns its signals read, and by `external_cols(e)`, the unknowns external
    /// signal `e` depends on.
    pub fn pattern_entries<'c>(
        &self,
        external_cols: impl Fn(usize) -> &'c [usize],
        out: &mut Vec<(usize, usize)>,
    ) {
        for inst in &self.instances {
            for &r in &inst.vars {
                out.extend(inst.vars.iter().map(|&c| (r, c)));
                for s in &inst.signals {
                    match *s {
                        SignalSrc::Const(_) => {}
                        SignalSrc::Unknown(u) => out.push((r, u)),
                        SignalSrc::External(e) => {
                            out.extend(external_cols(e).iter().map(|&c| (r, c)));
                        }
                    }
                }
            }
        }
    }

    /// Number of event functions: two per limit.
    pub fn n_events(&self) -> usize {
        2 * self
            .instances
            .iter()
            .map(|i| i.model.limiters.len())
            .sum::<usize>()
    }

    /// Direction filter of each event function (see `DaeSystem::event_directions`).
    pub fn event_directions(&self, dirs: &mut [i8]) {
        let mut k = 0;
        for inst in &self.instances {
            for m in &inst.modes {
                let (up, lo) = match m {
                    Mode::Free => (1, -1),
                    Mode::AtMax => (-1, 0),
                    Mode::AtMin => (0, 1),
                };
                dirs[k] = up;
                dirs[k + 1] = lo;
                k += 2;
            }
        }
    }

    /// Event function values at `y` (with the arming shifts of the last restart).
    pub fn events(&mut self, y: &[f64], ext: &External, g: &mut [f64]) {
        let mut k = 0;
        for inst in &mut self.instances {
            if inst.model.limiters.is_empty() {
                continue;
            }
            inst.load(y, ext);
            inst.eval_equations();
            for l in 0..inst.model.limiters.len() {
                let [up, lo] = inst.raw_events(l);
                let [au, al] = inst.arm[l];
                // Free: rising through +arm (upper), falling through -arm (lower).
                // On a limit: the release side falls/rises through its arm.
                let (gu, gl) = match inst.modes[l] {
                    Mode::Free => (up - au, lo + al),
                    Mode::AtMax => (up + au, 1.0),
                    Mode::AtMin => (-1.0, lo - al),
                };
                g[k] = gu;
                g[k + 1] = gl;
                k += 2;
            }
        }
    }

    /// Restart the held state of every just-released moving non-windup limit from the
    /// limit's output: `x = z`, with `z` still at the bound it sat on (call before the
    /// consistent solve of a restart, and again after a [`Bank::settle`] that changed a
    /// mode). The output is continuous through the release and the state resumes from
    /// it, as the block diagram's lag does. Returns whether a state was set.
    pub fn apply_resets(&mut self, y: &mut [f64]) -> bool {
        let mut any = false;
        for inst in &mut self.instances {
            for (l, lim) in inst.model.limiters.iter().enumerate() {
                if !std::mem::take(&mut inst.reset[l]) {
                    continue;
                }
                if let Some(VarRef::State(i)) = lim.held
                    && inst.is_differential(i)
                {
                    let z = inst.index(lim.var);
                    y[inst.vars[i]] = y[z];
                    any = true;
                }
            }
        }
        any
    }

    /// Switch the limit of event `index` (fired in its direction).
    pub fn switch(&mut self, index: usize) {
        let (l, side) = (index / 2, index % 2);
        let mut k = l;
        for inst in &mut self.instances {
            let n = inst.model.limiters.len();
            if k < n {
                inst.arm[k] = [0.0; 2];
                let old = inst.modes[k];
                inst.modes[k] = match (old, side) {
                    (Mode::Free, 0) => Mode::AtMax,
                    (Mode::Free, _) => Mode::AtMin,
                    (Mode::AtMax, 0) | (Mode::AtMin, 1) => Mode::Free,
                    (m, _) => m,
                };
                inst.mark_release(k, old);
                return;
            }
            k -= n;
        }
    }

    /// At a restart from a consistent `y`: put each limit in the mode its values call
    /// for (a free limit beyond a bound by more than [`KNIFE_EDGE`] goes onto it; a limit
    /// whose release condition holds by more than that is freed) and arm each event
    /// function that sits within [`KNIFE_EDGE`] of zero so that it starts strictly on
    /// its side. Returns whether a mode changed (the caller then re-solves the
    /// algebraic unknowns and calls this again).
    pub fn settle(&mut self, y: &[f64], ext: &External) -> bool {
        let mut changed = false;
        for inst in &mut self.instances {
            if inst.model.limiters.is_empty() {
                continue;
            }
            inst.load(y, ext);
            inst.eval_equations();
            for l in 0..inst.model.limiters.len() {
                let scale = inst.scale(l);
                let tol = KNIFE_EDGE * scale;
                let arm = |v: f64| 2.0 * v.abs() + 4.0 * f64::EPSILON * scale;
                let [up, lo] = inst.raw_events(l);
                inst.arm[l] = [0.0; 2];
                let new = match inst.modes[l] {
                    Mode::Free if up > tol => Some(Mode::AtMax),
                    Mode::Free if lo < -tol => Some(Mode::AtMin),
                    Mode::AtMax if up < -tol => Some(Mode::Free),
                    Mode::AtMin if lo > tol => Some(Mode::Free),
                    _ => None,
                };
                if let Some(m) = new {
                    let old = inst.modes[l];
                    inst.modes[l] = m;
                    inst.mark_release(l, old);
                    changed = true;
                    continue;
                }
                match inst.modes[l] {
                    Mode::Free => {
                        if up > -tol {
                            inst.arm[l][0] = arm(up).max(up + arm(0.0));
                        }
                        if lo < tol {
                            inst.arm[l][1] = arm(lo).max(-lo + arm(0.0));
                        }
                    }
                    Mode::AtMax => {
                        if up < tol {
                            inst.arm[l][0] = arm(up).max(-up + arm(0.0));
                        }
                    }
                    Mode::AtMin => {
                        if lo > -tol {
                            inst.arm[l][1] = arm(lo).max(lo + arm(0.0));
                        }
                    }
                }
            }
        }
        changed
    }

    /// Name of unknown `k` if an instance owns it: `<variable>` (the caller adds the
    /// machine).
    pub fn var_name(&self, k: usize) -> Option<(usize, &'static str)> {
        for (n, inst) in self.instances.iter().enumerate() {
            if let Some(p) = inst.vars.iter().position(|v| *v == k) {
                let nx = inst.model.n_x();
                let name = if p < nx {
                    inst.model.states[p]
                } else {
                    inst.model.algebraics[p - nx]
                };
                return Some((n, name));
            }
        }
        None
    }
}
