//! The two-axis steady-state initialization of WSCC 9 with Anderson & Fouad's machines
//! against an independent computation: on Anderson & Fouad's own network (the shipped
//! network has three other line reactances, `runtime/cases/README.md`), the load flow and
//! each machine's δ, E'_q, E'_d, E_fd, I_d, I_q.
//!
//! Reference numbers: the Power System Toolbox initialization of its two-axis machine
//! (`mac_tra.m`, flag 0, as in sandialabs/snl-pstess `pstess/mac_tra.m`: δ from
//! `V + j x_q I`, E'_q from `V + j x'_d I` in the rotor frame, E_fd = E'_q + (x_d - x'_d) I_d)
//! run by hand (Python with numpy, not part of the project) after a Newton load flow of
//! A&F's network, printed to 4 decimals. PST's `mac_tra` sets x'_q = x'_d, so its E'_d is
//! not the two-axis one; E'_d is compared with the two-axis steady state (x_q - x'_q) I_q of
//! that run. The printed table of Sauer & Pai's Example 7.1 was not available to check.

use dfl_runtime::case::Case;
use dfl_runtime::init::initialize;
use std::path::PathBuf;

/// Anderson & Fouad's reactances of the three lines where the shipped (ANDES) network
/// differs: 4-5 0.085, 6-9 0.170, 7-8 0.072 p.u. (as in PST's `data3m9b.m`, whose bus
/// numbers differ: its 9-4, 5-6, 7-8; and in Bevrani et al., Power System Monitoring
/// and Control, 2014, Table B.1).
const AF_REACTANCES: [(&str, f64); 3] = [("5-4", 0.085), ("9-6", 0.170), ("7-8", 0.072)];

/// Bus voltage magnitudes 1..9 of A&F's load flow (the hand run), p.u.
const V_PU: [f64; 9] = [
    1.04, 1.025, 1.025, 1.0258, 0.9956, 1.0127, 1.0258, 1.0159, 1.0324,
];
/// Bus angles 1..9, deg.
const ANGLE_DEG: [f64; 9] = [
    0.0, 9.28, 4.6648, -2.2168, -3.9888, -3.6874, 3.7197, 0.7275, 1.9667,
];

/// Per machine: δ (deg, network frame), E'_q, E'_d, E_fd, I_d, I_q.
const MACHINES: [[f64; 6]; 3] = [
    [3.5857, 1.0564, 0.0000, 1.0821, 0.3026, 0.6712],
    [61.0984, 0.7882, 0.6222, 1.7893, 1.2901, 0.9320],
    [54.1366, 0.7679, 0.6242, 1.4030, 0.5615, 0.6194],
];

/// Half a unit in the 4th decimal, plus rounding of the reference's inputs.
const TOL: f64 = 1.0e-4;

fn af_case() -> Case {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9_lq.toml");
    let mut case = Case::load(p).unwrap();
    for (name, x) in AF_REACTANCES {
        let line = case
            .lines
            .iter_mut()
            .find(|l| l.name == name)
            .unwrap_or_else(|| panic!("line {name}"));
        line.x_pu = x;
    }
    case.validate().unwrap();
    case
}

#[test]
fn two_axis_initialization_matches_an_independent_one_on_anderson_fouads_network() {
    let case = af_case();
    let eq = initialize(&case, "base").unwrap();
    let buses = eq.load_flow.bus_voltages();
    for (k, (v, a)) in V_PU.iter().zip(ANGLE_DEG).enumerate() {
        let name = format!("{}", k + 1);
        let b = buses.iter().find(|b| b.name == name).unwrap();
        assert!((b.v_pu - v).abs() < TOL, "bus {name}: V {} vs {v}", b.v_pu);
        assert!(
            (b.angle_deg - a).abs() < TOL,
            "bus {name}: angle {} vs {a}",
            b.angle_deg
        );
    }
    for (m, r) in eq.machines.iter().zip(MACHINES) {
        let got = [
            m.delta.to_degrees(),
            m.e_q_prime,
            m.e_d_prime,
            m.e_f,
            m.i_d,
            m.i_q,
        ];
        for (k, name) in ["delta_deg", "e_q_prime", "e_d_prime", "e_fd", "i_d", "i_q"]
            .iter()
            .enumerate()
        {
            assert!(
                (got[k] - r[k]).abs() < TOL,
                "{} {name}: {} vs {}",
                m.name,
                got[k],
                r[k]
            );
        }
    }
}

/// The same initialization on the shipped (ANDES) network differs from these numbers by
/// more than the tolerance: the check sees the three reactances.
#[test]
fn the_shipped_network_gives_other_numbers() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9_lq.toml");
    let eq = initialize(&Case::load(p).unwrap(), "base").unwrap();
    let d2 = eq.machines[1].delta.to_degrees();
    assert!((d2 - MACHINES[1][0]).abs() > 10.0 * TOL, "{d2}");
}
