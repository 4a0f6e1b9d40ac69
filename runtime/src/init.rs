//! Machine initial states from a load flow, and the controller's target angles.
//!
//! Given a machine's terminal voltage `V_t` and current `I_t = conj((P + jQ)/V_t)`
//! (network frame), the steady state of its model comes from the model's generated
//! `steady_state` kernel (derived in `modelgen/dfl_modelgen/models.py` beside the
//! model's equations), in the machine's d-q frame with the convention
//! `X_d + j X_q = j X e^{-j delta}` ([`crate::network::to_dq`]):
//!
//! - classical and one-axis: `E' = V_t + (r_a + j x'_d) I_t`, `delta = arg E'`,
//!   `E'_q = |E'|`;
//! - two-axis: `delta = arg(V_t + (r_a + j x_q) I_t)` (the q axis),
//!   `E'_q = V_q + x'_d I_d + r_a I_q`, `E'_d = V_d - x'_q I_q + r_a I_d`;
//!
//! and in every case `E_f = E_q = E'_q + (x_d - x'_d) I_d` (so `dE'_q/dt = 0`), with
//! `I_d > 0` for an over-excited machine. Speeds start at `omega_dev = 0`. With a stator
//! resistance the electrical power `p_e` is the air-gap power `P_t + r_a |I_t|^2`, which
//! is the mechanical power the plant is given (`scenario::build_plant`).

use crate::case::{Case, FaultScenario, Machine, ModelKind, OperatingPoint};
use crate::loadflow::{self, CaseLoadFlow, LoadFlowError, Options};
use crate::models::{MachineModel, machine_data, with_model};
use crate::network::{NetworkError, ReducedNetwork, Stage, from_dq};
use num_complex::Complex64;

/// Steady state of one machine.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineInit {
    /// Machine name.
    pub name: String,
    /// Model the state is for.
    pub model: ModelKind,
    /// Rotor (q-axis) angle in the network frame, rad.
    pub delta: f64,
    /// Speed deviation `omega - omega_0`, rad/s (0).
    pub omega_dev: f64,
    /// q-axis transient EMF `E'_q`.
    pub e_q_prime: f64,
    /// d-axis transient EMF `E'_d` (two-axis only, else 0).
    pub e_d_prime: f64,
    /// q-axis source behind the source reactance that the network sees: `E'_q`, or
    /// GENROU's/GENSAL's `psi''_d` (behind `x''_d`).
    pub e_q_source: f64,
    /// d-axis source that the network sees: `E'_d + (x'_q - x'_d) I_q` (two-axis), 0
    /// (classical and one-axis), `psi''_q` (GENROU, GENSAL).
    pub e_d_source: f64,
    /// EMF behind `x_d`, `E_q = E'_q + (x_d - x'_d) I_d`.
    pub e_q: f64,
    /// Field voltage holding the steady state, `E_f = E_q` (for a classical machine,
    /// the value a flux-decay machine would need; not used by the model).
    pub e_f: f64,
    /// Exciter input `u_f = E_f / k_e`.
    pub u_f: f64,
    /// Field current `I_f = E_q / x_ad` when `x_ad` is given.
    pub i_f: Option<f64>,
    /// Machine-frame stator current components.
    pub i_d: f64,
    /// See `i_d`.
    pub i_q: f64,
    /// Machine-frame terminal voltage components.
    pub v_d: f64,
    /// See `v_d`.
    pub v_q: f64,
    /// Electrical (air-gap) power at the source behind `r_a + j x'_d`:
    /// `E'_q I_q + E'_d I_d + (x'_q - x'_d) I_d I_q` (= terminal `P` + `r_a |I_t|^2`).
    pub p_e: f64,
    /// Reactive power at the source behind `x'_d`: `E'_q I_d - e_d_source I_q`
    /// (`E'_q I_d` for one-axis).
    pub q_e: f64,
    /// Terminal voltage phasor (network frame).
    pub v_t: Complex64,
    /// Terminal current phasor out of the machine (network frame).
    pub i_t: Complex64,
    /// How the generated steady state was found (Newton's residual for GENROU/GENSAL).
    pub solve: dfl_model_api::SteadySolve,
    /// State vector in the generated kernels' order: classical `[delta, omega_dev]`,
    /// one-axis `[delta, omega_dev, e_q_prime]`, two-axis
    /// `[delta, omega_dev, e_q_prime, e_d_prime]`.
    pub state: Vec<f64>,
}

impl MachineInit {
    /// The internal source phasor behind the source reactance in the network frame,
    /// `(e_q_source - j e_d_source) e^{j delta}`, as fed to [`ReducedNetwork::currents`].
    pub fn source(&self) -> Complex64 {
        from_dq(self.e_d_source, self.e_q_source, self.delta)
    }
}

/// Steady state of machine `m` delivering current `i_t` at terminal voltage `v_t`
/// (network frame), from its model's generated `steady_state` kernel (each state's
/// initial value is derived beside its equation in modelgen).
pub fn init_machine(m: &Machine, v_t: Complex64, i_t: Complex64) -> MachineInit {
    // The steady state depends on the reactances only.
    let data = machine_data(m, 0.0, 0.0, 0.0);
    let (vt, it) = ([v_t.re, v_t.im], [i_t.re, i_t.im]);
    let (state, ss, delta, omega_dev) = with_model!(m.model, M => {
        let (x, ss) = M::steady_state(&data, &vt, &it);
        (x.as_ref().to_vec(), ss, x.as_ref()[M::DELTA], x.as_ref()[M::OMEGA_DEV])
    });
    MachineInit {
        name: m.name.clone(),
        model: m.model,
        delta,
        omega_dev,
        e_q_prime: ss.e_q_prime,
        e_d_prime: ss.e_d_prime,
        e_q_source: ss.e_q_source,
        e_d_source: ss.e_d_source,
        e_q: ss.e_q,
        e_f: ss.e_f,
        u_f: ss.e_f / m.k_e,
        i_f: m.x_ad_pu.map(|x| ss.e_q / x),
        i_d: ss.i_d,
        i_q: ss.i_q,
        v_d: ss.v_d,
        v_q: ss.v_q,
        p_e: ss.p_e,
        q_e: ss.q_e,
        v_t,
        i_t,
        solve: ss.solve,
        state,
    }
}

/// Initialization failures.
#[derive(Debug, thiserror::Error)]
pub enum InitError {
    /// The load flow failed.
    #[error(transparent)]
    LoadFlow(#[from] LoadFlowError),
    /// Building or reducing the network failed.
    #[error(transparent)]
    Network(#[from] NetworkError),
    /// A case lookup failed.
    #[error(transparent)]
    Case(#[from] crate::case::CaseError),
    /// A machine's steady state did not converge at its load-flow point.
    #[error(
        "machine {machine} ({model} model): no steady state at its load-flow point (V_t = {v_t}, I_t = {i_t}): Newton's method left a residual of {residual:e} after {iterations} iterations"
    )]
    SteadyState {
        machine: String,
        model: &'static str,
        v_t: Complex64,
        i_t: Complex64,
        residual: f64,
        iterations: u32,
    },
}

/// An equilibrium of the whole system in one stage.
#[derive(Debug, Clone)]
pub struct Equilibrium {
    /// Operating point name.
    pub operating_point: String,
    /// The load flow it came from.
    pub load_flow: CaseLoadFlow,
    /// Per machine, case order.
    pub machines: Vec<MachineInit>,
    /// The stage's network reduced to internal nodes and the infinite bus; `None` from
    /// [`equilibrium_with`] without the reduction (the unreduced network form needs
    /// none, and at a thousand buses the dense reduction is most of the preparation).
    pub reduced: Option<ReducedNetwork>,
    /// Infinite-bus voltage phasor.
    pub infinite_voltage: Complex64,
}

impl Equilibrium {
    /// Source phasors for [`ReducedNetwork::currents`]: machines, then the infinite bus.
    pub fn sources(&self) -> Vec<Complex64> {
        self.machines
            .iter()
            .map(MachineInit::source)
            .chain(std::iter::once(self.infinite_voltage))
            .collect()
    }

    /// Rotor angles relative to the infinite bus, degrees.
    pub fn deltas_deg(&self) -> Vec<f64> {
        let theta = self.infinite_voltage.arg();
        self.machines
            .iter()
            .map(|m| (m.delta - theta).to_degrees())
            .collect()
    }
}

/// The equilibrium of `case` at operating point `op` in configuration `stage`: a load
/// flow with the machines' `P_m`, `|V_t|`, then each machine's steady state, and the
/// stage's reduced network.
pub fn equilibrium(
    case: &Case,
    op: &OperatingPoint,
    stage: &Stage,
) -> Result<Equilibrium, InitError> {
    equilibrium_with(case, op, stage, &Options::default(), true)
}

/// [`equilibrium`] with load-flow options `opts` (e.g. sparse Newton steps), and the
/// Kron reduction only when `reduce`. Each machine's steady state needs only its own
/// terminal voltage and current from the load flow ([`init_machine`]), never the
/// reduced network, so the equilibrium is the same either way.
pub fn equilibrium_with(
    case: &Case,
    op: &OperatingPoint,
    stage: &Stage,
    opts: &Options,
    reduce: bool,
) -> Result<Equilibrium, InitError> {
    case.require_dynamics()?;
    // Constant-power loads as admittances at the solved voltage, machine data on the
    // system base, the slack machine's P_m solved (loadflow::transient_case): the
    // converted case's operating point (the set points whose P the load flow solved).
    if loadflow::needs_transient_conversion(case) {
        let (converted, lf) = loadflow::transient_case_and_flow(case, &op.name, opts)?;
        let op = converted.operating_point(&op.name)?.clone();
        let mut eq =
            equilibrium_of_transient_case(&converted, &op, stage, opts, reduce, lf.as_ref())?;
        // The converted case holds its slack where the given case's moved to: the
        // equilibrium says where that was.
        if let Some(moved) = lf.and_then(|lf| lf.slack_moved) {
            eq.load_flow.slack_moved.get_or_insert(moved);
        }
        return Ok(eq);
    }
    equilibrium_of_transient_case(case, op, stage, opts, reduce, None)
}

/// [`equilibrium_with`] of a case that is already the transient simulation's
/// ([`loadflow::transient_case_with`] of the same operating point): no second
/// conversion, so one load flow less; its load flow started from `warm` (a load flow of
/// the same operating point, [`loadflow::solve_case_from`]) when given.
pub fn equilibrium_of_transient_case(
    case: &Case,
    op: &OperatingPoint,
    stage: &Stage,
    opts: &Options,
    reduce: bool,
    warm: Option<&loadflow::CaseLoadFlow>,
) -> Result<Equilibrium, InitError> {
    case.require_dynamics()?;
    let load_flow = loadflow::solve_case_from(case, op, stage, opts, warm)?;
    let machines: Vec<MachineInit> = case
        .machines
        .iter()
        .zip(&load_flow.machines)
        .map(|(m, t)| init_machine(m, t.v, t.i))
        .collect();
    if let Some(mi) = machines.iter().find(|mi| !mi.solve.converged) {
        return Err(InitError::SteadyState {
            machine: mi.name.clone(),
            model: mi.model.name(),
            v_t: mi.v_t,
            i_t: mi.i_t,
            residual: mi.solve.residual,
            iterations: mi.solve.iterations,
        });
    }
    let reduced = if reduce {
        Some(load_flow.network.reduce()?)
    } else {
        None
    };
    let infinite_voltage = load_flow.network.infinite_voltage();
    Ok(Equilibrium {
        operating_point: op.name.clone(),
        load_flow,
        machines,
        reduced,
        infinite_voltage,
    })
}

/// Pre-fault initial state: the equilibrium of the intact network at operating point
/// `op_name`.
pub fn initialize(case: &Case, op_name: &str) -> Result<Equilibrium, InitError> {
    equilibrium(case, case.operating_point(op_name)?, &Stage::Intact)
}

/// The controller's target `delta_0` per machine (rad, network frame): the rotor
/// angles of the post-fault network's equilibrium with the same `P_m`, `|V_t|` (the
/// circuit open for sequence II, the intact network for sequence I).
pub fn post_fault_target(
    case: &Case,
    op_name: &str,
    fault: &FaultScenario,
) -> Result<Vec<f64>, InitError> {
    let eq = equilibrium(
        case,
        case.operating_point(op_name)?,
        &fault.post_fault_stage(),
    )?;
    Ok(eq.machines.iter().map(|m| m.delta).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{CircuitRef, Network, to_dq};
    use approx::assert_relative_eq;

    /// The state is an equilibrium of the reduced-network model: currents from the
    /// reduced network with the initial sources equal the machine's, P_e = P_m,
    /// E_f = E_q, and (one-axis) the pair formulas of docs/physics.md, "Conventions", agree.
    fn check_equilibrium(case: &Case, eq: &Equilibrium) {
        let sources = eq.sources();
        let cur = eq.reduced.as_ref().unwrap().currents(&sources);
        let op = case.operating_point(&eq.operating_point).unwrap();
        for (k, (m, mi)) in case.machines.iter().zip(&eq.machines).enumerate() {
            let (i_d, i_q) = to_dq(cur[k], mi.delta);
            assert_relative_eq!(i_d, mi.i_d, epsilon = 1e-10);
            assert_relative_eq!(i_q, mi.i_q, epsilon = 1e-10);
            let xqp = match m.model {
                ModelKind::TwoAxis => m.x_q_prime(),
                _ => m.x_d_prime_pu,
            };
            let p_e = mi.e_d_prime * i_d + mi.e_q_prime * i_q + (xqp - m.x_d_prime_pu) * i_d * i_q;
            // Air-gap power = terminal P + the stator loss r_a |I|^2.
            let p_m = op.setpoint(&m.name).unwrap().p_m_pu + m.r_a_pu * (i_d * i_d + i_q * i_q);
            assert_relative_eq!(p_e, p_m, epsilon = 1e-10);
            // Stator equations with r_a (two-axis form; x'_q = x'_d otherwise).
            assert_relative_eq!(
                mi.v_d,
                mi.e_d_prime + xqp * i_q - m.r_a_pu * i_d,
                epsilon = 1e-10
            );
            assert_relative_eq!(
                mi.v_q,
                mi.e_q_prime - m.x_d_prime_pu * i_d - m.r_a_pu * i_q,
                epsilon = 1e-10
            );
            assert_relative_eq!(mi.p_e, p_m, epsilon = 1e-10);
            // Terminal Q from the load flow equals the machine-frame one.
            assert_relative_eq!(
                mi.v_q * i_d - mi.v_d * i_q,
                eq.load_flow.machines[k].s.im,
                epsilon = 1e-10
            );
            // dE'_q/dt = 0.
            let e_q = mi.e_q_prime + (m.x_d_pu - m.x_d_prime_pu) * i_d;
            assert_relative_eq!(e_q, mi.e_f, epsilon = 1e-10);
            if m.model == ModelKind::TwoAxis {
                // dE'_d/dt = 0.
                assert_relative_eq!(
                    mi.e_d_prime,
                    (m.x_q() - m.x_q_prime()) * i_q,
                    epsilon = 1e-10
                );
            } else {
                // Pair formulas of docs/physics.md, "Conventions" (E'_d = 0 everywhere).
                let n = sources.len();
                let (mut iq, mut id) = (0.0, 0.0);
                for jx in 0..n {
                    let (e_j, d_j) = if jx < case.machines.len() {
                        (eq.machines[jx].e_q_prime, eq.machines[jx].delta)
                    } else {
                        (eq.infinite_voltage.norm(), eq.infinite_voltage.arg())
                    };
                    let dij = mi.delta - d_j;
                    let red = eq.reduced.as_ref().unwrap();
                    let (g, b) = (red.g[(k, jx)], red.b[(k, jx)]);
                    iq += e_j * (g * dij.cos() + b * dij.sin());
                    id += e_j * (g * dij.sin() - b * dij.cos());
                }
                assert_relative_eq!(iq, mi.i_q, epsilon = 1e-10);
                assert_relative_eq!(id, mi.i_d, epsilon = 1e-10);
                assert_relative_eq!(mi.q_e, mi.e_q_prime * id, epsilon = 1e-10);
            }
        }
        // Terminal voltages recovered from the reduction equal the load flow's.
        let vt = eq.reduced.as_ref().unwrap().terminal_voltages(&sources);
        for (v, t) in vt.iter().zip(&eq.load_flow.machines) {
            assert_relative_eq!((v - t.v).norm(), 0.0, epsilon = 1e-10);
        }
        // The infinite bus absorbs what the load flow's slack says.
        let n = sources.len();
        let s_inf = eq.infinite_voltage * cur[n - 1].conj();
        assert_relative_eq!(
            (s_inf - eq.load_flow.slack_power).norm(),
            0.0,
            epsilon = 1e-10
        );
    }

    #[test]
    fn study_initial_states_are_equilibria() {
        let case = Case::default_study();
        for op in ["I", "II"] {
            let eq = initialize(&case, op).unwrap();
            check_equilibrium(&case, &eq);
            let opd = case.operating_point(op).unwrap();
            println!("operating point {op}:");
            for (mi, d) in eq.machines.iter().zip(eq.deltas_deg()) {
                let seed = opd.setpoint(&mi.name).unwrap().delta_deg.unwrap();
                println!(
                    "  {}: delta = {d:.4}° (seed prints {seed}°), E'_q = {:.6}, E_f = {:.6}, \
                     P_e = {:.6}, Q_e = {:.6}, I_d = {:.6}, I_q = {:.6}, Q_t = {:.6}",
                    mi.name,
                    mi.e_q_prime,
                    mi.e_f,
                    mi.p_e,
                    mi.q_e,
                    mi.i_d,
                    mi.i_q,
                    mi.v_q * mi.i_d - mi.v_d * mi.i_q
                );
                assert!(mi.e_f > -3.0 && mi.e_f < 6.0);
            }
        }
    }

    #[test]
    fn lossy_case_with_loads_is_equilibrium() {
        let mut case = Case::default_study();
        case.lines[1].r_pu = 0.04;
        case.lines[0].b_shunt_pu = 0.2;
        case.loads.push(crate::case::Load {
            name: None,
            bus: "H1".into(),
            p_pu: 0.3,
            q_pu: 0.1,
            model: Default::default(),
        });
        for op in ["I", "II"] {
            let eq = initialize(&case, op).unwrap();
            assert!(eq.reduced.as_ref().unwrap().g.abs().max() > 1e-3);
            check_equilibrium(&case, &eq);
        }
    }

    #[test]
    fn two_axis_equilibria() {
        let mut case = Case::default_study();
        for m in &mut case.machines {
            m.model = ModelKind::TwoAxis;
        }
        for op in ["I", "II"] {
            let eq = initialize(&case, op).unwrap();
            check_equilibrium(&case, &eq);
            for mi in &eq.machines {
                // Round-rotor default: x_q = x_d, so E_q I_q = P_e at steady state.
                assert!(mi.e_d_prime.abs() > 1e-3);
                assert_eq!(mi.state.len(), 4);
            }
        }
        // Also with x'_q != x'_d (source depends on I_q).
        for m in &mut case.machines {
            m.x_q_prime_pu = Some(0.5);
        }
        let eq = initialize(&case, "I").unwrap();
        check_equilibrium(&case, &eq);
    }

    #[test]
    fn stator_resistance_equilibria() {
        for model in [ModelKind::Classical, ModelKind::OneAxis, ModelKind::TwoAxis] {
            let mut case = Case::default_study();
            case.lines[1].r_pu = 0.03;
            for (k, m) in case.machines.iter_mut().enumerate() {
                m.model = model;
                m.r_a_pu = 0.01 + 0.02 * k as f64;
                m.x_q_prime_pu = Some(0.45);
            }
            for op in ["I", "II"] {
                let eq = initialize(&case, op).unwrap();
                check_equilibrium(&case, &eq);
                let lossless = {
                    let mut c = case.clone();
                    c.machines.iter_mut().for_each(|m| m.r_a_pu = 0.0);
                    initialize(&c, op).unwrap()
                };
                // r_a moves the internal EMF (and the angle) but not the load flow.
                for (a, b) in eq.machines.iter().zip(&lossless.machines) {
                    assert_relative_eq!((a.v_t - b.v_t).norm(), 0.0, epsilon = 1e-10);
                    assert!((a.delta - b.delta).abs() > 1e-4, "{model:?}");
                }
            }
        }
    }

    #[test]
    fn two_axis_reduces_to_one_axis() {
        let one = initialize(&Case::default_study(), "I").unwrap();
        let mut case = Case::default_study();
        for m in &mut case.machines {
            m.model = ModelKind::TwoAxis;
            m.x_q_pu = Some(m.x_d_prime_pu);
            m.x_q_prime_pu = Some(m.x_d_prime_pu);
        }
        let two = initialize(&case, "I").unwrap();
        for (a, b) in one.machines.iter().zip(&two.machines) {
            assert_relative_eq!(a.delta, b.delta, epsilon = 1e-13);
            assert_relative_eq!(a.e_q_prime, b.e_q_prime, epsilon = 1e-13);
            assert_relative_eq!(b.e_d_prime, 0.0, epsilon = 1e-13);
            assert_relative_eq!(a.e_f, b.e_f, epsilon = 1e-13);
        }
    }

    #[test]
    fn two_bus_analytic_init() {
        let case = crate::loadflow::tests::two_bus();
        let eq = initialize(&case, "A").unwrap();
        let m = &eq.machines[0];
        // E' V / (x'_d + x) sin(delta) = P for the SMIB.
        let x = 0.3 + 0.1 + 0.4;
        assert_relative_eq!(m.e_q_prime * m.delta.sin() / x, 0.8, epsilon = 1e-12);
        // Q_e = (E'^2 - E' V cos delta) / x = E'_q I_d.
        let q = (m.e_q_prime.powi(2) - m.e_q_prime * m.delta.cos()) / x;
        assert_relative_eq!(m.q_e, q, epsilon = 1e-12);
        // Over-excited (Q > 0) means I_d > 0.
        assert!(eq.load_flow.machines[0].s.im > 0.0 && m.i_d > 0.0);
        assert_relative_eq!(m.e_f, m.e_q_prime + 1.5 * m.i_d, epsilon = 1e-14);
        // Reduced network of an SMIB: B_12 = 1/x.
        assert_relative_eq!(
            eq.reduced.as_ref().unwrap().b[(0, 1)],
            1.0 / x,
            epsilon = 1e-12
        );
        check_equilibrium(&case, &eq);
    }

    #[test]
    fn under_excited_machine_has_negative_i_d() {
        let mut case = crate::loadflow::tests::two_bus();
        case.operating_points[0].machines[0].v_t_pu = 0.9;
        case.operating_points[0].machines[0].p_m_pu = 0.2;
        let eq = initialize(&case, "A").unwrap();
        assert!(eq.load_flow.machines[0].s.im < 0.0);
        assert!(eq.machines[0].i_d < 0.0);
        check_equilibrium(&case, &eq);
    }

    #[test]
    fn alternative_double_circuit_reading() {
        // "Each circuit x12": circuits = 2, x_pu = 0.55.
        let text = crate::case::DEFAULT_CASE
            .replace("x_pu = 1.1\ncircuits = 2", "x_pu = 0.55\ncircuits = 2");
        assert_ne!(text, crate::case::DEFAULT_CASE);
        let case = Case::from_toml_str(&text).unwrap();
        case.validate().unwrap();
        for op in ["I", "II"] {
            let eq = initialize(&case, op).unwrap();
            check_equilibrium(&case, &eq);
            println!(
                "each-circuit-x12 reading, op {op}: delta = {:?}°",
                eq.deltas_deg()
            );
        }
    }

    #[test]
    fn post_fault_targets() {
        let case = Case::default_study();
        let perm = case.fault("near-h1-0.66").unwrap();
        let temp = case.fault("reclose-1.2").unwrap();
        for op in ["I", "II"] {
            let pre = initialize(&case, op).unwrap();
            let d_perm = post_fault_target(&case, op, perm).unwrap();
            let d_temp = post_fault_target(&case, op, temp).unwrap();
            for (k, m) in pre.machines.iter().enumerate() {
                assert_relative_eq!(d_temp[k], m.delta, epsilon = 1e-12);
            }
            // With one circuit open the post-fault equilibrium is itself an equilibrium
            // of the post-fault reduced network.
            let stage = Stage::CircuitOpen(CircuitRef {
                line: "H1-H2".into(),
                circuit: 1,
            });
            let post = equilibrium(&case, case.operating_point(op).unwrap(), &stage).unwrap();
            check_equilibrium(&case, &post);
            let degs: Vec<f64> = d_perm.iter().map(|d| d.to_degrees()).collect();
            println!(
                "op {op}: pre-fault delta = {:?}°, post-fault (one H1-H2 circuit open) delta_0 = {:?}°, E_f post = {:?}",
                pre.deltas_deg(),
                degs,
                post.machines.iter().map(|m| m.e_f).collect::<Vec<_>>()
            );
            let n = Network::new(&case, &stage).unwrap();
            assert_eq!(n.branches().len(), 5);
        }
    }
}
