//! Generator reactive-power limits in the load flow: a PV bus whose machines would need
//! more (less) reactive power than their limits allow becomes a PQ bus holding the sum
//! of the limits, and goes back to PV when its voltage recovers past the set point (at
//! the upper limit: `|V|` above it; at the lower: below it). All violations of a round
//! switch at once and the load flow is solved again from the last voltages, as
//! MATPOWER's `ENFORCE_Q_LIMS = 1` does, until no bus switches. The slack bus is not
//! limited.

use super::{BusSpec, LoadFlowError, Options, Solution, solve_from};
use crate::network::Network;

/// Switching rounds allowed before the limits are declared not to settle.
pub const MAX_ROUNDS: usize = 50;

/// A violation smaller than this (p.u. of reactive power) does not switch a bus.
const Q_TOLERANCE: f64 = 1e-9;

/// A voltage this close to the set point (p.u.) does not switch a limited bus back.
const V_TOLERANCE: f64 = 1e-9;

/// Which reactive limit a bus (and its machines) ended on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// The upper limit (`q_max_mvar`).
    Max,
    /// The lower limit (`q_min_mvar`).
    Min,
}

impl Limit {
    /// `q_max` or `q_min`.
    pub fn name(self) -> &'static str {
        match self {
            Limit::Max => "q_max",
            Limit::Min => "q_min",
        }
    }
}

/// The reactive limits of one PV bus, as limits on its net injection (the machines'
/// limits summed, less the bus's constant-power load), p.u. on the system base
/// (infinite where a machine on it has no limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusLimits {
    /// Node index.
    pub node: usize,
    /// Lower limit of the injected `Q`.
    pub q_min: f64,
    /// Upper limit of the injected `Q`.
    pub q_max: f64,
}

/// Solves the load flow with `specs`, switching the PV buses of `limits` between PV and
/// PQ at their limits. Returns the solution and, per entry of `limits`, the limit it
/// ended on (`None`: it holds its voltage).
pub fn solve_limited(
    net: &Network,
    specs: &[BusSpec],
    limits: &[BusLimits],
    opts: &Options,
) -> Result<(Solution, Vec<Option<Limit>>), LoadFlowError> {
    solve_limited_from(net, specs, limits, opts, None, None)
}

/// [`solve_limited`] from the voltages `start` (indexed like [`Network::nodes`]) and
/// the limits `initial` (per entry of `limits`) of a load flow of the same system: a
/// warm start that a solution of the same data leaves in one round.
pub fn solve_limited_from(
    net: &Network,
    specs: &[BusSpec],
    limits: &[BusLimits],
    opts: &Options,
    start: Option<Vec<num_complex::Complex64>>,
    initial: Option<Vec<Option<Limit>>>,
) -> Result<(Solution, Vec<Option<Limit>>), LoadFlowError> {
    let mut specs = specs.to_vec();
    let pv: Vec<(f64, f64)> = limits
        .iter()
        .map(|b| match specs[b.node] {
            BusSpec::Pv { p, v } => Ok((p, v)),
            _ => Err(LoadFlowError::BadSpec {
                bus: net.nodes()[b.node].name.clone(),
                message: "reactive limits are for PV buses".into(),
            }),
        })
        .collect::<Result<_, _>>()?;
    let mut state: Vec<Option<Limit>> = vec![None; limits.len()];
    if let Some(init) = initial.filter(|i| i.len() == limits.len()) {
        for (i, b) in limits.iter().enumerate() {
            let (p, _) = pv[i];
            state[i] = init[i];
            match init[i] {
                None => {}
                Some(Limit::Max) => specs[b.node] = BusSpec::Pq { p, q: b.q_max },
                Some(Limit::Min) => specs[b.node] = BusSpec::Pq { p, q: b.q_min },
            }
        }
    }
    let mut start = start;
    for _ in 0..MAX_ROUNDS {
        let sol = solve_from(net, &specs, opts, start.as_deref())?;
        let mut switched = false;
        for (i, b) in limits.iter().enumerate() {
            let (p, v_set) = pv[i];
            let q = sol.injections[b.node].im;
            let v = sol.voltages[b.node].norm();
            let next = match state[i] {
                None if q > b.q_max + Q_TOLERANCE => Some(Limit::Max),
                None if q < b.q_min - Q_TOLERANCE => Some(Limit::Min),
                Some(Limit::Max) if v > v_set + V_TOLERANCE => None,
                Some(Limit::Min) if v < v_set - V_TOLERANCE => None,
                s => s,
            };
            if next != state[i] {
                switched = true;
                state[i] = next;
                specs[b.node] = match next {
                    None => BusSpec::Pv { p, v: v_set },
                    Some(Limit::Max) => BusSpec::Pq { p, q: b.q_max },
                    Some(Limit::Min) => BusSpec::Pq { p, q: b.q_min },
                };
            }
        }
        if !switched {
            return Ok((sol, state));
        }
        start = Some(sol.voltages);
    }
    Err(LoadFlowError::QLimitsUnsettled { rounds: MAX_ROUNDS })
}
