//! `dfl case import` as a library: the shipped source files (`runtime/cases/*/`) convert
//! to valid cases named as issue 11's contract says, round-trip through TOML, and their
//! load flow reproduces the files' own solution (bus VM, VA).

use std::path::{Path, PathBuf};

use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::import::{DetailedAs, ImportOptions, Imported, import_file};
use dfl_runtime::loadflow::{Options, solve_case};
use dfl_runtime::network::Stage;

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn import(net: &str, dyr: Option<&str>) -> Imported {
    import_as(net, dyr, DetailedAs::TwoAxis)
}

/// `dfl case import NET --dyr DYR` with GENROU/GENSAL as `detailed_as` (the shipped
/// commands of runtime/cases/README.md: `--model two-axis` for kundur, native for IEEE 14).
fn import_as(net: &str, dyr: Option<&str>, detailed_as: DetailedAs) -> Imported {
    let dir = cases_dir();
    let opts = ImportOptions {
        dyr: dyr.map(|d| dir.join(d)),
        detailed_as,
        ..ImportOptions::default()
    };
    import_file(&dir.join(net), &opts).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped systems: network file, DYR file, the imported TOML beside them.
const SHIPPED: [(&str, &str, &str); 3] = [
    (
        "wscc9/wscc9_gencls.raw",
        "wscc9/wscc9_gencls.dyr",
        "wscc9/wscc9.toml",
    ),
    (
        "kundur/kundur.raw",
        "kundur/kundur_full.dyr",
        "kundur/kundur.toml",
    ),
    (
        "ieee39/ieee39_gencls.raw",
        "ieee39/ieee39_gencls.dyr",
        "ieee39/ieee39.toml",
    ),
];

#[test]
fn shipped_sources_import_to_valid_cases() {
    for (net, dyr, _) in SHIPPED {
        let imp = import(net, Some(dyr));
        assert!(imp.missing.is_empty(), "{net}: {:?}", imp.missing);
        imp.case.validate().unwrap_or_else(|e| panic!("{net}: {e}"));
    }
    let w = import("wscc9/wscc9_gencls.raw", Some("wscc9/wscc9_gencls.dyr"));
    let c = &w.case;
    assert_eq!(c.frequency_hz, Some(60.0));
    let names: Vec<&str> = c.buses.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["1", "2", "3", "4", "5", "6", "7", "8", "9"]);
    let m: Vec<&str> = c.machines.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(m, ["G1", "G2", "G3"]);
    assert_eq!(c.slack.as_ref().unwrap().machine, "G1");
    assert!(c.machines.iter().all(|m| m.model == ModelKind::Classical));
    // x'_d from the RAW generator's ZSORCE, H from the DYR record, on the machine base.
    assert_eq!(
        (c.machines[1].x_d_prime_pu, c.machines[1].h_s),
        (0.1198, 6.4)
    );
    assert_eq!(c.machines[1].mva_base, Some(100.0));
    assert!(c.transformers.iter().any(|t| t.name == "4-1"));
    assert!(
        c.lines
            .iter()
            .any(|l| l.name == "5-4" && l.b_shunt_pu == 0.176)
    );
    assert_eq!(c.loads.len(), 3);
    assert_eq!(
        (c.loads[0].bus.as_str(), c.loads[0].p_pu, c.loads[0].q_pu),
        ("5", 1.25, 0.5)
    );

    // Kundur: parallel circuits named with their id, GENROU to two-axis with a warning
    // naming the machine and the dropped parameters, exciters and governors named.
    let k = import("kundur/kundur.raw", Some("kundur/kundur_full.dyr"));
    let lines: Vec<&str> = k.case.lines.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(&lines[..3], ["5-6#1", "5-6#2", "6-7#1"]);
    assert!(lines.contains(&"7-8#3"));
    let g1 = &k.case.machines[0];
    assert_eq!(g1.model, ModelKind::TwoAxis);
    assert_eq!(
        (g1.x_d_pu, g1.x_q_pu, g1.x_d_prime_pu, g1.x_q_prime_pu),
        (1.8, Some(1.7), 0.3, Some(0.55))
    );
    assert_eq!(
        (g1.t_do_prime_s, g1.t_qo_prime_s, g1.h_s, g1.mva_base),
        (8.0, Some(0.4), 6.5, Some(900.0))
    );
    let w = k.warnings.join("\n");
    assert!(
        w.contains("machine G1 (GENROU at bus 1 id '1', ")
            && w.contains("mapped to the two-axis model; dropped T''do = 0.03, T''qo = 0.05, X''d = 0.25, Xl = 0.06, S(1.0) = 0, S(1.2) = 0"),
        "{w}"
    );
    assert!(
        w.contains("EXDC2 (exciter) at bus 3 id '1' is not modelled: skipped"),
        "{w}"
    );
    assert!(w.contains("TGOV1 (governor) at bus 2 id '1'"), "{w}");
}

#[test]
fn one_axis_on_request_drops_the_q_axis_too() {
    let dir = cases_dir();
    let opts = ImportOptions {
        dyr: Some(dir.join("ieee39/ieee39_genrou.dyr")),
        detailed_as: DetailedAs::OneAxis,
        frequency_hz: None,
        controller: None,
    };
    let imp = import_file(&dir.join("ieee39/ieee39_gencls.raw"), &opts).unwrap();
    assert!(
        imp.case
            .machines
            .iter()
            .all(|m| m.model == ModelKind::OneAxis)
    );
    // The RAW file's generator order: 39 first.
    assert_eq!(
        (
            imp.case.machines[0].name.as_str(),
            imp.case.machines[1].name.as_str()
        ),
        ("G39", "G30")
    );
    let w = imp.warnings.join("\n");
    assert!(w.contains("machine G30 (GENROU at bus 30 id '1', "), "{w}");
    assert!(
        w.contains("one-axis model; dropped T''do = 0.03, T'qo = 1.5, T''qo = 0.04, X'q = 0.69"),
        "{w}"
    );
    imp.case.validate().unwrap();
}

#[test]
fn matpower_without_dyr_is_load_flow_only_and_names_what_is_missing() {
    let m = import("wscc9/wscc9_gencls.m", None);
    assert_eq!(m.case.frequency_hz, Some(60.0));
    assert_eq!(m.missing.len(), 3);
    assert!(
        m.missing[0].starts_with(
            "machine G1: no machine model (H, D, x'_d, ...): no dynamic data file (--dyr) was given"
        ),
        "{:?}",
        m.missing
    );
    let e = m.case.validate().unwrap_err().to_string();
    assert!(e.contains("machines[0].h_s"), "{e}");
    // With the DYR: GENCLS needs x'_d, which MATPOWER does not have.
    let m = import("wscc9/wscc9_gencls.m", Some("wscc9/wscc9_gencls.dyr"));
    assert_eq!(m.missing.len(), 3);
    assert!(
        m.missing[2].contains("machine G3: GENCLS needs x'_d"),
        "{:?}",
        m.missing
    );
    // --frequency for MATPOWER.
    let dir = cases_dir();
    let opts = ImportOptions {
        frequency_hz: Some(50.0),
        ..ImportOptions::default()
    };
    let m = import_file(&dir.join("wscc9/wscc9_gencls.m"), &opts).unwrap();
    assert_eq!(m.case.frequency_hz, Some(50.0));
}

#[test]
fn imported_toml_round_trips() {
    for (net, dyr, _) in SHIPPED {
        let imp = import(net, Some(dyr));
        let text = imp.to_toml().unwrap();
        let back = Case::from_toml_str(&text).unwrap_or_else(|e| panic!("{net}: {e}"));
        assert_eq!(back, imp.case, "{net}");
        assert_eq!(
            toml::to_string(&back).unwrap(),
            toml::to_string(&imp.case).unwrap()
        );
    }
}

#[test]
fn shipped_tomls_are_the_import_of_the_files_beside_them() {
    for (net, dyr, toml_path) in SHIPPED {
        let imp = import(net, Some(dyr));
        let shipped = std::fs::read_to_string(cases_dir().join(toml_path))
            .unwrap_or_else(|e| panic!("{toml_path}: {e}"));
        // The header names the files as given on the command line: compare the body.
        let body = |s: &str| {
            s.lines()
                .skip_while(|l| l.starts_with('#') || l.is_empty())
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert_eq!(
            body(&shipped),
            body(&imp.to_toml().unwrap()),
            "{toml_path} is stale: regenerate with dfl case import"
        );
        let case = Case::load(cases_dir().join(toml_path)).unwrap();
        case.validate().unwrap();
    }
}

/// The file's own solution (RAW bus VM, VA) against the load flow of the imported case.
#[test]
fn shipped_cases_load_flow_reproduces_the_files_solution() {
    for (net, dyr, _) in SHIPPED {
        let imp = import(net, Some(dyr));
        let src = dfl_import::read_network(&cases_dir().join(net)).unwrap();
        let op = &imp.case.operating_points[0];
        let sol = solve_case(&imp.case, op, &Stage::Intact, &Options::default())
            .unwrap_or_else(|e| panic!("{net}: {e}"));
        // Kundur's RAW (as distributed with ANDES) prints VM to 5 decimals and VA to 4, and
        // its VM/VA are not a converged solution of its own data: at the printed voltages
        // the PQ buses' mismatch is up to 4.7e-4 p.u. (and the slack's P 0.19 p.u. off its
        // PG). Its load flow is held to what that solution allows; WSCC 9 and IEEE 39 to
        // issue 11's 1e-6 p.u. / 1e-4 deg.
        let (tol_v, tol_a) = if net.starts_with("kundur") {
            (1e-5, 3e-3)
        } else {
            (1e-6, 1e-4)
        };
        let (mut dv, mut da) = (0.0f64, 0.0f64);
        for b in sol.bus_voltages() {
            let s = src.bus(b.name.parse().unwrap()).unwrap();
            dv = dv.max((b.v_pu - s.vm_pu).abs());
            da = da.max((b.angle_deg - s.va_deg).abs());
        }
        eprintln!("{net}: max |dV| = {dv:.2e} p.u., max |dVa| = {da:.2e} deg");
        assert!(
            dv <= tol_v && da <= tol_a,
            "{net}: |dV| {dv:e} p.u., |dVa| {da:e} deg"
        );
    }
}

/// The shipped cases with machine dynamics and an LQ controller for the laws: network,
/// DYR (GENROU as two-axis, or one-axis with `--model one-axis`), `--controller` file,
/// the TOML beside them.
const CONTROLLED: [(&str, &str, &str, &str, DetailedAs); 4] = [
    (
        "ieee39/ieee39_gencls.raw",
        "ieee39/ieee39_genrou.dyr",
        "ieee39/lq_controller.toml",
        "ieee39/ieee39_genrou.toml",
        DetailedAs::TwoAxis,
    ),
    (
        "kundur/kundur.raw",
        "kundur/kundur_full.dyr",
        "kundur/lq_controller.toml",
        "kundur/kundur_lq.toml",
        DetailedAs::TwoAxis,
    ),
    (
        "wscc9/wscc9_gencls.raw",
        "wscc9/wscc9_af.dyr",
        "wscc9/lq_controller.toml",
        "wscc9/wscc9_lq.toml",
        DetailedAs::TwoAxis,
    ),
    (
        "wscc9/wscc9_gencls.raw",
        "wscc9/wscc9_af.dyr",
        "wscc9/lq_controller.toml",
        "wscc9/wscc9_lq_one_axis.toml",
        DetailedAs::OneAxis,
    ),
];

/// `dfl case import --controller`: each controlled shipped case is the current import of
/// its files, two-axis with `design = "lq"` weights and field-voltage limits for every
/// machine, the controller file's notes (where weights and limits come from) in the header.
#[test]
fn controlled_shipped_cases_are_the_import_of_their_files() {
    for (net, dyr, ctl, toml_path, detailed_as) in CONTROLLED {
        let dir = cases_dir();
        let opts = ImportOptions {
            dyr: Some(dir.join(dyr)),
            controller: Some(dir.join(ctl)),
            detailed_as,
            ..ImportOptions::default()
        };
        let imp = import_file(&dir.join(net), &opts).unwrap_or_else(|e| panic!("{e}"));
        let text = imp.to_toml().unwrap();
        assert!(
            text.contains("# Controller data:\n#   LQ weights"),
            "{text}"
        );
        let shipped = std::fs::read_to_string(dir.join(toml_path)).unwrap();
        let body = |s: &str| {
            s.lines()
                .skip_while(|l| l.starts_with('#') || l.is_empty())
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert_eq!(
            body(&shipped),
            body(&text),
            "{toml_path} is stale: regenerate with dfl case import --controller"
        );
        let case = Case::load(dir.join(toml_path)).unwrap();
        assert_eq!(case.controller.design, dfl_runtime::case::GainDesign::Lq);
        for m in &case.machines {
            let model = match detailed_as {
                DetailedAs::TwoAxis => ModelKind::TwoAxis,
                DetailedAs::OneAxis => ModelKind::OneAxis,
                DetailedAs::Native => ModelKind::Genrou,
            };
            assert_eq!(m.model, model, "{toml_path} {}", m.name);
            let c = case
                .controller
                .machine(&m.name)
                .expect("an entry per machine");
            assert!(c.lq.is_some() && c.e_f_min.is_some() && c.e_f_max.is_some());
        }
    }
}

/// A `--controller` file naming a machine the case lacks, or with a limit pair the wrong
/// way round, is refused naming the file and the field.
#[test]
fn controller_file_errors_name_the_file_and_field() {
    let dir = std::env::temp_dir().join(format!("dfl-import-ctl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let opts = ImportOptions {
            dyr: Some(cases_dir().join("kundur/kundur_full.dyr")),
            controller: Some(p),
            ..ImportOptions::default()
        };
        import_file(&cases_dir().join("kundur/kundur.raw"), &opts)
            .expect_err("refused")
            .to_string()
    };
    let e = run(
        "ghost.toml",
        "[controller]\ndesign = \"lq\"\n[[controller.machines]]\nmachine = \"G9\"\nlq = { q = [1.0, 1.0, 1.0], r = 1.0 }\n",
    );
    assert!(e.contains("ghost.toml") && e.contains("G9"), "{e}");
    let e = run(
        "limits.toml",
        "[controller]\n[[controller.machines]]\nmachine = \"G1\"\ngains = { k_delta = -1.0, k_omega = -1.0, k_p = 1.0 }\ne_f_min = 2.0\ne_f_max = 1.0\n",
    );
    assert!(
        e.contains("limits.toml") && e.contains("controller.machines[0].e_f_max"),
        "{e}"
    );
    let e = run("typo.toml", "[controller]\ne_f_maxx = 3.0\n");
    assert!(e.contains("typo.toml") && e.contains("line 2"), "{e}");
}

/// IEEE 14 imported without `--model`: its GENROU records stay GENROU machines with all
/// their data (subtransient, saturation), the shipped `ieee14.toml` is that import, and
/// it validates.
#[test]
fn ieee14_keeps_genrou_with_all_its_data() {
    let imp = import_as(
        "ieee14/ieee14.raw",
        Some("ieee14/ieee14.dyr"),
        DetailedAs::Native,
    );
    assert!(imp.missing.is_empty(), "{:?}", imp.missing);
    imp.case.validate().unwrap();
    assert_eq!(imp.case.machines.len(), 5);
    for m in &imp.case.machines {
        assert_eq!(m.model, ModelKind::Genrou, "{}", m.name);
        assert!(m.x_d_dprime_pu.is_some() && m.x_l_pu.is_some());
        assert_eq!((m.s_1_0, m.s_1_2), (Some(0.09), Some(0.38)), "{}", m.name);
        assert_eq!(m.t_do_dprime_s, Some(0.06));
    }
    let shipped = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.toml")).unwrap();
    let body = |s: &str| {
        s.lines()
            .skip_while(|l| l.starts_with('#') || l.is_empty())
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(body(&shipped), body(&imp.to_toml().unwrap()), "ieee14.toml is stale");
    // --model two-axis is the stated reduction.
    let two = import_as(
        "ieee14/ieee14.raw",
        Some("ieee14/ieee14.dyr"),
        DetailedAs::TwoAxis,
    );
    assert!(two.case.machines.iter().all(|m| m.model == ModelKind::TwoAxis));
}

/// A GENROU parameter out of range is an import error naming the file, line, record
/// and field.
#[test]
fn genrou_parameter_out_of_range_names_file_line_record_field() {
    let dir = std::env::temp_dir().join(format!("dfl-import-genrou-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let dyr = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.dyr")).unwrap();
    // Machine 2's X''d (0.23 -> 0.7, above its X'd = 0.6).
    let bad = dyr.replacen("0.80000      0.28000", "0.80000      0.70000", 1);
    assert_ne!(bad, dyr);
    let f = dir.join("bad.dyr");
    std::fs::write(&f, bad).unwrap();
    let opts = ImportOptions {
        dyr: Some(f.clone()),
        ..ImportOptions::default()
    };
    let e = import_file(&cases_dir().join("ieee14/ieee14.raw"), &opts)
        .expect_err("an out-of-range X''d is refused")
        .to_string();
    assert!(e.contains("bad.dyr:16:"), "{e}");
    assert!(e.contains("GENROU record for bus 2"), "{e}");
    assert!(e.contains("X''d = 0.7: must be <= X'd = 0.6"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
