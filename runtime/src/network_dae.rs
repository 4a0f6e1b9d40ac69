//! The unreduced network form of the plant (`--network unreduced`): the bus voltages
//! as algebraic unknowns instead of the Kron-reduced admittance between the machines'
//! internal nodes ([`crate::network::Network::reduce`]).
//!
//! Unknowns: the machine part of the plant's layout ([`crate::plant::Layout`] without a
//! law: states, the components' differential states, then the two-axis sources `ψ` and
//! the components' algebraic unknowns), then `V_re`, `V_im` of every network node: the
//! case buses in case order, then the fault nodes of the stages' line faults (a node of
//! one stage is an unknown in every stage).
//!
//! Equations, per stage:
//! - each machine `i` (in service) is its source `E_i = source_phasor(src_i, δ_i)` (seed
//!   (4.7), (4.8)) behind its internal admittance `y_i = 1 / (r_a + j x'_d)` at its
//!   terminal bus `t(i)`: it injects `I_i = y_i (E_i - V_t(i))` (network frame), whose
//!   machine-frame components `machine_frame_currents(I_i, δ_i)` are the `i_d`, `i_q`
//!   of its dynamics; a tripped machine injects nothing;
//! - each node `k` that is neither grounded (a bolted fault), absent from the stage (a
//!   fault node of another stage), nor the infinite bus has Kirchhoff's current law
//!   `sum_j Y'_kj V_j - sum_{i at k} y_i E_i = 0` (real and imaginary parts), with `Y'`
//!   the stage's bus admittance (lines, transformers, constant-impedance loads, shunts,
//!   fault admittances: [`crate::network::Network::ybus_entries`]) plus each connected
//!   machine's `y_i` on its terminal diagonal;
//! - a grounded or absent node has `V = 0`, the infinite bus `V = V_inf`.
//!
//! The machine currents equal those of the reduced form for the same states (the Kron
//! reduction eliminates exactly these node equations), so both forms have the same
//! trajectories; `runtime/tests/network_forms.rs` checks it. The Jacobian is sparse
//! (each machine row couples to its own unknowns and its terminal voltage, each node row
//! to its neighbours and its machines) on one pattern, the union over the stages, so
//! the integrator's sparse LU ([`dfl_numerics::SparsePattern`]) analyses it once per
//! run. Under a control law the field voltages are algebraic unknowns as in the reduced
//! plant, and a law that measures current rates adds them and the bus-voltage rates as
//! unknowns ([`law`]).
//!
//! Control components (exciters, governors, stabilizers) run as in the reduced plant
//! ([`crate::plant::Plant::with_components`]): the same [`crate::control::Bank`], the
//! same external signals (machine outputs and currents, here at the terminal voltage
//! unknowns), with sparse derivative rows on each machine's own columns (its states,
//! its `ψ`, its terminal voltage), the same limit events and the same rest.

use crate::control::{ExtRows, External, PatternSink};
use crate::models::with_model;
use crate::network::Network;
use crate::plant::controls::{Controls, Measure};
use crate::plant::{
    ControllerParams, FieldLimiters, Layout, MachineControls, MachineParams, MachineSignals,
    N_EXTERNAL, PlantError, RateForm, Terms, check_law_beside_components,
};
use dfl_generated::network;
use dfl_model_api::{Buf, MachineModel};
use dfl_numerics::SparsePattern;
use dfl_numerics::radau5::{DaeSystem, SystemError};
use nalgebra::DMatrix;
use num_complex::Complex64;

use crate::models::{Law, ModelKind};

mod law;

/// The network form a simulation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, clap::ValueEnum)]
pub enum NetworkForm {
    /// The Kron-reduced dense admittance between the machines' internal nodes.
    Reduced,
    /// Bus voltages as algebraic unknowns, a sparse Jacobian and a sparse LU.
    Unreduced,
    /// Unreduced from [`AUTO_UNREDUCED_MIN_MACHINES`] machines on, reduced otherwise: the
    /// default, so that a large system takes the sparse path without a flag.
    #[default]
    Auto,
}

/// Machine count from which [`NetworkForm::Auto`] takes the unreduced form, about
/// where the unreduced form overtakes the reduced one (docs/numerics.md, "Large
/// systems").
pub const AUTO_UNREDUCED_MIN_MACHINES: usize = 50;

impl NetworkForm {
    /// The form's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            NetworkForm::Reduced => "reduced",
            NetworkForm::Unreduced => "unreduced",
            NetworkForm::Auto => "auto",
        }
    }

    /// Every form, in command-line order.
    pub const ALL: [NetworkForm; 3] = [
        NetworkForm::Reduced,
        NetworkForm::Unreduced,
        NetworkForm::Auto,
    ];

    /// The form of a name ([`NetworkForm::name`]); `None` for any other.
    pub fn from_name(name: &str) -> Option<NetworkForm> {
        NetworkForm::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The form a run of `n_machines` machines uses: `Auto` resolved (by size, with or
    /// without a law or control components).
    pub fn resolve(self, n_machines: usize) -> NetworkForm {
        match self {
            NetworkForm::Auto if n_machines >= AUTO_UNREDUCED_MIN_MACHINES => {
                NetworkForm::Unreduced
            }
            NetworkForm::Auto => NetworkForm::Reduced,
            f => f,
        }
    }
}

/// One stage of the unreduced network.
#[derive(Clone, Debug)]
struct StageNet {
    /// Bus admittance terms `(row, col, g, b)` over the unified nodes, machines'
    /// internal admittances included, rows of fixed nodes left out.
    entries: Vec<(usize, usize, f64, f64)>,
    /// Per node: `None` for a KCL row, `Some(V)` for a fixed voltage.
    fixed: Vec<Option<[f64; 2]>>,
    /// Machines connected in this stage.
    machine_on: Vec<bool>,
}

/// The network of every stage of a run over one node set (built once per preparation).
#[derive(Clone, Debug)]
pub struct UnreducedNetwork {
    /// Node names: the case buses, then the stages' fault nodes.
    pub node_names: Vec<String>,
    /// Terminal node of each machine.
    machine_nodes: Vec<usize>,
    /// Internal admittance `[g, b]` of each machine.
    machine_y: Vec<[f64; 2]>,
    stages: Vec<StageNet>,
}

impl UnreducedNetwork {
    /// The stage networks `nets` (in schedule order, of one case) over their union of
    /// nodes, with the infinite-bus voltage `v_inf` (the load flow's).
    pub fn new(nets: &[Network], v_inf: Complex64) -> UnreducedNetwork {
        let mut node_names: Vec<String> = Vec::new();
        let mut index: std::collections::HashMap<String, usize> = Default::default();
        let mut maps: Vec<Vec<usize>> = Vec::new();
        for net in nets {
            let map = net
                .nodes()
                .iter()
                .map(|nd| {
                    *index.entry(nd.name.clone()).or_insert_with(|| {
                        node_names.push(nd.name.clone());
                        node_names.len() - 1
                    })
                })
                .collect();
            maps.push(map);
        }
        let nn = node_names.len();
        let first = nets.first();
        let machine_y: Vec<[f64; 2]> = first
            .map(|n| n.machine_admittances())
            .unwrap_or_default()
            .iter()
            .map(|y| [y.re, y.im])
            .collect();
        let machine_nodes: Vec<usize> = match (first, maps.first()) {
            (Some(n), Some(map)) => n.machine_nodes().iter().map(|&k| map[k]).collect(),
            _ => Vec::new(),
        };
        let stages = nets
            .iter()
            .zip(&maps)
            .map(|(net, map)| {
                let mut fixed = vec![Some([0.0, 0.0]); nn];
                for (k, nd) in net.nodes().iter().enumerate() {
                    if !nd.grounded {
                        fixed[map[k]] = None;
                    }
                }
                if let Some(k) = net.infinite_node() {
                    fixed[map[k]] = Some([v_inf.re, v_inf.im]);
                }
                let mut entries: Vec<(usize, usize, f64, f64)> = net
                    .ybus_entries()
                    .into_iter()
                    .map(|(r, c, v)| (map[r], map[c], v.re, v.im))
                    .filter(|e| fixed[e.0].is_none())
                    .collect();
                let machine_on = net.machine_in_service().to_vec();
                for (i, &t) in machine_nodes.iter().enumerate() {
                    if machine_on[i] && fixed[t].is_none() {
                        entries.push((t, t, machine_y[i][0], machine_y[i][1]));
                    }
                }
                StageNet {
                    entries,
                    fixed,
                    machine_on,
                }
            })
            .collect();
        UnreducedNetwork {
            node_names,
            machine_nodes,
            machine_y,
            stages,
        }
    }

    /// Number of nodes (two voltage unknowns each).
    pub fn n_nodes(&self) -> usize {
        self.node_names.len()
    }

    /// Number of stages.
    pub fn n_stages(&self) -> usize {
        self.stages.len()
    }
}

/// The plant in the unreduced network form, without a control law, with the machines'
/// control components (exciters, governors, stabilizers) when they have any.
pub struct UnreducedPlant {
    pub models: Vec<ModelKind>,
    pub omega_0: f64,
    pub machines: Vec<MachineParams>,
    /// Field voltage of each machine without an exciter (constant: no law), and the
    /// operating point's of each with one.
    pub e_f: Vec<f64>,
    /// The machine and component part of the unknowns (states, two-axis sources,
    /// component unknowns): the voltages follow.
    pub layout: Layout,
    /// The control components ([`UnreducedPlant::with_components`]).
    comp: Option<Box<Controls>>,
    /// Outputs of the machines that components read (each from its first output row).
    y_out: Vec<f64>,
    /// Per machine with components: its outputs' derivatives, by its states then by
    /// `[i_d, i_q]` (column-major, `N_OUTPUTS` rows), of the last Jacobian evaluation.
    out_jac: Vec<Vec<f64>>,
    /// Per machine: the derivatives of its currents of the last Jacobian evaluation.
    nd: Vec<NetDerivs>,
    pub signals: Vec<MachineSignals>,
    net: UnreducedNetwork,
    stage: usize,
    /// First voltage unknown.
    v0: usize,
    n: usize,
    pattern: SparsePattern,
    /// Jacobian values of the dense [`DaeSystem::jacobian`] path.
    values: Vec<f64>,
    /// Residual scratch of the Jacobian evaluations.
    fbuf: Vec<f64>,
    /// Each machine's network quantities of the current evaluation.
    mnet: Vec<MachineNet>,
    /// The control law (`Law::None`: none) and each machine's controller.
    pub law: Law,
    pub control: Vec<ControllerParams>,
    /// The laws' limiter modes, holds, angle reference and guard count.
    laws: law::LawState,
    /// First bus-voltage-rate unknown (`dV_re/dt`, `dV_im/dt` per node, after the
    /// voltages), when the law measures current rates.
    w0: Option<usize>,
    /// The two centre-of-inertia unknowns `[δ_COI - δ_0,COI, ω_COI]` (last), with the
    /// centre-of-inertia law reference.
    coi: Option<usize>,
    /// Per machine under a law: the columns and values of its rate and measurement rows.
    local: Vec<law::Local>,
    /// Scratch of [`UnreducedPlant::hold_outside_domain`].
    hold: law::HoldScratch,
}

/// Derivatives of one machine's `[i_d, i_q]`: w.r.t. its angle, its two source
/// components and its terminal voltage `[re, im]`.
#[derive(Clone, Copy, Default)]
struct NetDerivs {
    delta: [f64; 2],
    src: [[f64; 2]; 2],
    v: [[f64; 2]; 2],
}

/// One machine's network quantities at `y`.
#[derive(Clone, Copy, Default)]
struct MachineNet {
    /// `[sin δ, cos δ]`.
    sc: [f64; 2],
    src: [f64; 2],
    /// Source phasor `E` and injected current `I` (network frame).
    e: [f64; 2],
    /// `[i_d, i_q]`.
    dq: [f64; 2],
}

/// `y · v` for a complex admittance `y = [g, b]` and phasor `v`.
#[inline]
fn cmul(y: [f64; 2], v: [f64; 2]) -> [f64; 2] {
    [y[0] * v[0] - y[1] * v[1], y[0] * v[1] + y[1] * v[0]]
}

impl UnreducedPlant {
    /// The plant of machines on `models` with data `machines` and constant field
    /// voltages `e_f` on the network `net`, starting in stage 0.
    pub fn new(
        models: Vec<ModelKind>,
        omega_0: f64,
        machines: Vec<MachineParams>,
        e_f: Vec<f64>,
        net: UnreducedNetwork,
    ) -> Result<Self, PlantError> {
        Self::with_components(models, omega_0, machines, e_f, net, Vec::new())
    }

    /// [`UnreducedPlant::new`] with control components on the machines, as
    /// [`crate::plant::Plant::with_components`] takes them (one entry per machine, or
    /// none): an exciter drives its machine's field voltage (`e_f` is then the operating
    /// point's, its output at rest), a governor its mechanical power. Before a run the
    /// components must rest at the operating point: [`UnreducedPlant::init_components`].
    pub fn with_components(
        models: Vec<ModelKind>,
        omega_0: f64,
        machines: Vec<MachineParams>,
        e_f: Vec<f64>,
        net: UnreducedNetwork,
        components: Vec<MachineControls>,
    ) -> Result<Self, PlantError> {
        let control = e_f
            .iter()
            .map(|&e| ControllerParams {
                k: [0.0; 3],
                delta_0: 0.0,
                e_f_min: f64::NEG_INFINITY,
                e_f_max: f64::INFINITY,
                e_f_fixed: e,
                y_offset: 0.0,
                law: false,
            })
            .collect();
        Self::with_law(
            models,
            Law::None,
            omega_0,
            machines,
            control,
            net,
            components,
            None,
        )
    }

    /// [`UnreducedPlant::with_components`] under the control law `law` with the
    /// controllers `control` (one per machine; `e_f_fixed` is the field voltage of a
    /// machine without the law and without an exciter), the laws measuring angles and
    /// speeds from the network frame (`coi_weights` `None`) or from the centre of
    /// inertia with those weights ([`crate::plant::Plant::set_law_reference`]). A law
    /// that measures current rates adds the machines' rates `j_d`, `j_q` and the
    /// bus-voltage rates as algebraic unknowns (docs/numerics.md, "Large systems").
    #[allow(clippy::too_many_arguments)]
    pub fn with_law(
        models: Vec<ModelKind>,
        law: Law,
        omega_0: f64,
        machines: Vec<MachineParams>,
        control: Vec<ControllerParams>,
        net: UnreducedNetwork,
        components: Vec<MachineControls>,
        coi_weights: Option<Vec<f64>>,
    ) -> Result<Self, PlantError> {
        let n_m = machines.len();
        if models.len() != n_m || control.len() != n_m || net.machine_nodes.len() != n_m {
            return Err(PlantError::Shape(format!(
                "{} machine models, {} machines, {} controllers and {} terminal nodes: must be equal",
                models.len(),
                n_m,
                control.len(),
                net.machine_nodes.len()
            )));
        }
        check_law_beside_components(law, &components, &control)?;
        if let Some(w) = &coi_weights
            && w.len() != n_m
        {
            return Err(PlantError::Shape(format!(
                "{} centre-of-inertia weights for {} machines",
                w.len(),
                n_m
            )));
        }
        let e_f: Vec<f64> = control.iter().map(|c| c.e_f_fixed).collect();
        let law_on: Vec<bool> = control.iter().map(|c| c.law).collect();
        // The rates as unknowns: local rows, and the two-axis source's rate reads them.
        let (layout, comp) = crate::plant::controls::layout_with_controls(
            &models,
            law,
            &law_on,
            &machines,
            RateForm::Implicit,
            &components,
            &e_f,
            omega_0,
            false,
        )?;
        let v0 = layout.n;
        let mut n = v0 + 2 * net.n_nodes();
        let w0 = layout.rates.map(|_| {
            let at = n;
            n += 2 * net.n_nodes();
            at
        });
        let coi_weights = coi_weights.filter(|_| law != Law::None);
        let coi = coi_weights.as_ref().map(|_| {
            let at = n;
            n += 2;
            at
        });
        let mut plant = UnreducedPlant {
            signals: vec![MachineSignals::default(); models.len()],
            models,
            omega_0,
            machines,
            e_f,
            y_out: vec![0.0; layout.n_outputs],
            out_jac: Vec::new(),
            nd: vec![NetDerivs::default(); n_m],
            layout,
            comp,
            net,
            stage: 0,
            v0,
            n,
            pattern: SparsePattern::default(),
            values: Vec::new(),
            fbuf: vec![0.0; n],
            mnet: Vec::new(),
            law,
            control,
            laws: law::LawState::new(n_m, coi_weights),
            w0,
            coi,
            local: Vec::new(),
            hold: law::HoldScratch::default(),
        };
        plant.mnet = vec![MachineNet::default(); n_m];
        plant.size_component_rows();
        plant.size_law_rows();
        plant.pattern = plant.build_pattern();
        plant.values = vec![0.0; plant.pattern.nnz()];
        Ok(plant)
    }

    /// The columns of each controlled machine's measurements (its states, its algebraic
    /// source, its terminal voltage) and room for their derivatives.
    fn size_component_rows(&mut self) {
        let Some(comp) = self.comp.as_deref_mut() else {
            return;
        };
        let n_m = self.layout.n_machines;
        comp.ext_cols = vec![Vec::new(); n_m];
        comp.ext_vals = vec![Vec::new(); N_EXTERNAL * n_m];
        self.out_jac = vec![Vec::new(); n_m];
        for (i, att) in comp.attached.iter().enumerate() {
            if att.is_none() {
                continue;
            }
            let m = &self.layout.machines[i];
            let vt = self.v0 + 2 * self.net.machine_nodes[i];
            let mut cols: Vec<usize> = (m.x0..m.x0 + m.nx).collect();
            cols.extend(m.psi);
            cols.extend([vt, vt + 1]);
            for e in 0..N_EXTERNAL {
                comp.ext_vals[N_EXTERNAL * i + e] = vec![0.0; cols.len()];
            }
            comp.ext_cols[i] = cols;
            let ny = with_model!(m.model, M => M::N_OUTPUTS);
            self.out_jac[i] = vec![0.0; ny * (m.nx + 2)];
        }
    }

    /// Switch to stage `k` of the network.
    pub fn set_stage(&mut self, k: usize) {
        self.stage = k.min(self.net.n_stages().saturating_sub(1));
    }

    /// Index of node `k`'s real voltage part (the imaginary part follows).
    pub fn voltage(&self, k: usize) -> usize {
        self.v0 + 2 * k
    }

    /// Readable name of unknown `k`.
    pub fn name(&self, k: usize) -> String {
        if k < self.v0 {
            return self.layout.name(k);
        }
        if let Some(c) = self.coi
            && k >= c
        {
            return if k == c { "delta_coi" } else { "omega_coi" }.into();
        }
        let (base, prefix) = match self.w0 {
            Some(w0) if k >= w0 => (w0, "dv"),
            _ => (self.v0, "v"),
        };
        let node = (k - base) / 2;
        let part = if (k - base).is_multiple_of(2) {
            "re"
        } else {
            "im"
        };
        match self.net.node_names.get(node) {
            Some(b) => format!("{prefix}_{part}_{b}"),
            None => format!("unknown_{k}"),
        }
    }

    /// The unknowns machine `i`'s currents depend on: angle, sources (or `None`), and
    /// terminal voltage.
    fn machine_cols(&self, i: usize) -> (usize, [Terms; 2], [usize; 2]) {
        let m = &self.layout.machines[i];
        let src = m.source.map(|s| s.terms());
        let vt = self.voltage(self.net.machine_nodes[i]);
        (m.delta, src, [vt, vt + 1])
    }

    /// The union of the stages' Jacobian patterns.
    fn build_pattern(&self) -> SparsePattern {
        let mut e: Vec<(usize, usize)> = Vec::new();
        for (i, m) in self.layout.machines.iter().enumerate() {
            let (d, src, vt) = self.machine_cols(i);
            let mut cols: Vec<usize> = (m.x0..m.x0 + m.nx).collect();
            cols.push(d);
            cols.extend(src.iter().flat_map(|t| t.iter().map(|(k, _)| k)));
            cols.extend(vt);
            let mut rows: Vec<usize> = (m.x0..m.x0 + m.nx).collect();
            rows.extend(m.psi);
            for &r in &rows {
                for &c in &cols {
                    e.push((r, c));
                }
            }
            // The dynamics read the law's field voltage, the exciter's and the
            // governor's outputs.
            let ef = self.layout.ef.map(|o| o + i);
            for c in ef.iter().chain(&m.e_fd).chain(&m.p_m) {
                e.extend((m.x0..m.x0 + m.nx).map(|r| (r, *c)));
            }
            // The terminal node's KCL rows: the injection y_i E_i.
            for r in vt {
                e.push((r, d));
                for c in src.iter().flat_map(|t| t.iter().map(|(k, _)| k)) {
                    e.push((r, c));
                }
            }
        }
        for st in &self.net.stages {
            for &(r, c, _, _) in &st.entries {
                let (vr, vc) = (self.voltage(r), self.voltage(c));
                for (a, b) in [(vr, vc), (vr, vc + 1), (vr + 1, vc), (vr + 1, vc + 1)] {
                    e.push((a, b));
                }
            }
        }
        if let Some(comp) = self.comp.as_deref() {
            comp.bank
                .pattern_entries(|x| &comp.ext_cols[x / N_EXTERNAL][..], &mut e);
        }
        self.law_pattern(&mut e);
        SparsePattern::from_entries(self.n, &e).expect("pattern entries are in range")
    }

    /// Machine `i`'s network quantities at `y` (zero current when tripped).
    fn machine_net(&self, i: usize, y: &[f64]) -> MachineNet {
        let m = &self.layout.machines[i];
        let src = m.source.map(|s| s.value(y));
        let (sn, cs) = y[m.delta].sin_cos();
        let sc = [sn, cs];
        let mut e = [0.0; 2];
        network::source_phasor(&src, &sc, &mut e);
        let mut dq = [0.0; 2];
        if self.net.stages[self.stage].machine_on[i] {
            let vt = self.voltage(self.net.machine_nodes[i]);
            let cur = cmul(self.net.machine_y[i], [e[0] - y[vt], e[1] - y[vt + 1]]);
            let mut c = [0.0; 2];
            network::machine_frame_currents(&cur, &sc, &mut c);
            dq = [
                c[network::machine_frame_currents_i::I_D],
                c[network::machine_frame_currents_i::I_Q],
            ];
        }
        MachineNet { sc, src, e, dq }
    }

    /// Derivatives of machine `i`'s `[i_d, i_q]`, from the generated kernels (each is
    /// linear in its phasor input and in `[sin, cos]`, so these are exact).
    fn net_derivs(&self, i: usize, mn: &MachineNet, y: &[f64]) -> NetDerivs {
        if !self.net.stages[self.stage].machine_on[i] {
            return NetDerivs::default();
        }
        let yi = self.net.machine_y[i];
        let vt = self.voltage(self.net.machine_nodes[i]);
        let dsc = [mn.sc[1], -mn.sc[0]];
        let mf = |v: [f64; 2], sc: &[f64; 2]| {
            let mut c = [0.0; 2];
            network::machine_frame_currents(&v, sc, &mut c);
            [
                c[network::machine_frame_currents_i::I_D],
                c[network::machine_frame_currents_i::I_Q],
            ]
        };
        let cur = cmul(yi, [mn.e[0] - y[vt], mn.e[1] - y[vt + 1]]);
        let mut de = [0.0; 2];
        network::source_phasor(&mn.src, &dsc, &mut de);
        let a = mf(cur, &dsc);
        let b = mf(cmul(yi, de), &mn.sc);
        let mut d = NetDerivs {
            delta: [a[0] + b[0], a[1] + b[1]],
            ..NetDerivs::default()
        };
        for c in 0..2 {
            let mut unit = [0.0; 2];
            unit[c] = 1.0;
            let mut des = [0.0; 2];
            network::source_phasor(&unit, &mn.sc, &mut des);
            d.src[c] = mf(cmul(yi, des), &mn.sc);
            let dv = cmul(yi, unit);
            d.v[c] = mf([-dv[0], -dv[1]], &mn.sc);
        }
        d
    }

    /// Machine `i` on model `M`: its dynamics (and ψ residual) into `f`, its outputs into
    /// `signals`; with `jac`, its rows of the Jacobian on the pattern.
    fn machine_block<M: MachineModel>(
        &mut self,
        i: usize,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let mn = self.machine_net(i, y);
        self.mnet[i] = mn;
        let m = &self.layout.machines[i];
        let xo = m.x0;
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(&y[xo..xo + M::N_STATES]);
        let mut data = self.machines[i];
        data.p_m = self.layout.p_m_at(i, data.p_m, y);
        let p = M::params(&data);
        let e_f = match (self.layout.ef, m.e_fd) {
            (Some(o), _) => y[o + i],
            (None, Some(k)) => y[k],
            (None, None) => self.e_f[i],
        };
        let mut dx = M::X::zeros();
        M::rhs(&x, e_f, &mn.dq, &p, &mut dx);
        f[xo..xo + M::N_STATES].copy_from_slice(dx.as_ref());
        let mut out = M::Y::zeros();
        M::outputs(&x, &mn.dq, &p, &mut out);
        let o = out.as_ref();
        if m.controlled {
            self.y_out[m.y0..m.y0 + M::N_OUTPUTS].copy_from_slice(o);
        }
        let sg = &mut self.signals[i];
        sg.i_d = mn.dq[0];
        sg.i_q = mn.dq[1];
        sg.p_e = o[M::P_E];
        sg.q_e = o[M::Q_E];
        sg.e_f = e_f;
        if let (Some(ps), Some(k)) = (m.psi, m.source_output) {
            f[ps] = y[ps] - o[k];
        }
        let Some(jac) = jac else { return };
        let nd = self.net_derivs(i, &mn, y);
        self.nd[i] = nd;
        let (dcol, src, vt) = self.machine_cols(i);
        let pat = &self.pattern;
        let mut add = |r: usize, c: usize, v: f64| {
            if v != 0.0 {
                let k = pat.position(r, c).expect("entry in the pattern");
                jac[k] += v;
            }
        };
        // d(row)/dy from d(row)/d net (a pair of weights) through the current derivatives.
        let chain = |r: usize, w: [f64; 2], add: &mut dyn FnMut(usize, usize, f64)| {
            add(r, dcol, w[0] * nd.delta[0] + w[1] * nd.delta[1]);
            for c in 0..2 {
                for (k, a) in src[c].iter() {
                    add(r, k, a * (w[0] * nd.src[c][0] + w[1] * nd.src[c][1]));
                }
                add(r, vt[c], w[0] * nd.v[c][0] + w[1] * nd.v[c][1]);
            }
        };
        let nx = M::N_STATES;
        let mut jx = M::DxDx::zeros();
        let mut ju = M::X::zeros();
        let mut jn = M::DxDnet::zeros();
        M::rhs_jacobian(&x, e_f, &mn.dq, &p, &mut jx, &mut ju, &mut jn);
        let (jx, jn) = (jx.as_ref(), jn.as_ref());
        for r in 0..nx {
            for c in 0..nx {
                add(xo + r, xo + c, jx[r + nx * c]);
            }
            chain(xo + r, [jn[r], jn[r + nx]], &mut add);
        }
        if let (Some(k), true) = (self.layout.ef.map(|o| o + i).or(m.e_fd), M::HAS_FIELD) {
            for (r, &v) in ju.as_ref().iter().enumerate() {
                add(xo + r, k, v);
            }
        }
        if let Some(k) = m.p_m {
            // Affine in P_m (as in the reduced plant): the difference of the right-hand
            // sides one unit apart is the exact column, times S_machine / S_system.
            let mut data1 = data;
            data1.p_m += 1.0;
            let mut dx1 = M::X::zeros();
            M::rhs(&x, e_f, &mn.dq, &M::params(&data1), &mut dx1);
            for (r, (&a, &b)) in dx1.as_ref().iter().zip(dx.as_ref()).enumerate() {
                add(xo + r, k, (a - b) * m.mva_ratio);
            }
        }
        if m.psi.is_some() || m.controlled {
            let ny = M::N_OUTPUTS;
            let mut yx = M::DyDx::zeros();
            let mut yn = M::DyDnet::zeros();
            M::outputs_jacobian(&x, &mn.dq, &p, &mut yx, &mut yn);
            let (yx, yn) = (yx.as_ref(), yn.as_ref());
            if let (Some(ps), Some(k)) = (m.psi, m.source_output) {
                add(ps, ps, 1.0);
                for c in 0..nx {
                    add(ps, xo + c, -yx[k + ny * c]);
                }
                chain(ps, [-yn[k], -yn[k + ny]], &mut add);
            }
            if m.controlled {
                let oj = &mut self.out_jac[i];
                oj[..ny * nx].copy_from_slice(yx);
                oj[ny * nx..].copy_from_slice(yn);
            }
        }
    }

    /// The external signals of every controlled machine (and with `jac` their sparse
    /// derivative rows, on each machine's columns [`Controls::ext_cols`]) from this
    /// evaluation's outputs, currents and (with `jac`) their derivatives.
    fn external(&mut self, y: &[f64], jac: bool) {
        let Some(comp) = self.comp.as_deref_mut() else {
            return;
        };
        for (i, att) in comp.attached.iter().enumerate() {
            let Some(att) = att else { continue };
            let m = &self.layout.machines[i];
            let (nx, y0) = (m.nx, m.y0);
            let dq = self.mnet[i].dq;
            let ny = if jac {
                self.out_jac[i].len() / (nx + 2)
            } else {
                0
            };
            // Column positions in ext_cols[i]: states, then psi, then the voltage.
            let (pv, psi_pos) = (nx + usize::from(m.psi.is_some()), m.psi.map(|_| nx));
            let nd = &self.nd[i];
            let src = m.source.map(|s| s.terms());
            let cols = &comp.ext_cols[i];
            let pos = |k: usize| -> usize {
                if (m.x0..m.x0 + nx).contains(&k) {
                    k - m.x0
                } else {
                    debug_assert_eq!(Some(k), m.psi);
                    psi_pos.expect("a source term is a state or the algebraic source")
                }
            };
            for (e, ms) in att.measures.iter().enumerate() {
                let row = N_EXTERNAL * i + e;
                comp.ext[row] = match *ms {
                    Measure::Output(k, sc) => sc * self.y_out[y0 + k],
                    Measure::Current(c, sc) => sc * dq[c],
                    Measure::Speed(sc) => sc * y[m.omega],
                    Measure::Missing => f64::NAN,
                };
                if !jac {
                    continue;
                }
                let vals = &mut comp.ext_vals[row];
                vals.fill(0.0);
                // d(signal) = w . d[i_d, i_q] (+ the state part of an output).
                let w = match *ms {
                    Measure::Output(k, sc) => {
                        let oj = &self.out_jac[i];
                        for c in 0..nx {
                            vals[c] += sc * oj[k + ny * c];
                        }
                        [sc * oj[ny * nx + k], sc * oj[ny * nx + ny + k]]
                    }
                    Measure::Current(0, sc) => [sc, 0.0],
                    Measure::Current(_, sc) => [0.0, sc],
                    Measure::Speed(sc) => {
                        vals[m.omega - m.x0] += sc;
                        [0.0, 0.0]
                    }
                    Measure::Missing => [0.0, 0.0],
                };
                if w == [0.0, 0.0] {
                    continue;
                }
                vals[m.delta - m.x0] += w[0] * nd.delta[0] + w[1] * nd.delta[1];
                for c in 0..2 {
                    for (k, a) in src[c].iter() {
                        vals[pos(k)] += a * (w[0] * nd.src[c][0] + w[1] * nd.src[c][1]);
                    }
                    vals[pv + c] += w[0] * nd.v[c][0] + w[1] * nd.v[c][1];
                }
                debug_assert_eq!(vals.len(), cols.len());
            }
        }
    }

    /// Residual and (with `jac`) Jacobian values on the pattern.
    fn eval(&mut self, y: &[f64], f: &mut [f64], mut jac: Option<&mut [f64]>) {
        for i in 0..self.layout.n_machines {
            with_model!(self.models[i], M => self.machine_block::<M>(i, y, f, jac.as_deref_mut()));
        }
        self.network_rows(y, f, jac.as_deref_mut());
        if self.law != Law::None {
            self.law_part(y, f, jac.as_deref_mut());
        }
        if self.comp.is_some() {
            self.external(y, jac.is_some());
            let Some(comp) = self.comp.as_deref_mut() else {
                return;
            };
            let Controls {
                bank,
                ext,
                ext_cols,
                ext_vals,
                ..
            } = comp;
            match jac {
                Some(values) => {
                    let ext = External {
                        values: ext,
                        rows: Some(ExtRows::Sparse {
                            cols: ext_cols,
                            group: N_EXTERNAL,
                            vals: ext_vals,
                        }),
                    };
                    let mut sink = PatternSink {
                        pattern: &self.pattern,
                        values,
                    };
                    bank.residual_jacobian(y, &ext, f, &mut sink);
                }
                None => {
                    let ext = External {
                        values: ext,
                        rows: None,
                    };
                    bank.residual(y, &ext, f);
                }
            }
        }
    }

    /// The node rows: fixed voltages, or Kirchhoff's current law.
    fn network_rows(&mut self, y: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        let st = &self.net.stages[self.stage];
        let v0 = self.v0;
        // Node rows: fixed voltages, or KCL.
        for (k, fx) in st.fixed.iter().enumerate() {
            let r = v0 + 2 * k;
            match fx {
                Some(v) => {
                    f[r] = y[r] - v[0];
                    f[r + 1] = y[r + 1] - v[1];
                }
                None => {
                    f[r] = 0.0;
                    f[r + 1] = 0.0;
                }
            }
        }
        for &(r, c, g, b) in &st.entries {
            let (vr, vc) = (v0 + 2 * r, v0 + 2 * c);
            let i = cmul([g, b], [y[vc], y[vc + 1]]);
            f[vr] += i[0];
            f[vr + 1] += i[1];
        }
        for i in 0..self.layout.n_machines {
            let t = self.net.machine_nodes[i];
            if !st.machine_on[i] || st.fixed[t].is_some() {
                continue;
            }
            let inj = cmul(self.net.machine_y[i], self.mnet[i].e);
            f[v0 + 2 * t] -= inj[0];
            f[v0 + 2 * t + 1] -= inj[1];
        }
        let Some(jac) = jac else { return };
        let pat = &self.pattern;
        let mut add = |r: usize, c: usize, v: f64| {
            let k = pat.position(r, c).expect("entry in the pattern");
            jac[k] += v;
        };
        for (k, fx) in st.fixed.iter().enumerate() {
            if fx.is_some() {
                let r = v0 + 2 * k;
                add(r, r, 1.0);
                add(r + 1, r + 1, 1.0);
            }
        }
        for &(r, c, g, b) in &st.entries {
            let (vr, vc) = (v0 + 2 * r, v0 + 2 * c);
            add(vr, vc, g);
            add(vr, vc + 1, -b);
            add(vr + 1, vc, b);
            add(vr + 1, vc + 1, g);
        }
        for i in 0..self.layout.n_machines {
            let t = self.net.machine_nodes[i];
            if !st.machine_on[i] || st.fixed[t].is_some() {
                continue;
            }
            let m = &self.layout.machines[i];
            let yi = self.net.machine_y[i];
            let MachineNet { sc, src, .. } = self.mnet[i];
            let [sn, cs] = sc;
            let r = v0 + 2 * t;
            let mut de = [0.0; 2];
            network::source_phasor(&src, &[cs, -sn], &mut de);
            let d = cmul(yi, de);
            add(r, m.delta, -d[0]);
            add(r + 1, m.delta, -d[1]);
            for (c, slot) in m.source.iter().enumerate() {
                for (k, a) in slot.terms().iter() {
                    let mut unit = [0.0; 2];
                    unit[c] = 1.0;
                    let mut des = [0.0; 2];
                    network::source_phasor(&unit, &[sn, cs], &mut des);
                    let d = cmul(yi, des);
                    add(r, k, -a * d[0]);
                    add(r + 1, k, -a * d[1]);
                }
            }
        }
    }

    /// The machine outputs at `y` into `signals` (`P_e`, `Q_e`, currents, `E_f`).
    pub fn eval_signals(&mut self, y: &[f64], f: &mut [f64]) {
        self.eval(y, f, None);
    }

    /// Whether the plant carries control components.
    pub fn has_components(&self) -> bool {
        self.comp.is_some()
    }

    /// The component instances (all machines), e.g. to read their limit modes.
    pub fn components(&self) -> &[crate::control::Instance] {
        self.comp.as_deref().map_or(&[], |c| &c.bank.instances[..])
    }

    /// Put every component at rest at the operating point `y` (machine states, their
    /// algebraic sources and at least the machines' terminal voltages of an equilibrium
    /// at the machines' operating `E_f` and `P_m`), as
    /// [`crate::plant::Plant::init_components`] does: writes their unknowns into `y`
    /// (kept for [`UnreducedPlant::component_rest`]) and sets the setpoints.
    pub fn init_components(&mut self, y: &mut [f64]) -> Result<(), PlantError> {
        if self.comp.is_none() {
            return Ok(());
        }
        Controls::seed_outputs(&self.layout, &self.machines, &self.e_f, y);
        self.eval_external(y);
        let Some(mut comp) = self.comp.take() else {
            return Ok(());
        };
        let r = comp.rest_at(&self.layout, &self.machines, &self.e_f, y);
        self.comp = Some(comp);
        r
    }

    /// Write the components' rest values (from [`UnreducedPlant::init_components`])
    /// into `y`; returns whether they were initialized (always true without components).
    pub fn component_rest(&self, y: &mut [f64]) -> bool {
        self.comp.as_deref().is_none_or(|c| c.write_rest(y))
    }

    /// Index in `y` of machine `i`'s terminal voltage (real part; the imaginary follows).
    pub fn terminal_voltage(&self, i: usize) -> usize {
        self.voltage(self.net.machine_nodes[i])
    }

    /// An evaluation at `y` without the Jacobian, for the external signals it leaves in
    /// the components ([`Controls::ext`]): the bank's rest, settle and event calls read them.
    fn eval_external(&mut self, y: &[f64]) {
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval(y, &mut f, None);
        self.fbuf = f;
    }
}

impl DaeSystem for UnreducedPlant {
    fn n(&self) -> usize {
        self.n
    }
    fn n_diff(&self) -> usize {
        self.layout.n_diff
    }
    fn residual(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        self.eval(y, f, None);
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        let mut vals = std::mem::take(&mut self.values);
        let mut f = std::mem::take(&mut self.fbuf);
        vals.fill(0.0);
        self.eval(y, &mut f, Some(&mut vals));
        self.fbuf = f;
        let (cp, ri) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for c in 0..self.n {
            for k in cp[c]..cp[c + 1] {
                jac[(ri[k], c)] += vals[k];
            }
        }
        self.values = vals;
        Ok(())
    }
    fn jacobian_pattern(&self) -> Option<&SparsePattern> {
        Some(&self.pattern)
    }
    fn n_events(&self) -> usize {
        self.n_field_events() + self.comp.as_deref().map_or(0, |c| c.bank.n_events())
    }
    fn event_components(&self, components: &mut [Option<usize>]) {
        self.field_event_components(components);
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        let nl = self.n_field_events();
        if let Some(comp) = self.comp.as_deref() {
            comp.bank.event_directions(&mut dirs[nl..]);
        }
        self.field_event_directions(dirs);
    }
    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        let nl = self.n_field_events();
        // One evaluation for the components' signals and the laws' values on a limit.
        if self.comp.is_some() {
            self.eval_external(y);
        } else if self.any_field_limited() {
            self.eval_law_values(y);
        }
        if let Some(comp) = self.comp.as_deref_mut() {
            let ext = External {
                values: &comp.ext,
                rows: None,
            };
            comp.bank.events(y, &ext, &mut g[nl..]);
        }
        self.field_events(y, g);
        Ok(())
    }
    fn sparse_jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        values: &mut [f64],
    ) -> Result<(), SystemError> {
        // The residual is needed only for the machine outputs along the way.
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval(y, &mut f, Some(values));
        self.fbuf = f;
        Ok(())
    }
}

impl crate::plant::StudyPlant for UnreducedPlant {
    fn layout(&self) -> &Layout {
        &self.layout
    }
    fn models(&self) -> &[ModelKind] {
        &self.models
    }
    fn omega_0(&self) -> f64 {
        self.omega_0
    }
    fn e_q_const(&self, i: usize) -> f64 {
        self.machines[i].e_q_prime
    }
    fn p_m_at(&self, i: usize, y: &[f64]) -> f64 {
        self.layout.p_m_at(i, self.machines[i].p_m, y)
    }
    fn law(&self) -> Law {
        self.law
    }
    fn set_stage(&mut self, _stages: &[crate::plant::ReducedStage], k: usize) {
        UnreducedPlant::set_stage(self, k);
    }
    fn set_targets(&mut self, delta_0: &[f64]) {
        UnreducedPlant::set_targets(self, delta_0);
    }
    fn settle_limiters(&mut self, y: &[f64]) -> bool {
        UnreducedPlant::settle_limiters(self, y)
    }
    fn settle_components(&mut self, y: &[f64]) -> bool {
        if self.comp.is_none() {
            return false;
        }
        self.eval_external(y);
        let Some(comp) = self.comp.as_deref_mut() else {
            return false;
        };
        let ext = External {
            values: &comp.ext,
            rows: None,
        };
        comp.bank.settle(y, &ext)
    }
    fn apply_component_resets(&mut self, y: &mut [f64]) {
        if let Some(comp) = self.comp.as_deref_mut() {
            comp.bank.apply_resets(y);
        }
    }
    fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        UnreducedPlant::clamp_free_limiters(self, y, alg_rates)
    }
    fn time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        UnreducedPlant::time_to_limit(self, y, alg_rates)
    }
    fn switch_limiter(&mut self, index: usize) {
        UnreducedPlant::switch_limiter(self, index);
    }
    fn eval_signals(&mut self, y: &[f64], f: &mut [f64]) {
        UnreducedPlant::eval_signals(self, y, f);
    }
    fn signals(&self) -> &[MachineSignals] {
        &self.signals
    }
    fn guard_hits(&self) -> u64 {
        UnreducedPlant::guard_hits(self)
    }
    fn unknown_name(&self, k: usize) -> String {
        self.name(k)
    }
    fn hold_outside_domain(&mut self, y: &[f64]) -> bool {
        UnreducedPlant::hold_outside_domain(self, y)
    }
    fn is_held(&self, i: usize) -> bool {
        UnreducedPlant::is_held(self, i)
    }
    fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        UnreducedPlant::law_loop_factors(self, y)
    }
}

#[cfg(test)]
mod names {
    use super::NetworkForm;
    use clap::ValueEnum;

    /// The command line's names (clap's), `name()` and `from_name` agree for every form.
    #[test]
    fn command_line_names_round_trip() {
        assert_eq!(NetworkForm::value_variants(), &NetworkForm::ALL[..]);
        for f in NetworkForm::ALL {
            let clap_name = f.to_possible_value().expect("a named form");
            assert_eq!(clap_name.get_name(), f.name());
            assert_eq!(NetworkForm::from_name(f.name()), Some(f));
        }
        assert_eq!(NetworkForm::from_name("sparse"), None);
    }
}
