//! Buses, branches and loads.

use super::*;

impl Case {
    /// Bus names, the infinite bus, base voltages and shunts.
    pub(super) fn check_buses(&self, v: &mut Validator) {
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
    }

    /// Lines and transformers: their buses, impedances, taps and names.
    pub(super) fn check_branches(&self, v: &mut Validator) {
        let buses: std::collections::HashSet<&str> =
            self.buses.iter().map(|b| b.name.as_str()).collect();
        let bus_exists = |name: &str| buses.contains(name);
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
        let line_index: std::collections::HashMap<&str, usize> = self
            .lines
            .iter()
            .enumerate()
            .rev()
            .map(|(j, l)| (l.name.as_str(), j))
            .collect();
        for (k, t) in self.transformers.iter().enumerate() {
            if let Some(j) = line_index.get(t.name.as_str()) {
                v.push(
                    &format!("transformers[{k}].name"),
                    &t.name,
                    format!("a line has this name (lines[{j}]): branch names must be unique"),
                );
            }
        }
    }

    /// Loads: their buses and powers.
    pub(super) fn check_loads(&self, v: &mut Validator) {
        let buses: std::collections::HashSet<&str> =
            self.buses.iter().map(|b| b.name.as_str()).collect();
        let bus_exists = |name: &str| buses.contains(name);
        for (k, l) in self.loads.iter().enumerate() {
            let p = format!("loads[{k}]");
            v.bus_ref(&format!("{p}.bus"), &l.bus, bus_exists(&l.bus));
            v.finite(&format!("{p}.p_pu"), l.p_pu);
            v.finite(&format!("{p}.q_pu"), l.q_pu);
        }
    }
}
