//! Every source file shipped in `runtime/cases/*/` (the public benchmark systems, see
//! `runtime/cases/README.md`) parses; the RAW and MATPOWER versions of the same system agree
//! record by record; the DYR records bind to their generators; skipped records are warned
//! about by name.

use std::path::{Path, PathBuf};

use dfl_import::{MachineModel, Network, match_machines, read_dyr, read_network};

/// The systems shipped in `runtime/cases/`, one directory each.
const SYSTEMS: [&str; 5] = ["wscc9", "kundur", "ieee39", "ieee14", "raw34"];

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases")
}

/// A shipped source file by name: `runtime/cases/<system>/<name>`, the system being the
/// name's stem up to its first `_` (`ieee39_genrou.dyr` -> `ieee39/`).
fn shipped(name: &str) -> PathBuf {
    let stem = Path::new(name).file_stem().unwrap().to_str().unwrap();
    let system = stem.split('_').next().unwrap();
    cases_dir().join(system).join(name)
}

#[test]
fn every_shipped_file_parses() {
    let mut names: Vec<PathBuf> = SYSTEMS
        .iter()
        .flat_map(|system| std::fs::read_dir(cases_dir().join(system)).unwrap())
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    let mut seen = 0;
    for path in &names {
        match path.extension().and_then(|e| e.to_str()) {
            Some("m") | Some("raw") => {
                let net = read_network(path).unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    !net.buses.is_empty() && !net.generators.is_empty(),
                    "{path:?}"
                );
                assert!(!net.branches.is_empty());
                seen += 1;
            }
            Some("dyr") => {
                let dyr = read_dyr(path).unwrap_or_else(|e| panic!("{e}"));
                assert!(!dyr.machines.is_empty(), "{path:?}");
                // Bind to the system's RAW file (`ieee39_genrou.dyr` -> `ieee39_gencls.raw`).
                let stem = path.file_stem().unwrap().to_str().unwrap();
                let system = stem.split('_').next().unwrap();
                let raw = names
                    .iter()
                    .find(|p| {
                        p.extension().is_some_and(|e| e == "raw")
                            && p.file_stem().unwrap().to_str().unwrap().starts_with(system)
                    })
                    .unwrap_or_else(|| panic!("no RAW file for {path:?}"));
                let net = read_network(raw).unwrap();
                let by_gen = match_machines(&net, &dyr).unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    by_gen.iter().all(Option::is_some),
                    "{path:?}: a generator without a model"
                );
                seen += 1;
            }
            _ => {}
        }
    }
    assert_eq!(seen, 21, "files read in {}", cases_dir().display());
}

#[test]
fn wscc9_raw_header_and_records() {
    let net = read_network(&shipped("wscc9_gencls.raw")).unwrap();
    assert_eq!(
        net.format,
        dfl_import::SourceFormat::PsseRaw { version: 33 }
    );
    assert_eq!(net.base_mva, 100.0);
    assert_eq!(net.base_frequency_hz, Some(60.0));
    assert_eq!(
        (net.buses.len(), net.generators.len(), net.branches.len()),
        (9, 3, 9)
    );
    assert_eq!(net.transformers.len(), 3);
    let b5 = net.bus(5).unwrap();
    assert_eq!((b5.pd_mw, b5.qd_mvar, b5.base_kv), (125.0, 50.0, 230.0));
    assert_eq!(b5.vm_pu, 0.9997231181);
    assert_eq!(net.bus(1).unwrap().kind, dfl_import::BusType::Slack);
    let g2 = &net.generators[1];
    assert_eq!(
        (g2.bus, g2.id.as_str(), g2.pg_mw, g2.vg_pu),
        (2, "1", 163.0, 1.025)
    );
    assert_eq!(g2.zsource, Some((0.0, 0.1198)));
    assert_eq!(g2.mbase_mva, 100.0);
    let t = net
        .branches
        .iter()
        .find(|b| (b.from, b.to) == (4, 1))
        .unwrap();
    assert!(t.transformer);
    assert_eq!((t.x, t.ratio, t.angle_deg), (0.0576, 1.0, 0.0));
    // The file's header line: no warnings for this clean file.
    assert!(net.warnings.is_empty(), "{:?}", net.warnings);
}

/// The same system written as RAW and as MATPOWER reads into the same network.
fn assert_same_network(raw: &Network, m: &Network) {
    assert_eq!(raw.base_mva, m.base_mva);
    assert_eq!(raw.buses.len(), m.buses.len());
    for (a, b) in raw.buses.iter().zip(&m.buses) {
        assert_eq!(a.number, b.number);
        assert_eq!(a.kind, b.kind, "bus {}", a.number);
        for (x, y, what) in [
            (a.pd_mw, b.pd_mw, "Pd"),
            (a.qd_mvar, b.qd_mvar, "Qd"),
            (a.gs_mw, b.gs_mw, "Gs"),
            (a.bs_mvar, b.bs_mvar, "Bs"),
            (a.vm_pu, b.vm_pu, "Vm"),
            (a.va_deg, b.va_deg, "Va"),
            (a.base_kv, b.base_kv, "baseKV"),
        ] {
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                "bus {} {what}: {x} vs {y}",
                a.number
            );
        }
    }
    assert_eq!(raw.generators.len(), m.generators.len());
    for (a, b) in raw.generators.iter().zip(&m.generators) {
        assert_eq!((a.bus, &a.id, a.in_service), (b.bus, &b.id, b.in_service));
        assert_eq!(
            (a.pg_mw, a.qg_mvar, a.vg_pu, a.mbase_mva),
            (b.pg_mw, b.qg_mvar, b.vg_pu, b.mbase_mva)
        );
    }
    assert_eq!(raw.branches.len(), m.branches.len());
    for a in &raw.branches {
        let b = m
            .branches
            .iter()
            .find(|b| (b.from, b.to, &b.circuit) == (a.from, a.to, &a.circuit))
            .unwrap_or_else(|| panic!("branch {}-{} not in the MATPOWER file", a.from, a.to));
        for (x, y, what) in [
            (a.r, b.r, "r"),
            (a.x, b.x, "x"),
            (a.b, b.b, "b"),
            (a.ratio, b.ratio, "ratio"),
            (a.angle_deg, b.angle_deg, "angle"),
        ] {
            assert!(
                (x - y).abs() <= 1e-12,
                "branch {}-{} {what}: {x} vs {y}",
                a.from,
                a.to
            );
        }
        assert_eq!(a.in_service, b.in_service);
    }
}

#[test]
fn raw_and_matpower_versions_agree() {
    for system in ["wscc9_gencls", "ieee39_gencls"] {
        let raw = read_network(&shipped(&format!("{system}.raw"))).unwrap();
        let m = read_network(&shipped(&format!("{system}.m"))).unwrap();
        assert_eq!(m.base_frequency_hz, None);
        assert_same_network(&raw, &m);
    }
}

#[test]
fn dyr_machine_models_by_name_and_skipped_records_warned() {
    let dyr = read_dyr(&shipped("kundur_full.dyr")).unwrap();
    assert_eq!(dyr.machines.len(), 4);
    let MachineModel::Genrou(g) = &dyr.machines[2].model else {
        panic!("GENROU expected")
    };
    assert_eq!((dyr.machines[2].bus, dyr.machines[2].id.as_str()), (3, "1"));
    assert_eq!(
        (g.t_d0_prime, g.h, g.x_d, g.x_d_prime, g.x_l),
        (8.0, 6.175, 1.8, 0.3, 0.06)
    );
    assert_eq!(
        (g.t_q0_prime, g.x_q_prime, g.x_subtransient),
        (0.4, 0.55, 0.25)
    );
    // EXDC2 and TGOV1 per machine, and ANDES' line-toggle record: all named, none silent.
    let msgs: Vec<String> = dyr.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(msgs.len(), 9, "{msgs:#?}");
    assert!(
        msgs.iter()
            .any(|m| m.contains("EXDC2 (exciter) at bus 1 id '1'")),
        "{msgs:#?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.contains("TGOV1 (governor) at bus 4 id '1'")),
        "{msgs:#?}"
    );
    assert!(
        msgs.iter().any(|m| m.contains("'TOGGLE' for 'Line'")),
        "{msgs:#?}"
    );
    assert!(msgs[0].contains("kundur_full.dyr:"), "{}", msgs[0]);

    let ieee14 = read_dyr(&shipped("ieee14.dyr")).unwrap();
    let w: Vec<String> = ieee14.warnings.iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|m| m.contains("IEEEST (power system stabilizer) at bus 3 id '1'")),
        "{w:#?}"
    );

    let cls = read_dyr(&shipped("wscc9_gencls.dyr")).unwrap();
    assert_eq!(
        cls.machines
            .iter()
            .map(|m| m.model.parameters()[0].1)
            .collect::<Vec<_>>(),
        [23.64, 6.4, 3.01]
    );
    assert!(cls.warnings.is_empty());
}

#[test]
fn raw_v32_switched_shunts_and_parallel_circuits() {
    let k = read_network(&shipped("kundur.raw")).unwrap();
    assert_eq!(k.format, dfl_import::SourceFormat::PsseRaw { version: 32 });
    let circuits: Vec<&str> = k
        .branches
        .iter()
        .filter(|b| (b.from, b.to) == (7, 8))
        .map(|b| b.circuit.as_str())
        .collect();
    assert_eq!(circuits, ["1", "2", "3"]);
    // Transformer impedance on its 100 MVA winding base (CZ = 2) = the system base here.
    let t = k
        .branches
        .iter()
        .find(|b| (b.from, b.to) == (1, 5))
        .unwrap();
    assert_eq!((t.r, t.x), (1e-3, 1.2e-2));
    assert_eq!(k.generators[0].mbase_mva, 900.0);

    let n14 = read_network(&shipped("ieee14.raw")).unwrap();
    assert_eq!(n14.bus(9).unwrap().bs_mvar, 19.0);
    assert!(
        n14.warnings
            .iter()
            .any(|w| w.message.contains("switched shunt at bus 9"))
    );
    let t = n14
        .branches
        .iter()
        .find(|b| (b.from, b.to) == (4, 7))
        .unwrap();
    assert_eq!(t.ratio, 0.99677);
}
