//! The pre-fault part of a preparation shared across faults (`prepare_pre_fault`, then
//! `prepare_on` per fault, as screens do) gives the runs of preparing each fault from
//! scratch, to the bit, on the reduced and the unreduced form, with and without a law;
//! a shared part is refused for another operating point or law.

use dfl_runtime::case::Case;
use dfl_runtime::cct::{critical_clearing_time, critical_clearing_time_on};
use dfl_runtime::disturbance::BusFault;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::scenario::{SimSpec, prepare, prepare_on, prepare_pre_fault, simulate_prepared};
use std::path::PathBuf;

fn case(name: &str) -> Case {
    Case::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(name)).unwrap()
}

fn bus_fault(case: &Case, bus: &str, open: &str, law: Law, network: NetworkForm) -> SimSpec {
    let op = case.operating_points[0].name.clone();
    let fault = BusFault {
        bus: bus.into(),
        r_f: 0.0,
        x_f: 0.0,
        open: vec![open.into()],
        t0_s: 0.1,
        t1_s: 0.2,
        t2_s: None,
    };
    let mut s = SimSpec::new(case, &op, fault, law, None);
    s.t_end = 2.0;
    s.network = network;
    s
}

#[test]
fn a_shared_pre_fault_part_gives_the_same_runs() {
    let wscc9 = case("cases/wscc9/wscc9.toml");
    let wscc9_lq = case("cases/wscc9/wscc9_lq.toml");
    for (c, law, network) in [
        (&wscc9, Law::None, NetworkForm::Reduced),
        (&wscc9, Law::None, NetworkForm::Unreduced),
        (&wscc9_lq, Law::Proposed, NetworkForm::Reduced),
    ] {
        let first = bus_fault(c, "7", "7-5", law, network);
        let shared = prepare_pre_fault(c, &first).unwrap();
        for (bus, open) in [("7", "7-5"), ("8", "8-9"), ("9", "9-6")] {
            let spec = bus_fault(c, bus, open, law, network);
            let a = simulate_prepared(&prepare(c, &spec).unwrap(), &spec).unwrap();
            let b = simulate_prepared(&prepare_on(&shared, &spec).unwrap(), &spec).unwrap();
            assert_eq!(
                a.rows, b.rows,
                "{} {bus} {open} {law:?} {network:?}",
                c.name
            );
            assert_eq!(a.delta_post_deg, b.delta_post_deg);
            let ca = critical_clearing_time(c, &spec, 1e-3, 0.5).unwrap();
            let cb = critical_clearing_time_on(c, Some(&shared), &spec, 1e-3, 0.5).unwrap();
            assert_eq!((ca.lower_s, ca.upper_s), (cb.lower_s, cb.upper_s));
        }
    }
    // Another law (or operating point) is refused, naming both.
    let none = bus_fault(&wscc9_lq, "7", "7-5", Law::None, NetworkForm::Reduced);
    let shared = prepare_pre_fault(&wscc9_lq, &none).unwrap();
    let proposed = bus_fault(&wscc9_lq, "7", "7-5", Law::Proposed, NetworkForm::Reduced);
    let e = prepare_on(&shared, &proposed).err().unwrap().to_string();
    assert!(
        e.contains("law none used for operating point") && e.contains("law proposed"),
        "{e}"
    );
}
