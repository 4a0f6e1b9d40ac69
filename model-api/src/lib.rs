//! The interface between the generated model descriptors (`dfl-generated`, emitted by
//! `cargo xtask gen`) and the simulator (`dfl-runtime`).
//!
//! A machine model or a control law is declared once, in modelgen; `cargo xtask gen`
//! emits `impl MachineModel for FluxDecay` (and `TwoAxis`, `Classical`) and
//! `impl ControlLaw for Proposed` (and `Existing`, `Alternative`) from its IR. The
//! parameters of every generated kernel are filled from [`MachineData`],
//! [`LawGains`] and [`Measurements`] **by name**: xtask checks each kernel parameter
//! name against [`MACHINE_DATA_FIELDS`], [`LAW_GAIN_FIELDS`], [`MEASUREMENT_FIELDS`] and
//! [`STEADY_STATE_FIELDS`] and refuses to generate on a mismatch.
//!
//! Array types are associated types (`[f64; N]`) so generic code stays allocation-free
//! and monomorphized.

pub mod component;
pub use component::{ComponentModel, ComponentParam, LimitKind, Limiter, ParamCheck, Role, VarRef};

/// A fixed-size `f64` buffer (`[f64; N]`, any `N`: the standard `Default` stops at 32).
pub trait Buf: Copy + AsRef<[f64]> + AsMut<[f64]> {
    /// All zeros.
    fn zeros() -> Self;
}
impl<const N: usize> Buf for [f64; N] {
    #[inline]
    fn zeros() -> Self {
        [0.0; N]
    }
}

/// Data of one machine, named as the modelgen kernel parameters (per unit on the
/// system base, seconds, rad/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MachineData {
    /// Synchronous speed `omega_0` (rad/s).
    pub omega_0: f64,
    /// Inertia constant `H` (s).
    pub h: f64,
    /// Damping `D` of seed (4.2), on the speed deviation.
    pub d: f64,
    /// `x_d`.
    pub x_d: f64,
    /// `x'_d`.
    pub x_d_prime: f64,
    /// `x_q`.
    pub x_q: f64,
    /// `x'_q`.
    pub x_q_prime: f64,
    /// Stator (armature) resistance `r_a`: the source sits behind `r_a + j x'_d`.
    pub r_a: f64,
    /// `T'_do` (s).
    pub t_do_prime: f64,
    /// `T'_qo` (s).
    pub t_qo_prime: f64,
    /// Exciter gain `k_e` of (4.9).
    pub k_e: f64,
    /// Mechanical power `P_m`.
    pub p_m: f64,
    /// Constant `E'_q` of the classical model (from the initial load flow).
    pub e_q_prime: f64,
    /// Subtransient reactance `x''_d` (= `x''_q`, as PSS/E's GENROU and GENSAL assume):
    /// the source of those models sits behind `r_a + j x''_d`.
    pub x_d_dprime: f64,
    /// Stator leakage reactance `x_l`.
    pub x_l: f64,
    /// d-axis open-circuit subtransient time constant `T''_do` (s).
    pub t_do_dprime: f64,
    /// q-axis open-circuit subtransient time constant `T''_qo` (s).
    pub t_qo_dprime: f64,
    /// Saturation factor `S(1.0)` (PSS/E's quadratic saturation).
    pub s_1_0: f64,
    /// Saturation factor `S(1.2)`.
    pub s_1_2: f64,
}

/// Field names of [`MachineData`], the names a machine kernel parameter may have.
pub const MACHINE_DATA_FIELDS: &[&str] = &[
    "omega_0",
    "h",
    "d",
    "x_d",
    "x_d_prime",
    "x_q",
    "x_q_prime",
    "r_a",
    "t_do_prime",
    "t_qo_prime",
    "k_e",
    "p_m",
    "e_q_prime",
    "x_d_dprime",
    "x_l",
    "t_do_dprime",
    "t_qo_dprime",
    "s_1_0",
    "s_1_2",
];

/// Outer-loop gains and target of a law, `v = -k_delta (delta - delta_0) - k_omega
/// omega_dev - k_p (p_e - p_m)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LawGains {
    /// `k_delta`.
    pub k_delta: f64,
    /// `k_omega`.
    pub k_omega: f64,
    /// `k_p`.
    pub k_p: f64,
    /// Target rotor angle `delta_0` (rad).
    pub delta_0: f64,
}

/// Field names of [`LawGains`].
pub const LAW_GAIN_FIELDS: &[&str] = &["k_delta", "k_omega", "k_p", "delta_0"];

/// What a law measures at its machine.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// d-axis current.
    pub i_d: f64,
    /// q-axis current.
    pub i_q: f64,
    /// `dI_d/dt`.
    pub j_d: f64,
    /// `dI_q/dt`.
    pub j_q: f64,
    /// Electrical power.
    pub p_e: f64,
    /// Reactive power.
    pub q_e: f64,
}

/// Field names of [`Measurements`].
pub const MEASUREMENT_FIELDS: &[&str] = &["i_d", "i_q", "j_d", "j_q", "p_e", "q_e"];

/// Where a measurement of a law comes from in the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementSource {
    /// Network current, component 0 (`i_d`) or 1 (`i_q`).
    Current(usize),
    /// Current rate, component 0 (`j_d`) or 1 (`j_q`).
    Rate(usize),
    /// The machine's output `p_e` ([`MachineModel::P_E`]).
    ActivePower,
    /// The machine's output `q_e` ([`MachineModel::Q_E`]).
    ReactivePower,
}

impl MeasurementSource {
    /// The source of measurement `name` (one of [`MEASUREMENT_FIELDS`]).
    pub fn of(name: &str) -> Option<MeasurementSource> {
        Some(match name {
            "i_d" => MeasurementSource::Current(0),
            "i_q" => MeasurementSource::Current(1),
            "j_d" => MeasurementSource::Rate(0),
            "j_q" => MeasurementSource::Rate(1),
            "p_e" => MeasurementSource::ActivePower,
            "q_e" => MeasurementSource::ReactivePower,
            _ => return None,
        })
    }
}

impl MachineData {
    /// The field named `name` (one of [`MACHINE_DATA_FIELDS`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "omega_0" => self.omega_0,
            "h" => self.h,
            "d" => self.d,
            "x_d" => self.x_d,
            "x_d_prime" => self.x_d_prime,
            "x_q" => self.x_q,
            "x_q_prime" => self.x_q_prime,
            "r_a" => self.r_a,
            "t_do_prime" => self.t_do_prime,
            "t_qo_prime" => self.t_qo_prime,
            "k_e" => self.k_e,
            "p_m" => self.p_m,
            "e_q_prime" => self.e_q_prime,
            "x_d_dprime" => self.x_d_dprime,
            "x_l" => self.x_l,
            "t_do_dprime" => self.t_do_dprime,
            "t_qo_dprime" => self.t_qo_dprime,
            "s_1_0" => self.s_1_0,
            "s_1_2" => self.s_1_2,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_declared_name_resolves() {
        let d = MachineData::default();
        for f in MACHINE_DATA_FIELDS {
            assert!(d.get(f).is_some(), "MachineData::get({f})");
        }
        assert!(d.get("x_dd").is_none());
        for f in MEASUREMENT_FIELDS {
            assert!(
                MeasurementSource::of(f).is_some(),
                "MeasurementSource::of({f})"
            );
        }
    }
}

/// Steady state of a machine delivering terminal current `i_t` at terminal voltage
/// `v_t` (both network frame), besides the state vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SteadyState {
    /// q-axis transient EMF `E'_q` (a state, or the classical model's constant).
    pub e_q_prime: f64,
    /// d-axis transient EMF `E'_d` (0 unless the model has it).
    pub e_d_prime: f64,
    /// q-axis source the network sees behind the source reactance
    /// ([`MachineModel::SOURCE_REACTANCE`]): `E'_q`, or GENROU's/GENSAL's `psi''_d`.
    pub e_q_source: f64,
    /// d-axis source the network sees behind the source reactance.
    pub e_d_source: f64,
    /// EMF behind `x_d`.
    pub e_q: f64,
    /// Field voltage holding the steady state.
    pub e_f: f64,
    /// Machine-frame current, d axis.
    pub i_d: f64,
    /// Machine-frame current, q axis.
    pub i_q: f64,
    /// Machine-frame terminal voltage, d axis.
    pub v_d: f64,
    /// Machine-frame terminal voltage, q axis.
    pub v_q: f64,
    /// Electrical power at the source behind `x'_d`.
    pub p_e: f64,
    /// Reactive power at the source behind `x'_d`.
    pub q_e: f64,
    /// How the state was found (closed form, or Newton's method and its residual).
    pub solve: SteadySolve,
}

/// How a generated steady state was found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SteadySolve {
    /// Newton iterations taken (0: the model's closed form, exact by construction,
    /// with no residual kernel to evaluate).
    pub iterations: u32,
    /// Largest absolute entry of the steady-state residual (every state derivative but
    /// the speed's, and the stator equations) at the returned state; 0 for a closed form.
    pub residual: f64,
    /// Whether the residual met the tolerance [`STEADY_STATE_TOL`] (always for a closed
    /// form). When not, the state returned is the best iterate.
    pub converged: bool,
}

/// Tolerance of the generated Newton steady states (largest residual entry).
pub const STEADY_STATE_TOL: f64 = 1e-12;

/// Largest number of Newton iterations of a generated steady state.
pub const STEADY_STATE_MAX_ITER: u32 = 20;

/// Field names of [`SteadyState`], the components of a `steady_state` kernel's `aux`.
pub const STEADY_STATE_FIELDS: &[&str] = &[
    "e_q_prime",
    "e_d_prime",
    "e_q_source",
    "e_d_source",
    "e_q",
    "e_f",
    "i_d",
    "i_q",
    "v_d",
    "v_q",
    "p_e",
    "q_e",
];

/// One component of the source `[e_q, e_d]` behind `x'_d` that a machine presents to
/// the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Zero.
    Zero,
    /// The state of this index.
    State(usize),
    /// The [`MachineData`] field of this name (constant).
    Data(&'static str),
    /// The output of this index; it depends on the network currents, so the plant
    /// carries it as an algebraic unknown.
    Output(usize),
    /// The output of this index, affine in the states alone (no currents; modelgen
    /// checks it, and that it reads at most [`MAX_AFFINE_TERMS`] states): the plant
    /// evaluates it from the states with its constant derivative row, no unknown.
    StateAffine(usize),
}

/// Most states a [`Source::StateAffine`] output may read.
pub const MAX_AFFINE_TERMS: usize = 4;

/// A machine model: states, parameters and kernels (generated; see `docs/ir.md`).
///
/// Kernels are the generated functions of the model's group; matrices are column-major.
pub trait MachineModel {
    /// The modelgen group.
    const GROUP: &'static str;
    /// State names, in state order.
    const STATE_NAMES: &'static [&'static str];
    /// Output names, in output order.
    const OUTPUT_NAMES: &'static [&'static str];
    /// Whether the model takes the field voltage `E_f` as input.
    const HAS_FIELD: bool;
    /// The source `[e_q, e_d]` seen by the network behind `r_a + j x`.
    const SOURCE: [Source; 2];
    /// The [`MachineData`] field that is the source reactance `x`: `x_d_prime` (the
    /// transient models), `x_d_dprime` (GENROU, GENSAL).
    const SOURCE_REACTANCE: &'static str;
    /// Index of the rotor angle `delta` (rad) among the states.
    const DELTA: usize;
    /// Index of the speed deviation `omega_dev` (rad/s) among the states.
    const OMEGA_DEV: usize;
    /// Index of the electrical power `p_e` among the outputs.
    const P_E: usize;
    /// Index of the reactive power `q_e` among the outputs.
    const Q_E: usize;
    /// State vector.
    type X: Buf;
    /// Parameters of `rhs`, `outputs` and their Jacobians.
    type P: Buf;
    /// Outputs.
    type Y: Buf;
    /// `d dx / d x`.
    type DxDx: Buf;
    /// `d dx / d net`.
    type DxDnet: Buf;
    /// `d y / d x`.
    type DyDx: Buf;
    /// `d y / d net`.
    type DyDnet: Buf;
    /// Number of states.
    const N_STATES: usize = Self::STATE_NAMES.len();
    /// Number of outputs.
    const N_OUTPUTS: usize = Self::OUTPUT_NAMES.len();
    /// The parameter vector from the machine's data, by name.
    fn params(data: &MachineData) -> Self::P;
    /// State derivative; `e_f` is ignored without [`MachineModel::HAS_FIELD`].
    fn rhs(x: &Self::X, e_f: f64, net: &[f64; 2], p: &Self::P, dx: &mut Self::X);
    /// Jacobians of [`MachineModel::rhs`] (`d_dx_d_u` is zero without a field input).
    fn rhs_jacobian(
        x: &Self::X,
        e_f: f64,
        net: &[f64; 2],
        p: &Self::P,
        d_dx_d_x: &mut Self::DxDx,
        d_dx_d_u: &mut Self::X,
        d_dx_d_net: &mut Self::DxDnet,
    );
    /// Electrical outputs.
    fn outputs(x: &Self::X, net: &[f64; 2], p: &Self::P, y: &mut Self::Y);
    /// Jacobians of [`MachineModel::outputs`].
    fn outputs_jacobian(
        x: &Self::X,
        net: &[f64; 2],
        p: &Self::P,
        d_y_d_x: &mut Self::DyDx,
        d_y_d_net: &mut Self::DyDnet,
    );
    /// Steady state at terminal voltage `v_t` and current `i_t` (network frame,
    /// `[re, im]`): the state vector and the quantities of [`SteadyState`] (with
    /// [`SteadyState::solve`] saying whether a Newton refinement converged).
    fn steady_state(data: &MachineData, v_t: &[f64; 2], i_t: &[f64; 2]) -> (Self::X, SteadyState);
}

/// An excitation control law `E_f = num / den` (generated; see `docs/ir.md`).
pub trait ControlLaw {
    /// The modelgen group.
    const GROUP: &'static str;
    /// Names of the machine states the law reads, in the order of its `x` input.
    const STATE_NAMES: &'static [&'static str];
    /// Names of the measurements, in the order of its `meas` input.
    const MEASUREMENT_NAMES: &'static [&'static str];
    /// Whether `E_f` depends on the current rates `j_d`, `j_q`.
    const MEASURES_RATES: bool;
    /// The law's state input.
    type X: Buf;
    /// The law's measurement input.
    type M: Buf;
    /// Parameters.
    type P: Buf;
    /// Gains and target.
    type K: Buf;
    /// `d [num, den] / d x`.
    type DfDx: Buf;
    /// `d [num, den] / d meas`.
    type DfDm: Buf;
    /// Parameters from the machine's data, by name.
    fn params(data: &MachineData) -> Self::P;
    /// Gains from [`LawGains`], by name.
    fn gains(g: &LawGains) -> Self::K;
    /// Measurements from [`Measurements`], by name.
    fn measurements(m: &Measurements) -> Self::M;
    /// Unlimited field voltage as `[num, den]`.
    fn field_voltage(x: &Self::X, meas: &Self::M, k: &Self::K, p: &Self::P, e_f: &mut [f64; 2]);
    /// Jacobians of [`ControlLaw::field_voltage`].
    fn field_voltage_jacobian(
        x: &Self::X,
        meas: &Self::M,
        k: &Self::K,
        p: &Self::P,
        d_e_f_d_x: &mut Self::DfDx,
        d_e_f_d_meas: &mut Self::DfDm,
    );
}

/// Solves `a z = b` in place (`a` column-major `n x n`, `n = b.len()`; `b` becomes `z`)
/// by Gaussian elimination with partial pivoting. Allocation-free; returns `false`
/// (leaving `b` unspecified) for a wrong size or a singular or non-finite pivot.
pub fn solve_dense(a: &mut [f64], b: &mut [f64]) -> bool {
    let n = b.len();
    if a.len() != n * n {
        return false;
    }
    for k in 0..n {
        let mut piv = k;
        for r in k + 1..n {
            if a[r + n * k].abs() > a[piv + n * k].abs() {
                piv = r;
            }
        }
        let pv = a[piv + n * k];
        if pv == 0.0 || !pv.is_finite() {
            return false;
        }
        if piv != k {
            for c in 0..n {
                a.swap(k + n * c, piv + n * c);
            }
            b.swap(k, piv);
        }
        for r in k + 1..n {
            let f = a[r + n * k] / pv;
            if f != 0.0 {
                for c in k..n {
                    a[r + n * c] -= f * a[k + n * c];
                }
                b[r] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for c in k + 1..n {
            s -= a[k + n * c] * b[c];
        }
        b[k] = s / a[k + n * k];
    }
    b.iter().all(|v| v.is_finite())
}

/// Newton's method on `r(z) = 0` from `z` (in place): `eval(z, r, jac)` writes the
/// residual and its Jacobian (column-major, `dr/dz`); `r`, `jac` and `step` are the
/// caller's buffers (`r.len() = step.len() = z.len()`, `jac.len() = z.len()^2`).
/// Stops when the largest residual entry is below `tol` or after `max_iter` steps and
/// leaves in `z` the iterate with the smallest residual; never panics.
#[allow(clippy::too_many_arguments)]
pub fn newton(
    z: &mut [f64],
    r: &mut [f64],
    jac: &mut [f64],
    step: &mut [f64],
    best: &mut [f64],
    tol: f64,
    max_iter: u32,
    mut eval: impl FnMut(&[f64], &mut [f64], &mut [f64]),
) -> SteadySolve {
    let norm = |r: &[f64]| {
        r.iter().fold(0.0_f64, |m, v| {
            if v.is_nan() {
                f64::INFINITY
            } else {
                m.max(v.abs())
            }
        })
    };
    eval(z, r, jac);
    let mut res = norm(r);
    best.copy_from_slice(z);
    let mut best_res = res;
    let mut it = 0;
    while it < max_iter && res >= tol {
        step.copy_from_slice(r);
        if !solve_dense(jac, step) {
            break;
        }
        for (zi, s) in z.iter_mut().zip(step.iter()) {
            *zi -= s;
        }
        it += 1;
        eval(z, r, jac);
        res = norm(r);
        if res < best_res {
            best_res = res;
            best.copy_from_slice(z);
        }
    }
    z.copy_from_slice(best);
    SteadySolve {
        iterations: it,
        residual: best_res,
        converged: best_res < tol,
    }
}

#[cfg(test)]
mod newton_tests {
    use super::*;

    #[test]
    fn dense_solve_with_pivoting() {
        // [[0, 2], [3, 1]] z = [4, 5] -> z = [1, 2] (needs a row swap).
        let mut a = [0.0, 3.0, 2.0, 1.0];
        let mut b = [4.0, 5.0];
        assert!(solve_dense(&mut a, &mut b));
        assert!((b[0] - 1.0).abs() < 1e-15 && (b[1] - 2.0).abs() < 1e-15);
        let mut sing = [1.0, 2.0, 2.0, 4.0];
        assert!(!solve_dense(&mut sing, &mut [1.0, 1.0]));
        assert!(!solve_dense(&mut [1.0; 3], &mut [1.0, 1.0]));
    }

    #[test]
    fn newton_converges_and_reports_failure() {
        let circle = |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            // x^2 + y^2 = 2, x = y.
            r[0] = z[0] * z[0] + z[1] * z[1] - 2.0;
            r[1] = z[0] - z[1];
            j.copy_from_slice(&[2.0 * z[0], 1.0, 2.0 * z[1], -1.0]);
        };
        let (mut r, mut j, mut s, mut b) = ([0.0; 2], [0.0; 4], [0.0; 2], [0.0; 2]);
        let mut z = [2.0, 0.5];
        let rep = newton(&mut z, &mut r, &mut j, &mut s, &mut b, 1e-13, 30, circle);
        assert!(rep.converged && rep.iterations > 2, "{rep:?}");
        assert!((z[0] - 1.0).abs() < 1e-13 && (z[1] - 1.0).abs() < 1e-13);
        // No root: x^2 + 1 = 0.
        let none = |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            r[0] = z[0] * z[0] + 1.0;
            j[0] = 2.0 * z[0];
        };
        let (mut r, mut j, mut s, mut b) = ([0.0; 1], [0.0; 1], [0.0; 1], [0.0; 1]);
        let mut z = [0.3];
        let rep = newton(&mut z, &mut r, &mut j, &mut s, &mut b, 1e-13, 20, none);
        assert!(!rep.converged && rep.residual >= 1.0, "{rep:?}");
    }
}
