//! Case validation: every name resolves, names are unique, values are finite and of
//! the right sign, and the pieces fit together. Each problem is an [`Issue`] naming the
//! field path and its value.
//!
//! One function per case section: [`network`] (buses, branches, loads), [`machines`],
//! [`operation`] (slack and operating points), [`controller`], [`scenarios`] (faults,
//! disturbances, simulation and stability settings).

mod controller;
mod machines;
mod network;
mod operation;
mod scenarios;

use super::*;
use std::collections::BTreeSet;
use std::fmt;

impl Case {
    pub(super) fn check(&self, v: &mut Validator) {
        self.check_base(v);
        self.check_buses(v);
        self.check_branches(v);
        self.check_loads(v);
        self.check_machines(v);
        self.check_slack(v);
        self.check_operating_points(v);
        self.check_controller(v);
        self.check_faults(v);
        self.check_disturbances(v);
        self.check_settings(v);
    }

    /// System base and frequency.
    fn check_base(&self, v: &mut Validator) {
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
    /// A branch's series impedance: finite, `x` of either sign (a negative `x` is a
    /// series capacitor), `r` of either sign (the star-equivalent windings of a
    /// three-winding transformer can have a negative one, as real network files carry
    /// them), and not both zero (a zero impedance joins two buses into one: merge them).
    fn impedance(&mut self, prefix: &str, r: f64, x: f64) {
        self.finite(&format!("{prefix}.r_pu"), r);
        self.finite(&format!("{prefix}.x_pu"), x);
        if r == 0.0 && x == 0.0 {
            self.push(
                &format!("{prefix}.x_pu"),
                0,
                "a zero series impedance (r_pu = x_pu = 0) is no branch: merge its two buses",
            );
        }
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
