//! Radau IIA's trajectories, bit for bit: every output sample of representative runs
//! against stored values (`tests/fixtures/radau5_trajectories.hex`, the `f64` bits of each
//! sample in hexadecimal). The runs: the seed's study without a law, with the proposed
//! law (limiter events and restarts) and with the existing law on the two-axis plant;
//! WSCC 9 with a bus fault in the reduced form and in the unreduced form (sparse
//! Jacobian, sparse LU).
//!
//! A change of any bit of any sample fails the test. The file is written by the test
//! itself: `DFL_BLESS=1 cargo test -p dfl-runtime --test radau5_bit_identity` rewrites
//! it from the current code (only when a change of the trajectories is intended).

use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::disturbance::BusFault;
use dfl_runtime::integrator::Method;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::plant::Law;
use dfl_runtime::scenario::{SimSpec, prepare, simulate_prepared};
use std::fmt::Write as _;
use std::path::PathBuf;

fn reference_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/radau5_trajectories.hex")
}

/// The study fault (op II, near H1, lambda 0.005) cleared at 0.64 s, over 3 s.
fn study(law: Law, plant: ModelKind) -> (Case, SimSpec) {
    let case = Case::default_study();
    let mut fault = case.fault("near-h1-0.66").unwrap().clone();
    fault.t1_s = 0.64;
    let mut sp = SimSpec::new(&case, "II", fault, law, plant);
    sp.method = Method::Radau5;
    sp.t_end = 3.0;
    sp.out_step = 0.02;
    (case, sp)
}

/// WSCC 9 (classical machines): a bolted fault at bus 7 cleared with line 7-5 opened.
fn wscc9_bus_fault(network: NetworkForm) -> (Case, SimSpec) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/wscc9/wscc9.toml");
    let case = Case::load(path).unwrap();
    let op = case.operating_points[0].name.clone();
    let fault = BusFault {
        bus: "7".into(),
        r_f: 0.0,
        x_f: 0.0,
        open: vec!["7-5".into()],
        t0_s: 0.1,
        t1_s: 0.25,
        t2_s: None,
    };
    let mut sp = SimSpec::new(&case, &op, fault, Law::None, None);
    sp.method = Method::Radau5;
    sp.t_end = 2.0;
    sp.out_step = 0.02;
    sp.network = network;
    (case, sp)
}

/// Every run: its name and its output table, each sample as the hex of its bits.
fn runs() -> String {
    let cases = [
        ("study-none-one-axis", study(Law::None, ModelKind::OneAxis)),
        (
            "study-proposed-one-axis",
            study(Law::Proposed, ModelKind::OneAxis),
        ),
        (
            "study-existing-two-axis",
            study(Law::Existing, ModelKind::TwoAxis),
        ),
        (
            "wscc9-bus-fault-reduced",
            wscc9_bus_fault(NetworkForm::Reduced),
        ),
        (
            "wscc9-bus-fault-unreduced",
            wscc9_bus_fault(NetworkForm::Unreduced),
        ),
    ];
    let mut text = String::new();
    for (name, (case, sp)) in cases {
        assert_eq!(sp.method, Method::Radau5);
        let prep = prepare(&case, &sp).unwrap();
        assert_eq!(
            prep.unreduced.is_some(),
            sp.network == NetworkForm::Unreduced,
            "{name}: network form"
        );
        let r = simulate_prepared(&prep, &sp).unwrap();
        assert!(r.rows.len() > 50, "{name}: {} rows", r.rows.len());
        eprintln!(
            "{name}: {} rows, {} steps, {} rejected, {} limiter switches",
            r.rows.len(),
            r.stats.accepted,
            r.stats.rejected,
            r.limiter_switches
        );
        if name == "study-proposed-one-axis" {
            assert!(r.limiter_switches > 0, "the proposed law switches limiters");
        }
        writeln!(
            text,
            "# {name} {} rows {} columns",
            r.rows.len(),
            r.header.len()
        )
        .unwrap();
        for row in &r.rows {
            let hex: Vec<String> = row
                .iter()
                .map(|v| format!("{:016x}", v.to_bits()))
                .collect();
            writeln!(text, "{}", hex.join(" ")).unwrap();
        }
    }
    text
}

#[test]
fn radau5_trajectories_are_bit_identical_to_the_stored_ones() {
    let got = runs();
    let path = reference_path();
    if std::env::var_os("DFL_BLESS").is_some() {
        std::fs::write(&path, &got).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (DFL_BLESS=1 writes it)", path.display()));
    let (mut run, mut row) = (String::new(), 0usize);
    let mut got_lines = got.lines();
    for (line_no, w) in want.lines().enumerate() {
        let g = got_lines
            .next()
            .unwrap_or_else(|| panic!("line {}: the run ends early", line_no + 1));
        if let Some(header) = w.strip_prefix("# ") {
            run = header.to_string();
            row = 0;
            assert_eq!(g, w, "line {}: a different run or table size", line_no + 1);
            continue;
        }
        if g != w {
            let bits = |s: &str| -> Vec<f64> {
                s.split(' ')
                    .map(|h| f64::from_bits(u64::from_str_radix(h, 16).unwrap()))
                    .collect()
            };
            let (gv, wv) = (bits(g), bits(w));
            let col = gv
                .iter()
                .zip(&wv)
                .position(|(a, b)| a.to_bits() != b.to_bits());
            panic!(
                "{run}: row {row} (t = {}) differs first in column {col:?}: got {:?}, stored {:?}",
                wv[0],
                col.map(|c| gv[c]),
                col.map(|c| wv[c])
            );
        }
        row += 1;
    }
    assert!(
        got_lines.next().is_none(),
        "the runs have more rows than stored"
    );
}
