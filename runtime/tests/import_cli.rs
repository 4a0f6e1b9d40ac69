//! `dfl case import` and `--case FILE.raw --dyr F` on the command line: output, warnings,
//! exit codes and messages naming file, line and field.

use std::path::{Path, PathBuf};
use std::process::Command;

fn dfl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfl"))
}

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfl-import-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn import_writes_a_case_that_loads_and_warns_on_stderr() {
    let out = tmp("kundur.toml");
    let o = dfl()
        .args(["case", "import"])
        .arg(cases().join("kundur/kundur.raw"))
        .arg("--dyr")
        .arg(cases().join("kundur/kundur_full.dyr"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: ") && err.contains("'TOGGLE'"),
        "{err}"
    );
    // EXDC2 and TGOV1 are library components: imported, not warned about.
    assert!(!err.contains("EXDC2") && !err.contains("TGOV1"), "{err}");
    // GENROU is kept as such: no reduction, so no warning about dropped parameters.
    assert!(!err.contains("machine G1 (GENROU at bus 1 id '1'"), "{err}");
    let case = dfl_runtime::case::Case::load(&out).unwrap();
    case.validate().unwrap();
    assert_eq!(case.machines.len(), 4);
    assert!(
        case.machines
            .iter()
            .all(|m| m.model == dfl_runtime::case::ModelKind::Genrou)
    );
    assert!(case.machines.iter().all(|m| {
        m.exciter.as_ref().is_some_and(|e| e.model == "exdc2")
            && m.governor.as_ref().is_some_and(|g| g.model == "tgov1")
    }));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("[machines.exciter]\nmodel = \"exdc2\"\n"),
        "{text}"
    );
    // --no-components leaves them out, a warning each.
    let o = dfl()
        .args(["case", "import"])
        .arg(cases().join("kundur/kundur.raw"))
        .arg("--dyr")
        .arg(cases().join("kundur/kundur_full.dyr"))
        .arg("--no-components")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("kundur_full.dyr:4: EXDC2 (exciter) at bus 1 id '1': left out"),
        "{err}"
    );
    assert!(!String::from_utf8_lossy(&o.stdout).contains("[machines.exciter]"));
    // `dfl case --case` on the written file describes it.
    let o = dfl().arg("case").arg("--case").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn case_flag_takes_raw_with_dyr_and_runs_the_load_flow_of_a_load_flow_only_import() {
    let o = dfl()
        .args(["loadflow", "--json", "--case"])
        .arg(cases().join("wscc9/wscc9_gencls.raw"))
        .arg("--dyr")
        .arg(cases().join("wscc9/wscc9_gencls.dyr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["delta_deg"].as_array().unwrap().len(), 3);
    // MATPOWER without dynamic data: the network's load flow runs, with the machines'
    // P, Q, |V|; a dynamic command refuses the case with one message naming them.
    let o = dfl()
        .args(["loadflow", "--json", "--case"])
        .arg(cases().join("wscc9/wscc9_gencls.m"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["network_only"], true, "{v}");
    assert_eq!(v["machines"].as_array().unwrap().len(), 3);
    assert!((v["p_mw"][1].as_f64().unwrap() - 163.0).abs() < 1e-9, "{v}");
    assert!((v["v_t"][1].as_f64().unwrap() - 1.025).abs() < 1e-12, "{v}");
    assert_eq!(v["buses"].as_array().unwrap().len(), 9);
    assert_eq!(v["q_limited"].as_array().unwrap().len(), 0);
    let o = dfl()
        .args(["simulate", "--case"])
        .arg(cases().join("wscc9/wscc9_gencls.m"))
        .args(["--fault-bus", "7", "--t1", "0.2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("3 of 3 machines have no dynamic data (load-flow sources only): G1, G2, G3")
            && err.contains("--default-dynamics"),
        "{err}"
    );
    // Reactive limits: IEEE 14's RAW (limits on) puts four machines on a limit, which
    // `--no-q-limits` lifts.
    let lf = |extra: &[&str]| {
        let o = dfl()
            .args(["loadflow", "--json", "--case"])
            .arg(cases().join("ieee14/ieee14.raw"))
            .arg("--dyr")
            .arg(cases().join("ieee14/ieee14.dyr"))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["q_limited"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| q["machine"].as_str().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(lf(&[]), ["G2", "G3", "G6", "G8"]);
    assert!(lf(&["--no-q-limits"]).is_empty());
}

#[test]
fn bad_files_exit_2_naming_file_line_and_field() {
    let raw = std::fs::read_to_string(cases().join("wscc9/wscc9_gencls.raw")).unwrap();
    let cut = tmp("cut.raw");
    std::fs::write(&cut, raw.lines().take(20).collect::<Vec<_>>().join("\n")).unwrap();
    let o = dfl().args(["case", "import"]).arg(&cut).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut.raw:20: generator record: the file ends inside the generator section"),
        "{err}"
    );
    let dyr = tmp("missing_bus.dyr");
    std::fs::write(&dyr, "1 'GENCLS' 1 23.64 0 /\n77 'GENCLS' 1 6.4 0 /\n").unwrap();
    let o = dfl()
        .args(["case", "import"])
        .arg(cases().join("wscc9/wscc9_gencls.raw"))
        .arg("--dyr")
        .arg(&dyr)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("missing_bus.dyr:2: GENCLS record, field IBUS: bus 77 is not in"),
        "{err}"
    );
    let m = std::fs::read_to_string(cases().join("wscc9/wscc9_gencls.m")).unwrap();
    let bad = tmp("bad.m");
    std::fs::write(
        &bad,
        m.replace("\t1.04\t100\t1\t450\t0;", "\t1.04\t100\t1\t450;"),
    )
    .unwrap();
    let o = dfl().args(["case", "import"]).arg(&bad).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.m:22: mpc.gen record: the row has 9 columns, expected 10 or 21 or 25"),
        "{err}"
    );
}

/// A bad component value in the DYR: exit code 2, the message names file:line, record,
/// field and value.
#[test]
fn import_refuses_a_bad_component_parameter() {
    let dyr = std::fs::read_to_string(cases().join("kundur/kundur_full.dyr")).unwrap();
    // G1's EXDC2 K_A (value 2) = 20 -> -20.
    let bad = dyr.replacen(
        "1 'EXDC2 ' 1    0.20000E-01   20.000",
        "1 'EXDC2 ' 1    0.20000E-01   -20.000",
        1,
    );
    assert_ne!(bad, dyr);
    let f = tmp("bad_ka.dyr");
    std::fs::write(&f, bad).unwrap();
    let o = dfl()
        .args(["case", "import"])
        .arg(cases().join("kundur/kundur.raw"))
        .arg("--dyr")
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad_ka.dyr:4: EXDC2 record for bus 1 id '1' (machine G1): exdc2 k_a (value 2) = -20: must be positive"),
        "{err}"
    );
}
