//! `dfl lq --check-table` (runtime::lq_check) against the numbers modelgen computed for
//! the derivation report (generated/ir/report.json), and the figures docs/physics.md quotes.

use dfl_runtime::case::Case;
use dfl_runtime::{init, lq_check};
use serde_json::Value;

fn report() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../generated/ir/report.json");
    serde_json::from_str(&std::fs::read_to_string(p).expect("read report.json")).unwrap()
}

fn section<'a>(rep: &'a Value, id: &str) -> &'a Value {
    rep["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == id)
        .unwrap_or_else(|| panic!("report.json has no section {id}"))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn gain_table_check_matches_the_lq_report() {
    let case = Case::default_study();
    let rep = report();
    let rows = section(&rep, "lq")["checks"]["gain_table"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(rows.len(), case.machines.len());
    for (k, row) in rows.iter().enumerate() {
        let c = lq_check::check_table(&case, k).unwrap();
        assert_eq!(row["machine"], c.machine.as_str());
        let f = |key: &str| row[key].as_f64().unwrap();
        assert!(close(c.implied_q11_over_r, f("implied_q11_over_r"), 1e-12));
        assert!(
            close(c.return_difference_min, f("return_difference_min"), 1e-7),
            "{c:?}"
        );
        assert!(close(
            c.return_difference_freq_rad_s,
            f("return_difference_freq_rad_s"),
            1e-3
        ));
        for (key, ours) in [
            ("eigenvalues_omega_rad_s", &c.eigenvalues_omega_rad_s),
            ("eigenvalues_omega_pu", &c.eigenvalues_omega_pu),
        ] {
            let theirs = row[key].as_array().unwrap();
            for (o, t) in ours.iter().zip(theirs) {
                assert!(close(o[0], t[0].as_f64().unwrap(), 1e-8), "{key}");
                assert!(close(o[1], t[1].as_f64().unwrap(), 1e-8), "{key}");
            }
        }
        let lq = &row["lq_q_500_10_1_r_1"];
        for i in 0..3 {
            assert!(close(c.lq_k[i], lq["k"][i].as_f64().unwrap(), 1e-7));
        }
    }
}

#[test]
fn gain_table_check_gives_the_issue_figures() {
    let case = Case::default_study();
    let g1 = lq_check::check_table(&case, 0).unwrap();
    let g2 = lq_check::check_table(&case, 1).unwrap();
    // generator 1 fails the Kalman test near 7.6 rad/s; generator 2 needs Q11/R = 329.54
    assert!((g1.return_difference_min - 0.88).abs() < 0.01, "{g1:?}");
    assert!((g1.return_difference_freq_rad_s - 7.6).abs() < 0.1);
    assert!((g2.implied_q11_over_r - 329.54).abs() < 0.01);
    assert!(g2.return_difference_min >= 1.0 - 1e-6);
    for c in [&g1, &g2] {
        assert!(c.eigenvalues_omega_rad_s.iter().all(|e| e[0] < 0.0));
        assert!(c.eigenvalues_omega_pu.iter().any(|e| e[0] > 0.0));
        assert!((c.lq_k[0].abs() - 500f64.sqrt()).abs() < 1e-9);
        assert!(c.lq_return_difference_min >= 1.0 - 1e-6);
    }
}

#[test]
fn operating_point_residual_matches_the_proposed_law_report() {
    // r = P_e - E_q I_q of the one-axis plant at the study's operating points: the
    // runtime's load flow and initialization against modelgen's (law_proposed.md)
    let case = Case::default_study();
    let rep = report();
    let rows = section(&rep, "law_proposed")["checks"]["r_at_operating_points"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(rows.len(), 4);
    for row in rows {
        let op = row["op"].as_str().unwrap();
        let eq = init::initialize(&case, op).unwrap();
        let m = eq
            .machines
            .iter()
            .find(|m| m.name == row["machine"].as_str().unwrap())
            .unwrap();
        let r = m.p_e - m.e_q * m.i_q;
        assert!((m.e_q - m.e_f).abs() < 1e-9);
        assert!(
            (r - row["r_one_axis_pu"].as_f64().unwrap()).abs() < 1e-8,
            "{op} {}",
            m.name
        );
        assert!((m.i_d - row["i_d_pu"].as_f64().unwrap()).abs() < 1e-8);
        assert!((m.i_q - row["i_q_pu"].as_f64().unwrap()).abs() < 1e-8);
    }
}

#[test]
fn cli_check_table_prints_the_analysis() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["lq", "--machine", "1", "--check-table", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = lq_check::check_table(&Case::default_study(), 0).unwrap();
    assert_eq!(v["machine"], "G1");
    assert_eq!(
        v["return_difference_min"].as_f64().unwrap(),
        c.return_difference_min
    );
    for key in [
        "k",
        "implied_q11_over_r",
        "return_difference_freq_rad_s",
        "eigenvalues_omega_rad_s",
        "eigenvalues_omega_pu",
        "lq_k",
        "lq_eigenvalues",
        "lq_return_difference_min",
    ] {
        assert!(!v[key].is_null(), "{key}");
    }
    let txt = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["lq", "--machine", "2", "--check-table"])
        .output()
        .unwrap();
    let s = String::from_utf8(txt.stdout).unwrap();
    assert!(s.contains("implied Q11/R = k_delta^2 = 329.54"), "{s}");
    // --check-table analyses the table: it conflicts with --q
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(["lq", "--machine", "1", "--check-table", "--q", "1,1,1"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
