//! Fault scenarios, disturbances and their events, simulation and stability settings.

use super::*;

impl Case {
    /// Fault scenarios.
    pub(super) fn check_faults(&self, v: &mut Validator) {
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
    }

    /// Disturbances and their events.
    pub(super) fn check_disturbances(&self, v: &mut Validator) {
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
    }

    /// Simulation and stability settings.
    pub(super) fn check_settings(&self, v: &mut Validator) {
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
