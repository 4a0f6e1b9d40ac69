//! The slack (infinite bus or slack machine) and the operating points.

use super::*;

impl Case {
    /// Infinite bus or slack machine.
    pub(super) fn check_slack(&self, v: &mut Validator) {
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
    }

    /// Operating points: one set point per machine, one voltage per bus.
    pub(super) fn check_operating_points(&self, v: &mut Validator) {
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
        // Machine buses by name (lookups in maps: a real network has thousands).
        let bus_of: std::collections::HashMap<&str, &str> = self
            .machines
            .iter()
            .map(|m| (m.name.as_str(), m.bus.as_str()))
            .collect();
        for (k, op) in self.operating_points.iter().enumerate() {
            let p = format!("operating_points[{k}]");
            let mut given = std::collections::HashSet::new();
            for (j, s) in op.machines.iter().enumerate() {
                let q = format!("{p}.machines[{j}]");
                if !bus_of.contains_key(s.machine.as_str()) {
                    v.push(&format!("{q}.machine"), &s.machine, "no such machine");
                }
                if !given.insert(s.machine.as_str()) {
                    v.push(&format!("{q}.machine"), &s.machine, "given twice");
                }
                v.finite(&format!("{q}.p_m_pu"), s.p_m_pu);
                v.positive(&format!("{q}.v_t_pu"), s.v_t_pu);
                if let Some(d) = s.delta_deg {
                    v.finite(&format!("{q}.delta_deg"), d);
                }
            }
            // Machines sharing a bus hold one voltage.
            // The earlier set points on each bus.
            let mut on_bus: std::collections::HashMap<&str, Vec<&crate::case::MachineSetpoint>> =
                std::collections::HashMap::new();
            for (j, s) in op.machines.iter().enumerate() {
                let Some(&bus) = bus_of.get(s.machine.as_str()) else {
                    continue;
                };
                let earlier = on_bus.entry(bus).or_default();
                let clash = earlier.iter().find(|o| o.v_t_pu != s.v_t_pu).copied();
                earlier.push(s);
                if let Some(o) = clash {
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
                if !given.contains(m.name.as_str()) {
                    v.push(
                        &format!("{p}.machines"),
                        &op.name,
                        format!("no set point for machine `{}`", m.name),
                    );
                }
            }
        }
    }
}
