//! The control laws in the unreduced network form ([`UnreducedPlant::with_law`]).
//!
//! A law measures its machine's currents `i_d`, `i_q`, powers `P_e`, `Q_e` and (all but
//! the existing law) the current rates `j = d[i_d, i_q]/dt`. Here a machine's current
//! `I_i = y_i (E_i - V_t)` depends on its terminal voltage, so its rate needs the
//! voltage's: with `W = dV/dt`,
//!
//! `j_i = mfc(y_i (dE_i/dt - W_t), δ_i) + mfc(I_i, ∂/∂δ) ω_i`, with
//! `dE_i/dt = source_phasor(d src_i/dt, δ_i) + source_phasor(src_i, ∂/∂δ) ω_i`
//!
//! (`mfc` the machine-frame rotation, `source_phasor` the network-frame source, both
//! generated and linear in the phasor and in `[sin δ, cos δ]`; `d src/dt` the sources'
//! state derivatives, or for the two-axis `ψ` its affine output's rate, which reads
//! `j_q`). The voltage rates follow from Kirchhoff's current law differentiated along
//! the solution: `sum_j Y'_kj W_j - sum_{i at k} y_i dE_i/dt = 0` at each free node,
//! `W = 0` at a fixed one (the infinite bus, a grounded node). Both `j` (two per machine,
//! residual `j - j(y)`, as [`crate::plant::RateForm::Implicit`]) and `W` (two per
//! node, after the voltages) are algebraic unknowns: every row stays local (a machine's
//! rows read its own unknowns and its terminal node's, a node's rows its neighbours and
//! its machines) and the DAE stays index 1 with the same sparse structure as the
//! network's. Under the centre-of-inertia reference two more unknowns carry
//! `δ_COI - δ_0,COI` and `ω_COI` (each row a weighted sum over the machines), so that a
//! law's row reads two columns, not every machine's angle and speed.
//!
//! The limiters, the `I_q` guard, the holds outside the law's domain and the inner
//! reference's anchoring are those of [`crate::plant::Plant`], with the same constants
//! and rules.

use super::{MachineNet, NetDerivs, UnreducedPlant, cmul};
use crate::models::{ControlLaw, Law, with_law, with_model};
use crate::plant::{FieldLimiters, LAW_HOLD_FACTOR, LimitMode, PlantError, Slot, law_value};
use dfl_generated::network;
use dfl_model_api::{Buf, MachineModel, MeasurementSource};
use dfl_numerics::SparsePattern;
use dfl_numerics::sparse_lu::SparseLu;

/// The laws' limiter modes, holds, angle reference and guard count (as in
/// [`crate::plant::Plant`]).
pub(super) struct LawState {
    pub(super) limiter: Vec<LimitMode>,
    /// See `Plant::release_shift`.
    release_shift: Vec<f64>,
    held: Vec<Option<f64>>,
    /// Centre-of-inertia weights (`None`: the network frame).
    weights: Option<Vec<f64>>,
    guard_hits: u64,
}

impl LawState {
    pub(super) fn new(n: usize, weights: Option<Vec<f64>>) -> Self {
        LawState {
            limiter: vec![LimitMode::Free; n],
            release_shift: vec![0.0; n],
            held: vec![None; n],
            weights,
            guard_hits: 0,
        }
    }
}

/// One machine's local rows: the unknowns its rate and measurement rows read (its
/// states, its algebraic source, its terminal voltage, its `E_f`, its governor's `P_m`,
/// its current rates, its terminal voltage's rates) and their derivatives there.
#[derive(Clone, Debug, Default)]
pub(super) struct Local {
    cols: Vec<usize>,
    /// Positions in `cols` of `V_t` (two), and of the optional columns.
    pv: usize,
    pe: Option<usize>,
    pp: Option<usize>,
    pj: Option<usize>,
    pw: Option<usize>,
    /// `d f_x / d cols` (the machine's dynamics; `nx` rows, column-major).
    dfx: Vec<f64>,
    /// `d (d src/dt) / d cols`, `d (dE/dt) / d cols`, `d I / d cols`, `d j / d cols`
    /// (two rows each).
    dsr: Vec<f64>,
    dedot: Vec<f64>,
    di: Vec<f64>,
    dj: Vec<f64>,
    /// `d [i_d, i_q, P_e, Q_e] / d cols` (four rows).
    dmeas: Vec<f64>,
    /// `dE/dt` (network frame, zero when tripped) and `j` of this evaluation.
    edot: [f64; 2],
    j: [f64; 2],
}

impl Local {
    fn pos(&self, k: usize) -> usize {
        self.cols
            .iter()
            .position(|&c| c == k)
            .expect("a local column")
    }
}

/// Scratch of the hold decision: the voltage block's pattern and LU, a copy of the
/// unknowns, the Jacobian values, a right-hand side.
#[derive(Default)]
pub(super) struct HoldScratch {
    pattern: SparsePattern,
    lu: Option<SparseLu>,
    values: Vec<f64>,
    y: Vec<f64>,
    jac: Vec<f64>,
    rhs: Vec<f64>,
    f: Vec<f64>,
}

fn sp(src: [f64; 2], sc: [f64; 2]) -> [f64; 2] {
    let mut e = [0.0; 2];
    network::source_phasor(&src, &sc, &mut e);
    e
}

fn mf(i: [f64; 2], sc: [f64; 2]) -> [f64; 2] {
    let mut c = [0.0; 2];
    network::machine_frame_currents(&i, &sc, &mut c);
    [
        c[network::machine_frame_currents_i::I_D],
        c[network::machine_frame_currents_i::I_Q],
    ]
}

fn add2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}

/// Row `r` (of `rows`) of a local matrix `d` += `w . d[i_d, i_q]` (the current
/// derivatives `nd`; `pdelta`, `src_pos`, `pv` the local positions of the angle, the
/// source terms and the terminal voltage).
#[allow(clippy::too_many_arguments)]
fn chain_net(
    d: &mut [f64],
    rows: usize,
    r: usize,
    w: [f64; 2],
    nd: &NetDerivs,
    pdelta: usize,
    src_pos: &[[(usize, f64); 4]; 2],
    src_n: [usize; 2],
    pv: usize,
) {
    d[r + rows * pdelta] += w[0] * nd.delta[0] + w[1] * nd.delta[1];
    for c in 0..2 {
        for &(p, a) in &src_pos[c][..src_n[c]] {
            d[r + rows * p] += a * (w[0] * nd.src[c][0] + w[1] * nd.src[c][1]);
        }
        d[r + rows * (pv + c)] += w[0] * nd.v[c][0] + w[1] * nd.v[c][1];
    }
}

impl UnreducedPlant {
    /// The local columns of every machine under a law (none without one).
    pub(super) fn size_law_rows(&mut self) {
        if self.law == Law::None {
            return;
        }
        let lay = &self.layout;
        self.local = (0..lay.n_machines)
            .map(|i| {
                let m = &lay.machines[i];
                let mut cols: Vec<usize> = (m.x0..m.x0 + m.nx).collect();
                cols.extend(m.psi);
                let vt = self.voltage(self.net.machine_nodes[i]);
                let pv = cols.len();
                cols.extend([vt, vt + 1]);
                let mut opt = |k: Option<usize>, w: usize| {
                    k.map(|k| {
                        let at = cols.len();
                        cols.extend(k..k + w);
                        at
                    })
                };
                let pe = opt(lay.ef.map(|o| o + i), 1);
                let pp = opt(m.p_m, 1);
                let pj = opt(lay.rates.map(|o| o + 2 * i), 2);
                let pw = opt(self.w0.map(|w| w + 2 * self.net.machine_nodes[i]), 2);
                let nc = cols.len();
                Local {
                    cols,
                    pv,
                    pe,
                    pp,
                    pj,
                    pw,
                    dfx: vec![0.0; m.nx * nc],
                    dsr: vec![0.0; 2 * nc],
                    dedot: vec![0.0; 2 * nc],
                    di: vec![0.0; 2 * nc],
                    dj: vec![0.0; 2 * nc],
                    dmeas: vec![0.0; 4 * nc],
                    edot: [0.0; 2],
                    j: [0.0; 2],
                }
            })
            .collect();
        // The voltage block (the bus admittance with the machines' and the fixed
        // nodes' identity rows), for the hold decision.
        let nn = self.net.n_nodes();
        let mut e = Vec::new();
        for st in &self.net.stages {
            for &(r, c, _, _) in &st.entries {
                for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    e.push((2 * r + a, 2 * c + b));
                }
            }
        }
        self.hold.pattern =
            SparsePattern::from_entries(2 * nn, &e).expect("voltage entries are in range");
        self.hold.values = vec![0.0; self.hold.pattern.nnz()];
        self.hold.y = vec![0.0; self.n];
        self.hold.rhs = vec![0.0; 2 * nn];
        self.hold.f = vec![0.0; self.n];
    }

    /// The law's pattern entries: the machines' E_f columns are added by the caller.
    pub(super) fn law_pattern(&self, e: &mut Vec<(usize, usize)>) {
        let Some(eo) = self.layout.ef else {
            return;
        };
        let lay = &self.layout;
        for (i, loc) in self.local.iter().enumerate() {
            let m = &lay.machines[i];
            let er = eo + i;
            if self.control[i].law {
                e.extend(loc.cols.iter().map(|&c| (er, c)));
                e.extend(m.law_x.iter().map(|&c| (er, c)));
                if let Some(c) = self.coi {
                    e.extend([(er, c), (er, c + 1)]);
                }
            } else if let Some(k) = m.e_fd {
                e.push((er, k));
            }
            if let Some(ro) = lay.rates {
                for r in [ro + 2 * i, ro + 2 * i + 1] {
                    e.extend(loc.cols.iter().map(|&c| (r, c)));
                }
            }
            if let Some(w0) = self.w0 {
                let wt = w0 + 2 * self.net.machine_nodes[i];
                for r in [wt, wt + 1] {
                    e.extend(loc.cols.iter().map(|&c| (r, c)));
                }
            }
        }
        if let Some(w0) = self.w0 {
            for st in &self.net.stages {
                for &(r, c, _, _) in &st.entries {
                    let (wr, wc) = (w0 + 2 * r, w0 + 2 * c);
                    for (a, b) in [(wr, wc), (wr, wc + 1), (wr + 1, wc), (wr + 1, wc + 1)] {
                        e.push((a, b));
                    }
                }
            }
        }
        if let Some(c) = self.coi {
            for i in 0..lay.n_machines {
                e.push((c, lay.delta(i)));
                e.push((c + 1, lay.omega(i)));
            }
        }
    }

    /// The law's rows: each machine's rates and measurements, the voltage-rate rows,
    /// the centre-of-inertia rows, the `E_f` rows.
    pub(super) fn law_part(&mut self, y: &[f64], f: &mut [f64], mut jac: Option<&mut [f64]>) {
        let Some(eo) = self.layout.ef else {
            return;
        };
        for i in 0..self.layout.n_machines {
            with_model!(self.models[i], M => self.local_rows::<M>(i, eo, y, f, jac.is_some()));
        }
        if let Some(w0) = self.w0 {
            self.rate_rows(w0, y, f, jac.as_deref_mut());
        }
        if let Some(c) = self.coi {
            self.coi_rows(c, y, f, jac.as_deref_mut());
        }
        let frame = self.coi.map(|c| [y[c], y[c + 1]]);
        for i in 0..self.layout.n_machines {
            if self.control[i].law {
                with_law!(self.law, self.models[i], L => self.law_row::<L>(i, eo, frame, y, f, jac.as_deref_mut()), ());
            } else {
                self.own_field_row(i, eo, y, f, jac.as_deref_mut());
            }
        }
    }

    /// Machine `i`'s current rate `j` and source rate `dE/dt` (with rates), and with
    /// `jac` their derivatives and those of its measurements, on its local columns.
    fn local_rows<M: MachineModel>(
        &mut self,
        i: usize,
        eo: usize,
        y: &[f64],
        f: &[f64],
        jac: bool,
    ) {
        let lay = &self.layout;
        let m = &lay.machines[i];
        let loc = &mut self.local[i];
        let mn: MachineNet = self.mnet[i];
        let nd = if jac {
            self.nd[i]
        } else {
            NetDerivs::default()
        };
        let on = self.net.stages[self.stage].machine_on[i];
        let (xo, nx, ny) = (m.x0, M::N_STATES, M::N_OUTPUTS);
        let nc = loc.cols.len();
        let rates = lay.rates.is_some();
        if !rates && !jac {
            return;
        }
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(&y[xo..xo + nx]);
        let mut data = self.machines[i];
        data.p_m = lay.p_m_at(i, data.p_m, y);
        let p = M::params(&data);
        let e_f = y[eo + i];
        let mut yx = M::DyDx::zeros();
        let mut yn = M::DyDnet::zeros();
        if jac || m.psi.is_some() {
            M::outputs_jacobian(&x, &mn.dq, &p, &mut yx, &mut yn);
        }
        let (yx, yn) = (yx.as_ref(), yn.as_ref());
        // Local positions of the source terms and of the angle and speed.
        let mut src_pos = [[(0usize, 0.0f64); 4]; 2];
        let mut src_n = [0usize; 2];
        for (c, slot) in m.source.iter().enumerate() {
            for (k, a) in slot.terms().iter() {
                if src_n[c] < 4 {
                    src_pos[c][src_n[c]] = (loc.pos(k), a);
                    src_n[c] += 1;
                }
            }
        }
        let (pd, pw_om) = (m.delta - xo, m.omega - xo);
        let pv = loc.pv;
        if jac {
            let d = &mut loc.dfx;
            d.fill(0.0);
            let mut jx = M::DxDx::zeros();
            let mut ju = M::X::zeros();
            let mut jn = M::DxDnet::zeros();
            M::rhs_jacobian(&x, e_f, &mn.dq, &p, &mut jx, &mut ju, &mut jn);
            let (jx, ju, jn) = (jx.as_ref(), ju.as_ref(), jn.as_ref());
            for r in 0..nx {
                for c in 0..nx {
                    d[r + nx * c] += jx[r + nx * c];
                }
                chain_net(d, nx, r, [jn[r], jn[r + nx]], &nd, pd, &src_pos, src_n, pv);
            }
            if let (Some(pe), true) = (loc.pe, M::HAS_FIELD) {
                for (r, &v) in ju.iter().enumerate() {
                    d[r + nx * pe] += v;
                }
            }
            if let Some(pp) = loc.pp {
                // Affine in P_m: the difference one unit apart (as the machine rows).
                let mut data1 = data;
                data1.p_m += 1.0;
                let mut dx1 = M::X::zeros();
                M::rhs(&x, e_f, &mn.dq, &M::params(&data1), &mut dx1);
                for (r, &a) in dx1.as_ref().iter().enumerate() {
                    d[r + nx * pp] += (a - f[xo + r]) * m.mva_ratio;
                }
            }
            // Measurements: i_d, i_q, P_e, Q_e.
            let dm = &mut loc.dmeas;
            dm.fill(0.0);
            chain_net(dm, 4, 0, [1.0, 0.0], &nd, pd, &src_pos, src_n, pv);
            chain_net(dm, 4, 1, [0.0, 1.0], &nd, pd, &src_pos, src_n, pv);
            for (row, k) in [(2, M::P_E), (3, M::Q_E)] {
                for c in 0..nx {
                    dm[row + 4 * c] += yx[k + ny * c];
                }
                chain_net(
                    dm,
                    4,
                    row,
                    [yn[k], yn[k + ny]],
                    &nd,
                    pd,
                    &src_pos,
                    src_n,
                    pv,
                );
            }
        }
        if !rates {
            return;
        }
        let (pj, pwt) = (
            loc.pj.expect("rate columns with rates"),
            loc.pw.expect("voltage-rate columns with rates"),
        );
        // d src / dt and (with jac) its derivative rows.
        let mut sr = [0.0; 2];
        if jac {
            loc.dsr.fill(0.0);
        }
        for (c, slot) in m.source.iter().enumerate() {
            // Weights of the state derivatives, and of j (the output source).
            debug_assert!(nx <= 8, "machine models have at most 8 states");
            let mut wx = [0.0; 8];
            let mut wj = [0.0; 2];
            match *slot {
                Slot::Const(_) => continue,
                Slot::Affine { terms, .. } => {
                    for (k, w) in terms.iter() {
                        wx[k - xo] += w;
                    }
                }
                Slot::Unknown(k) if Some(k) != m.psi => wx[k - xo] = 1.0,
                Slot::Unknown(_) => {
                    let k = m.source_output.expect("an output source");
                    for (st, w) in wx.iter_mut().enumerate().take(nx) {
                        *w = yx[k + ny * st];
                    }
                    wj = [yn[k], yn[k + ny]];
                }
            }
            let ro = lay.rates.map_or(0, |o| o + 2 * i);
            sr[c] = (0..nx).fold(0.0, |a, st| a + wx[st] * f[xo + st])
                + wj[0] * y[ro]
                + wj[1] * y[ro + 1];
            if jac {
                for col in 0..nc {
                    let mut v = 0.0;
                    for (st, &w) in wx.iter().enumerate().take(nx) {
                        if w != 0.0 {
                            v += w * loc.dfx[st + nx * col];
                        }
                    }
                    loc.dsr[c + 2 * col] = v;
                }
                loc.dsr[c + 2 * pj] += wj[0];
                loc.dsr[c + 2 * (pj + 1)] += wj[1];
            }
        }
        let [sn, cs] = mn.sc;
        let (sc, dsc, msc) = (mn.sc, [cs, -sn], [-sn, -cs]);
        let om = y[m.omega];
        let yi = self.net.machine_y[i];
        let vt = self.v0 + 2 * self.net.machine_nodes[i];
        let wt = self.w0.expect("voltage rates with rates") + 2 * self.net.machine_nodes[i];
        let edot = add2(sp(sr, sc), scale(sp(mn.src, dsc), om));
        let cur = cmul(yi, [mn.e[0] - y[vt], mn.e[1] - y[vt + 1]]);
        let idot = cmul(yi, [edot[0] - y[wt], edot[1] - y[wt + 1]]);
        if !on {
            loc.edot = [0.0; 2];
            loc.j = [0.0; 2];
            if jac {
                loc.dedot.fill(0.0);
                loc.dj.fill(0.0);
            }
            return;
        }
        loc.edot = edot;
        loc.j = add2(mf(idot, sc), scale(mf(cur, dsc), om));
        if !jac {
            return;
        }
        let (de, di) = (&mut loc.dedot, &mut loc.di);
        for col in 0..nc {
            let v = sp([loc.dsr[2 * col], loc.dsr[2 * col + 1]], sc);
            de[2 * col] = v[0];
            de[2 * col + 1] = v[1];
        }
        di.fill(0.0);
        let at = |d: &mut Vec<f64>, col: usize, v: [f64; 2]| {
            d[2 * col] += v[0];
            d[2 * col + 1] += v[1];
        };
        at(de, pd, add2(sp(sr, dsc), scale(sp(mn.src, msc), om)));
        at(de, pw_om, sp(mn.src, dsc));
        at(di, pd, cmul(yi, sp(mn.src, dsc)));
        for c in 0..2 {
            let mut unit = [0.0; 2];
            unit[c] = 1.0;
            for &(p, a) in &src_pos[c][..src_n[c]] {
                at(de, p, scale(sp(unit, dsc), a * om));
                at(di, p, scale(cmul(yi, sp(unit, sc)), a));
            }
            at(di, pv + c, scale(cmul(yi, unit), -1.0));
        }
        let dj = &mut loc.dj;
        for col in 0..nc {
            let mut didot = cmul(yi, [de[2 * col], de[2 * col + 1]]);
            if col == pwt || col == pwt + 1 {
                let mut unit = [0.0; 2];
                unit[col - pwt] = 1.0;
                didot = add2(didot, scale(cmul(yi, unit), -1.0));
            }
            let mut v = add2(
                mf(didot, sc),
                scale(mf([di[2 * col], di[2 * col + 1]], dsc), om),
            );
            if col == pd {
                v = add2(v, add2(mf(idot, dsc), scale(mf(cur, msc), om)));
            }
            if col == pw_om {
                v = add2(v, mf(cur, dsc));
            }
            dj[2 * col] = v[0];
            dj[2 * col + 1] = v[1];
        }
    }

    /// The current-rate rows `j - j(y)` of every machine and the voltage-rate rows
    /// (differentiated Kirchhoff's law, or `W = 0` at a fixed node).
    fn rate_rows(&mut self, w0: usize, y: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        let st = &self.net.stages[self.stage];
        let ro = self.layout.rates.expect("rates with voltage rates");
        for (k, fx) in st.fixed.iter().enumerate() {
            let r = w0 + 2 * k;
            if fx.is_some() {
                f[r] = y[r];
                f[r + 1] = y[r + 1];
            } else {
                f[r] = 0.0;
                f[r + 1] = 0.0;
            }
        }
        for &(r, c, g, b) in &st.entries {
            let (wr, wc) = (w0 + 2 * r, w0 + 2 * c);
            let i = cmul([g, b], [y[wc], y[wc + 1]]);
            f[wr] += i[0];
            f[wr + 1] += i[1];
        }
        for (i, loc) in self.local.iter().enumerate() {
            let t = self.net.machine_nodes[i];
            if st.machine_on[i] && st.fixed[t].is_none() {
                let inj = cmul(self.net.machine_y[i], loc.edot);
                f[w0 + 2 * t] -= inj[0];
                f[w0 + 2 * t + 1] -= inj[1];
            }
            let jr = ro + 2 * i;
            f[jr] = y[jr] - loc.j[0];
            f[jr + 1] = y[jr + 1] - loc.j[1];
        }
        let Some(jac) = jac else { return };
        let pat = &self.pattern;
        let mut add = |r: usize, c: usize, v: f64| {
            if v != 0.0 {
                let k = pat.position(r, c).expect("entry in the pattern");
                jac[k] += v;
            }
        };
        for (k, fx) in st.fixed.iter().enumerate() {
            if fx.is_some() {
                let r = w0 + 2 * k;
                add(r, r, 1.0);
                add(r + 1, r + 1, 1.0);
            }
        }
        for &(r, c, g, b) in &st.entries {
            let (wr, wc) = (w0 + 2 * r, w0 + 2 * c);
            add(wr, wc, g);
            add(wr, wc + 1, -b);
            add(wr + 1, wc, b);
            add(wr + 1, wc + 1, g);
        }
        for (i, loc) in self.local.iter().enumerate() {
            let t = self.net.machine_nodes[i];
            let yi = self.net.machine_y[i];
            let inject = st.machine_on[i] && st.fixed[t].is_none();
            let jr = ro + 2 * i;
            add(jr, jr, 1.0);
            add(jr + 1, jr + 1, 1.0);
            for (col, &k) in loc.cols.iter().enumerate() {
                add(jr, k, -loc.dj[2 * col]);
                add(jr + 1, k, -loc.dj[2 * col + 1]);
                if inject {
                    let d = cmul(yi, [loc.dedot[2 * col], loc.dedot[2 * col + 1]]);
                    add(w0 + 2 * t, k, -d[0]);
                    add(w0 + 2 * t + 1, k, -d[1]);
                }
            }
        }
    }

    /// The centre-of-inertia rows: `c_δ - sum_k w_k (δ_k - δ_0,k) = 0` and
    /// `c_ω - sum_k w_k ω_k = 0`.
    fn coi_rows(&mut self, c: usize, y: &[f64], f: &mut [f64], jac: Option<&mut [f64]>) {
        let Some(w) = self.laws.weights.as_ref() else {
            return;
        };
        let lay = &self.layout;
        let (mut d, mut o) = (0.0, 0.0);
        for (k, wk) in w.iter().enumerate() {
            d += wk * (y[lay.delta(k)] - self.control[k].delta_0);
            o += wk * y[lay.omega(k)];
        }
        f[c] = y[c] - d;
        f[c + 1] = y[c + 1] - o;
        let Some(jac) = jac else { return };
        let pat = &self.pattern;
        let mut add = |r: usize, col: usize, v: f64| {
            let k = pat.position(r, col).expect("entry in the pattern");
            jac[k] += v;
        };
        add(c, c, 1.0);
        add(c + 1, c + 1, 1.0);
        for (k, wk) in w.iter().enumerate() {
            add(c, lay.delta(k), -wk);
            add(c + 1, lay.omega(k), -wk);
        }
    }

    /// Law `L` with guard and limiter on machine `i` (as `Plant::law_row`).
    fn law_row<L: ControlLaw>(
        &mut self,
        i: usize,
        eo: usize,
        frame: Option<[f64; 2]>,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let lv = law_value::<L>(
            &self.layout,
            &self.signals[i],
            &self.control[i],
            &self.machines[i],
            i,
            y,
            [0.0; 2],
            frame,
        );
        let c = &self.control[i];
        let u = lv.nd[0] * lv.inv;
        let mode = self.laws.limiter[i];
        let held = self.laws.held[i];
        let target = match (held, mode) {
            (Some(v), _) => v,
            (None, LimitMode::Free) => u,
            (None, LimitMode::AtMax) => c.e_f_max,
            (None, LimitMode::AtMin) => c.e_f_min,
        };
        let inside = mode == LimitMode::Free && held.is_none();
        let e = eo + i;
        f[e] = y[e] - target;
        if lv.guarded {
            self.laws.guard_hits += 1;
        }
        let sg = &mut self.signals[i];
        sg.u_law = u;
        sg.guarded = lv.guarded;
        sg.limited = mode != LimitMode::Free && held.is_none();
        sg.held = held.is_some();
        let Some(jac) = jac else { return };
        let pat = &self.pattern;
        let mut add = |col: usize, v: f64| {
            if v != 0.0 {
                let k = pat.position(e, col).expect("entry in the pattern");
                jac[k] += v;
            }
        };
        add(e, 1.0);
        if !inside {
            return;
        }
        let m = &self.layout.machines[i];
        let loc = &self.local[i];
        let mut dx = L::DfDx::zeros();
        let mut dm = L::DfDm::zeros();
        L::field_voltage_jacobian(&lv.x, &lv.meas, &lv.k, &lv.p, &mut dx, &mut dm);
        let (dx, dm) = (dx.as_ref(), dm.as_ref());
        // u = num * inv(den): du = inv * dnum + num * inv'(den) * dden
        let wn = lv.inv;
        let wd = lv.nd[0] * lv.d_inv;
        for (cc, &col) in m.law_x.iter().enumerate() {
            let g = wn * dx[2 * cc] + wd * dx[1 + 2 * cc];
            add(col, -g);
            // Centre of inertia: the law's angle (speed) is δ_i - c_δ (ω_i - c_ω).
            if let Some(co) = self.coi {
                if col == m.delta {
                    add(co, g);
                } else if col == m.omega {
                    add(co + 1, g);
                }
            }
        }
        for (mi, name) in L::MEASUREMENT_NAMES.iter().enumerate() {
            let g = wn * dm[2 * mi] + wd * dm[1 + 2 * mi];
            if g == 0.0 {
                continue;
            }
            let row = match MeasurementSource::of(name) {
                Some(MeasurementSource::Current(c)) => c,
                Some(MeasurementSource::Rate(c)) => {
                    if let Some(ro) = self.layout.rates {
                        add(ro + 2 * i + c, -g);
                    }
                    continue;
                }
                Some(MeasurementSource::ActivePower) => 2,
                Some(MeasurementSource::ReactivePower) => 3,
                None => continue,
            };
            for (p, &col) in loc.cols.iter().enumerate() {
                add(col, -g * loc.dmeas[row + 4 * p]);
            }
        }
    }

    /// The `E_f` row of machine `i`, which the law does not cover (as
    /// `Plant::own_field_row`).
    fn own_field_row(
        &mut self,
        i: usize,
        eo: usize,
        y: &[f64],
        f: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let k = self.layout.machines[i].e_fd;
        let source = self.own_field(i, y);
        let e = eo + i;
        f[e] = y[e] - source;
        let sg = &mut self.signals[i];
        sg.u_law = source;
        sg.guarded = false;
        sg.limited = false;
        let Some(jac) = jac else { return };
        let pat = &self.pattern;
        jac[pat.diag(e)] += 1.0;
        if let Some(k) = k {
            let p = pat.position(e, k).expect("entry in the pattern");
            jac[p] -= 1.0;
        }
    }

    fn own_field(&self, i: usize, y: &[f64]) -> f64 {
        self.layout.machines[i]
            .e_fd
            .map_or(self.control[i].e_f_fixed, |k| y[k])
    }

    fn law_in_loop(&self, i: usize) -> bool {
        self.control[i].law && self.laws.held[i].is_none()
    }

    /// The laws' values `u_law` at `y` (into `signals`), as [`UnreducedPlant::eval`]
    /// computes them but without the dynamics, the network rows and the rates (the
    /// laws read `j`, the voltages and the centre-of-inertia unknowns from `y`): the
    /// event functions and the limiters' settling need only these. With control
    /// components a whole residual evaluation (their signals too).
    pub(super) fn eval_law_values(&mut self, y: &[f64]) {
        if self.comp.is_some() {
            let mut f = std::mem::take(&mut self.fbuf);
            self.eval(y, &mut f, None);
            self.fbuf = f;
            return;
        }
        if self.layout.ef.is_none() {
            return;
        }
        for i in 0..self.layout.n_machines {
            with_model!(self.models[i], M => self.law_signals::<M>(i, y));
        }
        let frame = self.coi.map(|c| [y[c], y[c + 1]]);
        for i in 0..self.layout.n_machines {
            if !self.control[i].law {
                self.signals[i].u_law = self.own_field(i, y);
                continue;
            }
            with_law!(self.law, self.models[i], L => {
                let lv = law_value::<L>(&self.layout, &self.signals[i], &self.control[i], &self.machines[i], i, y, [0.0; 2], frame);
                if lv.guarded {
                    self.laws.guard_hits += 1;
                }
                self.signals[i].u_law = lv.nd[0] * lv.inv;
            }, ());
        }
    }

    /// Machine `i`'s currents and powers at `y` into `signals` (as the machine rows).
    fn law_signals<M: MachineModel>(&mut self, i: usize, y: &[f64]) {
        let mn = self.machine_net(i, y);
        self.mnet[i] = mn;
        let m = &self.layout.machines[i];
        let mut x = M::X::zeros();
        x.as_mut().copy_from_slice(&y[m.x0..m.x0 + M::N_STATES]);
        let mut data = self.machines[i];
        data.p_m = self.layout.p_m_at(i, data.p_m, y);
        let p = M::params(&data);
        let mut out = M::Y::zeros();
        M::outputs(&x, &mn.dq, &p, &mut out);
        let o = out.as_ref();
        let sg = &mut self.signals[i];
        sg.i_d = mn.dq[0];
        sg.i_q = mn.dq[1];
        sg.p_e = o[M::P_E];
        sg.q_e = o[M::Q_E];
    }

    /// Initial values of the law's algebraic unknowns at an equilibrium `y` (the
    /// machines at rest): rates zero, the centre-of-inertia unknowns from the states.
    pub fn init_law_unknowns(&self, y: &mut [f64]) {
        if let Some(ro) = self.layout.rates {
            y[ro..ro + 2 * self.layout.n_machines].fill(0.0);
        }
        if let Some(w0) = self.w0 {
            y[w0..w0 + 2 * self.net.n_nodes()].fill(0.0);
        }
        if let (Some(c), Some(w)) = (self.coi, self.laws.weights.as_ref()) {
            let lay = &self.layout;
            let (mut d, mut o) = (0.0, 0.0);
            for (k, wk) in w.iter().enumerate() {
                d += wk * (y[lay.delta(k)] - self.control[k].delta_0);
                o += wk * y[lay.omega(k)];
            }
            y[c] = d;
            y[c + 1] = o;
        }
    }

    /// Whether the laws measure angles from the centre of inertia.
    pub fn law_reference(&self) -> Option<&[f64]> {
        self.laws.weights.as_deref()
    }

    /// As [`crate::plant::Plant::anchor_laws`]: each law's inner reference at the
    /// operating point `y` (consistent: voltages, rates and centre-of-inertia unknowns).
    pub fn anchor_laws(&mut self, y: &[f64]) -> Result<(), PlantError> {
        let Some(eo) = self.layout.ef else {
            return Ok(());
        };
        let n = self.layout.n_machines;
        let guard_hits = self.laws.guard_hits;
        let mut u = [Vec::with_capacity(n), Vec::with_capacity(n)];
        for (k, offset) in [0.0, 1.0].into_iter().enumerate() {
            for c in self.control.iter_mut() {
                c.y_offset = offset;
            }
            self.eval_law_values(y);
            u[k].extend(self.signals.iter().map(|s| s.u_law));
        }
        self.laws.guard_hits = guard_hits;
        for i in 0..n {
            if !self.control[i].law {
                continue;
            }
            let inv = u[1][i] - u[0][i];
            let offset = (y[eo + i] - u[0][i]) / inv;
            if !offset.is_finite() || inv == 0.0 {
                for c in self.control.iter_mut() {
                    c.y_offset = 0.0;
                }
                return Err(PlantError::Shape(format!(
                    "cannot anchor the law of machine {} at the operating point: its field voltage does not depend on the inner reference there (1/I_q = {inv})",
                    i + 1
                )));
            }
            self.control[i].y_offset = offset;
        }
        Ok(())
    }

    /// Change the controllers' target angles (rad).
    pub fn set_targets(&mut self, delta_0: &[f64]) {
        for (c, d) in self.control.iter_mut().zip(delta_0) {
            c.delta_0 = *d;
        }
    }

    /// Number of evaluations in which the `I_q` guard was active.
    pub fn guard_hits(&self) -> u64 {
        self.laws.guard_hits
    }

    /// Whether machine `i`'s field is held outside its law's domain.
    pub fn is_held(&self, i: usize) -> bool {
        self.laws.held.get(i).is_some_and(|h| h.is_some())
    }

    /// The limiter mode of every machine.
    pub fn limiter_modes(&self) -> &[LimitMode] {
        &self.laws.limiter
    }

    /// As [`crate::plant::Plant::settle_limiters`].
    pub fn settle_limiters(&mut self, y: &[f64]) -> bool {
        self.settle_field_limiters(y)
    }

    /// As [`crate::plant::Plant::clamp_free_limiters`].
    pub fn clamp_free_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        self.clamp_free_field_limiters(y, alg_rates)
    }

    /// As [`crate::plant::Plant::time_to_limit`].
    pub fn time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        self.field_time_to_limit(y, alg_rates)
    }

    /// As [`crate::plant::Plant::switch_limiter`].
    pub fn switch_limiter(&mut self, index: usize) {
        let nl = self.n_field_events();
        if index >= nl {
            if let Some(comp) = self.comp.as_deref_mut() {
                comp.bank.switch(index - nl);
            }
            return;
        }
        self.switch_field_limiter(index);
    }

    /// Factor the voltage block of the current stage and solve the voltages of `y`
    /// for its states and sources (Kirchhoff's law at the free nodes, the fixed values
    /// at the others): the point at which the hold decision reads the laws. Returns
    /// false if the block is singular.
    fn solve_stage_voltages(&mut self, y: &mut [f64]) -> bool {
        let st = &self.net.stages[self.stage];
        let h = &mut self.hold;
        h.values.fill(0.0);
        let pat = &h.pattern;
        for (k, fx) in st.fixed.iter().enumerate() {
            if fx.is_some() {
                h.values[pat.diag(2 * k)] += 1.0;
                h.values[pat.diag(2 * k + 1)] += 1.0;
            }
        }
        for &(r, c, g, b) in &st.entries {
            for (a, bb, v) in [(0, 0, g), (0, 1, -b), (1, 0, b), (1, 1, g)] {
                let p = pat
                    .position(2 * r + a, 2 * c + bb)
                    .expect("entry in the pattern");
                h.values[p] += v;
            }
        }
        if h.lu.is_none() {
            h.lu = SparseLu::new(pat).ok();
        }
        let Some(lu) = h.lu.as_mut() else {
            return false;
        };
        if lu.factor(&h.values).is_err() {
            return false;
        }
        h.rhs.fill(0.0);
        for (k, fx) in st.fixed.iter().enumerate() {
            if let Some(v) = fx {
                h.rhs[2 * k] = v[0];
                h.rhs[2 * k + 1] = v[1];
            }
        }
        for i in 0..self.layout.n_machines {
            let t = self.net.machine_nodes[i];
            if !st.machine_on[i] || st.fixed[t].is_some() {
                continue;
            }
            let m = &self.layout.machines[i];
            let src = m.source.map(|s| s.value(y));
            let (sn, cs) = y[m.delta].sin_cos();
            let inj = cmul(self.net.machine_y[i], sp(src, [sn, cs]));
            h.rhs[2 * t] += inj[0];
            h.rhs[2 * t + 1] += inj[1];
        }
        lu.solve_in_place(&mut h.rhs);
        y[self.v0..self.v0 + h.rhs.len()].copy_from_slice(&h.rhs);
        true
    }

    /// Machine `i`'s own-input loop factor from the Jacobian values `jac` at a point
    /// with this stage's voltages, the voltage block factored: the pivot of its `E_f`
    /// equation once its own current rates and every voltage rate are eliminated (the
    /// reduced plant's factor, whose network elimination is the Kron reduction).
    fn loop_factor_of(&mut self, i: usize, jac: &[f64]) -> f64 {
        let Some(eo) = self.layout.ef else {
            return f64::NAN;
        };
        let e = eo + i;
        let pat = &self.pattern;
        let a = |r: usize, c: usize| pat.position(r, c).map_or(0.0, |k| jac[k]);
        let (Some(ro), Some(w0)) = (self.layout.rates, self.w0) else {
            return a(e, e);
        };
        let t = self.net.machine_nodes[i];
        let jr = [ro + 2 * i, ro + 2 * i + 1];
        let wt = [w0 + 2 * t, w0 + 2 * t + 1];
        // Z: the (t, t) block of the voltage-rate block's inverse (the voltage block's).
        // Column b of the block: z_cols[b].
        let mut z_cols = [[0.0; 2]; 2];
        let h = &mut self.hold;
        let Some(lu) = h.lu.as_mut() else {
            return f64::NAN;
        };
        for (b, col) in z_cols.iter_mut().enumerate() {
            h.rhs.fill(0.0);
            h.rhs[2 * t + b] = 1.0;
            lu.solve_in_place(&mut h.rhs);
            *col = [h.rhs[2 * t], h.rhs[2 * t + 1]];
        }
        let z = [[z_cols[0][0], z_cols[1][0]], [z_cols[0][1], z_cols[1][1]]];
        let cols = [e, jr[0], jr[1]];
        let mut bm = nalgebra::Matrix3::<f64>::zeros();
        for (cc, &col) in cols.iter().enumerate() {
            bm[(0, cc)] = a(e, col);
            for r in 0..2 {
                let mut v = a(jr[r], col);
                for p in 0..2 {
                    for q in 0..2 {
                        v -= a(jr[r], wt[p]) * z[p][q] * a(wt[q], col);
                    }
                }
                bm[(1 + r, cc)] = v;
            }
        }
        let rr = bm.fixed_view::<2, 2>(1, 1).determinant();
        bm.determinant() / rr
    }

    /// The loop factors of every law machine at `y` with this stage's voltages, the
    /// limiters as they are (`free`: every law in the loop) into `out` (one per machine).
    fn loop_factors(&mut self, y: &[f64], free: bool, out: &mut Vec<f64>) {
        out.clear();
        let modes = free.then(|| {
            let m = self.laws.limiter.clone();
            self.laws.limiter.fill(LimitMode::Free);
            m
        });
        let mut yh = std::mem::take(&mut self.hold.y);
        yh.copy_from_slice(y);
        let solved = self.solve_stage_voltages(&mut yh);
        let mut jac = std::mem::take(&mut self.hold.jac);
        jac.resize(self.pattern.nnz(), 0.0);
        jac.fill(0.0);
        let mut f = std::mem::take(&mut self.hold.f);
        let hits = self.laws.guard_hits;
        self.eval(&yh, &mut f, Some(&mut jac));
        self.laws.guard_hits = hits;
        if let Some(m) = modes {
            self.laws.limiter = m;
        }
        for i in 0..self.layout.n_machines {
            out.push(if solved {
                self.loop_factor_of(i, &jac)
            } else {
                f64::NAN
            });
        }
        self.hold.y = yh;
        self.hold.jac = jac;
        self.hold.f = f;
    }

    /// As [`crate::plant::Plant::law_loop_factors`].
    pub fn law_loop_factors(&mut self, y: &[f64]) -> Vec<f64> {
        if self.layout.ef.is_none() {
            return Vec::new();
        }
        let mut out = Vec::new();
        self.loop_factors(y, false, &mut out);
        out
    }

    /// As [`crate::plant::Plant::hold_outside_domain`]: at a network change, hold the
    /// field of each law machine whose loop factor in the new network (at `y`'s states
    /// with that network's voltages) is within [`LAW_HOLD_FACTOR`] of zero.
    pub fn hold_outside_domain(&mut self, y: &[f64]) -> bool {
        let Some(eo) = self.layout.ef else {
            return false;
        };
        self.laws.held.fill(None);
        let mut factors = Vec::with_capacity(self.layout.n_machines);
        self.loop_factors(y, true, &mut factors);
        let mut any = false;
        for (i, factor) in factors.into_iter().enumerate() {
            if !self.control[i].law {
                continue;
            }
            if !(factor.abs() > LAW_HOLD_FACTOR) {
                self.laws.held[i] = Some(y[eo + i]);
                self.laws.limiter[i] = LimitMode::Free;
                self.laws.release_shift[i] = 0.0;
                any = true;
            }
        }
        any
    }
}

impl FieldLimiters for UnreducedPlant {
    fn field_unknowns(&self) -> Option<usize> {
        self.layout.ef
    }
    fn differential_unknowns(&self) -> usize {
        self.layout.n_diff
    }
    fn machines(&self) -> usize {
        self.layout.n_machines
    }
    fn modes(&self) -> &[LimitMode] {
        &self.laws.limiter
    }
    fn modes_mut(&mut self) -> &mut [LimitMode] {
        &mut self.laws.limiter
    }
    fn release_shifts(&self) -> &[f64] {
        &self.laws.release_shift
    }
    fn release_shifts_mut(&mut self) -> &mut [f64] {
        &mut self.laws.release_shift
    }
    fn law_value(&self, i: usize) -> f64 {
        self.signals[i].u_law
    }
    fn field_limits(&self, i: usize) -> (f64, f64) {
        (self.control[i].e_f_min, self.control[i].e_f_max)
    }
    fn limiter_live(&self, i: usize) -> bool {
        self.law_in_loop(i)
    }
    fn evaluate_laws(&mut self, y: &[f64]) {
        self.eval_law_values(y);
    }
}
