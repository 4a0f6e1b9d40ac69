//! The controller: limits, gains or LQ weights per machine.

use super::*;

impl Case {
    /// Controller limits, gains and LQ weights.
    pub(super) fn check_controller(&self, v: &mut Validator) {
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
    }
}
