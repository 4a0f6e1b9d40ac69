//! insta snapshots of the readable equations (`text` forms) of every model and law, one
//! snapshot per section of `generated/ir/report.json`. Review changes with `cargo insta review`.

use serde_json::Value;

fn s<'a>(v: &'a Value, k: &str) -> &'a str {
    v.get(k).and_then(Value::as_str).unwrap_or("")
}

fn render(section: &Value) -> String {
    let mut out = format!("{}\n", s(section, "title"));
    for eq in section
        .get("equations")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
    {
        let label = match s(eq, "label") {
            "" => "(derived)".to_string(),
            l => format!("({l})"),
        };
        out.push_str(&format!(
            "\n{label} {}\n    {}\n",
            s(eq, "name"),
            s(eq, "text")
        ));
        let note = s(eq, "note");
        if !note.is_empty() {
            out.push_str(&format!("    note: {note}\n"));
        }
    }
    out
}

#[test]
fn readable_equations() {
    let report = dfl_tests::report();
    let sections = report
        .get("sections")
        .and_then(Value::as_array)
        .cloned()
        .unwrap_or_default();
    let mut settings = insta::Settings::clone_current();
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        for section in &sections {
            let id = s(section, "id");
            assert!(!id.is_empty(), "report section without id");
            insta::assert_snapshot!(format!("equations__{id}"), render(section));
        }
    });
    // No snapshot left behind for a section that no longer exists.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let ids: Vec<String> = sections.iter().map(|x| s(x, "id").to_string()).collect();
    for e in std::fs::read_dir(&dir).into_iter().flatten() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if let Some(id) = name
            .strip_prefix("equations__")
            .and_then(|n| n.strip_suffix(".snap"))
        {
            assert!(
                ids.iter().any(|i| i == id),
                "stale snapshot tests/tests/snapshots/{name}: delete it"
            );
        }
    }
}
