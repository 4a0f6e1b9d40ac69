//! Stated default dynamics (`dfl case import --default-dynamics classical|one-axis`) for
//! machines whose files carry no dynamic data: typical values by the unit's kind, on the
//! machine's own MVA base (its rating, MATPOWER `mBase`), written per machine and named
//! as assumptions in the case's header.
//!
//! The values are mid-range picks from the typical ranges of Kundur, *Power System
//! Stability and Control* (McGraw-Hill 1994): Table 3.2 (inertia constant `H` on the
//! machine rating: thermal units 2.5-6.0 s at 3600 r/min and 4.0-10.0 s at 1800 r/min,
//! hydro units 2.0-4.0 s) and Table 4.2 (typical machine parameters: hydro `x_d`
//! 0.6-1.5, `x'_d` 0.2-0.5, `T'_do` 1.5-9.0 s; thermal `x_d` 1.0-2.3, `x'_d`
//! 0.15-0.4, `T'_do` 3.0-10.0 s). The unit's kind comes from the file's fuel (MATPOWER
//! `mpc.genfuel`): `hydro` is hydro; `nuclear` a four-pole (1800 r/min) thermal unit;
//! `coal`, `ng`, `oil`, ... a two-pole thermal unit; a unit without a fuel, and wind
//! and solar units (inverter-coupled, with no synchronous inertia of their own), take the
//! two-pole thermal values as the stated default. `D = 0` throughout (no damping
//! assumed).

use crate::case::{Machine, ModelKind};

/// The model of the default dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefaultDynamics {
    /// The classical model (`x_d = x_q = x'_q = x'_d`, as a GENCLS import).
    Classical,
    /// The one-axis model (`x_d`, `x'_d`, `T'_do`; `x_q = x_d`).
    OneAxis,
}

/// Typical data of one kind of unit, p.u. on the machine's MVA base, times in s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Typical {
    /// What the values are for, as written in the header.
    pub kind: &'static str,
    pub h_s: f64,
    pub x_d_pu: f64,
    pub x_d_prime_pu: f64,
    pub t_do_prime_s: f64,
}

/// Two-pole (3600 r/min) thermal unit: gas, coal, oil; the stated default.
pub const THERMAL: Typical = Typical {
    kind: "two-pole thermal unit (Kundur Tables 3.2, 4.2)",
    h_s: 4.0,
    x_d_pu: 1.8,
    x_d_prime_pu: 0.3,
    t_do_prime_s: 6.0,
};

/// Four-pole (1800 r/min) thermal unit: nuclear.
pub const NUCLEAR: Typical = Typical {
    kind: "four-pole thermal unit (Kundur Tables 3.2, 4.2)",
    h_s: 6.0,
    x_d_pu: 1.8,
    x_d_prime_pu: 0.3,
    t_do_prime_s: 6.0,
};

/// Hydro unit.
pub const HYDRO: Typical = Typical {
    kind: "hydro unit (Kundur Tables 3.2, 4.2)",
    h_s: 3.0,
    x_d_pu: 1.0,
    x_d_prime_pu: 0.3,
    t_do_prime_s: 5.0,
};

/// The typical data for a unit of fuel `fuel`, and whether they are the stated default
/// (no fuel, or one without a synchronous machine of its own) rather than the fuel's.
pub fn typical_for(fuel: Option<&str>) -> (Typical, bool) {
    match fuel.map(|f| f.trim().to_ascii_lowercase()).as_deref() {
        Some("hydro") => (HYDRO, false),
        Some("nuclear") => (NUCLEAR, false),
        Some("coal" | "ng" | "oil" | "dfo" | "gas" | "lignite" | "biomass" | "geothermal") => {
            (THERMAL, false)
        }
        _ => (THERMAL, true),
    }
}

/// `t_do_prime_s` of a classical default machine: a placeholder, as for GENCLS.
pub const CLASSICAL_T_DO_S: f64 = super::CLASSICAL_T_DO_S;

/// Gives machine `m` (without dynamic data) the typical data `t` of `model`.
pub fn apply(m: &mut Machine, model: DefaultDynamics, t: &Typical) {
    m.h_s = t.h_s;
    m.d_pu = 0.0;
    m.x_d_prime_pu = t.x_d_prime_pu;
    match model {
        DefaultDynamics::Classical => {
            m.model = ModelKind::Classical;
            m.x_d_pu = t.x_d_prime_pu;
            m.x_q_pu = Some(t.x_d_prime_pu);
            m.x_q_prime_pu = Some(t.x_d_prime_pu);
            m.t_do_prime_s = CLASSICAL_T_DO_S;
        }
        DefaultDynamics::OneAxis => {
            m.model = ModelKind::OneAxis;
            m.x_d_pu = t.x_d_pu;
            m.x_q_pu = Some(t.x_d_pu);
            m.x_q_prime_pu = None;
            m.t_do_prime_s = t.t_do_prime_s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fuels_map_to_their_kind_and_the_rest_to_the_stated_default() {
        assert_eq!(typical_for(Some("hydro")), (HYDRO, false));
        assert_eq!(typical_for(Some(" Nuclear ")), (NUCLEAR, false));
        assert_eq!(typical_for(Some("ng")), (THERMAL, false));
        assert_eq!(typical_for(Some("wind")), (THERMAL, true));
        assert_eq!(typical_for(None), (THERMAL, true));
        // Inside Kundur's ranges (Table 3.2: H; Table 4.2: x_d, x'_d, T'do).
        for (t, h, xd, xdp, tdo) in [
            (THERMAL, (2.5, 6.0), (1.0, 2.3), (0.15, 0.4), (3.0, 10.0)),
            (NUCLEAR, (4.0, 10.0), (1.0, 2.3), (0.15, 0.4), (3.0, 10.0)),
            (HYDRO, (2.0, 4.0), (0.6, 1.5), (0.2, 0.5), (1.5, 9.0)),
        ] {
            for (x, (lo, hi)) in [
                (t.h_s, h),
                (t.x_d_pu, xd),
                (t.x_d_prime_pu, xdp),
                (t.t_do_prime_s, tdo),
            ] {
                assert!((lo..=hi).contains(&x), "{}: {x} not in {lo}..{hi}", t.kind);
            }
        }
    }
}
