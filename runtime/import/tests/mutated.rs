//! The shipped source files, mutated (lines deleted, duplicated, cut, fields replaced by
//! garbage or numbers): parsing never panics, and every error names the file and a line
//! inside it (or one past its end). Honours `PROPTEST_CASES` (default 64).

use dfl_import::{ImportError, match_machines, parse_dyr, parse_matpower, parse_raw};
use proptest::prelude::*;

const FILES: [(&str, &str); 10] = [
    (
        "three_bus_as_distributed.m",
        include_str!("files/three_bus_as_distributed.m"),
    ),
    (
        "wscc9_gencls.raw",
        include_str!("../../cases/wscc9/wscc9_gencls.raw"),
    ),
    (
        "wscc9_gencls.m",
        include_str!("../../cases/wscc9/wscc9_gencls.m"),
    ),
    (
        "wscc9_gencls.dyr",
        include_str!("../../cases/wscc9/wscc9_gencls.dyr"),
    ),
    ("kundur.raw", include_str!("../../cases/kundur/kundur.raw")),
    (
        "kundur_full.dyr",
        include_str!("../../cases/kundur/kundur_full.dyr"),
    ),
    (
        "ieee39_gencls.raw",
        include_str!("../../cases/ieee39/ieee39_gencls.raw"),
    ),
    (
        "ieee39_gencls.m",
        include_str!("../../cases/ieee39/ieee39_gencls.m"),
    ),
    (
        "ieee39_genrou.dyr",
        include_str!("../../cases/ieee39/ieee39_genrou.dyr"),
    ),
    (
        "ieee-14-bus_d_rename_lodf.raw",
        include_str!("../../cases/raw34/ieee-14-bus_d_rename_lodf.raw"),
    ),
];

/// 64 cases unless `PROPTEST_CASES` asks for another number.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64)
}

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    DuplicateLine(usize),
    /// Keep the first `n` bytes (at a char boundary at or before).
    Truncate(usize),
    /// Replace the k-th field of a line (split at commas/blanks) by this text.
    Field(usize, usize, String),
    InsertLine(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let token = prop_oneof![
        Just("".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("Q".to_string()),
        Just("/".to_string()),
        Just("'".to_string()),
        Just("nan".to_string()),
        Just("1e400".to_string()),
        Just("];".to_string()),
        "[a-z0-9.,;'/ ]{0,8}",
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 0usize..20, token.clone()).prop_map(|(l, k, t)| Mutation::Field(l, k, t)),
        (any::<usize>(), token).prop_map(|(l, t)| Mutation::InsertLine(l, t)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in muts {
        let n = lines.len().max(1);
        match m {
            Mutation::DeleteLine(i) if !lines.is_empty() => {
                lines.remove(i % n);
            }
            Mutation::DuplicateLine(i) if !lines.is_empty() => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            Mutation::Truncate(b) => {
                let joined = lines.join("\n");
                let mut cut = b % (joined.len() + 1);
                while !joined.is_char_boundary(cut) {
                    cut -= 1;
                }
                lines = joined[..cut].lines().map(str::to_string).collect();
            }
            Mutation::Field(i, k, t) if !lines.is_empty() => {
                let l = &mut lines[i % n];
                let mut parts: Vec<String> = l.split(',').map(str::to_string).collect();
                if parts.len() == 1 {
                    parts = l.split_whitespace().map(str::to_string).collect();
                }
                if !parts.is_empty() {
                    let j = k % parts.len();
                    parts[j] = t.clone();
                    *l = parts.join(", ");
                }
            }
            Mutation::InsertLine(i, t) => {
                lines.insert(i % (lines.len() + 1), t.clone());
            }
            _ => {}
        }
    }
    lines.join("\n") + "\n"
}

fn check_located(e: &ImportError, file: &str, text: &str) -> Result<(), TestCaseError> {
    let at = e
        .location()
        .ok_or_else(|| TestCaseError::fail(format!("error without a location: {e}")))?;
    prop_assert_eq!(&at.file, file);
    let n = text.lines().count();
    prop_assert!(
        at.line >= 1 && at.line <= n + 1,
        "line {} of {}: {}",
        at.line,
        n,
        e
    );
    let shown = e.to_string();
    prop_assert!(
        shown.starts_with(&format!("{file}:{}:", at.line)),
        "{}",
        shown
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_source_files_never_panic_and_errors_name_a_line(
        which in 0usize..FILES.len(),
        muts in prop::collection::vec(mutation(), 1..4),
    ) {
        let (name, original) = FILES[which];
        let text = apply(original, &muts);
        if name.ends_with(".dyr") {
            match parse_dyr(&text, name) {
                Ok(dyr) => {
                    // Bind to the unmutated network of the same system.
                    let raw = FILES.iter().find(|(n, _)| n.ends_with(".raw") && n[..3] == name[..3]).unwrap();
                    let net = parse_raw(raw.1, raw.0).unwrap();
                    if let Err(e) = match_machines(&net, &dyr) {
                        check_located(&e, name, &text)?;
                    }
                }
                Err(e) => check_located(&e, name, &text)?,
            }
        } else {
            let parsed = if name.ends_with(".m") { parse_matpower(&text, name) } else { parse_raw(&text, name) };
            if let Err(e) = parsed {
                check_located(&e, name, &text)?;
            }
        }
    }
}

#[test]
fn proptest_cases_default_is_64() {
    if std::env::var_os("PROPTEST_CASES").is_none() {
        assert_eq!(cases(), 64);
    }
}
