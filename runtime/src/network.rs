//! The network: bus admittance matrix, network configurations ("stages") of a fault
//! sequence, and Kron reduction to the machines' internal nodes plus the infinite bus.
//!
//! # Frames
//! Phasors are in the common network frame (the infinite bus at `angle_deg`, normally
//! 0). A machine at rotor angle `delta` sees a network phasor `X` with d-q components
//! given by `X_d + j X_q = j X e^{-j delta}` (docs/physics.md), i.e.
//! `X_q = Re(X e^{-j delta})`, `X_d = -Im(X e^{-j delta})`, and conversely
//! `X = (X_q - j X_d) e^{j delta}`; see [`to_dq`] and [`from_dq`]. An EMF `E'_q` on the
//! q axis is therefore the phasor `E'_q e^{j delta}`.
//!
//! # Stages
//! [`Stage::Intact`] is the healthy network (pre-fault, and after reclosing in sequence
//! I); [`Stage::FaultOn`] has a bolted three-phase fault at fraction `lambda` of one
//! circuit; [`Stage::CircuitOpen`] has that circuit removed (post-fault, sequence II).
//! [`fault_schedule`] turns a [`FaultScenario`] into the timed list of stages.
//! [`Stage::Configured`] is the general case: faults with an impedance, branches
//! opened or closed, machines tripped; [`event_schedule`] builds it from a timed
//! [`Event`] list and [`first_islanding`] reports a stage that splits the system.
//!
//! # Branches
//! Lines are pi models; transformers are MATPOWER's branch (tap `t` on the `from`
//! side, `makeYbus`); bus shunts and constant-impedance loads are shunt admittances.
//! Constant-power loads are not in the network: the load flow takes them as
//! specifications, and [`crate::loadflow::transient_case`] turns them into
//! admittances before the network is reduced.
//!
//! # Reduction
//! [`Network::reduce`] adds one internal node per machine behind `j x'_d` and eliminates
//! every other bus, keeping `G`: the result is `Y = G + jB` between the internal nodes
//! (machine order) and the infinite bus (last), so that `I = Y E` with `E` the internal
//! EMF phasors and the infinite bus voltage, and `I` the currents injected into the
//! network (out of the machines' internal sources, into the infinite bus node).
//! Without an infinite bus the layout is kept with a zero last row and column (and a
//! zero infinite-bus voltage); a tripped machine's row and column are zero.

use crate::case::{BranchRef, Case, Event, FaultScenario, LoadModel};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Machine-frame components `(X_d, X_q)` of the network phasor `x` for rotor angle
/// `delta` (rad): `X_d + j X_q = j x e^{-j delta}`.
pub fn to_dq(x: Complex64, delta: f64) -> (f64, f64) {
    let r = x * Complex64::from_polar(1.0, -delta);
    (-r.im, r.re)
}

/// Network phasor with machine-frame components `(d, q)` at rotor angle `delta` (rad):
/// `(q - j d) e^{j delta}`. Inverse of [`to_dq`].
pub fn from_dq(d: f64, q: f64, delta: f64) -> Complex64 {
    Complex64::new(q, -d) * Complex64::from_polar(1.0, delta)
}

/// One circuit of a line: line name and 1-based circuit index.
#[derive(Debug, Clone, PartialEq)]
pub struct CircuitRef {
    /// Line name.
    pub line: String,
    /// 1-based circuit index.
    pub circuit: usize,
}

/// A bolted three-phase fault on one circuit at fraction `lambda` of its length from the
/// line's `from` bus (`0`: on `from`, `1`: on `to`).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultLocation {
    /// The faulted circuit.
    pub circuit: CircuitRef,
    /// Location, `0..=1`.
    pub lambda: f64,
}

/// A network configuration.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    /// Healthy network.
    Intact,
    /// Fault on: the circuit is split into `lambda z` and `(1 - lambda) z` meeting at a
    /// grounded fault node (`lambda = 0` grounds `from`, `lambda = 1` grounds `to`).
    FaultOn(FaultLocation),
    /// The circuit is open (removed); everything else healthy.
    CircuitOpen(CircuitRef),
    /// A bolted fault directly on a bus (the bus is grounded).
    BusFault(String),
    /// A general configuration: faults (with impedance), switched branches and
    /// tripped machines, as built from timed events by [`event_schedule`].
    Configured(Configuration),
}

/// A three-phase fault of a [`Configuration`]; the impedance `r_f + j x_f` to ground is
/// zero for a bolted fault (the faulted point is grounded).
#[derive(Debug, Clone, PartialEq)]
pub enum NetworkFault {
    /// At a bus.
    Bus {
        /// The bus.
        bus: String,
        /// Fault resistance, p.u.
        r_f: f64,
        /// Fault reactance, p.u.
        x_f: f64,
    },
    /// On one circuit of a line at fraction `lambda` from its `from` bus.
    Line {
        /// Circuit and location.
        location: FaultLocation,
        /// Fault resistance, p.u.
        r_f: f64,
        /// Fault reactance, p.u.
        x_f: f64,
    },
}

/// A network configuration relative to the case as written: faults present, branch
/// switchings applied in order (`(name, closed)`, names as in
/// [`Case::branch_ref`]), tripped machines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Configuration {
    /// Faults present.
    pub faults: Vec<NetworkFault>,
    /// Branch switchings in the order applied: `true` closes, `false` opens.
    pub switched: Vec<(String, bool)>,
    /// Disconnected machines.
    pub tripped: Vec<String>,
}

/// The configurations of a timed event list with their start times: the case's own
/// network from 0, then one stage per distinct event time (events in time order, same
/// instant in list order). Opening a circuit removes the faults on it.
pub fn event_schedule(case: &Case, events: &[Event]) -> Result<Vec<ScheduledStage>, NetworkError> {
    let mut order: Vec<usize> = (0..events.len()).collect();
    order.sort_by(|&a, &b| events[a].t_s().total_cmp(&events[b].t_s()));
    let mut cfg = Configuration::default();
    let mut out = vec![ScheduledStage {
        t_start_s: 0.0,
        stage: Stage::Configured(cfg.clone()),
    }];
    for (pos, &i) in order.iter().enumerate() {
        let e = &events[i];
        match e {
            Event::BusFault {
                bus,
                r_f_pu,
                x_f_pu,
                ..
            } => cfg.faults.push(NetworkFault::Bus {
                bus: bus.clone(),
                r_f: *r_f_pu,
                x_f: *x_f_pu,
            }),
            Event::LineFault {
                line,
                circuit,
                lambda,
                r_f_pu,
                x_f_pu,
                ..
            } => cfg.faults.push(NetworkFault::Line {
                location: FaultLocation {
                    circuit: CircuitRef {
                        line: line.clone(),
                        circuit: *circuit,
                    },
                    lambda: *lambda,
                },
                r_f: *r_f_pu,
                x_f: *x_f_pu,
            }),
            Event::ClearFault { .. } => cfg.faults.clear(),
            Event::Open { branches, .. } | Event::Close { branches, .. } => {
                let close = matches!(e, Event::Close { .. });
                for b in branches {
                    let refs = case.branch_refs(b);
                    if refs.is_empty() {
                        return Err(NetworkError::Unknown {
                            kind: "branch",
                            name: b.clone(),
                        });
                    }
                    for r in refs {
                        if !close && let BranchRef::Line { index, circuit } = r {
                            let name = &case.lines[index].name;
                            cfg.faults.retain(|f| match f {
                                NetworkFault::Line { location, .. } => {
                                    !(&location.circuit.line == name
                                        && circuit.is_none_or(|c| c == location.circuit.circuit))
                                }
                                NetworkFault::Bus { .. } => true,
                            });
                        }
                    }
                    cfg.switched.push((b.clone(), close));
                }
            }
            Event::TripMachine { machine, .. } => {
                if !cfg.tripped.contains(machine) {
                    cfg.tripped.push(machine.clone());
                }
            }
        }
        let t = e.t_s();
        let last_at_t = order.get(pos + 1).is_none_or(|&n| events[n].t_s() != t);
        if last_at_t {
            let stage = Stage::Configured(cfg.clone());
            match out.last_mut() {
                Some(s) if s.t_start_s == t => s.stage = stage,
                _ => out.push(ScheduledStage {
                    t_start_s: t,
                    stage,
                }),
            }
        }
    }
    // Validate every stage against the case (names, circuits, lambda).
    for s in &out {
        resolve_stage(case, &s.stage)?;
    }
    Ok(out)
}

/// A stage that splits the system into several islands with a source.
#[derive(Debug, Clone, PartialEq)]
pub struct Islanding {
    /// Start time of the stage, s.
    pub t_s: f64,
    /// Bus names of each island with a source.
    pub islands: Vec<Vec<String>>,
}

/// The first stage of `schedule` whose network splits into several islands with a
/// source ([`Network::source_islands`]). `None` when no stage islands the system.
pub fn first_islanding(
    case: &Case,
    schedule: &[ScheduledStage],
) -> Result<Option<Islanding>, NetworkError> {
    for s in schedule {
        let net = Network::new(case, &s.stage)?;
        let isl = net.source_islands();
        if isl.len() > 1 {
            let names = isl
                .iter()
                .map(|i| {
                    i.iter()
                        .filter(|&&k| net.nodes[k].bus.is_some())
                        .map(|&k| net.nodes[k].name.clone())
                        .collect()
                })
                .collect();
            return Ok(Some(Islanding {
                t_s: s.t_start_s,
                islands: names,
            }));
        }
    }
    Ok(None)
}

/// A fault resolved against the case: indices, and the fault admittance (`None`:
/// bolted, the point is grounded).
#[derive(Debug, Clone, Copy)]
enum ResolvedFault {
    Bus {
        bus: usize,
        y_f: Option<Complex64>,
    },
    Line {
        line: usize,
        circuit: usize,
        lambda: f64,
        y_f: Option<Complex64>,
    },
}

/// A stage resolved against the case: which circuits, transformers and machines are in
/// service, and the faults.
struct ResolvedState {
    line_on: Vec<Vec<bool>>,
    transformer_on: Vec<bool>,
    machine_on: Vec<bool>,
    faults: Vec<ResolvedFault>,
}

fn fault_admittance(r_f: f64, x_f: f64) -> Result<Option<Complex64>, NetworkError> {
    if !(r_f.is_finite() && r_f >= 0.0 && x_f.is_finite()) {
        return Err(NetworkError::BadFaultImpedance { r_f, x_f });
    }
    Ok((r_f != 0.0 || x_f != 0.0).then(|| branch_y(r_f, x_f)))
}

fn resolve_circuit(case: &Case, c: &CircuitRef) -> Result<usize, NetworkError> {
    let li = case
        .lines
        .iter()
        .position(|l| l.name == c.line)
        .ok_or_else(|| NetworkError::Unknown {
            kind: "line",
            name: c.line.clone(),
        })?;
    let circuits = case.lines[li].circuits;
    if c.circuit == 0 || c.circuit > circuits {
        return Err(NetworkError::NoSuchCircuit {
            line: c.line.clone(),
            circuit: c.circuit,
            circuits,
        });
    }
    Ok(li)
}

fn resolve_line_fault(
    case: &Case,
    f: &FaultLocation,
    y_f: Option<Complex64>,
) -> Result<ResolvedFault, NetworkError> {
    let line = resolve_circuit(case, &f.circuit)?;
    if !(0.0..=1.0).contains(&f.lambda) {
        return Err(NetworkError::BadLambda { lambda: f.lambda });
    }
    Ok(ResolvedFault::Line {
        line,
        circuit: f.circuit.circuit,
        lambda: f.lambda,
        y_f,
    })
}

fn resolve_stage(case: &Case, stage: &Stage) -> Result<ResolvedState, NetworkError> {
    let mut st = ResolvedState {
        line_on: case
            .lines
            .iter()
            .map(|l| vec![l.in_service; l.circuits])
            .collect(),
        transformer_on: case.transformers.iter().map(|t| t.in_service).collect(),
        machine_on: vec![true; case.machines.len()],
        faults: Vec::new(),
    };
    let bus = |name: &str| {
        case.bus_index(name).ok_or_else(|| NetworkError::Unknown {
            kind: "bus",
            name: name.to_string(),
        })
    };
    match stage {
        Stage::Intact => {}
        Stage::FaultOn(f) => st.faults.push(resolve_line_fault(case, f, None)?),
        Stage::CircuitOpen(c) => {
            let li = resolve_circuit(case, c)?;
            st.line_on[li][c.circuit - 1] = false;
        }
        Stage::BusFault(name) => st.faults.push(ResolvedFault::Bus {
            bus: bus(name)?,
            y_f: None,
        }),
        Stage::Configured(cfg) => {
            for f in &cfg.faults {
                st.faults.push(match f {
                    NetworkFault::Bus { bus: b, r_f, x_f } => ResolvedFault::Bus {
                        bus: bus(b)?,
                        y_f: fault_admittance(*r_f, *x_f)?,
                    },
                    NetworkFault::Line { location, r_f, x_f } => {
                        resolve_line_fault(case, location, fault_admittance(*r_f, *x_f)?)?
                    }
                });
            }
            for (name, closed) in &cfg.switched {
                let refs = case.branch_refs(name);
                if refs.is_empty() {
                    return Err(NetworkError::Unknown {
                        kind: "branch",
                        name: name.clone(),
                    });
                }
                for r in refs {
                    match r {
                        BranchRef::Line { index, circuit } => match circuit {
                            Some(c) => st.line_on[index][c - 1] = *closed,
                            None => st.line_on[index].iter_mut().for_each(|x| *x = *closed),
                        },
                        BranchRef::Transformer { index } => st.transformer_on[index] = *closed,
                    }
                }
            }
            for m in &cfg.tripped {
                let k = case.machine_index(m).ok_or_else(|| NetworkError::Unknown {
                    kind: "machine",
                    name: m.clone(),
                })?;
                st.machine_on[k] = false;
            }
        }
    }
    Ok(st)
}

/// A stage together with the time it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledStage {
    /// Start time, s.
    pub t_start_s: f64,
    /// The configuration from then on.
    pub stage: Stage,
}

impl FaultScenario {
    /// The faulted circuit.
    pub fn circuit_ref(&self) -> CircuitRef {
        CircuitRef {
            line: self.line.clone(),
            circuit: self.circuit,
        }
    }

    /// The fault-on stage.
    pub fn fault_on_stage(&self) -> Stage {
        Stage::FaultOn(FaultLocation {
            circuit: self.circuit_ref(),
            lambda: self.lambda,
        })
    }

    /// The final (post-fault) stage: the circuit open for a permanent fault (sequence
    /// II), the intact network when it is reclosed (sequence I).
    pub fn post_fault_stage(&self) -> Stage {
        if self.t2_s.is_some() {
            Stage::Intact
        } else {
            Stage::CircuitOpen(self.circuit_ref())
        }
    }
}

/// The stages of a fault scenario with their start times: intact from 0, fault on at
/// `t0`, circuit open at `t1`, and intact again at `t2` when reclosed.
pub fn fault_schedule(fault: &FaultScenario) -> Vec<ScheduledStage> {
    let mut s = vec![
        ScheduledStage {
            t_start_s: 0.0,
            stage: Stage::Intact,
        },
        ScheduledStage {
            t_start_s: fault.t0_s,
            stage: fault.fault_on_stage(),
        },
        ScheduledStage {
            t_start_s: fault.t1_s,
            stage: Stage::CircuitOpen(fault.circuit_ref()),
        },
    ];
    if let Some(t2) = fault.t2_s {
        s.push(ScheduledStage {
            t_start_s: t2,
            stage: Stage::Intact,
        });
    }
    s
}

/// Errors building or reducing a network.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// A name in the case or stage does not exist.
    #[error("unknown {kind} `{name}`")]
    Unknown {
        /// `bus`, `line`, ...
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A circuit index outside `1..=circuits`.
    #[error("line `{line}` has no circuit {circuit} (it has {circuits})")]
    NoSuchCircuit {
        /// Line.
        line: String,
        /// Requested 1-based index.
        circuit: usize,
        /// Number of circuits.
        circuits: usize,
    },
    /// A fault impedance with negative or non-finite resistance or non-finite reactance.
    #[error("fault impedance r_f = {r_f}, x_f = {x_f}: r_f must be >= 0 and both finite (p.u.)")]
    BadFaultImpedance {
        /// Resistance.
        r_f: f64,
        /// Reactance.
        x_f: f64,
    },
    /// A constant-power load is a load-flow specification: the transient network needs
    /// it as an admittance at the solved voltage first.
    #[error(
        "constant-power load at bus `{bus}` must be converted to an admittance at its solved voltage before the network is reduced (loadflow::transient_case)"
    )]
    UnconvertedPowerLoad {
        /// Its bus.
        bus: String,
    },
    /// `lambda` outside `[0, 1]`.
    #[error("fault location lambda = {lambda} is outside [0, 1]")]
    BadLambda {
        /// The value.
        lambda: f64,
    },
    /// The stage grounds the infinite bus, whose voltage is fixed.
    #[error("the fault grounds the infinite bus `{bus}`")]
    GroundsInfiniteBus {
        /// The bus.
        bus: String,
    },
    /// Part of the network has no connection to a source or ground: its voltages are
    /// undetermined.
    #[error("network is singular: bus `{bus}` is in an island with no source or ground ({island})")]
    Islanded {
        /// A bus of the island.
        bus: String,
        /// All buses of the island, comma separated.
        island: String,
    },
    /// Numerically singular elimination.
    #[error("network is numerically singular at bus `{bus}` (pivot {pivot:e})")]
    Singular {
        /// The bus at the vanishing pivot.
        bus: String,
        /// The pivot magnitude.
        pivot: f64,
    },
}

/// A node of the network: a case bus or a fault node.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Bus name (or `F(<line>#<circuit>@<lambda>)` for a fault node).
    pub name: String,
    /// Index into `Case::buses`, `None` for a fault node.
    pub bus: Option<usize>,
    /// Grounded by a fault: voltage 0, not part of any matrix solve.
    pub grounded: bool,
}

/// A two-port series branch with pi shunts.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Line or transformer name.
    pub name: String,
    /// Node index at one end.
    pub from: usize,
    /// Node index at the other end.
    pub to: usize,
    /// Series admittance (all parallel circuits together).
    pub y_series: Complex64,
    /// Shunt admittance at `from`.
    pub y_from: Complex64,
    /// Shunt admittance at `to`.
    pub y_to: Complex64,
    /// Complex ratio `t` of an ideal transformer on the `from` side (1 for lines):
    /// MATPOWER's branch model, see [`crate::case::Transformer`].
    pub tap: Complex64,
}

/// The network of one stage (buses only, no machine internal nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    nodes: Vec<Node>,
    /// Each node's index by name (the first node of a name), for [`Network::node_index`].
    node_of: std::collections::HashMap<String, usize>,
    branches: Vec<Branch>,
    shunts: Vec<Complex64>,
    infinite: Option<usize>,
    infinite_spec: Option<(f64, f64)>,
    machine_nodes: Vec<usize>,
    machine_names: Vec<String>,
    /// Each machine's internal impedance `(r_a, x'_d)` (system base): its source sits
    /// behind `r_a + j x'_d`.
    machine_z: Vec<(f64, f64)>,
    machine_in_service: Vec<bool>,
    power_load_bus: Option<String>,
}

fn branch_y(r: f64, x: f64) -> Complex64 {
    Complex64::new(1.0, 0.0) / Complex64::new(r, x)
}

impl Network {
    /// Builds the network of `case` in configuration `stage`. Machine data are taken
    /// on the system base ([`Case::on_system_base`]); `power` loads are left out (they
    /// are specifications of the load flow, see [`crate::loadflow`]).
    pub fn new(case: &Case, stage: &Stage) -> Result<Network, NetworkError> {
        let state = resolve_stage(case, stage)?;
        let mut nodes: Vec<Node> = case
            .buses
            .iter()
            .enumerate()
            .map(|(k, b)| Node {
                name: b.name.clone(),
                bus: Some(k),
                grounded: false,
            })
            .collect();
        // Node indices by name, once (a linear search per branch is quadratic in the
        // case size: a fifth of a 2000-bus case's run time): the case buses here, the
        // fault nodes added at the end; [`Network::node_index`] reads it.
        let mut node_of: std::collections::HashMap<String, usize> =
            std::collections::HashMap::with_capacity(nodes.len() + 1);
        for (k, n) in nodes.iter().enumerate() {
            node_of.entry(n.name.clone()).or_insert(k);
        }
        let bus = |name: &str| {
            node_of
                .get(name)
                .copied()
                .ok_or_else(|| NetworkError::Unknown {
                    kind: "bus",
                    name: name.to_string(),
                })
        };
        let mut branches = Vec::new();
        let mut fault_shunts: Vec<(usize, Complex64)> = Vec::new();
        let j = Complex64::new(0.0, 1.0);
        let one = Complex64::new(1.0, 0.0);

        for (li, line) in case.lines.iter().enumerate() {
            let from = bus(&line.from)?;
            let to = bus(&line.to)?;
            let y1 = branch_y(line.r_pu, line.x_pu);
            let b1 = j * line.b_shunt_pu;
            let on = &state.line_on[li];
            let line_faults: Vec<&ResolvedFault> = state
                .faults
                .iter()
                .filter(|f| matches!(f, ResolvedFault::Line { line, circuit, .. } if *line == li && on[*circuit - 1]))
                .collect();
            let faulted = |c: usize| {
                line_faults
                    .iter()
                    .any(|f| matches!(f, ResolvedFault::Line { circuit, .. } if *circuit == c))
            };
            let healthy = (1..=line.circuits)
                .filter(|&c| on[c - 1] && !faulted(c))
                .count();
            if healthy > 0 {
                let n = healthy as f64;
                branches.push(Branch {
                    name: line.name.clone(),
                    from,
                    to,
                    y_series: y1 * n,
                    y_from: b1 * n * 0.5,
                    y_to: b1 * n * 0.5,
                    tap: one,
                });
            }
            for f in line_faults {
                let ResolvedFault::Line {
                    circuit,
                    lambda: lam,
                    y_f,
                    ..
                } = *f
                else {
                    continue;
                };
                if lam == 0.0 || lam == 1.0 {
                    // The fault sits on a bus: ground it (or load it with the fault
                    // admittance), keep the circuit as it is.
                    let at = if lam == 0.0 { from } else { to };
                    match y_f {
                        None => nodes[at].grounded = true,
                        Some(y) => fault_shunts.push((at, y)),
                    }
                    branches.push(Branch {
                        name: format!("{}#{}", line.name, circuit),
                        from,
                        to,
                        y_series: y1,
                        y_from: b1 * 0.5,
                        y_to: b1 * 0.5,
                        tap: one,
                    });
                } else {
                    let fnode = nodes.len();
                    nodes.push(Node {
                        name: format!("F({}#{}@{})", line.name, circuit, lam),
                        bus: None,
                        grounded: y_f.is_none(),
                    });
                    if let Some(y) = y_f {
                        fault_shunts.push((fnode, y));
                    }
                    branches.push(Branch {
                        name: format!("{}#{}a", line.name, circuit),
                        from,
                        to: fnode,
                        y_series: y1 / lam,
                        y_from: b1 * lam * 0.5,
                        y_to: b1 * lam * 0.5,
                        tap: one,
                    });
                    let mu = 1.0 - lam;
                    branches.push(Branch {
                        name: format!("{}#{}b", line.name, circuit),
                        from: fnode,
                        to,
                        y_series: y1 / mu,
                        y_from: b1 * mu * 0.5,
                        y_to: b1 * mu * 0.5,
                        tap: one,
                    });
                }
            }
        }
        for (ti, t) in case.transformers.iter().enumerate() {
            let (from, to) = (bus(&t.from)?, bus(&t.to)?);
            if !state.transformer_on[ti] {
                continue;
            }
            let half_b = j * t.b_shunt_pu * 0.5;
            branches.push(Branch {
                name: t.name.clone(),
                from,
                to,
                y_series: branch_y(t.r_pu, t.x_pu),
                y_from: half_b,
                y_to: half_b,
                tap: Complex64::from_polar(t.tap_ratio, t.phase_shift_deg.to_radians()),
            });
        }
        let mut shunts = vec![Complex64::new(0.0, 0.0); nodes.len()];
        for l in &case.loads {
            let k = bus(&l.bus)?;
            if l.model == LoadModel::Impedance {
                shunts[k] += Complex64::new(l.p_pu, -l.q_pu);
            }
        }
        for (k, b) in case.buses.iter().enumerate() {
            if b.g_shunt_pu != 0.0 || b.b_shunt_pu != 0.0 {
                shunts[k] += Complex64::new(b.g_shunt_pu, b.b_shunt_pu);
            }
        }
        for f in &state.faults {
            if let ResolvedFault::Bus { bus: k, y_f } = *f {
                match y_f {
                    None => nodes[k].grounded = true,
                    Some(y) => fault_shunts.push((k, y)),
                }
            }
        }
        for (k, y) in fault_shunts {
            shunts[k] += y;
        }
        let (infinite, infinite_spec) = match &case.infinite_bus {
            Some(ib) => {
                let k = bus(&ib.bus)?;
                if nodes[k].grounded {
                    return Err(NetworkError::GroundsInfiniteBus {
                        bus: nodes[k].name.clone(),
                    });
                }
                (Some(k), Some((ib.v_pu, ib.angle_deg.to_radians())))
            }
            None => (None, None),
        };
        let machine_nodes = case
            .machines
            .iter()
            .map(|m| bus(&m.bus))
            .collect::<Result<Vec<_>, _>>()?;
        for (k, n) in nodes.iter().enumerate().skip(case.buses.len()) {
            node_of.entry(n.name.clone()).or_insert(k);
        }
        Ok(Network {
            nodes,
            node_of,
            branches,
            shunts,
            infinite,
            infinite_spec,
            machine_nodes,
            machine_names: case.machines.iter().map(|m| m.name.clone()).collect(),
            machine_z: case
                .machines
                .iter()
                .map(|m| {
                    let m = m.on_system_base(case.base_mva);
                    (m.r_a_pu, crate::models::source_reactance(&m))
                })
                .collect(),
            machine_in_service: state.machine_on,
            power_load_bus: case
                .loads
                .iter()
                .find(|l| l.model == LoadModel::Power)
                .map(|l| l.bus.clone()),
        })
    }

    /// All nodes: the case buses in case order, then a fault node if the stage has one.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The branches (parallel healthy circuits of a line merged into one branch).
    pub fn branches(&self) -> &[Branch] {
        &self.branches
    }

    /// The shunt admittance at each node: bus shunts, constant-impedance loads, fault
    /// impedances (branch charging is in [`Branch`]).
    pub fn shunts(&self) -> &[Complex64] {
        &self.shunts
    }

    /// Index of the node named `name`.
    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.node_of.get(name).copied()
    }

    /// Node index of the infinite bus, if the case has one.
    pub fn infinite_node(&self) -> Option<usize> {
        self.infinite
    }

    /// Voltage magnitude and angle (rad) of the infinite bus as the case gives them.
    pub fn infinite_spec(&self) -> Option<(f64, f64)> {
        self.infinite_spec
    }

    /// Voltage phasor of the infinite bus (0 without one).
    pub fn infinite_voltage(&self) -> Complex64 {
        match self.infinite_spec {
            Some((v, a)) => Complex64::from_polar(v, a),
            None => Complex64::new(0.0, 0.0),
        }
    }

    /// Whether each machine (case order) is connected (not tripped) in this stage.
    pub fn machine_in_service(&self) -> &[bool] {
        &self.machine_in_service
    }

    /// Islands of the branch topology (grounding by a fault does not split it) that hold
    /// a source: a connected machine's terminal or the infinite bus, as node lists. More
    /// than one means the configuration has split the system.
    pub fn source_islands(&self) -> Vec<Vec<usize>> {
        let edges: Vec<(usize, usize)> = self.branches.iter().map(|b| (b.from, b.to)).collect();
        components(self.nodes.len(), &edges, |_| true)
            .into_iter()
            .filter(|isl| {
                isl.iter().any(|k| {
                    Some(*k) == self.infinite
                        || self
                            .machine_nodes
                            .iter()
                            .zip(&self.machine_in_service)
                            .any(|(m, &on)| on && m == k)
                })
            })
            .collect()
    }

    /// Node index of each machine's terminal bus, in case machine order.
    pub fn machine_nodes(&self) -> &[usize] {
        &self.machine_nodes
    }

    /// Bus admittance matrix over all nodes (grounded nodes included: their rows and
    /// columns are present but must be skipped, their voltage being 0). Branches to a
    /// grounded node act as shunts on the other end.
    pub fn ybus(&self) -> DMatrix<Complex64> {
        let n = self.nodes.len();
        let mut y = DMatrix::from_element(n, n, Complex64::new(0.0, 0.0));
        for (r, c, v) in self.ybus_entries() {
            y[(r, c)] += v;
        }
        y
    }

    /// The entries of [`Network::ybus`] as `(row, col, value)` terms (repeated positions
    /// add up): shunts, then each branch's four terms. The sparse form of the bus
    /// admittance, for the unreduced network DAE ([`crate::network_dae`]).
    pub fn ybus_entries(&self) -> Vec<(usize, usize, Complex64)> {
        let mut e = Vec::with_capacity(self.shunts.len() + 4 * self.branches.len());
        for (k, s) in self.shunts.iter().enumerate() {
            e.push((k, k, *s));
        }
        for b in &self.branches {
            if b.tap == Complex64::new(1.0, 0.0) {
                e.push((b.from, b.from, b.y_series + b.y_from));
                e.push((b.to, b.to, b.y_series + b.y_to));
                e.push((b.from, b.to, -b.y_series));
                e.push((b.to, b.from, -b.y_series));
            } else {
                // MATPOWER makeYbus: Yff = Ytt / |t|², Yft = -Ys / conj(t), Ytf = -Ys / t.
                e.push((b.from, b.from, (b.y_series + b.y_from) / b.tap.norm_sqr()));
                e.push((b.to, b.to, b.y_series + b.y_to));
                e.push((b.from, b.to, -b.y_series / b.tap.conj()));
                e.push((b.to, b.from, -b.y_series / b.tap));
            }
        }
        e
    }

    /// Each machine's internal admittance `1 / (r_a + j x'_d)` (system base), case
    /// order: the admittance behind which [`Network::reduce`] places its source.
    pub fn machine_admittances(&self) -> Vec<Complex64> {
        self.machine_z
            .iter()
            .map(|&(r, x)| branch_y(r, x))
            .collect()
    }

    /// Connected components of the non-grounded nodes (through branches between
    /// non-grounded nodes), each sorted, in order of their smallest node.
    pub fn islands(&self) -> Vec<Vec<usize>> {
        let extra: Vec<(usize, usize)> = Vec::new();
        components(self.nodes.len(), &self.active_edges(&extra), |k| {
            !self.nodes[k].grounded
        })
    }

    fn active_edges(&self, extra: &[(usize, usize)]) -> Vec<(usize, usize)> {
        self.branches
            .iter()
            .map(|b| (b.from, b.to))
            .chain(extra.iter().copied())
            .filter(|&(a, b)| {
                self.nodes.get(a).is_none_or(|n| !n.grounded)
                    && self.nodes.get(b).is_none_or(|n| !n.grounded)
            })
            .collect()
    }

    /// Kron reduction to the machines' internal nodes (behind `r_a + j x'_d`, machine order)
    /// and the infinite bus (last). Errors when the eliminated part is singular,
    /// naming a bus.
    pub fn reduce(&self) -> Result<ReducedNetwork, NetworkError> {
        if let Some(bus) = &self.power_load_bus {
            return Err(NetworkError::UnconvertedPowerLoad { bus: bus.clone() });
        }
        let n = self.nodes.len();
        let m = self.machine_nodes.len();
        let ne = n + m; // extended: nodes, then internal nodes
        let mut y = DMatrix::from_element(ne, ne, Complex64::new(0.0, 0.0));
        y.view_mut((0, 0), (n, n)).copy_from(&self.ybus());
        let mut extra = Vec::new();
        for (k, (&t, &(r_a, x))) in self.machine_nodes.iter().zip(&self.machine_z).enumerate() {
            if !self.machine_in_service[k] {
                continue; // tripped: its internal node is isolated (zero row and column)
            }
            let ys = branch_y(r_a, x);
            let i = n + k;
            y[(i, i)] += ys;
            y[(t, t)] += ys;
            y[(i, t)] -= ys;
            y[(t, i)] -= ys;
            extra.push((i, t));
        }
        let kept: Vec<usize> = (n..ne).chain(self.infinite).collect();
        let elim: Vec<usize> = (0..n)
            .filter(|&k| !self.nodes[k].grounded && Some(k) != self.infinite)
            .collect();

        // Islands of eliminated nodes with no path to a kept node and no shunt.
        let edges = self.active_edges(&extra);
        let active = |k: usize| k >= n || !self.nodes[k].grounded;
        for comp in components(ne, &edges, active) {
            if comp.iter().any(|k| kept.contains(k)) {
                continue;
            }
            let has_shunt = comp.iter().any(|&r| {
                let s: Complex64 = (0..ne).filter(|&c| active(c)).map(|c| y[(r, c)]).sum();
                s.norm() > 1e-12 * y[(r, r)].norm().max(1.0)
            });
            if !has_shunt {
                let names: Vec<&str> = comp.iter().map(|&k| self.nodes[k].name.as_str()).collect();
                return Err(NetworkError::Islanded {
                    bus: names[0].to_string(),
                    island: names.join(", "),
                });
            }
        }

        let sub = |rows: &[usize], cols: &[usize]| {
            DMatrix::from_fn(rows.len(), cols.len(), |r, c| y[(rows[r], cols[c])])
        };
        let ykk = sub(&kept, &kept);
        let (yred, recovery) = if elim.is_empty() {
            (ykk, DMatrix::zeros(0, kept.len()))
        } else {
            let yee = sub(&elim, &elim);
            let yek = sub(&elim, &kept);
            let yke = sub(&kept, &elim);
            let scale = yee.iter().map(|z| z.norm()).fold(0.0, f64::max);
            let lu = yee.lu();
            let u = lu.u();
            for (k, &e) in elim.iter().enumerate() {
                let p = u[(k, k)].norm();
                if p.is_nan() || p <= 1e-12 * scale {
                    // Columns are not permuted by partial pivoting: column k is node e.
                    return Err(NetworkError::Singular {
                        bus: self.nodes[e].name.clone(),
                        pivot: p,
                    });
                }
            }
            let x = lu.solve(&yek).ok_or_else(|| NetworkError::Singular {
                bus: self.nodes[elim[0]].name.clone(),
                pivot: 0.0,
            })?;
            let recovery = -x;
            (&ykk + &yke * &recovery, recovery)
        };
        let mut names = self.machine_names.clone();
        let (yred, recovery) = match self.infinite {
            Some(k) => {
                names.push(self.nodes[k].name.clone());
                (yred, recovery)
            }
            None => {
                // Same layout, zero infinite-bus row and column.
                names.push(String::new());
                let z = Complex64::new(0.0, 0.0);
                let mut y = DMatrix::from_element(m + 1, m + 1, z);
                y.view_mut((0, 0), (m, m)).copy_from(&yred);
                let mut r = DMatrix::from_element(recovery.nrows(), m + 1, z);
                r.view_mut((0, 0), (recovery.nrows(), m))
                    .copy_from(&recovery);
                (y, r)
            }
        };
        Ok(ReducedNetwork {
            g: yred.map(|z| z.re),
            b: yred.map(|z| z.im),
            y: yred,
            names,
            recovery,
            elim,
            n_nodes: n,
            infinite: self.infinite,
            machine_nodes: self.machine_nodes.clone(),
        })
    }
}

/// Connected components among nodes `0..n` passing `keep`, by union-find.
fn components(n: usize, edges: &[(usize, usize)], keep: impl Fn(usize) -> bool) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut k: usize) -> usize {
        while p[k] != k {
            p[k] = p[p[k]];
            k = p[k];
        }
        k
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut root_of = vec![usize::MAX; n];
    for k in (0..n).filter(|&k| keep(k)) {
        let r = find(&mut parent, k);
        if root_of[r] == usize::MAX {
            root_of[r] = out.len();
            out.push(Vec::new());
        }
        out[root_of[r]].push(k);
    }
    out
}

/// Network of one stage reduced to the machines' internal nodes and the infinite bus.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedNetwork {
    /// Conductance part `G` of the reduced admittance, `(n_machines + 1)²`, machines
    /// then the infinite bus (a zero row and column when the case has none; a tripped
    /// machine's row and column are zero too).
    pub g: DMatrix<f64>,
    /// Susceptance part `B`, same layout.
    pub b: DMatrix<f64>,
    /// Names of the reduced nodes: machine names, then the infinite bus (empty when the
    /// case has none).
    pub names: Vec<String>,
    y: DMatrix<Complex64>,
    recovery: DMatrix<Complex64>,
    elim: Vec<usize>,
    n_nodes: usize,
    infinite: Option<usize>,
    machine_nodes: Vec<usize>,
}

impl ReducedNetwork {
    /// Number of machines (the matrices are one larger).
    pub fn n_machines(&self) -> usize {
        self.names.len() - 1
    }

    /// The complex reduced admittance `G + jB`.
    pub fn y(&self) -> &DMatrix<Complex64> {
        &self.y
    }

    /// Currents injected into the network at the reduced nodes, `I = Y E`, for source
    /// phasors `sources` (internal EMFs in machine order, then the infinite bus
    /// voltage).
    pub fn currents(&self, sources: &[Complex64]) -> Vec<Complex64> {
        assert_eq!(
            sources.len(),
            self.names.len(),
            "one source per reduced node"
        );
        (0..self.names.len())
            .map(|i| {
                (0..self.names.len())
                    .map(|j| self.y[(i, j)] * sources[j])
                    .sum()
            })
            .collect()
    }

    /// Voltages of all network nodes (indexed like [`Network::nodes`]) for the given
    /// sources: grounded nodes 0, the infinite bus its source, the rest recovered from
    /// the elimination.
    pub fn node_voltages(&self, sources: &[Complex64]) -> Vec<Complex64> {
        assert_eq!(
            sources.len(),
            self.names.len(),
            "one source per reduced node"
        );
        let mut v = vec![Complex64::new(0.0, 0.0); self.n_nodes];
        if let Some(k) = self.infinite {
            v[k] = sources[self.names.len() - 1];
        }
        for (r, &node) in self.elim.iter().enumerate() {
            v[node] = (0..sources.len())
                .map(|c| self.recovery[(r, c)] * sources[c])
                .sum();
        }
        v
    }

    /// Terminal-bus voltage of each machine for the given sources.
    pub fn terminal_voltages(&self, sources: &[Complex64]) -> Vec<Complex64> {
        let v = self.node_voltages(sources);
        self.machine_nodes.iter().map(|&k| v[k]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn study() -> Case {
        Case::default_study()
    }

    fn fault(lambda: f64) -> Stage {
        Stage::FaultOn(FaultLocation {
            circuit: CircuitRef {
                line: "H1-H2".into(),
                circuit: 1,
            },
            lambda,
        })
    }

    fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn frames_round_trip_and_convention() {
        let delta = 0.7;
        let x = Complex64::new(0.3, -1.2);
        let (d, q) = to_dq(x, delta);
        // X_d + j X_q = j X e^{-j delta}
        let lhs = Complex64::new(d, q);
        let rhs = Complex64::new(0.0, 1.0) * x * Complex64::from_polar(1.0, -delta);
        assert_relative_eq!((lhs - rhs).norm(), 0.0, epsilon = 1e-15);
        assert_relative_eq!((from_dq(d, q, delta) - x).norm(), 0.0, epsilon = 1e-15);
        // An EMF on the q axis.
        let (d, q) = to_dq(Complex64::from_polar(1.3, delta), delta);
        assert_relative_eq!(d, 0.0, epsilon = 1e-15);
        assert_relative_eq!(q, 1.3, epsilon = 1e-15);
    }

    #[test]
    fn intact_ybus_of_study() {
        let n = Network::new(&study(), &Stage::Intact).unwrap();
        let y = n.ybus();
        let h1 = n.node_index("H1").unwrap();
        let h2 = n.node_index("H2").unwrap();
        // Two circuits of 1.1 in parallel = 0.55.
        assert_relative_eq!(y[(h1, h2)].im, 1.0 / 0.55, epsilon = 1e-12);
        assert_relative_eq!(
            y[(h1, h1)].im,
            -(1.0 / 0.55 + 1.0 / 0.53 + 1.0 / 0.129),
            epsilon = 1e-12
        );
        let r = n.reduce().unwrap();
        assert_eq!(r.names, vec!["G1", "G2", "INF"]);
        assert!(r.g.abs().max() < 1e-14, "lossless network");
        assert!(max_diff(&r.b, &r.b.transpose()) < 1e-12);
    }

    /// Kron-reduced currents equal those of the full network solved directly with the
    /// internal EMFs and infinite-bus voltage imposed.
    #[test]
    fn kron_currents_match_full_solution() {
        let mut case = study();
        // Add losses, charging and loads so G matters.
        case.lines[1].r_pu = 0.05;
        case.lines[0].b_shunt_pu = 0.1;
        case.loads.push(crate::case::Load {
            name: None,
            bus: "H2".into(),
            p_pu: 0.4,
            q_pu: 0.1,
            model: Default::default(),
        });
        // A stator resistance on one machine: its source sits behind r_a + j x'_d.
        case.machines[1].r_a_pu = 0.02;
        for stage in [
            Stage::Intact,
            fault(0.3),
            Stage::CircuitOpen(CircuitRef {
                line: "H1-H2".into(),
                circuit: 2,
            }),
        ] {
            let net = Network::new(&case, &stage).unwrap();
            let red = net.reduce().unwrap();
            let e = vec![
                Complex64::from_polar(1.2, 0.6),
                Complex64::from_polar(1.1, 0.4),
                net.infinite_voltage(),
            ];
            let i_red = red.currents(&e);

            // Full extended network: all active nodes + internal nodes, with the
            // voltages of internal nodes and INF imposed by replacing their rows.
            let n = net.nodes().len();
            let m = 2;
            let ybus = net.ybus();
            let active: Vec<usize> = (0..n).filter(|&k| !net.nodes()[k].grounded).collect();
            let na = active.len() + m;
            let mut a = DMatrix::from_element(na, na, Complex64::new(0.0, 0.0));
            let mut rhs = nalgebra::DVector::from_element(na, Complex64::new(0.0, 0.0));
            let pos = |node: usize| active.iter().position(|&k| k == node).unwrap();
            for (r, &k) in active.iter().enumerate() {
                for (c, &l) in active.iter().enumerate() {
                    a[(r, c)] = ybus[(k, l)];
                }
            }
            for (mi, mach) in case.machines.iter().enumerate() {
                let t = pos(net.machine_nodes()[mi]);
                let i = active.len() + mi;
                let ys = Complex64::new(1.0, 0.0) / Complex64::new(mach.r_a_pu, mach.x_d_prime_pu);
                a[(t, t)] += ys;
                a[(t, i)] -= ys;
                // Row i: V_i = E_i.
                a[(i, i)] = Complex64::new(1.0, 0.0);
                rhs[i] = e[mi];
            }
            let inf = pos(net.infinite_node().unwrap());
            let mut full_inf_row = nalgebra::DVector::from_element(na, Complex64::new(0.0, 0.0));
            for c in 0..na {
                full_inf_row[c] = a[(inf, c)];
                a[(inf, c)] = Complex64::new(0.0, 0.0);
            }
            a[(inf, inf)] = Complex64::new(1.0, 0.0);
            rhs[inf] = e[2];
            let v = a.lu().solve(&rhs).unwrap();
            for (mi, mach) in case.machines.iter().enumerate() {
                let t = pos(net.machine_nodes()[mi]);
                let i_full =
                    (v[active.len() + mi] - v[t]) / Complex64::new(mach.r_a_pu, mach.x_d_prime_pu);
                assert_relative_eq!((i_full - i_red[mi]).norm(), 0.0, epsilon = 1e-12);
                // Terminal voltage recovery.
                let vt = red.terminal_voltages(&e)[mi];
                assert_relative_eq!((vt - v[t]).norm(), 0.0, epsilon = 1e-12);
            }
            let i_inf_full: Complex64 = (0..na).map(|c| full_inf_row[c] * v[c]).sum();
            assert_relative_eq!((i_inf_full - i_red[2]).norm(), 0.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn fault_at_lambda_zero_equals_grounded_from_bus() {
        let case = study();
        let f0 = Network::new(&case, &fault(0.0)).unwrap().reduce().unwrap();
        let g = Network::new(&case, &Stage::BusFault("H1".into()))
            .unwrap()
            .reduce()
            .unwrap();
        assert!(max_diff(&f0.b, &g.b) < 1e-12);
        assert!(max_diff(&f0.g, &g.g) < 1e-12);
        let f1 = Network::new(&case, &fault(1.0)).unwrap().reduce().unwrap();
        let g2 = Network::new(&case, &Stage::BusFault("H2".into()))
            .unwrap()
            .reduce()
            .unwrap();
        assert!(max_diff(&f1.b, &g2.b) < 1e-12);
        // A fault on H1 separates G1 from everything but ground.
        assert!(f0.b[(0, 1)].abs() < 1e-12 && f0.b[(0, 2)].abs() < 1e-12);
    }

    #[test]
    fn fault_location_is_continuous() {
        let case = study();
        let at = |l: f64| Network::new(&case, &fault(l)).unwrap().reduce().unwrap();
        let b0 = at(0.0).b;
        let mut prev = f64::INFINITY;
        for l in [1e-2, 1e-3, 1e-4, 1e-6, 1e-8] {
            let d = max_diff(&at(l).b, &b0);
            assert!(d < prev, "not converging: lambda {l}, diff {d}");
            assert!(d < 20.0 * l, "lambda {l}: diff {d}");
            prev = d;
        }
        let b1 = at(1.0).b;
        let d = max_diff(&at(1.0 - 1e-7).b, &b1);
        assert!(d < 1e-5, "{d}");
        // Mid-line fault against the hand-built shunt picture: the faulted circuit
        // becomes shunts 1/(j lambda x) at H1 and 1/(j (1-lambda) x) at H2.
        let mut c2 = case.clone();
        c2.lines[0].circuits = 1;
        c2.loads.push(crate::case::Load {
            name: None,
            bus: "H1".into(),
            p_pu: 0.0,
            q_pu: 1.0 / (0.25 * 1.1),
            model: Default::default(),
        });
        c2.loads.push(crate::case::Load {
            name: None,
            bus: "H2".into(),
            p_pu: 0.0,
            q_pu: 1.0 / (0.75 * 1.1),
            model: Default::default(),
        });
        let hand = Network::new(&c2, &Stage::Intact).unwrap().reduce().unwrap();
        assert!(max_diff(&at(0.25).b, &hand.b) < 1e-12);
    }

    #[test]
    fn circuit_open_halves_corridor() {
        let case = study();
        let net = Network::new(
            &case,
            &Stage::CircuitOpen(CircuitRef {
                line: "H1-H2".into(),
                circuit: 1,
            }),
        )
        .unwrap();
        let y = net.ybus();
        assert_relative_eq!(y[(2, 3)].im, 1.0 / 1.1, epsilon = 1e-12);
    }

    #[test]
    fn errors_name_the_problem() {
        let case = study();
        let bad = Stage::CircuitOpen(CircuitRef {
            line: "H1-H2".into(),
            circuit: 3,
        });
        assert!(matches!(
            Network::new(&case, &bad),
            Err(NetworkError::NoSuchCircuit { circuits: 2, .. })
        ));
        assert!(matches!(
            Network::new(&case, &Stage::BusFault("INF".into())),
            Err(NetworkError::GroundsInfiniteBus { .. })
        ));
        // An isolated bus.
        let mut c = case.clone();
        c.buses.push(crate::case::Bus {
            name: "X".into(),
            kind: crate::case::BusKind::Ht,
            base_kv: None,
            g_shunt_pu: 0.0,
            b_shunt_pu: 0.0,
        });
        let e = Network::new(&c, &Stage::Intact)
            .unwrap()
            .reduce()
            .unwrap_err();
        assert!(
            matches!(&e, NetworkError::Islanded { bus, .. } if bus == "X"),
            "{e}"
        );
        // Two buses connected only to each other.
        c.buses.push(crate::case::Bus {
            name: "Y".into(),
            kind: crate::case::BusKind::Ht,
            base_kv: None,
            g_shunt_pu: 0.0,
            b_shunt_pu: 0.0,
        });
        c.lines.push(crate::case::Line {
            name: "X-Y".into(),
            from: "X".into(),
            to: "Y".into(),
            x_pu: 0.1,
            r_pu: 0.0,
            b_shunt_pu: 0.0,
            circuits: 1,
            in_service: true,
        });
        let e = Network::new(&c, &Stage::Intact)
            .unwrap()
            .reduce()
            .unwrap_err();
        assert!(e.to_string().contains("X, Y"), "{e}");
    }

    #[test]
    fn schedule_of_sequences() {
        let case = study();
        let s2 = fault_schedule(case.fault("near-h1-0.66").unwrap());
        assert_eq!(s2.len(), 3);
        assert_eq!(s2[1].t_start_s, 0.1);
        assert!(matches!(s2[2].stage, Stage::CircuitOpen(_)));
        let s1 = fault_schedule(case.fault("reclose-1.2").unwrap());
        assert_eq!(s1.len(), 4);
        assert_eq!(s1[3].stage, Stage::Intact);
        assert_eq!(
            case.fault("reclose-1.2").unwrap().post_fault_stage(),
            Stage::Intact
        );
    }
}
