//! Generator reactive-power limits in the load flow: a PV bus whose machines would need
//! more (less) reactive power than their limits allow becomes a PQ bus holding the sum
//! of the limits, and goes back to PV when its voltage recovers past the set point (at
//! the upper limit: `|V|` above it; at the lower: below it). All violations of a round
//! switch at once and the load flow is solved again from the last voltages, as
//! MATPOWER's `ENFORCE_Q_LIMS = 1` does, until no bus switches.
//!
//! The slack bus is limited like the others when it is among the limited buses (a slack
//! machine's bus; an infinite bus never is), as MATPOWER's `runpf` does: on a limit it
//! becomes a PQ bus holding that limit and the active power of the solution at which it
//! reached it, and the slack moves to the first bus, in node order (the case's bus
//! order), that holds its voltage then (its `P` floats from there on); when no such bus
//! is left the load flow fails ([`LoadFlowError::NoSlackLeft`]). A bus that reaches a
//! limit while it holds the slack moved there does the same, and the slack moves on. The
//! slack goes back to its given bus when that bus's voltage recovers past its set point
//! (the bus that held it turns PV again, at its specified `P`). The angles of a solution
//! whose slack moved are turned by one common amount so that the given slack bus sits at
//! its given angle, the frame of a solution with the slack in place.

use super::{BusSpec, LoadFlowError, Options, Solution, solve_from};
use crate::network::Network;
use num_complex::Complex64;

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

/// The reactive limits of one PV bus or of the slack bus, as limits on its net
/// injection (the machines' limits summed, less the bus's constant-power load), p.u. on
/// the system base (infinite where a machine on it has no limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusLimits {
    /// Node index.
    pub node: usize,
    /// Lower limit of the injected `Q`.
    pub q_min: f64,
    /// Upper limit of the injected `Q`.
    pub q_max: f64,
    /// The slack bus started on a limit ([`solve_limited_from`]'s `initial`): the active
    /// power it injects there (its `P` floats while it holds the slack). Unused for a PV
    /// bus, which injects its specified `P` on a limit.
    pub p_on_limit: Option<f64>,
}

/// A load flow with reactive limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Limited {
    /// The solution (the given slack bus at its given angle).
    pub solution: Solution,
    /// Per entry of the limits, the limit it ended on (`None`: it holds its voltage).
    pub ended: Vec<Option<Limit>>,
    /// The node that holds the slack at the solution when the limits moved it off the
    /// given slack bus.
    pub slack_moved_to: Option<usize>,
}

/// Solves the load flow with `specs`, switching the buses of `limits` (PV buses and the
/// slack bus) between voltage control and PQ at their limits ([`Limited`]).
pub fn solve_limited(
    net: &Network,
    specs: &[BusSpec],
    limits: &[BusLimits],
    opts: &Options,
) -> Result<Limited, LoadFlowError> {
    solve_limited_from(net, specs, limits, opts, None, None)
}

/// One entry of the limits: the specified `P` (`None` at the slack bus) and `|V|`.
#[derive(Clone, Copy)]
struct Controlled {
    p: Option<f64>,
    v_set: f64,
}

/// [`solve_limited`] from the voltages `start` (indexed like [`Network::nodes`]) and
/// the limits `initial` (per entry of `limits`) of a load flow of the same system: a
/// warm start that a solution of the same data leaves in one round.
pub fn solve_limited_from(
    net: &Network,
    specs: &[BusSpec],
    limits: &[BusLimits],
    opts: &Options,
    start: Option<Vec<Complex64>>,
    initial: Option<Vec<Option<Limit>>>,
) -> Result<Limited, LoadFlowError> {
    let nodes = net.nodes();
    let name = |k: usize| nodes.get(k).map(|n| n.name.clone()).unwrap_or_default();
    // The given slack bus and its angle.
    let (given, given_angle) = specs
        .iter()
        .enumerate()
        .find_map(|(k, s)| match *s {
            BusSpec::Slack { angle, .. } => Some((Some(k), angle)),
            _ => None,
        })
        .unwrap_or((None, 0.0));
    let controlled: Vec<Controlled> = limits
        .iter()
        .map(|b| match specs.get(b.node) {
            Some(&BusSpec::Pv { p, v }) => Ok(Controlled {
                p: Some(p),
                v_set: v,
            }),
            Some(&BusSpec::Slack { v, .. }) => Ok(Controlled { p: None, v_set: v }),
            _ => Err(LoadFlowError::BadSpec {
                bus: name(b.node),
                message: "reactive limits are for PV buses and the slack bus".into(),
            }),
        })
        .collect::<Result<_, _>>()?;
    // Per entry: the limit it is on, and the active power it holds there when that is
    // not its specified one (it reached the limit holding the slack).
    let mut state: Vec<Option<Limit>> = vec![None; limits.len()];
    let mut held: Vec<Option<f64>> = vec![None; limits.len()];
    if let Some(init) = initial.filter(|i| i.len() == limits.len()) {
        for (i, b) in limits.iter().enumerate() {
            match controlled[i].p {
                Some(_) => state[i] = init[i],
                // The slack bus starts on a limit only with the power it held there.
                None => {
                    if let (Some(l), Some(p)) = (init[i], b.p_on_limit) {
                        state[i] = Some(l);
                        held[i] = Some(p);
                    }
                }
            }
        }
    }
    // The entry of the limits at each node.
    let mut entry = vec![None; specs.len()];
    for (i, b) in limits.iter().enumerate() {
        if let Some(e) = entry.get_mut(b.node) {
            *e = Some(i);
        }
    }
    let entry_of = |k: usize| entry.get(k).copied().flatten();
    let limited =
        |state: &[Option<Limit>], k: usize| entry_of(k).is_some_and(|i| state[i].is_some());
    // The bus holding the slack: the given one unless it is on a limit, else the first
    // bus holding its voltage (the one holding it already, while it does).
    let place = |state: &[Option<Limit>], now: Option<usize>| -> Result<Option<usize>, usize> {
        let Some(g) = given else { return Ok(None) };
        if !limited(state, g) {
            return Ok(Some(g));
        }
        if let Some(h) = now.filter(|&h| h != g && !limited(state, h)) {
            return Ok(Some(h));
        }
        (0..specs.len())
            .find(|&k| matches!(specs[k], BusSpec::Pv { .. }) && !limited(state, k))
            .map(Some)
            .ok_or(g)
    };
    let no_slack = |state: &[Option<Limit>], g: usize| {
        let limit = entry_of(g).and_then(|i| state[i]).unwrap_or(Limit::Max);
        LoadFlowError::NoSlackLeft {
            bus: name(g),
            limit: limit.name(),
        }
    };
    let mut holder = place(&state, None).map_err(|g| no_slack(&state, g))?;
    let start_angle = |k: usize| {
        start
            .as_ref()
            .and_then(|v| v.get(k))
            .filter(|v| v.norm() > 0.0)
            .map_or(0.0, |v| v.arg())
    };
    let mut holder_angle = holder.map_or(0.0, start_angle);
    let specs_now =
        |state: &[Option<Limit>], held: &[Option<f64>], holder: Option<usize>, angle: f64| {
            let mut out = specs.to_vec();
            for (i, b) in limits.iter().enumerate() {
                let Some(l) = state[i] else { continue };
                let p = held[i].or(controlled[i].p).unwrap_or(0.0);
                let q = match l {
                    Limit::Max => b.q_max,
                    Limit::Min => b.q_min,
                };
                out[b.node] = BusSpec::Pq { p, q };
            }
            if let Some(h) = holder.filter(|&h| Some(h) != given)
                && let BusSpec::Pv { v, .. } = specs[h]
            {
                out[h] = BusSpec::Slack { v, angle };
            }
            out
        };
    let mut start = start;
    for _ in 0..MAX_ROUNDS {
        let now = specs_now(&state, &held, holder, holder_angle);
        let mut sol = solve_from(net, &now, opts, start.as_deref())?;
        let mut switched = false;
        for (i, b) in limits.iter().enumerate() {
            let s = sol.injections[b.node];
            let (q, v) = (s.im, sol.voltages[b.node].norm());
            let v_set = controlled[i].v_set;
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
                // The bus holding the slack keeps the active power it reached the limit
                // with; any other holds its specified one.
                held[i] = match next {
                    Some(_) if holder == Some(b.node) => Some(s.re),
                    _ => None,
                };
            }
        }
        if !switched {
            if let (Some(g), Some(h)) = (given, holder)
                && g != h
            {
                let turn = Complex64::from_polar(1.0, given_angle - sol.voltages[g].arg());
                for v in &mut sol.voltages {
                    *v *= turn;
                }
            }
            return Ok(Limited {
                solution: sol,
                ended: state,
                slack_moved_to: holder.filter(|&h| Some(h) != given),
            });
        }
        let next = place(&state, holder).map_err(|g| no_slack(&state, g))?;
        if next != holder {
            holder = next;
            holder_angle = holder.map_or(0.0, |h| sol.voltages[h].arg());
        }
        start = Some(sol.voltages);
    }
    Err(LoadFlowError::QLimitsUnsettled { rounds: MAX_ROUNDS })
}
