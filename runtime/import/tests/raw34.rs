//! PSS/E RAW revision 34, on files written by PSS/E 34.6 (`runtime/cases/raw34/`, as
//! distributed with GridCal; sources in `runtime/cases/README.md`): the records are read
//! with revision 34's layouts (the ACTIVSg2000 file against MATPOWER's version of the same
//! system, record by record), a file whose revision label does not match its layouts is
//! refused, and the records revision 34 adds (distributed generation behind a load,
//! system switching devices, multi-line impedance correction tables, substation data)
//! are read as PSS/E defines them, inserted into the IEEE 14 file.

use std::collections::HashMap;

use dfl_import::{ImportError, Network, Problem, SourceFormat, parse_matpower, parse_raw};

const IEEE14: &str = include_str!("../../cases/raw34/ieee-14-bus_d_rename_lodf.raw");
const A2K: &str = include_str!("../../cases/raw34/ACTIVSg2000_rename.raw");
const A2K_M: &str = include_str!("../../cases/activsg2000/case_ACTIVSg2000.m");
const WSCC9_RAW: &str = include_str!("../../cases/wscc9/wscc9_gencls.raw");

fn located(e: &ImportError) -> (&str, usize, &str, &str, &Problem) {
    match e {
        ImportError::At { at, problem } => (&at.file, at.line, &at.record, &at.field, &**problem),
        ImportError::Io { .. } => panic!("not located: {e}"),
    }
}

fn ieee14() -> Network {
    parse_raw(IEEE14, "ieee14_34.raw").unwrap_or_else(|e| panic!("{e}"))
}

/// `text` with `record` inserted after the line that starts with `after`.
fn insert_after(text: &str, after: &str, record: &str) -> String {
    let k = text.find(after).unwrap_or_else(|| panic!("no {after:?}"));
    let end = k + text[k..].find('\n').unwrap() + 1;
    format!("{}{record}\n{}", &text[..end], &text[end..])
}

fn warnings(net: &Network) -> String {
    net.warnings
        .iter()
        .map(|w| w.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn ieee14_revision_34_records() {
    let net = ieee14();
    assert_eq!(net.format, SourceFormat::PsseRaw { version: 34 });
    assert_eq!((net.base_mva, net.base_frequency_hz), (100.0, Some(60.0)));
    assert_eq!(
        net.title,
        "08/19/93 UW ARCHIVE           100.0  1962 W IEEE 14 BUS TES"
    );
    assert_eq!(net.buses.len(), 14);
    assert_eq!(net.generators.len(), 5);
    // 17 lines and 3 transformers; no switching devices in this file.
    assert_eq!(net.branches.len(), 20);
    assert_eq!(net.transformers.len(), 3);
    assert!(net.warnings.is_empty(), "{}", warnings(&net));
    let b14 = net.bus(14).unwrap();
    assert_eq!((b14.vm_pu, b14.va_deg), (1.03533, -16.9785));
    assert_eq!(b14.line, 37);
    assert_eq!((b14.pd_mw, b14.qd_mvar), (14.9, 5.0));
    assert_eq!(net.bus(9).unwrap().bs_mvar, 19.0);
    assert_eq!(net.bus(1).unwrap().kind, dfl_import::BusType::Slack);
    // Branch 1-2: R, X, B ahead of NAME and twelve ratings; the status after them.
    let b = &net.branches[0];
    assert_eq!(
        (b.from, b.to, b.r, b.x, b.b),
        (1, 2, 1.938e-2, 5.917e-2, 0.0528)
    );
    assert!(b.in_service && !b.transformer);
    // Transformer 5-6: ratio and phase shift from its third line (twelve ratings there).
    let t = net
        .branches
        .iter()
        .find(|b| (b.from, b.to) == (5, 6))
        .unwrap();
    assert!(t.transformer);
    assert_eq!((t.ratio, t.angle_deg, t.x), (0.87976, 2.541, 0.25202));
    let g6 = net.generators.iter().find(|g| g.bus == 6).unwrap();
    assert_eq!(
        (g6.qg_mvar, g6.qmax_mvar, g6.qmin_mvar, g6.vg_pu),
        (-6.0, 24.0, -6.0, 1.07)
    );
}

/// The ACTIVSg2000 file of revision 34 and MATPOWER's case of the same system (both from
/// Texas A&M's ACTIVSg2000) hold the same network: every bus's type and load and every
/// in-service branch's impedance, tap and shift (and a line's charging), to the files'
/// printed digits. (Their
/// operating points differ: the switched shunts' settings, and so the stored voltages.)
#[test]
fn activsg2000_revision_34_is_matpowers_network() {
    let raw = parse_raw(A2K, "ACTIVSg2000_rename.raw").unwrap_or_else(|e| panic!("{e}"));
    let m = parse_matpower(A2K_M, "case_ACTIVSg2000.m").unwrap();
    assert_eq!(raw.format, SourceFormat::PsseRaw { version: 34 });
    assert_eq!((raw.buses.len(), m.buses.len()), (2000, 2000));
    assert_eq!(raw.generators.len(), m.generators.len());
    assert_eq!((raw.branches.len(), m.branches.len()), (3206, 3206));
    assert_eq!(raw.transformers.len(), 861);
    let by_number: HashMap<i64, &dfl_import::Bus> = m.buses.iter().map(|b| (b.number, b)).collect();
    let (mut dv, mut dp, mut ds) = (0.0_f64, 0.0_f64, 0.0_f64);
    for b in &raw.buses {
        let o = by_number[&b.number];
        assert_eq!(b.kind, o.kind, "bus {}", b.number);
        dv = dv.max((b.vm_pu - o.vm_pu).abs());
        dp = dp.max((b.pd_mw - o.pd_mw).abs().max((b.qd_mvar - o.qd_mvar).abs()));
        ds = ds.max((b.gs_mw - o.gs_mw).abs().max((b.bs_mvar - o.bs_mvar).abs()));
    }
    println!("buses: max |dload| {dp:.1e}; (operating point) |dshunt| {ds:.1e}, |dVM| {dv:.1e}");
    // Loads printed with 3 decimals in the RAW file.
    assert!(dp < 6e-3, "{dp}");
    // In-service branches by their end buses (either way round) and circuit order.
    let key = |b: &dfl_import::Branch| (b.from.min(b.to), b.from.max(b.to));
    let mut of_m: HashMap<(i64, i64), Vec<&dfl_import::Branch>> = HashMap::new();
    for b in m.branches.iter().filter(|b| b.in_service) {
        of_m.entry(key(b)).or_default().push(b);
    }
    let mut worst = 0.0_f64;
    let mut matched = 0;
    for b in raw.branches.iter().filter(|b| b.in_service) {
        let cands = of_m
            .get(&key(b))
            .unwrap_or_else(|| panic!("branch {}-{}", b.from, b.to));
        let d = cands
            .iter()
            .map(|o| {
                // (A transformer's charging is its MAG2 in the RAW file, a bus shunt.)
                let db = if b.transformer {
                    0.0
                } else {
                    (b.b - o.b).abs()
                };
                (b.r - o.r)
                    .abs()
                    .max((b.x - o.x).abs())
                    .max(db)
                    .max((b.ratio - o.ratio).abs())
                    .max((b.angle_deg - o.angle_deg).abs())
            })
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
        matched += 1;
    }
    println!("{matched} in-service branches: max |d(r, x, b, ratio, angle)| {worst:.1e}");
    assert_eq!(matched, m.branches.iter().filter(|b| b.in_service).count());
    assert!(worst < 1e-5, "{worst}");
    for (g, o) in raw.generators.iter().zip(&m.generators) {
        assert_eq!((g.bus, g.in_service), (o.bus, o.in_service));
    }
}

#[test]
fn a_revision_label_that_does_not_match_the_layouts_is_refused() {
    // A revision 34 file labelled 33: its system-wide data are not bus records.
    let bad = IEEE14.replace("0,   100.00, 34,", "0,   100.00, 33,");
    let e = parse_raw(&bad, "bad.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.raw:5: bus record, field I: 'GENERAL' is not a number"
    );
    // A revision 33 file labelled 34: no system-wide data before its buses.
    let bad = WSCC9_RAW.replace("0, 100.00, 33, 0, 1, 60.00", "0, 100.00, 34, 0, 1, 60.00");
    let e = parse_raw(&bad, "old.raw").unwrap_err();
    let (file, line, record, _, _) = located(&e);
    assert_eq!((file, line, record), ("old.raw", 4, "system-wide data"));
    assert!(
        e.to_string().contains("is the file of an older revision?"),
        "{e}"
    );
    let bad = IEEE14.replace("0,   100.00, 34,", "0,   100.00, 35,");
    assert_eq!(
        parse_raw(&bad, "new.raw").unwrap_err().to_string(),
        "new.raw:2: case identification record, field REV: PSS/E revision 35; revisions 32, 33 and 34 are supported"
    );
}

#[test]
fn system_wide_records_unknown_by_name_are_skipped_with_a_warning() {
    let text = insert_after(IEEE14, "TYSL,", "FUTURE, X=1");
    let net = parse_raw(&text, "x.raw").unwrap();
    assert_eq!(
        warnings(&net),
        "x.raw:10: system-wide data record 'FUTURE' not known: skipped"
    );
    assert_eq!(net.buses.len(), 14);
    let text = insert_after(IEEE14, "TYSL,", "1.5, 2");
    let e = parse_raw(&text, "x.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "x.raw:10: system-wide data record, field first field: '1.5' is out of range: a record name (GENERAL, GAUSS, NEWTON, ADJUST, TYSL, SOLVER, RATING)"
    );
}

#[test]
fn distributed_generation_is_netted_from_its_load_when_in_service() {
    let load3 = "     3,'1 ',   1,   1,   1,    94.200,    19.000,     0.000,     0.000,     0.000,     0.000,   1,    1,  0,     0.000,     0.000,   0";
    let with = |dg: &str| IEEE14.replace(load3, &load3.replace("     0.000,     0.000,   0", dg));
    let net = parse_raw(&with("    10.000,     4.000,   1"), "dg.raw").unwrap();
    let b3 = net.bus(3).unwrap();
    assert!((b3.pd_mw - 84.2).abs() < 1e-12 && (b3.qd_mvar - 15.0).abs() < 1e-12);
    // DGENF = 0: out of service, the load as written.
    let net = parse_raw(&with("    10.000,     4.000,   0"), "dg.raw").unwrap();
    assert_eq!(net.bus(3).unwrap().pd_mw, 94.2);
    let e = parse_raw(&with("    10.000,     4.000,   2"), "dg.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "dg.raw:41: load record, field DGENF: '2' is out of range: one of [0, 1]"
    );
}

#[test]
fn system_switching_devices_are_lines_of_their_reactance() {
    let dev = |x: &str, stat: &str| {
        format!(
            "     4,     5,'@1', {x},    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00, {stat},    1,    2,    2,'BREAKER 4-5'"
        )
    };
    let at = "@!   I,     J,'CKT',          X,";
    let net = parse_raw(&insert_after(IEEE14, at, &dev("2.00000E-4", "1")), "sw.raw").unwrap();
    assert_eq!(net.branches.len(), 21);
    let s = net.branches.iter().find(|b| b.circuit == "@1").unwrap();
    assert_eq!((s.from, s.to, s.r, s.x, s.b), (4, 5, 0.0, 2e-4, 0.0));
    assert!(s.in_service && !s.transformer);
    assert_eq!(s.line, 82);
    assert!(
        warnings(&net).starts_with(
            "sw.raw:82: 1 system switching device(s) in service imported as lines of their reactance X"
        ),
        "{}",
        warnings(&net)
    );
    // Open: out of service, no warning.
    let net = parse_raw(&insert_after(IEEE14, at, &dev("2.00000E-4", "0")), "sw.raw").unwrap();
    assert!(
        !net.branches
            .iter()
            .find(|b| b.circuit == "@1")
            .unwrap()
            .in_service
    );
    assert!(net.warnings.is_empty(), "{}", warnings(&net));
    let e = parse_raw(&insert_after(IEEE14, at, &dev("0.0", "1")), "sw.raw").unwrap_err();
    assert!(
        e.to_string().starts_with(
            "sw.raw:82: system switching device record, field X: '0.0' is out of range: a nonzero reactance"
        ),
        "{e}"
    );
}

/// Revision 34's impedance correction tables go on over several lines, and a line of
/// the table can begin with the point `0, 0, 0` that ends it: that line is not the
/// section's end, and the sections after it (a switched shunt here) are read in place.
#[test]
fn multi_line_impedance_correction_tables_keep_the_sections_in_place() {
    let six = " 1, 0.90, 1.05, 0.0, 0.95, 1.02, 0.0, 1.00, 1.00, 0.0, 1.05, 1.02, 0.0, 1.10, 1.05, 0.0, 1.15, 1.08, 0.0\n 0.00000, 0.00000, 0.00000";
    let two_lines = " 2, -30.0, 1.1, 0.0, -15.0, 1.05, 0.0, 0.0, 1.0, 0.0, 15.0, 1.05, 0.0, 30.0, 1.1, 0.0, 45.0, 1.2, 0.0\n 60.0, 1.3, 0.0, 0.0, 0.0, 0.0";
    let text = insert_after(IEEE14, "@!      ...", &format!("{six}\n{two_lines}"));
    let shunt =
        "     14,  1,  0,  1,1.04500,0.95500,   14,  100.0,'            ',   7.00, 1,   7.00";
    let text = insert_after(&text, "@!  I,MODSW,", shunt);
    let net = parse_raw(&text, "tab.raw").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(net.bus(14).unwrap().bs_mvar, 7.0);
    assert_eq!(
        warnings(&net),
        "tab.raw:137: switched shunt at bus 14: imported as a fixed susceptance of BINIT = 7 Mvar (its voltage control is not modelled)"
    );
    // A table cut by the end of the section's data: the record's line is named.
    let text = insert_after(IEEE14, "@!      ...", " 3, 0.9, 1.1, 0.0, 1.1");
    let e = parse_raw(&text, "tab.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "tab.raw:114: impedance correction table record: the section ends inside this impedance correction table (no point 0, 0, 0 ends it)"
    );
    // Transformers that refer to a table (4-7 and 4-9 here, whose third lines read
    // alike): warned about, their impedance as written.
    let text = IEEE14.replace(
        " 1.50000, 0.51000, 1.50000, 0.51000, 159, 0,",
        " 1.50000, 0.51000, 1.50000, 0.51000, 159, 1,",
    );
    let net = parse_raw(&text, "tab.raw").unwrap();
    assert_eq!(
        warnings(&net),
        "tab.raw:90: transformer 4-7 '1': impedance correction table TAB1 = 1 not applied (its impedance imported as written)\n\
         tab.raw:94: transformer 4-9 '1': impedance correction table TAB1 = 1 not applied (its impedance imported as written)"
    );
}

/// A GNE record's lines of reals can begin with `0.0`; a substation's node, switching
/// device and terminal data each end with their own `0` record. Neither ends its
/// section early: the induction machine record after the GNE device is counted in its
/// own section, and the substation is reported with its open switching device.
#[test]
fn gne_devices_and_substations_are_read_record_by_record() {
    let gne = "'GNE1', 'MYMODEL', 1, 14, 12, 1, 0\n 1, 1, 14\n 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0\n 0.0, 1.0\n 7";
    let text = insert_after(IEEE14, "@! CHAR1...", gne);
    let im = "    14,'1 ',1,1,2,   1,   1,   1,1,1,  10.000,   0.138,1, 1.0000,   1.000";
    let text = insert_after(&text, "@!   I,'ID',ST,SC,DC,", im);
    let sub = "     1,'SUB 14', 0.0, 0.0, 0.1\n     1,'N1', 14, 1\n     2,'N2', 14, 1\n     0 / END OF SUBSTATION NODE DATA\n     1,  2, '1 ','', 2, 0, 1, 0.0001\n     0 / END OF SUBSTATION SWITCHING DEVICE DATA\n    14,  1, 'L', '1 '\n     0 / END OF SUBSTATION TERMINAL DATA";
    let text = insert_after(
        &text,
        "0 / END OF INDUCTION MACHINE DATA, BEGIN SUBSTATION DATA",
        sub,
    );
    let net = parse_raw(&text, "gne.raw").unwrap_or_else(|e| panic!("{e}"));
    let w = warnings(&net);
    assert!(
        w.contains("gne.raw:139: 1 gne device record(s) not imported"),
        "{w}"
    );
    assert!(
        w.contains("gne.raw:146: 1 induction machine record(s) not imported"),
        "{w}"
    );
    assert!(
        w.contains("gne.raw:148: 1 substation(s) with 2 node(s) and 1 switching device(s), 1 of them open: node-breaker data not imported"),
        "{w}"
    );
    assert_eq!(net.warnings.len(), 3, "{w}");
    // A file that ends inside a substation's terminal data.
    let end = text.find("    14,  1, 'L', '1 '").unwrap();
    let cut = &text[..end + text[end..].find('\n').unwrap() + 1];
    let e = parse_raw(cut, "gne.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "gne.raw:154: substation terminal record: the substation terminal data of the substation on line 148 have no terminating 0 record"
    );
}

#[test]
fn a_renewable_machine_whose_q_follows_from_wpf_is_warned_about() {
    let g = "     8,'1 ',     0.000,    19.281,    24.000,    -6.000,1.09000,     8,    25.000, 0.00000E+0, 1.00000E+0, 0.00000E+0, 0.00000E+0,1.00000,1,  100.0, 10000.000,-10000.000,   1,1.0000";
    let text = IEEE14.replace(g, &format!("{g},   0,1.0,   0,1.0,   0,1.0, 2, 0.95"));
    let net = parse_raw(&text, "w.raw").unwrap();
    assert_eq!(
        warnings(&net),
        "w.raw:60: generator at bus 8 id '1': WMOD = 2 (reactive power from WPF = 0.95) not modelled: QT, QB and QG imported as written"
    );
    assert_eq!(net.generators[4].qmax_mvar, 24.0);
}
