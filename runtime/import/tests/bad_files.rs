//! Bad files give an error naming the file, the line and the field, and the value.

use dfl_import::{ImportError, Problem, match_machines, parse_dyr, parse_matpower, parse_raw};

const WSCC9_RAW: &str = include_str!("../../cases/wscc9/wscc9_gencls.raw");
const WSCC9_M: &str = include_str!("../../cases/wscc9/wscc9_gencls.m");
const WSCC9_DYR: &str = include_str!("../../cases/wscc9/wscc9_gencls.dyr");

fn located(e: &ImportError) -> (&str, usize, &str, &str, &Problem) {
    match e {
        ImportError::At { at, problem } => (&at.file, at.line, &at.record, &at.field, &**problem),
        ImportError::Io { .. } => panic!("not located: {e}"),
    }
}

#[test]
fn truncated_raw_names_the_section_and_line() {
    // Cut inside the generator data (after its second record).
    let cut: String = WSCC9_RAW
        .lines()
        .take(20)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = parse_raw(&cut, "cut.raw").unwrap_err();
    let (file, line, record, _, problem) = located(&e);
    assert_eq!((file, line, record), ("cut.raw", 20, "generator"));
    assert!(matches!(problem, Problem::Truncated { .. }));
    assert_eq!(
        e.to_string(),
        "cut.raw:20: generator record: the file ends inside the generator section (no terminating 0 record)"
    );
    // Cut inside a four-line transformer record.
    let cut: String = WSCC9_RAW
        .lines()
        .take(32)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = parse_raw(&cut, "cut.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cut.raw:30: transformer record: the file ends inside this 4-line record"
    );
}

#[test]
fn raw_non_number_names_field_and_value() {
    let bad = WSCC9_RAW.replace("2, '1 ', 163, 4.903196473", "2, '1 ', 16x3, 4.903196473");
    let e = parse_raw(&bad, "bad.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.raw:20: generator record, field PG: '16x3' is not a number"
    );
    let bad = WSCC9_RAW.replace("0, 100.00, 33, 0, 1, 60.00", "0, 100.00, 31, 0, 1, 60.00");
    let e = parse_raw(&bad, "old.raw").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("old.raw:1: case identification record, field REV: PSS/E revision 31"),
        "{e}"
    );
    let bad = WSCC9_RAW.replace("5, '1 ', 1, 1, 1, 125, 50", "55, '1 ', 1, 1, 1, 125, 50");
    let e = parse_raw(&bad, "bad.raw").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.raw:14: load record, field I: bus 55 is not in bad.raw"
    );
}

#[test]
fn dyr_record_for_a_missing_bus() {
    let net = parse_raw(WSCC9_RAW, "wscc9.raw").unwrap();
    let dyr = parse_dyr(&WSCC9_DYR.replace("3 'GENCLS'", "30 'GENCLS'"), "wscc9.dyr").unwrap();
    let e = match_machines(&net, &dyr).unwrap_err();
    assert_eq!(
        e.to_string(),
        "wscc9.dyr:3: GENCLS record, field IBUS: bus 30 is not in wscc9.raw"
    );
    // A bus without that generator id.
    let dyr = parse_dyr(
        &WSCC9_DYR.replace("3 'GENCLS' 1", "3 'GENCLS' 2"),
        "wscc9.dyr",
    )
    .unwrap();
    let e = match_machines(&net, &dyr).unwrap_err();
    assert_eq!(
        e.to_string(),
        "wscc9.dyr:3: GENCLS record, field ID: no in-service generator at bus 3 with id '2' in wscc9.raw"
    );
    // A non-number parameter, a wrong parameter count, an unterminated record.
    let e = parse_dyr("1 'GENCLS' 1 2.x3 0 /\n", "a.dyr").unwrap_err();
    assert_eq!(
        e.to_string(),
        "a.dyr:1: GENCLS record, field H: '2.x3' is not a number"
    );
    let e = parse_dyr("1 'GENCLS' 1 2.3 /\n", "a.dyr").unwrap_err();
    assert!(
        e.to_string().starts_with(
            "a.dyr:1: GENCLS record: GENCLS at bus 1 id '1' has 1 parameters, expected 2"
        ),
        "{e}"
    );
    let e = parse_dyr("1 'GENCLS' 1 3 0 /\n2 'GENROU' 1 1 2\n 3 4\n", "a.dyr").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("a.dyr:2: DYR 'GENROU' record: the file ends inside this record"),
        "{e}"
    );
}

#[test]
fn matpower_wrong_column_count_and_non_number() {
    let bad = WSCC9_M.replace(
        "\t2\t2\t0\t0\t0\t0\t1\t1.025\t9.35067113\t18\t1\t1.1\t0.9;",
        "\t2\t2\t0\t0\t0\t0\t1\t1.025\t9.35067113\t18\t1\t1.1;",
    );
    let e = parse_matpower(&bad, "bad.m").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.m:10: mpc.bus record: the row has 12 columns, expected 13 or 17"
    );
    let bad = WSCC9_M.replace("\t163\t4.903196473", "\t1,63\t4.903196473");
    let e = parse_matpower(&bad, "bad.m").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("bad.m:23: mpc.gen record: the row has 11 columns"),
        "{e}"
    );
    let bad = WSCC9_M.replace("\t0.0119\t0.1008", "\t0.0119\t0.1O08");
    let e = parse_matpower(&bad, "bad.m").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.m:34: mpc.branch record, field column 4 (x): '0.1O08' is not a number"
    );
    let bad = WSCC9_M.replace("mpc.version = '2';", "mpc.version = '1';");
    let e = parse_matpower(&bad, "v1.m").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("v1.m:4: mpc.version record: MATPOWER case format version '1'"),
        "{e}"
    );
    let cut = &WSCC9_M[..WSCC9_M.rfind("];").unwrap()];
    let e = parse_matpower(cut, "cut.m").unwrap_err();
    assert_eq!(
        e.to_string(),
        "cut.m:28: mpc.branch record: the file ends before this matrix's closing ']'"
    );
}

/// What distributed MATPOWER files carry reads as MATPOWER defines it: `mBase = 0` is
/// the system base with a warning naming the line, the fuel of each generator from
/// `mpc.genfuel`, a series capacitor's negative reactance kept.
#[test]
fn matpower_as_distributed_mbase_zero_fuel_series_capacitor() {
    let text = include_str!("files/three_bus_as_distributed.m");
    let net = parse_matpower(text, "three_bus_as_distributed.m").unwrap();
    assert_eq!(net.generators[1].mbase_mva, 100.0);
    let w: Vec<String> = net.warnings.iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter().any(|w| w
            .starts_with("three_bus_as_distributed.m:23: mpc.gen: generator at bus 2: mBase = 0")),
        "{w:?}"
    );
    let fuels: Vec<Option<&str>> = net.generators.iter().map(|g| g.fuel.as_deref()).collect();
    assert_eq!(
        fuels,
        [Some("coal"), Some("hydro"), Some("wind"), Some("solar")]
    );
    assert_eq!(net.branches[3].x, -0.02);
    // A genfuel list of the wrong length is not used, with a warning.
    let short = text.replace("\t'wind';\n", "");
    let net = parse_matpower(&short, "short.m").unwrap();
    assert!(net.generators.iter().all(|g| g.fuel.is_none()));
    assert!(
        net.warnings.iter().any(|w| w
            .message
            .contains("mpc.genfuel has 3 entries for 4 generators")),
        "{:?}",
        net.warnings
    );
}
