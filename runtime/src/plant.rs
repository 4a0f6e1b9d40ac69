//! The multimachine plant as a semi-explicit DAE `M y' = F(y)`, assembled from the
//! generated per-machine and per-pair kernels.
//!
//! Unknowns, machine-major within each block:
//! - differential: the machine states (`classical`: δ, Δω; `one-axis`: δ, Δω, E'_q;
//!   `two-axis`: δ, Δω, E'_q, E'_d);
//! - algebraic, per machine, only where the configuration needs them:
//!   `E_f` (a control law is active: the law with its limits is solved in the implicit
//!   step, across machines), `j_d = dI_d/dt`, `j_q = dI_q/dt` (the law measures current
//!   derivatives: alternative and proposed laws), and `ψ = E'_d + (x'_q - x'_d) I_q`, the
//!   d-axis source behind `x'_d` that a two-axis machine presents to the network.
//!
//! The reduced network `Y = G + jB` (machines, then the infinite bus) is swapped per stage
//! by the scenario; everything here is allocation-free after construction.

use dfl_generated::{
    classical, flux_decay, law_alternative, law_existing, law_proposed, network, two_axis,
};
use nalgebra::DMatrix;

/// Machine model used for every machine of the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// Constant `E'_q` behind `x'_d` (no field dynamics).
    Classical,
    /// One-axis flux-decay model (4.1)-(4.4).
    OneAxis,
    /// Two-axis model (physics notes).
    TwoAxis,
}

impl PlantKind {
    /// Number of differential states per machine.
    pub fn n_states(self) -> usize {
        match self {
            PlantKind::Classical => 2,
            PlantKind::OneAxis => 3,
            PlantKind::TwoAxis => 4,
        }
    }
    /// Name as used on the command line and in case files.
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Classical => "classical",
            PlantKind::OneAxis => "one-axis",
            PlantKind::TwoAxis => "two-axis",
        }
    }
}

/// Excitation control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// `E_f` held at its pre-fault value.
    None,
    /// Existing DFL law (4.14)/(4.15).
    Existing,
    /// Alternative DFL law (4.17)/(4.18).
    Alternative,
    /// Proposed (two-axis) DFL law of section 4.3.
    Proposed,
}

impl Law {
    /// Whether the law measures the current derivatives `j_d`, `j_q`.
    pub fn needs_rates(self) -> bool {
        matches!(self, Law::Alternative | Law::Proposed)
    }
    /// Name as used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Law::None => "none",
            Law::Existing => "existing",
            Law::Alternative => "alternative",
            Law::Proposed => "proposed",
        }
    }
    /// All laws, in command-line order.
    pub const ALL: [Law; 4] = [Law::None, Law::Existing, Law::Alternative, Law::Proposed];
}

/// Parameters of one machine, in the units of the case file (per unit, seconds, rad/s).
#[derive(Clone, Debug)]
pub struct MachineParams {
    pub h: f64,
    pub d: f64,
    pub x_d: f64,
    pub x_d_prime: f64,
    pub x_q: f64,
    pub x_q_prime: f64,
    pub t_do_prime: f64,
    pub t_qo_prime: f64,
    pub k_e: f64,
    pub p_m: f64,
    /// Constant `E'_q` of the classical model (from the initial load flow).
    pub e_q_prime_classical: f64,
}

/// Controller data of one machine.
#[derive(Clone, Debug)]
pub struct ControllerParams {
    /// `[k_delta, k_omega, k_p]` of `v = -K [Δδ, Δω, Δy]`.
    pub k: [f64; 3],
    /// Target rotor angle δ_0 (rad), the equilibrium of the network that follows.
    pub delta_0: f64,
    pub e_f_min: f64,
    pub e_f_max: f64,
    /// Field voltage when no law is active (pre-fault value).
    pub e_f_fixed: f64,
}

/// Guard of the laws' `1 / I_q` (per unit current). Outside `|I_q| < eps` the laws use
/// the exact `1 / I_q`; inside, the odd cubic `2 I_q / eps^2 - I_q^3 / eps^4`, which meets
/// `1 / I_q` with value and slope at `|I_q| = eps` (C1, so Newton sees a smooth equation),
/// passes through zero at `I_q = 0` and is bounded by `1.09 / eps`: no division by zero,
/// no NaN. The band is wide enough that the law's swing from one field-voltage limit to the
/// other while a fault drives `I_q` through zero lasts tens of milliseconds, so it is
/// resolved the same way at any tolerance (with a 1e-3 band it lasted about 2 ms and was
/// resolved or skipped depending on the step sequence). Normal operation (`|I_q| >= 0.05`)
/// is untouched. Evaluations inside the band count as guard hits.
pub const I_Q_GUARD: f64 = 0.05;

/// Layout of the unknown vector.
#[derive(Clone, Debug)]
pub struct Layout {
    pub n_machines: usize,
    pub nx: usize,
    pub n_diff: usize,
    pub ef: Option<usize>,
    pub rates: Option<usize>,
    pub psi: Option<usize>,
    pub n: usize,
}

impl Layout {
    fn new(kind: PlantKind, law: Law, n_machines: usize) -> Self {
        let nx = kind.n_states();
        let n_diff = nx * n_machines;
        let mut next = n_diff;
        let mut take = |width: usize, on: bool| {
            on.then(|| {
                let at = next;
                next += width * n_machines;
                at
            })
        };
        let ef = take(1, law != Law::None);
        let rates = take(2, law.needs_rates());
        let psi = take(1, kind == PlantKind::TwoAxis);
        Layout {
            n_machines,
            nx,
            n_diff,
            ef,
            rates,
            psi,
            n: next,
        }
    }
    /// Readable name of unknown `k` (e.g. `e_q_prime_2`, `e_f_1`, `j_q_2`).
    pub fn name(&self, k: usize, kind: PlantKind) -> String {
        let states: &[&str] = match kind {
            PlantKind::Classical => &["delta", "omega_dev"],
            PlantKind::OneAxis => &["delta", "omega_dev", "e_q_prime"],
            PlantKind::TwoAxis => &["delta", "omega_dev", "e_q_prime", "e_d_prime"],
        };
        if k < self.n_diff {
            return format!("{}_{}", states[k % self.nx], k / self.nx + 1);
        }
        if let Some(o) = self.ef
            && (o..o + self.n_machines).contains(&k)
        {
            return format!("e_f_{}", k - o + 1);
        }
        if let Some(o) = self.rates
            && (o..o + 2 * self.n_machines).contains(&k)
        {
            let r = k - o;
            return format!(
                "{}_{}",
                if r.is_multiple_of(2) { "j_d" } else { "j_q" },
                r / 2 + 1
            );
        }
        if let Some(o) = self.psi
            && (o..o + self.n_machines).contains(&k)
        {
            return format!("psi_{}", k - o + 1);
        }
        format!("unknown_{k}")
    }
    /// Index of machine i's state component c.
    pub fn x(&self, i: usize, c: usize) -> usize {
        i * self.nx + c
    }
}

/// Per-machine quantities computed by an evaluation (kept for output and checks).
#[derive(Clone, Debug, Default)]
pub struct MachineSignals {
    pub i_d: f64,
    pub i_q: f64,
    pub p_e: f64,
    pub q_e: f64,
    pub e_q: f64,
    pub v_t: f64,
    pub e_f: f64,
    /// Whether the `I_q` guard was active in the law at this evaluation.
    pub guarded: bool,
    /// Whether `E_f` sits on a limit.
    pub limited: bool,
    /// The law's unlimited field voltage `E_f = num / den`.
    pub u_law: f64,
}

/// Mode of a field-voltage limiter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitMode {
    /// `E_f` follows the law.
    Free,
    /// `E_f = E_f,max`.
    AtMax,
    /// `E_f = E_f,min`.
    AtMin,
}

/// The DAE of the multimachine plant under one control law.
pub struct Plant {
    pub kind: PlantKind,
    pub law: Law,
    pub omega_0: f64,
    pub machines: Vec<MachineParams>,
    pub control: Vec<ControllerParams>,
    /// Infinite bus source `[|V|, angle]`.
    pub infinite_bus: [f64; 2],
    pub layout: Layout,
    /// Reduced network of the current stage, (n+1)x(n+1), machines then infinite bus.
    pub g: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub signals: Vec<MachineSignals>,
    /// Number of evaluations in which the `I_q` guard was active.
    pub guard_hits: u64,
    /// Limiter mode per machine (used when a law is active).
    pub limiter: Vec<LimitMode>,
    scratch: Scratch,
    fbuf: Vec<f64>,
}

/// Preallocated derivative rows (each row is d(quantity)/dy over all unknowns).
struct Scratch {
    src: Vec<[f64; 2]>,
    /// `[sin, cos]` of `delta_i - delta_j` per pair `i * (n + 1) + j`, once per evaluation.
    trig: Vec<[f64; 2]>,
    net: NetScratch,
    src_rate: Vec<[f64; 2]>,
    d_src: DMatrix<f64>,      // 2n x N
    d_src_rate: DMatrix<f64>, // 2n x N
    d_net: DMatrix<f64>,      // 2n x N  (i_d, i_q)
    d_dx: DMatrix<f64>,       // nx*n x N
    d_y_out: DMatrix<f64>,    // 5n x N (outputs)
}

impl Plant {
    /// A plant with `n` machines; networks are set with [`Plant::set_network`].
    pub fn new(
        kind: PlantKind,
        law: Law,
        omega_0: f64,
        machines: Vec<MachineParams>,
        control: Vec<ControllerParams>,
        infinite_bus: [f64; 2],
    ) -> Self {
        let n = machines.len();
        let layout = Layout::new(kind, law, n);
        let big_n = layout.n;
        let nx = layout.nx;
        Plant {
            kind,
            law,
            omega_0,
            machines,
            control,
            infinite_bus,
            g: DMatrix::zeros(n + 1, n + 1),
            b: DMatrix::zeros(n + 1, n + 1),
            signals: vec![MachineSignals::default(); n],
            guard_hits: 0,
            limiter: vec![LimitMode::Free; n],
            fbuf: vec![0.0; big_n],
            scratch: Scratch {
                src: vec![[0.0; 2]; n + 1],
                trig: vec![[0.0, 1.0]; n * (n + 1)],
                net: NetScratch::new(n),
                src_rate: vec![[0.0; 2]; n + 1],
                d_src: DMatrix::zeros(2 * n, big_n),
                d_src_rate: DMatrix::zeros(2 * n, big_n),
                d_net: DMatrix::zeros(2 * n, big_n),
                d_dx: DMatrix::zeros(nx * n, big_n),
                d_y_out: DMatrix::zeros(5 * n, big_n),
            },
            layout,
        }
    }

    /// Install the reduced network of a stage.
    pub fn set_network(&mut self, g: &DMatrix<f64>, b: &DMatrix<f64>) {
        self.g.copy_from(g);
        self.b.copy_from(b);
    }

    /// Change the controllers' target angles (rad), e.g. at fault inception.
    pub fn set_targets(&mut self, delta_0: &[f64]) {
        for (c, d) in self.control.iter_mut().zip(delta_0) {
            c.delta_0 = *d;
        }
    }

    pub fn n(&self) -> usize {
        self.layout.n
    }
    pub fn n_diff(&self) -> usize {
        self.layout.n_diff
    }

    fn flux_params(m: &MachineParams, omega_0: f64) -> [f64; 7] {
        [omega_0, m.h, m.d, m.t_do_prime, m.x_d, m.x_d_prime, m.p_m]
    }
    fn two_axis_params(m: &MachineParams, omega_0: f64) -> [f64; 10] {
        [
            omega_0,
            m.h,
            m.d,
            m.t_do_prime,
            m.t_qo_prime,
            m.x_d,
            m.x_d_prime,
            m.x_q,
            m.x_q_prime,
            m.p_m,
        ]
    }
    fn classical_params(m: &MachineParams, omega_0: f64) -> [f64; 5] {
        [omega_0, m.h, m.d, m.p_m, m.e_q_prime_classical]
    }
    fn law_params(m: &MachineParams) -> [f64; 5] {
        [m.t_do_prime, m.x_d, m.x_d_prime, m.k_e, m.p_m]
    }

    /// Evaluate `F(y)`; with `jac` also `dF/dy` (dense, row-major semantics of nalgebra).
    pub fn eval(&mut self, y: &[f64], f: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        self.eval_with(y, f, jac, true);
    }

    /// [`Plant::eval`]; with `signals = false` and no law the machine outputs (`P_e`,
    /// `Q_e`, `E_q`, `V_t` in `signals`) are not computed: the integrator's residuals
    /// without control need only the dynamics.
    fn eval_with(
        &mut self,
        y: &[f64],
        f: &mut [f64],
        mut jac: Option<&mut DMatrix<f64>>,
        signals: bool,
    ) {
        let lay = self.layout.clone();
        let signals = signals || lay.ef.is_some() || jac.is_some();
        let n = lay.n_machines;
        let nx = lay.nx;
        let want = jac.is_some();
        let s = &mut self.scratch;
        if want {
            s.d_src.fill(0.0);
            s.d_net.fill(0.0);
            s.d_dx.fill(0.0);
            // Read only with a law (outputs, current rates) or the two-axis psi rows.
            if lay.rates.is_some() {
                s.d_src_rate.fill(0.0);
            }
            if lay.ef.is_some() || lay.psi.is_some() {
                s.d_y_out.fill(0.0);
            }
        }
        // Sources seen by the network: [E'_q, e_d_source].
        fill_sources(
            &mut s.src,
            self.kind,
            &lay,
            &self.machines,
            self.infinite_bus,
            y,
        );
        if want {
            for i in 0..n {
                if self.kind != PlantKind::Classical {
                    s.d_src[(2 * i, lay.x(i, 2))] = 1.0;
                }
                if let Some(p) = lay.psi {
                    s.d_src[(2 * i + 1, p + i)] = 1.0;
                }
            }
        }

        // Network currents I_i = sum_j pair(src_j, delta_i, delta_j).
        // Pair sin/cos only for the pair kernels (Jacobian, current rates).
        let need_trig = want || lay.rates.is_some();
        network_currents(
            &mut self.signals,
            need_trig.then_some(&mut s.trig[..]),
            &mut s.net,
            &s.src,
            &self.g,
            &self.b,
            &lay,
            self.infinite_bus,
            y,
        );
        if want {
            for i in 0..n {
                for j in 0..=n {
                    let yij = [self.g[(i, j)], self.b[(i, j)]];
                    let t = s.trig[i * (n + 1) + j];
                    let mut d_src = [0.0; 4];
                    let mut d_trig = [0.0; 4];
                    network::pair_currents_trig_jacobian(
                        &s.src[j],
                        &t,
                        &yij,
                        &mut d_src,
                        &mut d_trig,
                    );
                    let d_ang = angle_derivative(&d_trig, t);
                    for r in 0..2 {
                        // column-major 2x2: (r, c) at r + 2c
                        s.d_net[(2 * i + r, lay.x(i, 0))] += d_ang[r];
                        if j < n {
                            s.d_net[(2 * i + r, lay.x(j, 0))] += d_ang[r + 2];
                            // d_src rows have one nonzero (1.0): E'_q and psi columns.
                            for c in 0..2 {
                                let w = d_src[r + 2 * c];
                                let col = if c == 0 {
                                    (self.kind != PlantKind::Classical).then(|| lay.x(j, 2))
                                } else {
                                    lay.psi.map(|p| p + j)
                                };
                                if let (true, Some(k)) = (w != 0.0, col) {
                                    s.d_net[(2 * i + r, k)] += w * 1.0;
                                }
                            }
                        }
                    }
                }
            }
        }

        // Machine dynamics and outputs.
        for i in 0..n {
            let net = [self.signals[i].i_d, self.signals[i].i_q];
            let e_f = match lay.ef {
                Some(o) => y[o + i],
                None => self.control[i].e_f_fixed,
            };
            self.signals[i].e_f = e_f;
            let xo = lay.x(i, 0);
            match self.kind {
                PlantKind::Classical => {
                    let x = [y[xo], y[xo + 1]];
                    let p = Self::classical_params(&self.machines[i], self.omega_0);
                    let mut dx = [0.0; 2];
                    classical::rhs(&x, &net, &p, &mut dx);
                    f[xo..xo + 2].copy_from_slice(&dx);
                    if signals {
                        let mut out = [0.0; 2];
                        classical::outputs(&x, &net, &p, &mut out);
                        let sg = &mut self.signals[i];
                        sg.p_e = out[0];
                        sg.q_e = out[1];
                        sg.e_q = p[4];
                        sg.v_t = f64::NAN;
                    }
                    if want {
                        let mut jx = [0.0; 4];
                        let mut jn = [0.0; 4];
                        classical::rhs_jacobian(&x, &net, &p, &mut jx, &mut jn);
                        chain(&mut s.d_dx, nx * i, 2, &jx, 2, xo, &s.d_net, 2 * i, &jn);
                    }
                }
                PlantKind::OneAxis => {
                    let x = [y[xo], y[xo + 1], y[xo + 2]];
                    let p = Self::flux_params(&self.machines[i], self.omega_0);
                    let mut dx = [0.0; 3];
                    flux_decay::rhs(&x, &[e_f], &net, &p, &mut dx);
                    f[xo..xo + 3].copy_from_slice(&dx);
                    if signals {
                        let mut out = [0.0; 4];
                        flux_decay::outputs(&x, &net, &p, &mut out);
                        let sg = &mut self.signals[i];
                        sg.p_e = out[0];
                        sg.q_e = out[1];
                        sg.e_q = out[2];
                        sg.v_t = out[3];
                    }
                    if want {
                        let mut jx = [0.0; 9];
                        let mut ju = [0.0; 3];
                        let mut jn = [0.0; 6];
                        flux_decay::rhs_jacobian(&x, &[e_f], &net, &p, &mut jx, &mut ju, &mut jn);
                        chain(&mut s.d_dx, nx * i, 3, &jx, 3, xo, &s.d_net, 2 * i, &jn);
                        if let Some(o) = lay.ef {
                            for (r, &v) in ju.iter().enumerate() {
                                s.d_dx[(nx * i + r, o + i)] += v;
                            }
                        }
                        // Output derivatives: read only by the law's Jacobian below.
                        if lay.ef.is_some() {
                            let mut yx = [0.0; 12];
                            let mut yn = [0.0; 8];
                            flux_decay::outputs_jacobian(&x, &net, &p, &mut yx, &mut yn);
                            chain(&mut s.d_y_out, 5 * i, 4, &yx, 3, xo, &s.d_net, 2 * i, &yn);
                        }
                    }
                }
                PlantKind::TwoAxis => {
                    let x = [y[xo], y[xo + 1], y[xo + 2], y[xo + 3]];
                    let p = Self::two_axis_params(&self.machines[i], self.omega_0);
                    let mut dx = [0.0; 4];
                    two_axis::rhs(&x, &[e_f], &net, &p, &mut dx);
                    f[xo..xo + 4].copy_from_slice(&dx);
                    let mut out = [0.0; 5];
                    two_axis::outputs(&x, &net, &p, &mut out);
                    let sg = &mut self.signals[i];
                    sg.p_e = out[0];
                    sg.q_e = out[1];
                    sg.e_q = out[2];
                    sg.v_t = out[3];
                    let psi_o = lay.psi.expect("two-axis has psi");
                    f[psi_o + i] = y[psi_o + i] - out[4];
                    if want {
                        let mut jx = [0.0; 16];
                        let mut ju = [0.0; 4];
                        let mut jn = [0.0; 8];
                        two_axis::rhs_jacobian(&x, &[e_f], &net, &p, &mut jx, &mut ju, &mut jn);
                        chain(&mut s.d_dx, nx * i, 4, &jx, 4, xo, &s.d_net, 2 * i, &jn);
                        if let Some(o) = lay.ef {
                            for (r, &v) in ju.iter().enumerate() {
                                s.d_dx[(nx * i + r, o + i)] += v;
                            }
                        }
                        let mut yx = [0.0; 20];
                        let mut yn = [0.0; 10];
                        two_axis::outputs_jacobian(&x, &net, &p, &mut yx, &mut yn);
                        chain(&mut s.d_y_out, 5 * i, 5, &yx, 4, xo, &s.d_net, 2 * i, &yn);
                    }
                }
            }
        }
        if let (Some(psi_o), Some(jac)) = (lay.psi, jac.as_deref_mut()) {
            for i in 0..n {
                for k in 0..lay.n {
                    jac[(psi_o + i, k)] = -s.d_y_out[(5 * i + 4, k)];
                }
                jac[(psi_o + i, psi_o + i)] += 1.0;
            }
        }

        // Current derivatives along the dynamics (algebraic j_d, j_q).
        if let Some(ro) = lay.rates {
            for i in 0..n {
                let eq_dot = if self.kind == PlantKind::Classical {
                    0.0
                } else {
                    f[lay.x(i, 2)]
                };
                let ed_dot = if self.kind == PlantKind::TwoAxis {
                    let m = &self.machines[i];
                    f[lay.x(i, 3)] + (m.x_q_prime - m.x_d_prime) * y[ro + 2 * i + 1]
                } else {
                    0.0
                };
                s.src_rate[i] = [eq_dot, ed_dot];
                if want {
                    if self.kind != PlantKind::Classical {
                        for k in 0..lay.n {
                            s.d_src_rate[(2 * i, k)] = s.d_dx[(nx * i + 2, k)];
                        }
                    }
                    if self.kind == PlantKind::TwoAxis {
                        let m = &self.machines[i];
                        for k in 0..lay.n {
                            s.d_src_rate[(2 * i + 1, k)] = s.d_dx[(nx * i + 3, k)];
                        }
                        s.d_src_rate[(2 * i + 1, ro + 2 * i + 1)] += m.x_q_prime - m.x_d_prime;
                    }
                }
            }
            s.src_rate[n] = [0.0, 0.0];
            for i in 0..n {
                let wi = y[lay.x(i, 1)];
                let mut jsum = [0.0; 2];
                if let Some(jac) = jac.as_deref_mut() {
                    for k in 0..lay.n {
                        jac[(ro + 2 * i, k)] = 0.0;
                        jac[(ro + 2 * i + 1, k)] = 0.0;
                    }
                }
                for j in 0..=n {
                    let yij = [self.g[(i, j)], self.b[(i, j)]];
                    let t = s.trig[i * (n + 1) + j];
                    let rate = [wi, if j < n { y[lay.x(j, 1)] } else { 0.0 }];
                    let mut c = [0.0; 2];
                    network::pair_current_rates_trig(
                        &s.src[j],
                        &s.src_rate[j],
                        &t,
                        &rate,
                        &yij,
                        &mut c,
                    );
                    jsum[0] += c[0];
                    jsum[1] += c[1];
                    if let Some(jac) = jac.as_deref_mut() {
                        let mut ds = [0.0; 4];
                        let mut dsr = [0.0; 4];
                        let mut dt = [0.0; 4];
                        let mut dar = [0.0; 4];
                        network::pair_current_rates_trig_jacobian(
                            &s.src[j],
                            &s.src_rate[j],
                            &t,
                            &rate,
                            &yij,
                            &mut ds,
                            &mut dsr,
                            &mut dt,
                            &mut dar,
                        );
                        let da = angle_derivative(&dt, t);
                        for r in 0..2 {
                            let row = ro + 2 * i + r;
                            jac[(row, lay.x(i, 0))] -= da[r];
                            jac[(row, lay.x(i, 1))] -= dar[r];
                            if j < n {
                                jac[(row, lay.x(j, 0))] -= da[r + 2];
                                jac[(row, lay.x(j, 1))] -= dar[r + 2];
                                let nr_src = s.d_src.nrows();
                                let nr_jac = jac.nrows();
                                let src_sl = s.d_src.as_slice();
                                let rate_sl = s.d_src_rate.as_slice();
                                let jac_sl = jac.as_mut_slice();
                                for c in 0..2 {
                                    let w1 = ds[r + 2 * c];
                                    let w2 = dsr[r + 2 * c];
                                    let sr = 2 * j + c;
                                    for k in 0..lay.n {
                                        let v = w1 * src_sl[sr + k * nr_src]
                                            + w2 * rate_sl[sr + k * nr_src];
                                        if v != 0.0 {
                                            jac_sl[row + k * nr_jac] -= v;
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
                f[ro + 2 * i] = y[ro + 2 * i] - jsum[0];
                f[ro + 2 * i + 1] = y[ro + 2 * i + 1] - jsum[1];
                if let Some(jac) = jac.as_deref_mut() {
                    jac[(ro + 2 * i, ro + 2 * i)] += 1.0;
                    jac[(ro + 2 * i + 1, ro + 2 * i + 1)] += 1.0;
                }
            }
        }

        // Control laws with guard and limits.
        if let Some(eo) = lay.ef {
            for i in 0..n {
                let xo = lay.x(i, 0);
                let LawValue {
                    x,
                    meas,
                    k,
                    p,
                    nd,
                    inv,
                    d_inv,
                    guarded,
                } = law_value(
                    self.law,
                    &lay,
                    &self.signals[i],
                    &self.control[i],
                    &self.machines[i],
                    i,
                    y,
                );
                let c = &self.control[i];
                let u = nd[0] * inv;
                // The limiter is a mode (free or on a limit), switched by events, so that
                // each mode's algebraic equation is smooth for the Newton iteration.
                let mode = self.limiter[i];
                let target = match mode {
                    LimitMode::Free => u,
                    LimitMode::AtMax => c.e_f_max,
                    LimitMode::AtMin => c.e_f_min,
                };
                let inside = mode == LimitMode::Free;
                f[eo + i] = y[eo + i] - target;
                if guarded {
                    self.guard_hits += 1;
                }
                let sg = &mut self.signals[i];
                sg.u_law = u;
                sg.guarded = guarded;
                sg.limited = !inside;
                if let Some(jac) = jac.as_deref_mut() {
                    for k in 0..lay.n {
                        jac[(eo + i, k)] = 0.0;
                    }
                    jac[(eo + i, eo + i)] = 1.0;
                    if inside {
                        let mut dx = [0.0; 6];
                        let mut dm = [0.0; 12];
                        eval_law_jacobian(self.law, &x, &meas, &k, &p, &mut dx, &mut dm);
                        // u = num * inv(den): du = inv * dnum + num * inv'(den) * dden
                        let wn = inv;
                        let wd = nd[0] * d_inv;
                        // w.r.t. local states (2x3 column-major: (r, c) at r + 2c)
                        for cc in 0..3 {
                            let g = wn * dx[2 * cc] + wd * dx[1 + 2 * cc];
                            jac[(eo + i, xo + cc)] -= g;
                        }
                        // w.r.t. measurements [i_d, i_q, j_d, j_q, p_e, q_e] (2x6)
                        for (mi, _) in meas.iter().enumerate() {
                            let g = wn * dm[2 * mi] + wd * dm[1 + 2 * mi];
                            if g == 0.0 {
                                continue;
                            }
                            match mi {
                                0 | 1 => {
                                    for k in 0..lay.n {
                                        jac[(eo + i, k)] -= g * s.d_net[(2 * i + mi, k)];
                                    }
                                }
                                2 | 3 => {
                                    let ro =
                                        lay.rates.expect("rates present when law measures them");
                                    jac[(eo + i, ro + 2 * i + (mi - 2))] -= g;
                                }
                                _ => {
                                    let out_row = 5 * i + (mi - 4);
                                    for k in 0..lay.n {
                                        jac[(eo + i, k)] -= g * s.d_y_out[(out_row, k)];
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }

        if let Some(jac) = jac {
            let nr = jac.nrows();
            let nd = s.d_dx.nrows();
            let src = s.d_dx.as_slice();
            let dst = jac.as_mut_slice();
            for k in 0..lay.n {
                dst[k * nr..k * nr + lay.n_diff].copy_from_slice(&src[k * nd..k * nd + lay.n_diff]);
            }
        }
    }
}

/// The law of machine `i` at `y`, from the measurements in `sg` (currents, `P_e`, `Q_e`
/// of this evaluation) and `j_d`, `j_q` from `y`.
fn law_value(
    law: Law,
    lay: &Layout,
    sg: &MachineSignals,
    c: &ControllerParams,
    m: &MachineParams,
    i: usize,
    y: &[f64],
) -> LawValue {
    let xo = lay.x(i, 0);
    let x = [y[xo], y[xo + 1], y[xo + 2]];
    let (jd, jq) = match lay.rates {
        Some(ro) => (y[ro + 2 * i], y[ro + 2 * i + 1]),
        None => (0.0, 0.0),
    };
    let meas = [sg.i_d, sg.i_q, jd, jq, sg.p_e, sg.q_e];
    let k = [c.k[0], c.k[1], c.k[2], c.delta_0];
    let p = Plant::law_params(m);
    let mut nd = [0.0; 2];
    eval_law(law, &x, &meas, &k, &p, &mut nd);
    let (inv, d_inv, guarded) = guarded_inverse(nd[1]);
    LawValue {
        x,
        meas,
        k,
        p,
        nd,
        inv,
        d_inv,
        guarded,
    }
}

/// One law evaluation: its inputs and `E_f = nd[0] * inv` (`inv` the guarded `1 / nd[1]`).
struct LawValue {
    x: [f64; 3],
    meas: [f64; 6],
    k: [f64; 4],
    p: [f64; 5],
    nd: [f64; 2],
    inv: f64,
    d_inv: f64,
    guarded: bool,
}

/// The sources `[E'_q, e_d_source]` the network sees, machines then the infinite bus.
fn fill_sources(
    src: &mut [[f64; 2]],
    kind: PlantKind,
    lay: &Layout,
    machines: &[MachineParams],
    infinite_bus: [f64; 2],
    y: &[f64],
) {
    let n = lay.n_machines;
    for i in 0..n {
        let eq = match kind {
            PlantKind::Classical => machines[i].e_q_prime_classical,
            _ => y[lay.x(i, 2)],
        };
        let ed = match lay.psi {
            Some(p) => y[p + i],
            None => 0.0,
        };
        src[i] = [eq, ed];
    }
    src[n] = [infinite_bus[0], 0.0];
}

/// Up to this many machines [`network_currents`] sums row by row (in registers);
/// above, column by column (vectorized).
const SMALL_NETWORK: usize = 8;

/// Buffers of [`network_currents`].
struct NetScratch {
    /// `[sin, cos]` of each machine's angle (once per evaluation) and of the infinite
    /// bus's (`sc[n]`, recomputed when its angle, stored in `sc[n + 1][0]`, changes).
    sc: Vec<[f64; 2]>,
    /// Network-frame source phasors `E_j`, `j = 0..=n`.
    ph: Vec<[f64; 2]>,
    /// Network-frame machine currents `I_i = sum_j Y_ij E_j`, real and imaginary parts.
    acc_re: Vec<f64>,
    acc_im: Vec<f64>,
}

impl NetScratch {
    fn new(n: usize) -> Self {
        let mut sc = vec![[0.0, 1.0]; n + 2];
        sc[n + 1] = [f64::NAN, 0.0];
        NetScratch {
            sc,
            ph: vec![[0.0; 2]; n + 1],
            acc_re: vec![0.0; n],
            acc_im: vec![0.0; n],
        }
    }
}

/// Machine-frame currents `I_i = sum_j pair(src_j, delta_i, delta_j)` into `signals`, in
/// the generated phasor form: `E_j = source_phasor(src_j, delta_j)`, the network-frame
/// sum `sum_j Y_ij E_j` as a matrix-vector product, `machine_frame_currents(., delta_i)`
/// (equal to the pair kernels' sum: modelgen checks it). With `trig`, also the pairs'
/// `[sin, cos]` of `delta_i - delta_j` for the pair kernels of the Jacobian and the rates.
#[allow(clippy::too_many_arguments)]
fn network_currents(
    signals: &mut [MachineSignals],
    trig: Option<&mut [[f64; 2]]>,
    ns: &mut NetScratch,
    src: &[[f64; 2]],
    g: &DMatrix<f64>,
    b: &DMatrix<f64>,
    lay: &Layout,
    infinite_bus: [f64; 2],
    y: &[f64],
) {
    let n = lay.n_machines;
    let np1 = n + 1;
    let sc = &mut ns.sc;
    for (j, t) in sc.iter_mut().enumerate().take(n) {
        let (sn, cs) = y[lay.x(j, 0)].sin_cos();
        *t = [sn, cs];
    }
    if sc[n + 1][0].to_bits() != infinite_bus[1].to_bits() {
        let (sn, cs) = infinite_bus[1].sin_cos();
        sc[n] = [sn, cs];
        sc[n + 1] = [infinite_bus[1], 0.0];
    }
    for j in 0..np1 {
        network::source_phasor(&src[j], &sc[j], &mut ns.ph[j]);
    }
    let gs = g.as_slice();
    let bs = b.as_slice();
    let gr = g.nrows();
    let (are, aim) = (&mut ns.acc_re[..n], &mut ns.acc_im[..n]);
    if n <= SMALL_NETWORK {
        // Few machines: one row at a time, sums in registers (same products and order
        // of summation as the column sweep below).
        for i in 0..n {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, &[vr, vi]) in ns.ph.iter().enumerate() {
                let (gv, bv) = (gs[i + j * gr], bs[i + j * gr]);
                re += gv * vr - bv * vi;
                im += gv * vi + bv * vr;
            }
            are[i] = re;
            aim[i] = im;
        }
    } else {
        // Column sweep over the column-major G and B (vectorizes over i).
        are.fill(0.0);
        aim.fill(0.0);
        for (j, &[vr, vi]) in ns.ph.iter().enumerate() {
            let gc = &gs[j * gr..j * gr + n];
            let bc = &bs[j * gr..j * gr + n];
            for (((re, im), &gv), &bv) in are.iter_mut().zip(aim.iter_mut()).zip(gc).zip(bc) {
                *re += gv * vr - bv * vi;
                *im += gv * vi + bv * vr;
            }
        }
    }
    for (i, sg) in signals.iter_mut().enumerate().take(n) {
        let mut cur = [0.0; 2];
        network::machine_frame_currents(&[are[i], aim[i]], &sc[i], &mut cur);
        sg.i_d = cur[0];
        sg.i_q = cur[1];
    }
    if let Some(trig) = trig {
        for i in 0..n {
            let [si, ci] = sc[i];
            for (j, t_out) in trig[i * np1..(i + 1) * np1].iter_mut().enumerate() {
                *t_out = if j == i {
                    [0.0, 1.0]
                } else {
                    let [sj, cj] = sc[j];
                    [si * cj - ci * sj, ci * cj + si * sj]
                };
            }
        }
    }
}

/// Derivatives w.r.t. `[delta_i, delta_j]` (2x2 column-major) from those w.r.t.
/// `trig = [sin, cos]` of `delta_i - delta_j`: `d/d delta_i = cos d/d sin - sin d/d cos`,
/// `d/d delta_j = -d/d delta_i`.
fn angle_derivative(d_trig: &[f64; 4], trig: [f64; 2]) -> [f64; 4] {
    let [sn, cs] = trig;
    let a = d_trig[0] * cs - d_trig[2] * sn;
    let b = d_trig[1] * cs - d_trig[3] * sn;
    [a, b, -a, -b]
}

/// `(guarded 1 / den, its derivative, guard active)`; see [`I_Q_GUARD`].
fn guarded_inverse(den: f64) -> (f64, f64, bool) {
    let e = I_Q_GUARD;
    if den.abs() >= e {
        (1.0 / den, -1.0 / (den * den), false)
    } else {
        let e2 = e * e;
        (
            den * (2.0 - den * den / e2) / e2,
            (2.0 - 3.0 * den * den / e2) / e2,
            true,
        )
    }
}

fn eval_law(
    law: Law,
    x: &[f64; 3],
    meas: &[f64; 6],
    k: &[f64; 4],
    p: &[f64; 5],
    out: &mut [f64; 2],
) {
    match law {
        Law::Existing => law_existing::field_voltage(x, meas, k, p, out),
        Law::Alternative => law_alternative::field_voltage(x, meas, k, p, out),
        Law::Proposed => law_proposed::field_voltage(x, meas, k, p, out),
        Law::None => unreachable!("no law kernel for Law::None"),
    }
}

fn eval_law_jacobian(
    law: Law,
    x: &[f64; 3],
    meas: &[f64; 6],
    k: &[f64; 4],
    p: &[f64; 5],
    dx: &mut [f64; 6],
    dm: &mut [f64; 12],
) {
    match law {
        Law::Existing => law_existing::field_voltage_jacobian(x, meas, k, p, dx, dm),
        Law::Alternative => law_alternative::field_voltage_jacobian(x, meas, k, p, dx, dm),
        Law::Proposed => law_proposed::field_voltage_jacobian(x, meas, k, p, dx, dm),
        Law::None => unreachable!("no law kernel for Law::None"),
    }
}

/// `dst[r0 + r, :] += Jx (rows x nxl, column-major) * e_{x0..x0+nxl} + Jn (rows x 2) * d_net[n0..n0+2, :]`
///
/// One pass per row; the terms of each entry are summed in the order
/// `0 + Jx + Jn[:, 0] d_net[n0] + Jn[:, 1] d_net[n0 + 1]` (zero weights skipped).
#[allow(clippy::too_many_arguments)]
fn chain(
    dst: &mut DMatrix<f64>,
    r0: usize,
    rows: usize,
    jx: &[f64],
    nxl: usize,
    x0: usize,
    d_net: &DMatrix<f64>,
    n0: usize,
    jn: &[f64],
) {
    let big_n = dst.ncols();
    let dr = dst.nrows();
    let nr = d_net.nrows();
    let dst = dst.as_mut_slice();
    let d_net = d_net.as_slice();
    for k in 0..big_n {
        let a0 = d_net[n0 + k * nr];
        let a1 = d_net[n0 + 1 + k * nr];
        let col = &mut dst[k * dr + r0..k * dr + r0 + rows];
        let local = (x0..x0 + nxl).contains(&k);
        for (r, d) in col.iter_mut().enumerate() {
            let w0 = jn[r];
            let w1 = jn[r + rows];
            let mut v = 0.0;
            if local {
                v += jx[r + rows * (k - x0)];
            }
            if w0 != 0.0 {
                v += w0 * a0;
            }
            if w1 != 0.0 {
                v += w1 * a1;
            }
            *d += v;
        }
    }
}

impl Plant {
    /// The laws' unlimited field voltages `u_law` at `y` (into `signals`), computed
    /// exactly as in [`Plant::eval`] but without the dynamics, the current rates (the
    /// law reads `j_d`, `j_q` from `y`) and any derivative: the event functions need
    /// only these.
    fn eval_law_values(&mut self, y: &[f64]) {
        let lay = self.layout.clone();
        let n = lay.n_machines;
        if lay.ef.is_none() {
            return;
        }
        let s = &mut self.scratch;
        fill_sources(
            &mut s.src,
            self.kind,
            &lay,
            &self.machines,
            self.infinite_bus,
            y,
        );
        network_currents(
            &mut self.signals,
            None,
            &mut s.net,
            &s.src,
            &self.g,
            &self.b,
            &lay,
            self.infinite_bus,
            y,
        );
        for i in 0..n {
            let xo = lay.x(i, 0);
            let net = [self.signals[i].i_d, self.signals[i].i_q];
            let (p_e, q_e) = match self.kind {
                PlantKind::Classical => {
                    let x = [y[xo], y[xo + 1]];
                    let p = Self::classical_params(&self.machines[i], self.omega_0);
                    let mut out = [0.0; 2];
                    classical::outputs(&x, &net, &p, &mut out);
                    (out[0], out[1])
                }
                PlantKind::OneAxis => {
                    let x = [y[xo], y[xo + 1], y[xo + 2]];
                    let p = Self::flux_params(&self.machines[i], self.omega_0);
                    let mut out = [0.0; 4];
                    flux_decay::outputs(&x, &net, &p, &mut out);
                    (out[0], out[1])
                }
                PlantKind::TwoAxis => {
                    let x = [y[xo], y[xo + 1], y[xo + 2], y[xo + 3]];
                    let p = Self::two_axis_params(&self.machines[i], self.omega_0);
                    let mut out = [0.0; 5];
                    two_axis::outputs(&x, &net, &p, &mut out);
                    (out[0], out[1])
                }
            };
            self.signals[i].p_e = p_e;
            self.signals[i].q_e = q_e;
            let lv = self.law_value(i, y);
            if lv.guarded {
                self.guard_hits += 1;
            }
            self.signals[i].u_law = lv.nd[0] * lv.inv;
        }
    }

    /// The law of machine `i` at `y`, from the measurements in `signals` (currents,
    /// `P_e`, `Q_e` of this evaluation) and `j_d`, `j_q` from `y`.
    fn law_value(&self, i: usize, y: &[f64]) -> LawValue {
        law_value(
            self.law,
            &self.layout,
            &self.signals[i],
            &self.control[i],
            &self.machines[i],
            i,
            y,
        )
    }

    /// Set each limiter's mode from the law's current value at `y` (no hysteresis):
    /// free inside the limits, on the violated limit outside. Returns whether any changed.
    pub fn settle_limiters(&mut self, y: &[f64]) -> bool {
        if self.layout.ef.is_none() {
            return false;
        }
        self.eval_law_values(y);
        let mut changed = false;
        for i in 0..self.layout.n_machines {
            let u = self.signals[i].u_law;
            let c = &self.control[i];
            let m = if u >= c.e_f_max {
                LimitMode::AtMax
            } else if u <= c.e_f_min {
                LimitMode::AtMin
            } else {
                LimitMode::Free
            };
            changed |= m != self.limiter[i];
            self.limiter[i] = m;
        }
        changed
    }

    /// Switch the limiter of event `index` (2 per machine: upper, lower limit).
    pub fn switch_limiter(&mut self, index: usize) {
        let i = index / 2;
        let upper = index.is_multiple_of(2);
        self.limiter[i] = match (self.limiter[i], upper) {
            (LimitMode::Free, true) => LimitMode::AtMax,
            (LimitMode::Free, false) => LimitMode::AtMin,
            (LimitMode::AtMax, true) | (LimitMode::AtMin, false) => LimitMode::Free,
            (m, _) => m,
        };
    }
}

impl dfl_numerics::radau5::DaeSystem for Plant {
    fn n_events(&self) -> usize {
        if self.layout.ef.is_some() {
            2 * self.layout.n_machines
        } else {
            0
        }
    }
    /// Limiter events: `u - E_f,max` and `u - E_f,min` per machine.
    fn event_directions(&self, dirs: &mut [i8]) {
        for i in 0..self.layout.n_machines {
            let (up, lo) = match self.limiter[i] {
                LimitMode::Free => (1, -1),
                LimitMode::AtMax => (-1, -1),
                LimitMode::AtMin => (1, 1),
            };
            dirs[2 * i] = up;
            dirs[2 * i + 1] = lo;
        }
    }
    fn events(
        &mut self,
        _t: f64,
        y: &[f64],
        g: &mut [f64],
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        self.eval_law_values(y);
        for i in 0..self.layout.n_machines {
            let u = self.signals[i].u_law;
            g[2 * i] = u - self.control[i].e_f_max;
            g[2 * i + 1] = u - self.control[i].e_f_min;
        }
        Ok(())
    }
    fn n(&self) -> usize {
        self.layout.n
    }
    fn n_diff(&self) -> usize {
        self.layout.n_diff
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        f: &mut [f64],
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        self.eval_with(y, f, None, false);
        Ok(())
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), dfl_numerics::radau5::SystemError> {
        let mut f = std::mem::take(&mut self.fbuf);
        self.eval(y, &mut f, Some(jac));
        self.fbuf = f;
        Ok(())
    }
}
