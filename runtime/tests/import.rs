//! `dfl case import` as a library: the shipped source files (`runtime/cases/*/`) convert
//! to valid cases named as docs/import.md says, round-trip through TOML, and their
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
        // The reduced Kundur cases are imported with --no-components (runtime/cases/README.md).
        no_components: net.starts_with("kundur") && detailed_as != DetailedAs::Native,
        // IEEE 14 is imported with --no-q-limits: its generators' limits bind, and the
        // ANDES reference it is checked against holds their voltages (README there).
        no_q_limits: net.starts_with("ieee14"),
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
        w.contains("EXDC2 (exciter) at bus 3 id '1': left out"),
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
        no_components: false,
        no_q_limits: false,
        default_dynamics: None,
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
            "machine G1: no machine model (H, D, x'_d, ...): no dynamic data file was given"
        ),
        "{:?}",
        m.missing
    );
    // A load-flow-only case is valid and its load flow runs; a dynamic study refuses it
    // naming the machines.
    m.case.validate().unwrap();
    let op = m.case.operating_point("base").unwrap();
    let lf = solve_case(&m.case, op, &Stage::Intact, &Options::default()).unwrap();
    assert!(lf.solution.max_mismatch < 1e-10);
    let e = m.case.require_dynamics().unwrap_err().to_string();
    assert!(e.starts_with("3 of 3 machines have no dynamic data"), "{e}");
    assert!(e.contains("G1, G2, G3"), "{e}");
    // With the DYR: GENCLS needs x'_d, which MATPOWER does not have; the load flow
    // runs all the same (IEEE 39 too).
    for (net, dyr) in [
        ("wscc9/wscc9_gencls.m", "wscc9/wscc9_gencls.dyr"),
        ("ieee39/ieee39_gencls.m", "ieee39/ieee39_gencls.dyr"),
    ] {
        let m = import(net, Some(dyr));
        assert_eq!(m.missing.len(), m.case.machines.len(), "{net}");
        assert!(
            m.missing[0].contains("GENCLS needs x'_d"),
            "{:?}",
            m.missing
        );
        let op = m.case.operating_point("base").unwrap();
        let lf = solve_case(&m.case, op, &Stage::Intact, &Options::default()).unwrap();
        assert!(lf.solution.max_mismatch < 1e-10, "{net}");
        assert!(lf.q_limited.is_empty(), "{net}: {:?}", lf.q_limited);
        // --default-dynamics: the GENCLS records keep their H and D, x'_d is the stated
        // default; the case initializes.
        let opts = ImportOptions {
            dyr: Some(cases_dir().join(dyr)),
            default_dynamics: Some(dfl_runtime::import::DefaultDynamics::Classical),
            ..ImportOptions::default()
        };
        let d = import_file(&cases_dir().join(net), &opts).unwrap();
        assert!(d.missing.is_empty());
        let raw = import(&net.replace(".m", ".raw"), Some(dyr));
        for (a, b) in d.case.machines.iter().zip(&raw.case.machines) {
            assert_eq!((a.h_s, a.d_pu), (b.h_s, b.d_pu), "{net}: {}", a.name);
            assert_eq!(a.x_d_prime_pu, 0.3);
        }
        assert!(
            d.assumed[0].contains("H and D from the GENCLS record"),
            "{:?}",
            d.assumed
        );
        dfl_runtime::init::initialize(&d.case, "base").unwrap();
    }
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
        // 1e-6 p.u. / 1e-4 deg.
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
/// DYR (GENROU as two-axis, or one-axis with `--model one-axis`, or kept), `--controller`
/// file, the TOML beside them, whether the DYR's exciters, governors and stabilizers are
/// kept (`kundur_lq.toml` leaves Kundur's out, so its law runs keep a constant `P_m`;
/// `kundur_full.toml` keeps them).
const CONTROLLED: [(&str, &str, &str, &str, DetailedAs, bool); 6] = [
    (
        "ieee39/ieee39_gencls.raw",
        "ieee39/ieee39_full.dyr",
        "ieee39/lq_controller_full.toml",
        "ieee39/ieee39_full.toml",
        DetailedAs::TwoAxis,
        true,
    ),
    (
        "kundur/kundur.raw",
        "kundur/kundur_full.dyr",
        "kundur/lq_controller.toml",
        "kundur/kundur_full.toml",
        DetailedAs::Native,
        true,
    ),
    (
        "ieee39/ieee39_gencls.raw",
        "ieee39/ieee39_genrou.dyr",
        "ieee39/lq_controller.toml",
        "ieee39/ieee39_genrou.toml",
        DetailedAs::TwoAxis,
        true,
    ),
    (
        "kundur/kundur.raw",
        "kundur/kundur_full.dyr",
        "kundur/lq_controller.toml",
        "kundur/kundur_lq.toml",
        DetailedAs::TwoAxis,
        false,
    ),
    (
        "wscc9/wscc9_gencls.raw",
        "wscc9/wscc9_af.dyr",
        "wscc9/lq_controller.toml",
        "wscc9/wscc9_lq.toml",
        DetailedAs::TwoAxis,
        true,
    ),
    (
        "wscc9/wscc9_gencls.raw",
        "wscc9/wscc9_af.dyr",
        "wscc9/lq_controller.toml",
        "wscc9/wscc9_lq_one_axis.toml",
        DetailedAs::OneAxis,
        true,
    ),
];

/// `dfl case import --controller`: each controlled shipped case is the current import of
/// its files, two-axis with `design = "lq"` weights and field-voltage limits for every
/// machine, the controller file's notes (where weights and limits come from) in the header.
#[test]
fn controlled_shipped_cases_are_the_import_of_their_files() {
    for (net, dyr, ctl, toml_path, detailed_as, components) in CONTROLLED {
        let dir = cases_dir();
        let opts = ImportOptions {
            dyr: Some(dir.join(dyr)),
            controller: Some(dir.join(ctl)),
            detailed_as,
            no_components: !components,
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
    assert_eq!(
        body(&shipped),
        body(&imp.to_toml().unwrap()),
        "ieee14.toml is stale"
    );
    // --model two-axis is the stated reduction.
    let two = import_as(
        "ieee14/ieee14.raw",
        Some("ieee14/ieee14.dyr"),
        DetailedAs::TwoAxis,
    );
    assert!(
        two.case
            .machines
            .iter()
            .all(|m| m.model == ModelKind::TwoAxis)
    );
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

/// `body` of a written case: the lines after the header comments.
fn body(s: &str) -> String {
    s.lines()
        .skip_while(|l| l.starts_with('#') || l.is_empty())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The DYR's exciters, governors and stabilizers become the machines' components (by
/// their DYR positions), the written case lists them, and loading it gives the same
/// components; the shipped `ieee14.toml` and `kundur_full.toml` carry them.
#[test]
fn components_are_imported_and_round_trip() {
    use dfl_model_api::Role;
    let imp = import_as(
        "ieee14/ieee14.raw",
        Some("ieee14/ieee14.dyr"),
        DetailedAs::Native,
    );
    let c = &imp.case;
    let roles = |m: &dfl_runtime::case::Machine| {
        [&m.exciter, &m.governor, &m.stabilizer]
            .map(|e| e.as_ref().map(|e| e.model.clone()).unwrap_or_default())
    };
    assert_eq!(roles(&c.machines[0]), ["esst3a", "tgov1", "st2cut"]);
    assert_eq!(roles(&c.machines[1]), ["exst1", "ieeeg1", "st2cut"]);
    // ESST3A of G1: K_A is value 7 of the record, T_R value 1.
    let e = c.machines[0].exciter.as_ref().unwrap();
    assert_eq!(e.get("k_a"), Some(20.0));
    assert_eq!(e.get("t_r"), Some(0.02));
    // No warning names a record the library implements.
    for w in &imp.warnings {
        assert!(
            !w.contains("ESST3A") && !w.contains("TGOV1") && !w.contains("ST2CUT"),
            "{w}"
        );
    }
    let text = imp.to_toml().unwrap();
    assert!(
        text.contains("[machines.exciter]\nmodel = \"esst3a\"\n"),
        "{text}"
    );
    let back = Case::from_toml_str_checked(&text).unwrap();
    assert_eq!(back, imp.case);
    let (a, b) = (
        dfl_runtime::plant::MachineControls::of_case(&back),
        dfl_runtime::plant::MachineControls::of_case(&imp.case),
    );
    let n: usize = a
        .iter()
        .zip(&b)
        .map(|(x, y)| {
            let mut k = 0;
            for (r, p, q) in [
                (Role::Exciter, &x.exciter, &y.exciter),
                (Role::Governor, &x.governor, &y.governor),
                (Role::Stabilizer, &x.stabilizer, &y.stabilizer),
            ] {
                assert_eq!(p.is_some(), q.is_some(), "{r:?}");
                if let (Some(p), Some(q)) = (p, q) {
                    assert_eq!(p.model.name, q.model.name);
                    assert_eq!(p.params, q.params);
                    assert!(p.params.iter().all(|v| v.is_finite()));
                    assert_eq!(p.model.role, r);
                    k += 1;
                }
            }
            k
        })
        .sum();
    assert_eq!(n, 13, "IEEE 14: 5 exciters, 5 governors, 3 stabilizers");
    // The shipped files are these imports.
    let shipped = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.toml")).unwrap();
    assert_eq!(body(&shipped), body(&text), "ieee14.toml is stale");
    let k = import_as(
        "kundur/kundur.raw",
        Some("kundur/kundur_full.dyr"),
        DetailedAs::Native,
    );
    assert!(k.case.machines.iter().all(|m| {
        m.model == ModelKind::Genrou
            && m.exciter.as_ref().is_some_and(|e| e.model == "exdc2")
            && m.governor.as_ref().is_some_and(|g| g.model == "tgov1")
            && m.stabilizer.is_none()
    }));
    // kundur_full.toml is this import with a controller
    // (controlled_shipped_cases_are_the_import_of_their_files).
    Case::load(cases_dir().join("kundur/kundur_full.toml")).unwrap();
}

/// Write `text` as `name` in a fresh directory and import IEEE 14's RAW with it as DYR.
fn import_with_dyr(name: &str, text: &str) -> Result<Imported, String> {
    let dir = std::env::temp_dir().join(format!("dfl-import-comp-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap();
    let opts = ImportOptions {
        dyr: Some(f),
        ..ImportOptions::default()
    };
    let r = import_file(&cases_dir().join("ieee14/ieee14.raw"), &opts).map_err(|e| e.to_string());
    std::fs::remove_dir_all(&dir).ok();
    r
}

/// A component parameter that fails its check, a record with too few values, and a
/// second exciter on one machine are import errors naming the file, line, record and
/// field; a component the library lacks is a warning naming file and line.
#[test]
fn component_record_errors_name_file_line_record_field() {
    let dyr = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.dyr")).unwrap();
    // G1's TGOV1 (line 14): T1 = 0.05 -> -0.05 (a time constant, zero or positive).
    let tgov1 = "      1 'TGOV1'  1    0.50000E-01  0.50000E-01   1.0500      0.30000";
    assert!(dyr.contains(tgov1));
    let bad = dyr.replacen(
        tgov1,
        "      1 'TGOV1'  1    0.50000E-01  -0.50000E-01   1.0500      0.30000",
        1,
    );
    let e = import_with_dyr("bad.dyr", &bad).expect_err("T1 < 0 refused");
    assert!(
        e.contains("bad.dyr:14: TGOV1 record for bus 1 id '1' (machine G1)"),
        "{e}"
    );
    assert!(
        e.contains("tgov1 t_1 (value 2) = -0.05: must be zero or positive"),
        "{e}"
    );
    // The same record cut short after three values.
    let short = dyr.replacen(
        &format!("{tgov1}\n          1.0000       2.1000       0.0000      /"),
        "      1 'TGOV1'  1    0.50000E-01  0.50000E-01   1.0500  /",
        1,
    );
    assert_ne!(short, dyr);
    let e = import_with_dyr("short.dyr", &short).expect_err("too few values refused");
    assert!(
        e.contains("short.dyr:14: TGOV1 record for bus 1 id '1' (machine G1)"),
        "{e}"
    );
    assert!(
        e.contains("v_min (value 4) missing: the record has 3 values"),
        "{e}"
    );
    // A second exciter on G1 (a SEXS record appended).
    let twice = format!("{dyr}\n      1 'SEXS' 1  0.1 10.0 100.0 0.05 -3.0 6.0 /\n");
    let e = import_with_dyr("twice.dyr", &twice).expect_err("a second exciter refused");
    assert!(
        e.contains("twice.dyr:") && e.contains("SEXS record for bus 1 id '1'"),
        "{e}"
    );
    assert!(
        e.contains("a second exciter") && e.contains("twice.dyr:9"),
        "{e}"
    );
    // A model outside the library: warned about with file and line, skipped.
    let other = format!("{dyr}\n      1 'ESAC1A' 1  0.1 10.0 /\n");
    let imp = import_with_dyr("other.dyr", &other).unwrap();
    assert!(
        imp.warnings.iter().any(|w| w.contains("other.dyr:")
            && w.contains("ESAC1A (exciter) at bus 1 id '1' is not modelled: skipped")),
        "{:?}",
        imp.warnings
    );
}

/// The input codes 2 and 6 import, IEEEST's and both of ST2CUT's (the IEEE 14 variants,
/// whose shipped cases are that import); ICS = 7 is refused naming the codes allowed, in
/// IEEEST and in either input of ST2CUT.
#[test]
fn input_codes_2_and_6_import_and_others_are_refused() {
    let body = |s: &str| {
        s.lines()
            .skip_while(|l| l.starts_with('#') || l.is_empty())
            .collect::<Vec<_>>()
            .join("\n")
    };
    for (stem, machine, model, codes) in [
        ("ieee14_ieeest_freq", 2, "ieeest", &[("ics", 2.0)][..]),
        ("ieee14_ieeest_dvdt", 2, "ieeest", &[("ics", 6.0)][..]),
        (
            "ieee14_st2cut_freq_dvdt",
            1,
            "st2cut",
            &[("ics_1", 2.0), ("ics_2", 6.0)][..],
        ),
    ] {
        let imp = import_as(
            "ieee14/ieee14.raw",
            Some(&format!("ieee14/{stem}.dyr")),
            DetailedAs::Native,
        );
        imp.case.validate().unwrap();
        let st = imp.case.machines[machine]
            .stabilizer
            .as_ref()
            .expect("the variant's stabilizer");
        assert_eq!(st.model.as_str(), model, "{stem}");
        for (name, ics) in codes {
            assert_eq!(st.get(name), Some(*ics), "{stem}: {name}");
        }
        let shipped =
            std::fs::read_to_string(cases_dir().join(format!("ieee14/{stem}.toml"))).unwrap();
        assert_eq!(
            body(&shipped),
            body(&imp.to_toml().unwrap()),
            "{stem}.toml is stale: regenerate with dfl case import"
        );
    }
    let dyr = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.dyr")).unwrap();
    let ieeest = "      3 'IEEEST' 1          3 ";
    assert!(dyr.contains(ieeest));
    let bad = dyr.replacen(ieeest, "      3 'IEEEST' 1          7 ", 1);
    let e = import_with_dyr("ics7.dyr", &bad).expect_err("ICS = 7 refused");
    assert!(e.contains("ics7.dyr:35: IEEEST record for bus 3"), "{e}");
    assert!(e.contains("ieeest ics (value 1) = 7"), "{e}");
    assert!(
        e.contains("2 (bus frequency deviation)") && e.contains("6 (dV/dt"),
        "{e}"
    );
    let st2cut = "      2 'ST2CUT' 1          1 ";
    assert!(dyr.contains(st2cut));
    let bad = dyr.replacen(st2cut, "      2 'ST2CUT' 1          7 ", 1);
    let e = import_with_dyr("st2cut7.dyr", &bad).expect_err("ST2CUT ICS1 = 7 refused");
    assert!(e.contains("st2cut7.dyr:19: ST2CUT record for bus 2"), "{e}");
    assert!(e.contains("st2cut ics_1 (value 1) = 7"), "{e}");
    assert!(
        e.contains("2 (bus frequency deviation)") && e.contains("6 (dV/dt"),
        "{e}"
    );
    let st2cut = "      2 'ST2CUT' 1          1            0            0 ";
    assert!(dyr.contains(st2cut));
    let bad = dyr.replacen(
        st2cut,
        "      2 'ST2CUT' 1          1            0            7 ",
        1,
    );
    let e = import_with_dyr("st2cut7.dyr", &bad).expect_err("ST2CUT ICS2 = 7 refused");
    assert!(e.contains("st2cut ics_2 (value 3) = 7"), "{e}");
}

/// A stabilizer's remote bus (IEEEST's IB, ST2CUT's IB1, IB2) is read and not modelled:
/// a record naming another bus imports with a warning naming the file, line, record and
/// field; 0 or the machine's own bus is silent; a value that is not a bus number is an
/// error.
#[test]
fn a_stabilizer_remote_bus_is_warned_about() {
    let dyr = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.dyr")).unwrap();
    let ieeest = "      3 'IEEEST' 1          3            0 ";
    assert!(dyr.contains(ieeest));
    let with_ib = |ib: &str| {
        dyr.replacen(
            ieeest,
            &format!("      3 'IEEEST' 1          3 {ib:>12} "),
            1,
        )
    };
    let remote =
        "IEEEST record for bus 3 id '1' (machine G3): ieeest ib = 5: a remote bus is not modelled";
    let imp = import_with_dyr("ib5.dyr", &with_ib("5")).unwrap();
    let w: Vec<&String> = imp
        .warnings
        .iter()
        .filter(|w| w.contains("remote bus"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", imp.warnings);
    assert!(
        w[0].contains("ib5.dyr:35: ") && w[0].contains(remote),
        "{}",
        w[0]
    );
    for (file, ib) in [("ib0.dyr", "0"), ("ib3.dyr", "3")] {
        let imp = import_with_dyr(file, &with_ib(ib)).unwrap();
        assert!(
            !imp.warnings.iter().any(|w| w.contains("remote bus")),
            "IB = {ib}: {:?}",
            imp.warnings
        );
    }
    let e = import_with_dyr("ib25.dyr", &with_ib("2.5")).expect_err("IB = 2.5 refused");
    assert!(e.contains("ib25.dyr:35: IEEEST record for bus 3"), "{e}");
    assert!(
        e.contains("ieeest ib (value 2) = 2.5") && e.contains("must be a bus number"),
        "{e}"
    );
    let st2cut = "      2 'ST2CUT' 1          1            0            0 ";
    assert!(dyr.contains(st2cut));
    let bad = dyr.replacen(
        st2cut,
        "      2 'ST2CUT' 1          1            0            0            9 ",
        1,
    );
    let imp = import_with_dyr("st2cut_ib9.dyr", &bad).unwrap();
    assert!(
        imp.warnings
            .iter()
            .any(|w| w.contains("st2cut_ib9.dyr:19: ") && w.contains("st2cut ib_2 = 9")),
        "{:?}",
        imp.warnings
    );
}

/// A hand edit of a case's components is checked at load: unknown model (the known ones
/// listed), wrong role, unknown and missing parameters, a failed check, a stabilizer
/// without an exciter, each naming the machine and field with its line.
#[test]
fn edited_components_are_checked_at_load() {
    let text = std::fs::read_to_string(cases_dir().join("ieee14/ieee14.toml")).unwrap();
    let err = |t: &str| {
        Case::from_toml_str_checked(t)
            .expect_err("refused")
            .to_string()
    };
    let line_of = |t: &str, pat: &str| t.lines().position(|l| l == pat).unwrap() + 1;
    let t = text.replacen("model = \"esst3a\"", "model = \"esst9z\"", 1);
    let e = err(&t);
    let l = line_of(&t, "model = \"esst9z\"");
    assert!(
        e.contains(&format!(":{l}: machines[0].exciter.model = \"esst9z\": machine G1 exciter: unknown model (known exciters: ")),
        "{e}"
    );
    assert!(e.contains("esst3a") && e.contains("sexs"), "{e}");
    let t = text.replacen("model = \"esst3a\"", "model = \"tgov1\"", 1);
    let e = err(&t);
    assert!(e.contains("machines[0].exciter.model = \"tgov1\": machine G1 exciter: tgov1 is a governor model, not an exciter"), "{e}");
    let t = text.replacen("k_a = 20.0", "k_aa = 20.0", 1);
    let e = err(&t);
    assert!(
        e.contains(
            "machines[0].exciter.k_aa = 20: machine G1 exciter: esst3a has no parameter k_aa"
        ),
        "{e}"
    );
    assert!(
        e.contains("machines[0].exciter.k_a = missing: machine G1 exciter esst3a: required"),
        "{e}"
    );
    let t = text.replacen("k_a = 20.0", "k_a = -20.0", 1);
    let e = err(&t);
    let l = line_of(&t, "k_a = -20.0");
    assert!(
        e.contains(&format!(
            ":{l}: machines[0].exciter.k_a = -20: machine G1 exciter esst3a: must be positive"
        )),
        "{e}"
    );
    // G1 without its exciter keeps its stabilizer.
    let start = text.find("[machines.exciter]").unwrap();
    let end = start + text[start..].find("[machines.governor]").unwrap();
    let t = format!("{}{}", &text[..start], &text[end..]);
    let e = err(&t);
    assert!(
        e.contains(
            "machines[0].stabilizer = \"st2cut\": machine G1: a stabilizer needs an exciter"
        ),
        "{e}"
    );
}
