//! Machines: their buses, dynamic data, subtransient data and control components.

use super::*;

impl Case {
    /// Machines.
    pub(super) fn check_machines(&self, v: &mut Validator) {
        if self.machines.is_empty() {
            v.push("machines", "[]", "at least one machine is required");
        }
        v.unique("machines", self.machines.iter().map(|m| m.name.as_str()));
        let mut machine_buses = BTreeSet::new();
        let bus_index: std::collections::HashMap<&str, usize> = self
            .buses
            .iter()
            .enumerate()
            .map(|(k, b)| (b.name.as_str(), k))
            .collect();
        for (k, m) in self.machines.iter().enumerate() {
            let p = format!("machines[{k}]");
            match bus_index.get(m.bus.as_str()).copied() {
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
            if let Some(q) = m.q_max_mvar {
                v.finite(&format!("{p}.q_max_mvar"), q);
            }
            if let Some(q) = m.q_min_mvar {
                v.finite(&format!("{p}.q_min_mvar"), q);
            }
            if let (Some(lo), Some(hi)) = (m.q_min_mvar, m.q_max_mvar)
                && lo > hi
            {
                v.push(
                    &format!("{p}.q_max_mvar"),
                    num(hi),
                    format!("must be >= q_min_mvar = {} (MVAr)", num(lo)),
                );
            }
            if !m.has_dynamics() {
                // A load-flow source: no dynamics, so no components either.
                for (role, e) in [
                    ("exciter", &m.exciter),
                    ("governor", &m.governor),
                    ("stabilizer", &m.stabilizer),
                ] {
                    if let Some(e) = e {
                        v.push(
                            &format!("{p}.{role}"),
                            &e.model,
                            "a machine without dynamic data (x_d_pu, h_s, ...) cannot have one",
                        );
                    }
                }
                continue;
            }
            for (field, x) in m.dynamic_data() {
                if super::is_not_given_value(x) {
                    v.push(
                        &format!("{p}.{field}"),
                        "missing",
                        format!(
                            "give all of {} or none (a load-flow-only machine)",
                            super::Machine::DYNAMIC_FIELDS.join(", ")
                        ),
                    );
                }
            }
            check_dynamics(v, &p, m);
        }
    }
}

/// The dynamic data of machine `m` (path `p`), a machine with dynamics; a datum not
/// given is reported by the caller.
fn check_dynamics(v: &mut Validator, p: &str, m: &super::Machine) {
    for (field, x) in m.dynamic_data() {
        match field {
            _ if super::is_not_given_value(x) => {}
            "d_pu" => v.non_negative(&format!("{p}.{field}"), x),
            _ => v.positive(&format!("{p}.{field}"), x),
        }
    }
    v.non_negative(&format!("{p}.r_a_pu"), m.r_a_pu);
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
    check_subtransient(v, p, m);
    check_components(v, p, m);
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
