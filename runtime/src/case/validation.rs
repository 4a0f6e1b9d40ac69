//! Case validation: every name resolves, names are unique, values are finite and of
//! the right sign, and the pieces fit together. Each problem is an [`Issue`] naming the
//! field path and its value.

use super::*;
use std::collections::BTreeSet;
use std::fmt;

impl Case {
    pub(super) fn check(&self, v: &mut Validator) {
        v.positive("base_mva", self.base_mva);
        match (self.omega_0_rad_s, self.frequency_hz) {
            (None, None) => v.push(
                "omega_0_rad_s",
                "missing",
                "give omega_0_rad_s or frequency_hz",
            ),
            (w, f) => {
                if let Some(w) = w {
                    v.positive("omega_0_rad_s", w);
                }
                if let Some(f) = f {
                    v.positive("frequency_hz", f);
                }
                if let (Some(w), Some(f)) = (w, f) {
                    let w_f = 2.0 * std::f64::consts::PI * f;
                    if w > 0.0 && f > 0.0 && ((w - w_f) / w_f).abs() > 1e-3 {
                        v.push(
                            "omega_0_rad_s",
                            w,
                            format!("disagrees with frequency_hz = {f} (2 pi f = {w_f})"),
                        );
                    }
                }
            }
        }

        // Buses.
        v.unique("buses", self.buses.iter().map(|b| b.name.as_str()));
        let n_inf = self
            .buses
            .iter()
            .filter(|b| b.kind == BusKind::Infinite)
            .count();
        let want_inf = usize::from(self.infinite_bus.is_some());
        if n_inf != want_inf {
            v.push(
                "buses",
                format!("{n_inf} infinite buses"),
                if want_inf == 1 {
                    "exactly one bus must have kind = \"infinite\""
                } else {
                    "a case with a slack machine has no bus of kind \"infinite\""
                },
            );
        }
        for (k, b) in self.buses.iter().enumerate() {
            let p = format!("buses[{k}]");
            if let Some(kv) = b.base_kv {
                v.positive(&format!("{p}.base_kv"), kv);
            }
            v.finite(&format!("{p}.g_shunt_pu"), b.g_shunt_pu);
            v.finite(&format!("{p}.b_shunt_pu"), b.b_shunt_pu);
        }

        // Branches.
        let bus_exists = |name: &str| self.bus_index(name).is_some();
        v.unique("lines", self.lines.iter().map(|l| l.name.as_str()));
        for (k, l) in self.lines.iter().enumerate() {
            let p = format!("lines[{k}]");
            v.bus_ref(&format!("{p}.from"), &l.from, bus_exists(&l.from));
            v.bus_ref(&format!("{p}.to"), &l.to, bus_exists(&l.to));
            if l.from == l.to {
                v.push(
                    &format!("{p}.to"),
                    &l.to,
                    "a line must join two different buses",
                );
            }
            v.impedance(&p, l.r_pu, l.x_pu);
            v.finite(&format!("{p}.b_shunt_pu"), l.b_shunt_pu);
            if l.circuits == 0 {
                v.push(&format!("{p}.circuits"), 0, "must be at least 1");
            }
        }
        v.unique(
            "transformers",
            self.transformers.iter().map(|t| t.name.as_str()),
        );
        for (k, t) in self.transformers.iter().enumerate() {
            let p = format!("transformers[{k}]");
            v.bus_ref(&format!("{p}.from"), &t.from, bus_exists(&t.from));
            v.bus_ref(&format!("{p}.to"), &t.to, bus_exists(&t.to));
            if t.from == t.to {
                v.push(
                    &format!("{p}.to"),
                    &t.to,
                    "a transformer must join two different buses",
                );
            }
            v.impedance(&p, t.r_pu, t.x_pu);
            v.finite(&format!("{p}.b_shunt_pu"), t.b_shunt_pu);
            v.positive(&format!("{p}.tap_ratio"), t.tap_ratio);
            v.finite(&format!("{p}.phase_shift_deg"), t.phase_shift_deg);
        }
        for (k, name) in self
            .lines
            .iter()
            .map(|l| &l.name)
            .chain(self.transformers.iter().map(|t| &t.name))
            .enumerate()
        {
            if let Some(j) = self.lines.iter().position(|l| &l.name == name)
                && k >= self.lines.len()
            {
                v.push(
                    &format!("transformers[{}].name", k - self.lines.len()),
                    name,
                    format!("a line has this name (lines[{j}]): branch names must be unique"),
                );
            }
        }
        for (k, l) in self.loads.iter().enumerate() {
            let p = format!("loads[{k}]");
            v.bus_ref(&format!("{p}.bus"), &l.bus, bus_exists(&l.bus));
            v.finite(&format!("{p}.p_pu"), l.p_pu);
            v.finite(&format!("{p}.q_pu"), l.q_pu);
        }

        // Machines.
        if self.machines.is_empty() {
            v.push("machines", "[]", "at least one machine is required");
        }
        v.unique("machines", self.machines.iter().map(|m| m.name.as_str()));
        let mut machine_buses = BTreeSet::new();
        for (k, m) in self.machines.iter().enumerate() {
            let p = format!("machines[{k}]");
            match self.bus_index(&m.bus) {
                None => v.bus_ref(&format!("{p}.bus"), &m.bus, false),
                Some(b) if self.buses[b].kind != BusKind::Terminal => v.push(
                    &format!("{p}.bus"),
                    &m.bus,
                    "a machine must sit on a bus of kind \"terminal\"",
                ),
                Some(_) => {}
            }
            machine_buses.insert(m.bus.as_str());
            if let Some(s) = m.mva_base {
                v.positive(&format!("{p}.mva_base"), s);
            }
            v.positive(&format!("{p}.x_d_pu"), m.x_d_pu);
            v.positive(&format!("{p}.x_d_prime_pu"), m.x_d_prime_pu);
            v.non_negative(&format!("{p}.r_a_pu"), m.r_a_pu);
            v.positive(&format!("{p}.t_do_prime_s"), m.t_do_prime_s);
            v.positive(&format!("{p}.h_s"), m.h_s);
            v.non_negative(&format!("{p}.d_pu"), m.d_pu);
            v.positive(&format!("{p}.k_e"), m.k_e);
            if m.x_d_pu.is_finite() && m.x_d_prime_pu.is_finite() && m.x_d_pu < m.x_d_prime_pu {
                v.push(
                    &format!("{p}.x_d_pu"),
                    m.x_d_pu,
                    format!("must be >= x_d_prime_pu = {}", m.x_d_prime_pu),
                );
            }
            if let Some(x) = m.x_ad_pu {
                v.positive(&format!("{p}.x_ad_pu"), x);
            }
            if let Some(x) = m.x_q_pu {
                v.positive(&format!("{p}.x_q_pu"), x);
            }
            if let Some(x) = m.x_q_prime_pu {
                v.positive(&format!("{p}.x_q_prime_pu"), x);
            }
            if let Some(t) = m.t_qo_prime_s {
                v.positive(&format!("{p}.t_qo_prime_s"), t);
            }
            if m.x_q() < m.x_q_prime() {
                v.push(
                    &format!("{p}.x_q_pu"),
                    m.x_q(),
                    format!("must be >= x'_q = {}", m.x_q_prime()),
                );
            }
            check_subtransient(v, &p, m);
            check_components(v, &p, m);
        }

        // Infinite bus or slack machine.
        match (&self.infinite_bus, &self.slack) {
            (None, None) => v.push(
                "infinite_bus",
                "missing",
                "give an infinite bus (`[infinite_bus]`) or a slack machine (`[slack]`)",
            ),
            (Some(_), Some(s)) => v.push(
                "slack.machine",
                &s.machine,
                "a case has either an infinite bus or a slack machine, not both",
            ),
            _ => {}
        }
        if let Some(s) = &self.slack {
            if self.machine_index(&s.machine).is_none() {
                v.push("slack.machine", &s.machine, "no such machine");
            }
            v.finite("slack.angle_deg", s.angle_deg);
        }
        if let Some(ib) = &self.infinite_bus {
            match self.bus_index(&ib.bus) {
                None => v.bus_ref("infinite_bus.bus", &ib.bus, false),
                Some(b) if self.buses[b].kind != BusKind::Infinite => v.push(
                    "infinite_bus.bus",
                    &ib.bus,
                    "must be the bus of kind \"infinite\"",
                ),
                Some(_) => {}
            }
            v.positive("infinite_bus.v_pu", ib.v_pu);
            v.finite("infinite_bus.angle_deg", ib.angle_deg);
        }

        // Operating points.
        if self.operating_points.is_empty() {
            v.push(
                "operating_points",
                "[]",
                "at least one operating point is required",
            );
        }
        v.unique(
            "operating_points",
            self.operating_points.iter().map(|o| o.name.as_str()),
        );
        for (k, op) in self.operating_points.iter().enumerate() {
            let p = format!("operating_points[{k}]");
            for (j, s) in op.machines.iter().enumerate() {
                let q = format!("{p}.machines[{j}]");
                if self.machine_index(&s.machine).is_none() {
                    v.push(&format!("{q}.machine"), &s.machine, "no such machine");
                }
                if op.machines[..j].iter().any(|o| o.machine == s.machine) {
                    v.push(&format!("{q}.machine"), &s.machine, "given twice");
                }
                v.finite(&format!("{q}.p_m_pu"), s.p_m_pu);
                v.positive(&format!("{q}.v_t_pu"), s.v_t_pu);
                if let Some(d) = s.delta_deg {
                    v.finite(&format!("{q}.delta_deg"), d);
                }
            }
            // Machines sharing a bus hold one voltage.
            for (j, s) in op.machines.iter().enumerate() {
                let Some(bus) = self.machine(&s.machine).map(|m| &m.bus) else {
                    continue;
                };
                if let Some(o) = op.machines[..j].iter().find(|o| {
                    self.machine(&o.machine).is_some_and(|m| &m.bus == bus) && o.v_t_pu != s.v_t_pu
                }) {
                    v.push(
                        &format!("{p}.machines[{j}].v_t_pu"),
                        num(s.v_t_pu),
                        format!(
                            "machine `{}` shares bus `{bus}` with `{}`, whose v_t_pu = {}: machines on one bus need one voltage",
                            s.machine, o.machine, num(o.v_t_pu)
                        ),
                    );
                }
            }
            for m in &self.machines {
                if op.setpoint(&m.name).is_none() {
                    v.push(
                        &format!("{p}.machines"),
                        &op.name,
                        format!("no set point for machine `{}`", m.name),
                    );
                }
            }
        }

        // Controller.
        let c = &self.controller;
        v.finite("controller.e_f_min", c.e_f_min);
        v.finite("controller.e_f_max", c.e_f_max);
        if !(c.e_f_min < c.e_f_max) {
            v.push(
                "controller.e_f_max",
                c.e_f_max,
                format!("must exceed e_f_min = {} (p.u.)", c.e_f_min),
            );
        }
        for (k, cm) in c.machines.iter().enumerate() {
            let p = format!("controller.machines[{k}]");
            if self.machine_index(&cm.machine).is_none() {
                v.push(&format!("{p}.machine"), &cm.machine, "no such machine");
            }
            if c.machines[..k].iter().any(|o| o.machine == cm.machine) {
                v.push(&format!("{p}.machine"), &cm.machine, "given twice");
            }
            if let Some(g) = &cm.gains {
                v.finite(&format!("{p}.gains.k_delta"), g.k_delta);
                v.finite(&format!("{p}.gains.k_omega"), g.k_omega);
                v.finite(&format!("{p}.gains.k_p"), g.k_p);
            }
            if let Some(x) = cm.e_f_min {
                v.finite(&format!("{p}.e_f_min"), x);
            }
            if let Some(x) = cm.e_f_max {
                v.finite(&format!("{p}.e_f_max"), x);
            }
            let [lo, hi] = c.limits(&cm.machine);
            if (cm.e_f_min.is_some() || cm.e_f_max.is_some()) && !(lo < hi) {
                v.push(
                    &format!("{p}.e_f_max"),
                    hi,
                    format!("must exceed this machine's e_f_min = {lo} (p.u.)"),
                );
            }
            if let Some(lq) = &cm.lq {
                for (i, q) in lq.q.iter().enumerate() {
                    v.non_negative(&format!("{p}.lq.q[{i}]"), *q);
                }
                v.positive(&format!("{p}.lq.r"), lq.r);
            }
        }
        if !c.machines.is_empty() {
            for m in &self.machines {
                let cm = c.machine(&m.name);
                let ok = match c.design {
                    GainDesign::Table => cm.is_some_and(|cm| cm.gains.is_some()),
                    GainDesign::Lq => cm.is_some_and(|cm| cm.lq.is_some()),
                };
                if !ok {
                    let what = match c.design {
                        GainDesign::Table => "gains",
                        GainDesign::Lq => "lq",
                    };
                    v.push(
                        "controller.machines",
                        &m.name,
                        format!("design = {:?} needs `{what}` for this machine", c.design),
                    );
                }
            }
        }

        // Faults.
        v.unique("faults", self.faults.iter().map(|f| f.name.as_str()));
        for (k, f) in self.faults.iter().enumerate() {
            let p = format!("faults[{k}]");
            match self.line(&f.line) {
                None => v.push(&format!("{p}.line"), &f.line, "no such line"),
                Some(l) => {
                    if f.circuit == 0 || f.circuit > l.circuits {
                        v.push(
                            &format!("{p}.circuit"),
                            f.circuit,
                            format!(
                                "line `{}` has circuits 1..={} (1-based)",
                                l.name, l.circuits
                            ),
                        );
                    }
                    let inf = self.infinite_bus.as_ref().map(|b| &b.bus);
                    if (f.lambda == 0.0 && Some(&l.from) == inf)
                        || (f.lambda == 1.0 && Some(&l.to) == inf)
                    {
                        v.push(
                            &format!("{p}.lambda"),
                            f.lambda,
                            "the fault would ground the infinite bus",
                        );
                    }
                }
            }
            // 0 <= t0 < t1 < t2, lambda in [0, 1] (crate::fault_rules); and every
            // switching before the horizon.
            let t_end = self.simulation.t_end_s;
            let field = |d: crate::fault_rules::FaultDatum| {
                use crate::fault_rules::FaultDatum::*;
                let key = match d {
                    T0 => "t0_s",
                    T1 => "t1_s",
                    T2 => "t2_s",
                    Lambda => "lambda",
                    Horizon => "simulation.t_end_s",
                };
                key.to_string()
            };
            for x in crate::fault_rules::violations(f.t0_s, f.t1_s, f.t2_s, f.lambda, None, field) {
                v.push(&format!("{p}.{}", field(x.datum)), num(x.value), x.rule);
            }
            let (last, last_name) = match f.t2_s {
                Some(t2) => (t2, "t2_s"),
                None => (f.t1_s, "t1_s"),
            };
            if last.is_finite() && t_end.is_finite() && !(last < t_end) {
                v.push(
                    &format!("{p}.{last_name}"),
                    last,
                    format!("must be before the horizon simulation.t_end_s = {t_end} (s)"),
                );
            }
            if let Some(op) = &f.operating_point
                && self.operating_point(op).is_err()
            {
                v.push(
                    &format!("{p}.operating_point"),
                    op,
                    "no such operating point",
                );
            }
        }

        // Disturbances.
        v.unique(
            "disturbances",
            self.disturbances.iter().map(|d| d.name.as_str()),
        );
        for (k, d) in self.disturbances.iter().enumerate() {
            let p = format!("disturbances[{k}]");
            if self.faults.iter().any(|f| f.name == d.name) {
                v.push(
                    &format!("{p}.name"),
                    &d.name,
                    "a fault scenario has this name",
                );
            }
            if let Some(op) = &d.operating_point
                && self.operating_point(op).is_err()
            {
                v.push(
                    &format!("{p}.operating_point"),
                    op,
                    "no such operating point",
                );
            }
            if d.events.is_empty() {
                v.push(
                    &format!("{p}.events"),
                    "[]",
                    "at least one event is required",
                );
            }
            for (j, e) in d.events.iter().enumerate() {
                self.check_event(v, &format!("{p}.events[{j}]"), e);
            }
        }

        v.positive("simulation.t_end_s", self.simulation.t_end_s);
        v.positive("simulation.out_step_s", self.simulation.out_step_s);
        let (t_end, out_step) = (self.simulation.t_end_s, self.simulation.out_step_s);
        let both_valid = [t_end, out_step].iter().all(|x| x.is_finite() && *x > 0.0);
        if let Some(points) = excess_output_points(t_end, out_step).filter(|_| both_valid) {
            v.push(
                "simulation.out_step_s",
                num(self.simulation.out_step_s),
                format!(
                    "gives {points:.3e} output points over simulation.t_end_s; at most {MAX_OUTPUT_POINTS}"
                ),
            );
        }
        v.positive(
            "stability.max_separation_deg",
            self.stability.max_separation_deg,
        );
    }
}

impl Case {
    fn check_event(&self, v: &mut Validator, p: &str, e: &Event) {
        let t = e.t_s();
        let t_end = self.simulation.t_end_s;
        if !(t.is_finite() && t >= 0.0) {
            v.push(
                &format!("{p}.t_s"),
                num(t),
                "must be non-negative and finite (s)",
            );
        } else if t_end.is_finite() && !(t < t_end) {
            v.push(
                &format!("{p}.t_s"),
                num(t),
                format!("must be before the horizon simulation.t_end_s = {t_end} (s)"),
            );
        }
        let fault_impedance = |v: &mut Validator, r: f64, x: f64| {
            v.non_negative(&format!("{p}.r_f_pu"), r);
            v.finite(&format!("{p}.x_f_pu"), x);
        };
        match e {
            Event::BusFault {
                bus,
                r_f_pu,
                x_f_pu,
                ..
            } => {
                match self.bus_index(bus) {
                    None => v.bus_ref(&format!("{p}.bus"), bus, false),
                    Some(b) => {
                        if self.buses[b].kind == BusKind::Infinite
                            && *r_f_pu == 0.0
                            && *x_f_pu == 0.0
                        {
                            v.push(
                                &format!("{p}.bus"),
                                bus,
                                "a bolted fault would ground the infinite bus",
                            );
                        }
                    }
                }
                fault_impedance(v, *r_f_pu, *x_f_pu);
            }
            Event::LineFault {
                line,
                circuit,
                lambda,
                r_f_pu,
                x_f_pu,
                ..
            } => {
                match self.line(line) {
                    None => v.push(&format!("{p}.line"), line, "no such line"),
                    Some(l) if *circuit == 0 || *circuit > l.circuits => v.push(
                        &format!("{p}.circuit"),
                        circuit,
                        format!(
                            "line `{}` has circuits 1..={} (1-based)",
                            l.name, l.circuits
                        ),
                    ),
                    Some(_) => {}
                }
                if !(0.0..=1.0).contains(lambda) {
                    v.push(
                        &format!("{p}.lambda"),
                        lambda,
                        "must be in [0, 1] (fraction of the line length from `from`)",
                    );
                }
                fault_impedance(v, *r_f_pu, *x_f_pu);
            }
            Event::ClearFault { .. } => {}
            Event::Open { branches, .. } | Event::Close { branches, .. } => {
                if branches.is_empty() {
                    v.push(&format!("{p}.branches"), "[]", "name at least one branch");
                }
                for (i, b) in branches.iter().enumerate() {
                    if self.branch_refs(b).is_empty() {
                        v.push(
                            &format!("{p}.branches[{i}]"),
                            b,
                            format!(
                                "no such line, transformer or line circuit (`LINE#k`); nearest: {}",
                                self.nearest_branch_names(b, 3).join(", ")
                            ),
                        );
                    }
                }
            }
            Event::TripMachine { machine, .. } => {
                if self.machine_index(machine).is_none() {
                    v.push(&format!("{p}.machine"), machine, "no such machine");
                }
            }
        }
    }
}

/// Most output points a simulation records (`t_end_s / out_step_s`): the integrator's
/// bound on an output grid, checked here first so the error names the field.
pub const MAX_OUTPUT_POINTS: usize = dfl_numerics::radau5::MAX_UNIFORM_POINTS;

/// The number of output points `t_end / out_step` when it exceeds [`MAX_OUTPUT_POINTS`]
/// (an overflow to infinity counts), for the case check and the `--tend`/`--out-step` flags.
pub fn excess_output_points(t_end: f64, out_step: f64) -> Option<f64> {
    let points = t_end / out_step;
    (points >= MAX_OUTPUT_POINTS as f64).then_some(points)
}

/// A number as written by a human: plain for ordinary magnitudes, exponent form for
/// very large or very small ones (`1e308`, not 309 digits).
/// A value as the user would write it: plain, or in exponent form when very large or small.
pub fn num(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// ` (unit)` for a field path, from its name's suffix (`_pu`, `_s`, `_deg`, ...);
/// empty when the name carries no unit.
fn unit_of(field: &str) -> &'static str {
    let last = field.rsplit('.').next().unwrap_or(field);
    let last = last.split('[').next().unwrap_or(last);
    if last.ends_with("_rad_s") {
        " (rad/s)"
    } else if last.ends_with("_s") {
        " (s)"
    } else if last.ends_with("_pu") || last.starts_with("e_f_") {
        " (p.u.)"
    } else if last.ends_with("_deg") {
        " (deg)"
    } else if last.ends_with("_hz") {
        " (Hz)"
    } else if last.ends_with("_mva") {
        " (MVA)"
    } else {
        ""
    }
}

#[derive(Default)]
pub(super) struct Validator {
    pub(super) issues: Vec<Issue>,
}

impl Validator {
    fn push(&mut self, field: &str, value: impl fmt::Display, message: impl Into<String>) {
        self.issues.push(Issue {
            field: field.to_string(),
            value: value.to_string(),
            message: message.into(),
            span: None,
            line: None,
        });
    }
    fn finite(&mut self, field: &str, x: f64) {
        if !x.is_finite() {
            self.push(field, num(x), format!("must be finite{}", unit_of(field)));
        }
    }
    fn positive(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x > 0.0) {
            self.push(
                field,
                num(x),
                format!("must be positive and finite{}", unit_of(field)),
            );
        }
    }
    fn non_negative(&mut self, field: &str, x: f64) {
        if !(x.is_finite() && x >= 0.0) {
            self.push(
                field,
                num(x),
                format!("must be non-negative and finite{}", unit_of(field)),
            );
        }
    }
    fn impedance(&mut self, prefix: &str, r: f64, x: f64) {
        self.non_negative(&format!("{prefix}.r_pu"), r);
        self.positive(&format!("{prefix}.x_pu"), x);
    }
    fn bus_ref(&mut self, field: &str, name: &str, exists: bool) {
        if !exists {
            self.push(field, name, "no such bus");
        }
    }
    fn unique<'a>(&mut self, field: &str, names: impl Iterator<Item = &'a str>) {
        let mut seen = BTreeSet::new();
        for (k, n) in names.enumerate() {
            if n.is_empty() {
                self.push(&format!("{field}[{k}].name"), "\"\"", "must not be empty");
            } else if !seen.insert(n) {
                self.push(&format!("{field}[{k}].name"), n, "duplicate name");
            }
        }
    }
}

/// The subtransient data of machine `m` (path `p`): required for GENROU and GENSAL,
/// `x_l < x''_d <= x'_d` (and `x''_d <= x'_q` for GENROU), time constants > 0,
/// `S(1.2) >= S(1.0) >= 0`.
fn check_subtransient(v: &mut Validator, p: &str, m: &super::Machine) {
    let sub = m.is_subtransient();
    let model = m.model.name();
    let req = |v: &mut Validator, field: &str, x: Option<f64>| -> Option<f64> {
        match x {
            None if sub => {
                v.push(
                    &format!("{p}.{field}"),
                    "missing",
                    format!("the {model} model needs it"),
                );
                None
            }
            None => None,
            Some(x) => {
                v.positive(&format!("{p}.{field}"), x);
                Some(x)
            }
        }
    };
    let xdd = req(v, "x_d_dprime_pu", m.x_d_dprime_pu);
    let xl = m.x_l_pu;
    match xl {
        None if sub => v.push(
            &format!("{p}.x_l_pu"),
            "missing",
            format!("the {model} model needs it"),
        ),
        Some(x) => v.non_negative(&format!("{p}.x_l_pu"), x),
        None => {}
    }
    req(v, "t_do_dprime_s", m.t_do_dprime_s);
    req(v, "t_qo_dprime_s", m.t_qo_dprime_s);
    if let Some(xdd) = xdd {
        if xdd > m.x_d_prime_pu {
            v.push(
                &format!("{p}.x_d_dprime_pu"),
                xdd,
                format!("must be <= x_d_prime_pu = {}", m.x_d_prime_pu),
            );
        }
        if m.model == super::ModelKind::Genrou && xdd > m.x_q_prime() {
            v.push(
                &format!("{p}.x_d_dprime_pu"),
                xdd,
                format!("must be <= x'_q = {} (x''_q = x''_d)", m.x_q_prime()),
            );
        }
        if let Some(xl) = xl
            && xl >= xdd
        {
            v.push(
                &format!("{p}.x_l_pu"),
                xl,
                format!("must be < x_d_dprime_pu = {xdd}"),
            );
        }
    }
    let (s10, s12) = (m.s_1_0.unwrap_or(0.0), m.s_1_2.unwrap_or(0.0));
    if let Some(s) = m.s_1_0 {
        v.non_negative(&format!("{p}.s_1_0"), s);
    }
    if let Some(s) = m.s_1_2 {
        v.non_negative(&format!("{p}.s_1_2"), s);
    }
    if s12 < s10 {
        v.push(
            &format!("{p}.s_1_2"),
            s12,
            format!("must be >= s_1_0 = {s10} (S(1.2) >= S(1.0))"),
        );
    }
}

/// The control components of machine `m` (path `p`): a library model of the entry's role,
/// every parameter known, given or defaulted, and allowed by its check; a stabilizer
/// only with an exciter.
fn check_components(v: &mut Validator, p: &str, m: &super::Machine) {
    use dfl_model_api::Role;
    for (role, entry) in [
        (Role::Exciter, &m.exciter),
        (Role::Governor, &m.governor),
        (Role::Stabilizer, &m.stabilizer),
    ] {
        let Some(e) = entry else { continue };
        let q = format!("{p}.{}", role.name());
        let who = format!("machine {} {}", m.name, role.name());
        let Some(model) = crate::control::model(&e.model) else {
            let known: Vec<&str> = dfl_generated::COMPONENTS
                .iter()
                .filter(|c| c.role == role)
                .map(|c| c.name)
                .collect();
            v.push(
                &format!("{q}.model"),
                format!("\"{}\"", e.model),
                format!(
                    "{who}: unknown model (known {}s: {})",
                    role.name(),
                    known.join(", ")
                ),
            );
            continue;
        };
        if model.role != role {
            v.push(
                &format!("{q}.model"),
                format!("\"{}\"", e.model),
                format!(
                    "{who}: {} is a {} model, not {} {}",
                    model.name,
                    model.role.name(),
                    if role == Role::Exciter { "an" } else { "a" },
                    role.name()
                ),
            );
            continue;
        }
        for (name, value) in &e.params {
            match model.params.iter().find(|c| c.name == name.as_str()) {
                None => {
                    let known: Vec<&str> = model.params.iter().map(|c| c.name).collect();
                    v.push(
                        &format!("{q}.{name}"),
                        num(*value),
                        format!(
                            "{who}: {} has no parameter {name} (its parameters: {})",
                            model.name,
                            known.join(", ")
                        ),
                    );
                }
                Some(c) if !c.check.allows(*value) => v.push(
                    &format!("{q}.{name}"),
                    num(*value),
                    format!("{who} {}: {}", model.name, c.check.requirement()),
                ),
                Some(_) => {}
            }
        }
        for c in model.params {
            if c.default.is_none() && e.get(c.name).is_none() {
                v.push(
                    &format!("{q}.{}", c.name),
                    "missing",
                    format!("{who} {}: required ({})", model.name, c.doc),
                );
            }
        }
    }
    if m.stabilizer.is_some() && m.exciter.is_none() {
        v.push(
            &format!("{p}.stabilizer"),
            m.stabilizer.as_ref().map_or(String::new(), |s| format!("\"{}\"", s.model)),
            format!(
                "machine {}: a stabilizer needs an exciter (its signal enters the exciter): give [machines.exciter]",
                m.name
            ),
        );
    }
}
