//! The network: bus admittance matrix, network configurations ("stages") of a fault
//! sequence, and Kron reduction to the machines' internal nodes plus the infinite bus.
//!
//! # Frames
//! Phasors are in the common network frame (the infinite bus at `angle_deg`, normally
//! 0). A machine at rotor angle `delta` sees a network phasor `X` with d-q components
//! given by `X_d + j X_q = j X e^{-j delta}` (physics notes), i.e.
//! `X_q = Re(X e^{-j delta})`, `X_d = -Im(X e^{-j delta})`, and conversely
//! `X = (X_q - j X_d) e^{j delta}`; see [`to_dq`] and [`from_dq`]. An EMF `E'_q` on the
//! q axis is therefore the phasor `E'_q e^{j delta}`.
//!
//! # Stages
//! [`Stage::Intact`] is the healthy network (pre-fault, and after reclosing in sequence
//! I); [`Stage::FaultOn`] has a bolted three-phase fault at fraction `lambda` of one
//! circuit; [`Stage::CircuitOpen`] has that circuit removed (post-fault, sequence II).
//! [`fault_schedule`] turns a [`FaultScenario`] into the timed list of stages.
//!
//! # Reduction
//! [`Network::reduce`] adds one internal node per machine behind `j x'_d` and eliminates
//! every other bus, keeping `G`: the result is `Y = G + jB` between the internal nodes
//! (machine order) and the infinite bus (last), so that `I = Y E` with `E` the internal
//! EMF phasors and the infinite bus voltage, and `I` the currents injected into the
//! network (out of the machines' internal sources, into the infinite bus node).

use crate::case::{Case, FaultScenario};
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
}

/// The network of one stage (buses only, no machine internal nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    nodes: Vec<Node>,
    branches: Vec<Branch>,
    shunts: Vec<Complex64>,
    infinite: usize,
    infinite_v: Complex64,
    machine_nodes: Vec<usize>,
    machine_names: Vec<String>,
    machine_x_d_prime: Vec<f64>,
}

fn branch_y(r: f64, x: f64) -> Complex64 {
    Complex64::new(1.0, 0.0) / Complex64::new(r, x)
}

impl Network {
    /// Builds the network of `case` in configuration `stage`.
    pub fn new(case: &Case, stage: &Stage) -> Result<Network, NetworkError> {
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
        let bus = |name: &str| {
            case.bus_index(name).ok_or_else(|| NetworkError::Unknown {
                kind: "bus",
                name: name.to_string(),
            })
        };
        let mut branches = Vec::new();
        let j = Complex64::new(0.0, 1.0);

        // Validate the stage's circuit reference.
        let (faulted, opened) = match stage {
            Stage::FaultOn(f) => (Some(f), Some(&f.circuit)),
            Stage::CircuitOpen(c) => (None, Some(c)),
            _ => (None, None),
        };
        if let Some(c) = opened {
            let line = case.line(&c.line).ok_or_else(|| NetworkError::Unknown {
                kind: "line",
                name: c.line.clone(),
            })?;
            if c.circuit == 0 || c.circuit > line.circuits {
                return Err(NetworkError::NoSuchCircuit {
                    line: c.line.clone(),
                    circuit: c.circuit,
                    circuits: line.circuits,
                });
            }
        }
        if let Some(f) = faulted
            && !(0.0..=1.0).contains(&f.lambda)
        {
            return Err(NetworkError::BadLambda { lambda: f.lambda });
        }

        for line in &case.lines {
            let from = bus(&line.from)?;
            let to = bus(&line.to)?;
            let y1 = branch_y(line.r_pu, line.x_pu);
            let b1 = j * line.b_shunt_pu;
            let removed = usize::from(opened.is_some_and(|c| c.line == line.name));
            let healthy = line.circuits - removed;
            if healthy > 0 {
                let n = healthy as f64;
                branches.push(Branch {
                    name: line.name.clone(),
                    from,
                    to,
                    y_series: y1 * n,
                    y_from: b1 * n * 0.5,
                    y_to: b1 * n * 0.5,
                });
            }
            if let Some(f) = faulted.filter(|f| f.circuit.line == line.name) {
                let lam = f.lambda;
                if lam == 0.0 || lam == 1.0 {
                    // The fault sits on a bus: ground it, keep the circuit as it is.
                    nodes[if lam == 0.0 { from } else { to }].grounded = true;
                    branches.push(Branch {
                        name: format!("{}#{}", line.name, f.circuit.circuit),
                        from,
                        to,
                        y_series: y1,
                        y_from: b1 * 0.5,
                        y_to: b1 * 0.5,
                    });
                } else {
                    let fnode = nodes.len();
                    nodes.push(Node {
                        name: format!("F({}#{}@{})", line.name, f.circuit.circuit, lam),
                        bus: None,
                        grounded: true,
                    });
                    branches.push(Branch {
                        name: format!("{}#{}a", line.name, f.circuit.circuit),
                        from,
                        to: fnode,
                        y_series: y1 / lam,
                        y_from: b1 * lam * 0.5,
                        y_to: b1 * lam * 0.5,
                    });
                    let mu = 1.0 - lam;
                    branches.push(Branch {
                        name: format!("{}#{}b", line.name, f.circuit.circuit),
                        from: fnode,
                        to,
                        y_series: y1 / mu,
                        y_from: b1 * mu * 0.5,
                        y_to: b1 * mu * 0.5,
                    });
                }
            }
        }
        for t in &case.transformers {
            branches.push(Branch {
                name: t.name.clone(),
                from: bus(&t.from)?,
                to: bus(&t.to)?,
                y_series: branch_y(t.r_pu, t.x_pu),
                y_from: Complex64::new(0.0, 0.0),
                y_to: Complex64::new(0.0, 0.0),
            });
        }
        let mut shunts = vec![Complex64::new(0.0, 0.0); nodes.len()];
        for l in &case.loads {
            shunts[bus(&l.bus)?] += Complex64::new(l.p_pu, -l.q_pu);
        }
        if let Stage::BusFault(name) = stage {
            nodes[bus(name)?].grounded = true;
        }
        let ib = case.infinite_bus.as_ref().ok_or(NetworkError::Unknown {
            kind: "infinite bus",
            name: String::new(),
        })?;
        let infinite = bus(&ib.bus)?;
        if nodes[infinite].grounded {
            return Err(NetworkError::GroundsInfiniteBus {
                bus: nodes[infinite].name.clone(),
            });
        }
        let machine_nodes = case
            .machines
            .iter()
            .map(|m| bus(&m.bus))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Network {
            nodes,
            branches,
            shunts,
            infinite,
            infinite_v: Complex64::from_polar(ib.v_pu, ib.angle_deg.to_radians()),
            machine_nodes,
            machine_names: case.machines.iter().map(|m| m.name.clone()).collect(),
            machine_x_d_prime: case.machines.iter().map(|m| m.x_d_prime_pu).collect(),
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

    /// Index of the node named `name`.
    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }

    /// Node index of the infinite bus.
    pub fn infinite_node(&self) -> usize {
        self.infinite
    }

    /// Voltage phasor of the infinite bus.
    pub fn infinite_voltage(&self) -> Complex64 {
        self.infinite_v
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
        for (k, s) in self.shunts.iter().enumerate() {
            y[(k, k)] += s;
        }
        for b in &self.branches {
            y[(b.from, b.from)] += b.y_series + b.y_from;
            y[(b.to, b.to)] += b.y_series + b.y_to;
            y[(b.from, b.to)] -= b.y_series;
            y[(b.to, b.from)] -= b.y_series;
        }
        y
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

    /// Kron reduction to the machines' internal nodes (behind `j x'_d`, machine order)
    /// and the infinite bus (last). Errors when the eliminated part is singular,
    /// naming a bus.
    pub fn reduce(&self) -> Result<ReducedNetwork, NetworkError> {
        let n = self.nodes.len();
        let m = self.machine_nodes.len();
        let ne = n + m; // extended: nodes, then internal nodes
        let mut y = DMatrix::from_element(ne, ne, Complex64::new(0.0, 0.0));
        y.view_mut((0, 0), (n, n)).copy_from(&self.ybus());
        let mut extra = Vec::new();
        for (k, (&t, &x)) in self
            .machine_nodes
            .iter()
            .zip(&self.machine_x_d_prime)
            .enumerate()
        {
            let ys = branch_y(0.0, x);
            let i = n + k;
            y[(i, i)] += ys;
            y[(t, t)] += ys;
            y[(i, t)] -= ys;
            y[(t, i)] -= ys;
            extra.push((i, t));
        }
        let kept: Vec<usize> = (n..ne).chain(std::iter::once(self.infinite)).collect();
        let elim: Vec<usize> = (0..n)
            .filter(|&k| !self.nodes[k].grounded && k != self.infinite)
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
        names.push(self.nodes[self.infinite].name.clone());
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
    /// then the infinite bus.
    pub g: DMatrix<f64>,
    /// Susceptance part `B`, same layout.
    pub b: DMatrix<f64>,
    /// Names of the reduced nodes: machine names, then the infinite bus.
    pub names: Vec<String>,
    y: DMatrix<Complex64>,
    recovery: DMatrix<Complex64>,
    elim: Vec<usize>,
    n_nodes: usize,
    infinite: usize,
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
        v[self.infinite] = sources[self.names.len() - 1];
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
                let ys = Complex64::new(0.0, -1.0 / mach.x_d_prime_pu);
                a[(t, t)] += ys;
                a[(t, i)] -= ys;
                // Row i: V_i = E_i.
                a[(i, i)] = Complex64::new(1.0, 0.0);
                rhs[i] = e[mi];
            }
            let inf = pos(net.infinite_node());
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
                let i_full = (v[active.len() + mi] - v[t]) / Complex64::new(0.0, mach.x_d_prime_pu);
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
