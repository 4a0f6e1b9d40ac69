//! Control components (exciters, governors, stabilizers): the descriptor a generated
//! component module exports as `pub static MODEL: ComponentModel` (see `docs/ir.md`,
//! "Components", and `modelgen/dfl_modelgen/components.py`).
//!
//! A component is a small DAE on one machine: states `x` with `T dx/dt = f(x, z, s, p)`
//! (a state whose time constant `T` is zero in the data is algebraic, `0 = f`),
//! algebraic variables `z` with `0 = g(x, z, s, p)`, the machine's signals `s` (named in
//! [`ComponentModel::signals`]), parameters `p` (named in [`ComponentModel::params`], in
//! the order of the generated kernels), one output variable and its limits. The kernels
//! take slices of exactly the declared lengths; matrices are column-major.

/// What a component drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Output: the machine's field voltage `E_fd`.
    Exciter,
    /// Output: the machine's mechanical power `P_m` (machine base).
    Governor,
    /// Output: the stabilizing signal `v_s` into the machine's exciter.
    Stabilizer,
}

impl Role {
    /// Name as in case files (`exciter`, `governor`, `stabilizer`).
    pub fn name(self) -> &'static str {
        match self {
            Role::Exciter => "exciter",
            Role::Governor => "governor",
            Role::Stabilizer => "stabilizer",
        }
    }
}

/// What values a parameter may take (checked when a case is read).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamCheck {
    /// Any finite value.
    Any,
    /// Finite and `> 0` (a division or a time constant that must not vanish).
    Positive,
    /// Finite and `>= 0` (a time constant where zero means "no lag").
    Nonneg,
    /// Finite and `!= 0`.
    Nonzero,
    /// One of these values (a mode switch); the text says why the others are refused.
    OneOf(&'static [f64], &'static str),
    /// A bus number (a whole number `>= 0`; 0: the machine's own bus) that the model reads
    /// and does not use: it takes the machine's own signals, and an import warns about a
    /// record naming another bus.
    RemoteBus,
}

impl ParamCheck {
    /// Whether `v` is allowed.
    pub fn allows(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                ParamCheck::Any => true,
                ParamCheck::Positive => v > 0.0,
                ParamCheck::Nonneg => v >= 0.0,
                ParamCheck::Nonzero => v != 0.0,
                ParamCheck::OneOf(allowed, _) => allowed.contains(&v),
                ParamCheck::RemoteBus => v >= 0.0 && v.fract() == 0.0,
            }
    }
    /// What is required, for messages.
    pub fn requirement(self) -> String {
        match self {
            ParamCheck::Any => "must be finite".into(),
            ParamCheck::Positive => "must be positive".into(),
            ParamCheck::Nonneg => "must be zero or positive".into(),
            ParamCheck::Nonzero => "must be nonzero".into(),
            ParamCheck::OneOf(allowed, reason) => {
                let list: Vec<String> = allowed.iter().map(|a| format!("{a}")).collect();
                format!("must be one of {} ({reason})", list.join(", "))
            }
            ParamCheck::RemoteBus => {
                "must be a bus number (a whole number >= 0; 0: the machine's own bus)".into()
            }
        }
    }
}

/// One parameter of a component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentParam {
    /// Name in case files and kernels (snake case of the PSS/E name, e.g. `t_r`, `k_a`).
    pub name: &'static str,
    /// What it is, with its PSS/E name and unit.
    pub doc: &'static str,
    /// 1-based position among the DYR record's values after `bus 'MODEL' id`; `None`
    /// when the record does not carry it.
    pub dyr: Option<usize>,
    /// Allowed values.
    pub check: ParamCheck,
    /// Unit (`s`, or empty for per unit).
    pub unit: &'static str,
    /// Value when a case or record omits it; `None`: required.
    pub default: Option<f64>,
}

/// A variable of a component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarRef {
    /// State of this index.
    State(usize),
    /// Algebraic variable of this index.
    Alg(usize),
}

/// Kind of a limit (see `modelgen/dfl_modelgen/components.py`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitKind {
    /// Windup (hard) limit of an algebraic variable, `z = clamp(u, lo, hi)`: on a
    /// limit its residual is `bound - z`. Events `u - hi`, `u - lo`.
    Clip,
    /// Non-windup limit of a state, `lo <= x <= hi`: on a limit the state is held;
    /// released when `f` points back inside. Events: free, `x - hi`, `x - lo`; on a
    /// limit, `f`.
    AntiWindup,
    /// Non-windup limit whose bounds move with the signals, on an algebraic output `z`
    /// that follows a held state `x` ([`Limiter::held`]) while free (`0 = x - z`, the
    /// state's equation reading `z`). It goes onto a bound when `x` is beyond it and
    /// the state's `f` points outward (ANDES's anti-windup test: a bound falling faster
    /// than a just-released output leaves it free above the bound); there `z = bound` and
    /// `x` is held (an algebraic `x`: `x = bound`); released when `f` points back inside,
    /// and at the release `x` restarts from `z`. Events: free, `min(x - hi, f)`,
    /// `max(x - lo, f)`; on a limit, `f`.
    AntiWindupMoving,
    /// Rate limit of a state, `lo <= dx/dt <= hi`. Events `f/T - hi`, `f/T - lo`. A
    /// state may carry a rate and an anti-windup limit: the rate clamp applies first.
    Rate,
    /// Output cutoff of an algebraic variable: while the monitored `u` is outside
    /// `lo < u < hi` its residual is `-z` (the variable is zero). Events `u - hi`,
    /// `u - lo`.
    Cutoff,
}

/// One limit of a component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limiter {
    /// Name (`<variable>_lim`, `<state>_rate`).
    pub name: &'static str,
    /// Kind.
    pub kind: LimitKind,
    /// The variable it acts on.
    pub var: VarRef,
    /// The lower and upper bound as declared (parameter names or expressions), for
    /// messages.
    pub lo: &'static str,
    pub hi: &'static str,
    /// The state held while the limit is active ([`LimitKind::AntiWindupMoving`] only).
    pub held: Option<VarRef>,
}

/// `f, g = equations(x, z, s, p)`.
pub type EquationsFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [f64], &mut [f64]);
/// Jacobians of the equations: `df/dx, df/dz, df/ds, dg/dx, dg/dz, dg/ds` (column-major).
pub type EquationsJacobianFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [&mut [f64]; 6]);
/// `t = time_constants(p)`.
pub type TimeConstantsFn = fn(&[f64], &mut [f64]);
/// `u, lo, hi = limits(x, z, s, p)`.
pub type LimitsFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [f64], &mut [f64], &mut [f64]);
/// Jacobians of the limits: `du/dx, du/dz, du/ds, dlo/dx, ..., dhi/ds` (column-major).
pub type LimitsJacobianFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [&mut [f64]; 9]);
/// `v0 = init_guess(s, p, [out0])`: states, algebraic variables, then the setpoint.
pub type InitGuessFn = fn(&[f64], &[f64], &[f64], &mut [f64]);

/// `f0 = rest_equations(x, z, s, p)`: the state rows of the rest point (see
/// [`ComponentModel::rest_equations`]).
pub type RestEquationsFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [f64]);
/// Jacobians of the rest equations: `df0/dx, df0/dz, df0/ds` (column-major).
pub type RestEquationsJacobianFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [&mut [f64]; 3]);

/// A generated component model.
#[derive(Clone, Copy, Debug)]
pub struct ComponentModel {
    /// The modelgen group (case-file name of the model, e.g. `ieeet1`).
    pub name: &'static str,
    /// What it drives.
    pub role: Role,
    /// PSS/E record names this model implements (e.g. `["IEEET1", "EXDC2"]`).
    pub records: &'static [&'static str],
    /// One line on the model.
    pub doc: &'static str,
    /// Parameters, in kernel order.
    pub params: &'static [ComponentParam],
    /// State names, in kernel order.
    pub states: &'static [&'static str],
    /// Algebraic variable names, in kernel order.
    pub algebraics: &'static [&'static str],
    /// Signal names (see `components.SIGNALS`), in kernel order.
    pub signals: &'static [&'static str],
    /// Index in `signals` of the setpoint solved at initialization (`v_ref`, `p_ref`).
    pub setpoint: Option<usize>,
    /// The output variable.
    pub output: VarRef,
    /// Limits.
    pub limiters: &'static [Limiter],
    /// Modelling notes (departures from the PSS/E diagram, ANDES conventions).
    pub notes: &'static [&'static str],
    pub equations: EquationsFn,
    pub equations_jacobian: EquationsJacobianFn,
    pub time_constants: TimeConstantsFn,
    pub limits: LimitsFn,
    pub limits_jacobian: LimitsJacobianFn,
    pub init_guess: InitGuessFn,
    /// The state rows of the rest point where a state's own equation does not fix it
    /// there (a state held constant through the run, `dx/dt = 0`, whose rest value an
    /// initialization-only equation sets: an integrator with a zero gain, a rest value
    /// kept as a constant); `f` for the other states. `None`: every state's rest row is
    /// its `f`.
    pub rest_equations: Option<RestEquationsFn>,
    /// Jacobian of [`ComponentModel::rest_equations`].
    pub rest_equations_jacobian: Option<RestEquationsJacobianFn>,
}

impl ComponentModel {
    /// Number of states.
    pub fn n_x(&self) -> usize {
        self.states.len()
    }
    /// Number of algebraic variables.
    pub fn n_z(&self) -> usize {
        self.algebraics.len()
    }
    /// Number of signals.
    pub fn n_s(&self) -> usize {
        self.signals.len()
    }
    /// Number of parameters.
    pub fn n_p(&self) -> usize {
        self.params.len()
    }
    /// Index of parameter `name`.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
    /// Index of signal `name`.
    pub fn signal_index(&self, name: &str) -> Option<usize> {
        self.signals.iter().position(|s| *s == name)
    }
    /// Name of a variable.
    pub fn var_name(&self, v: VarRef) -> &'static str {
        match v {
            VarRef::State(i) => self.states[i],
            VarRef::Alg(j) => self.algebraics[j],
        }
    }
}
