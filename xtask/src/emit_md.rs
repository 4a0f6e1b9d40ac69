//! report.json -> `generated/derivations/*.md`.
//!
//! The renderer knows the schema of docs/ir.md and renders any extra fields generically,
//! so modelgen can extend the report without breaking generation.

use std::fmt::Write as _;

use anyhow::{Context, Result, ensure};
use serde_json::{Map, Value};

use crate::ir::GENERATED;

fn header(hash: &str) -> String {
    format!("<!-- {GENERATED} -->\n<!-- ir-sha256: {hash} -->\n")
}

fn str_field<'a>(m: &'a Map<String, Value>, k: &str) -> Option<&'a str> {
    m.get(k)
        .and_then(Value::as_str)
        .filter(|s| !s.trim().is_empty())
}

/// Inline rendering of a scalar for prose.
fn scalar_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "-".to_string(),
        other => other.to_string(),
    }
}

/// One `$$ ... $$` block; the seed label goes inside, as printed in the seed.
fn math_block(out: &mut String, latex: &str, label: Option<&str>) {
    let latex = latex.trim();
    out.push_str("$$\n");
    out.push_str(latex);
    if let Some(l) = label {
        write!(out, " \\qquad ({l})").unwrap();
    }
    out.push_str("\n$$\n\n");
}

fn render_equation(out: &mut String, eq: &Value) -> Result<()> {
    let m = eq.as_object().context("an equation must be an object")?;
    let label = str_field(m, "label");
    let name = str_field(m, "name");
    let mut title = String::new();
    match label {
        Some(l) => write!(title, "**{}**", label_text(l)).unwrap(),
        None => title.push_str("**(derived)**"),
    }
    if let Some(n) = name {
        write!(title, " `{n}`").unwrap();
    }
    out.push_str(&title);
    out.push_str("\n\n");
    if let Some(latex) = str_field(m, "latex") {
        // The seed's own numbering goes into the block, as printed in the seed.
        math_block(
            out,
            latex,
            label.filter(|l| l.starts_with(|c: char| c.is_ascii_digit())),
        );
    }
    if let Some(note) = str_field(m, "note") {
        out.push_str(note.trim());
        out.push_str("\n\n");
    }
    render_extra(out, m, &["label", "name", "latex", "text", "note"], 4);
    Ok(())
}

/// Renders fields not in `known` generically (sorted by their order in the report).
fn render_extra(out: &mut String, m: &Map<String, Value>, known: &[&str], heading: usize) {
    for (k, v) in m {
        if known.contains(&k.as_str()) {
            continue;
        }
        match v {
            Value::Array(a) if a.is_empty() => {}
            Value::Array(a) => {
                writeln!(out, "{} {k}\n", "#".repeat(heading)).unwrap();
                for item in a {
                    match item {
                        Value::Object(o) if o.contains_key("latex") => {
                            let _ = render_equation(out, item);
                        }
                        Value::Object(_) | Value::Array(_) => {
                            writeln!(out, "- `{}`", item).unwrap();
                        }
                        s => writeln!(out, "- {}", scalar_text(s)).unwrap(),
                    }
                }
                out.push('\n');
            }
            Value::Object(o) => {
                writeln!(out, "{} {k}\n", "#".repeat(heading)).unwrap();
                for (kk, vv) in o {
                    let t = if vv.is_array() || vv.is_object() {
                        format!("`{vv}`")
                    } else {
                        scalar_text(vv)
                    };
                    writeln!(out, "- **{kk}**: {t}").unwrap();
                }
                out.push('\n');
            }
            Value::String(s) if s.trim().is_empty() => {}
            s => writeln!(out, "**{k}**: {}\n", scalar_text(s)).unwrap(),
        }
    }
}

fn check_file_id(id: &str) -> Result<()> {
    ensure!(
        !id.is_empty()
            && id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'),
        "section id `{id}` must be [A-Za-z0-9_-]+ (it names a file)"
    );
    ensure!(
        !matches!(id.to_ascii_lowercase().as_str(), "readme" | "errata"),
        "section id `{id}` is reserved"
    );
    Ok(())
}

fn render_section(s: &Map<String, Value>, hash: &str) -> Result<String> {
    let mut out = header(hash);
    let id = str_field(s, "id").context("section without id")?;
    let title = str_field(s, "title").unwrap_or(id);
    write!(out, "\n# {title}\n\n").unwrap();
    if let Some(intro) = str_field(s, "intro") {
        out.push_str(intro.trim());
        out.push_str("\n\n");
    }
    if let Some(eqs) = s.get("equations").and_then(Value::as_array) {
        for eq in eqs {
            render_equation(&mut out, eq).with_context(|| format!("section `{id}`"))?;
        }
    }
    if let Some(checks) = s.get("checks").filter(|v| !v.is_null()) {
        out.push_str("## Checks\n\n");
        render_tree(&mut out, checks, 0);
        out.push('\n');
    }
    if let Some(verdict) = str_field(s, "verdict") {
        write!(out, "## Verdict\n\n{}\n\n", verdict.trim()).unwrap();
    }
    render_extra(
        &mut out,
        s,
        &["id", "title", "intro", "equations", "checks", "verdict"],
        2,
    );
    Ok(finish(out))
}

/// Nested bullet list of a JSON value (verification results).
fn render_tree(out: &mut String, v: &Value, depth: usize) {
    let pad = "  ".repeat(depth);
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if is_leaf(x) {
                    writeln!(out, "{pad}- {}: {}", k.replace('_', " "), leaf_text(x)).unwrap();
                } else {
                    writeln!(out, "{pad}- {}:", k.replace('_', " ")).unwrap();
                    render_tree(out, x, depth + 1);
                }
            }
        }
        Value::Array(a) => {
            for x in a {
                if is_leaf(x) {
                    writeln!(out, "{pad}- {}", leaf_text(x)).unwrap();
                } else {
                    writeln!(out, "{pad}-").unwrap();
                    render_tree(out, x, depth + 1);
                }
            }
        }
        x => writeln!(out, "{pad}- {}", leaf_text(x)).unwrap(),
    }
}

fn is_leaf(v: &Value) -> bool {
    match v {
        Value::Array(a) => a.iter().all(|x| !x.is_array() && !x.is_object()),
        Value::Object(_) => false,
        _ => true,
    }
}

fn leaf_text(v: &Value) -> String {
    match v {
        Value::Bool(true) => "yes".into(),
        Value::Bool(false) => "**no**".into(),
        Value::Array(a) => a.iter().map(leaf_text).collect::<Vec<_>>().join(", "),
        Value::Number(_) => format!("`{v}`"),
        other => scalar_text(other),
    }
}

/// `(4.7)` for a seed label, the bare name for others such as `prop_u`.
fn label_text(l: &str) -> String {
    if l.starts_with(|c: char| c.is_ascii_digit()) {
        format!("({l})")
    } else {
        l.to_string()
    }
}

/// Trailing whitespace trimmed, exactly one final newline.
fn finish(mut s: String) -> String {
    let trimmed = s.trim_end().len();
    s.truncate(trimmed);
    s.push('\n');
    s
}

/// Escape for a GitHub table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn math_cell(v: Option<&Value>) -> String {
    match v.and_then(Value::as_str).map(str::trim) {
        Some(s) if !s.is_empty() => format!("${}$", cell(s)),
        _ => "-".to_string(),
    }
}

fn yes_no(v: Option<&Value>) -> String {
    match v {
        Some(Value::Bool(true)) => "yes".to_string(),
        Some(Value::Bool(false)) => "**no**".to_string(),
        Some(v) => scalar_text(v),
        None => "-".to_string(),
    }
}

fn render_errata(errata: &[Value], verdicts: &[Value], hash: &str) -> Result<String> {
    let mut out = header(hash);
    out.push_str("\n# Errata and conventions\n\n");
    out.push_str(
        "Each printed seed equation against the one derived by modelgen (CasADi), \
         compared at random points of the symbolic 3-machine system. *As printed*: the \
         literal reading (I_d of the printed (4.7), absolute speeds, the print as it \
         stands). *Consistent reading*: the reading with the fewest corrections under which \
         the equation agrees, naming the erratum each correction stands for. Rows marked \
         *implied* are not printed in the seed but implied by it; *derived* rows are the \
         reproduction's own statements.\n\n",
    );
    out.push_str(
        "| equation | printed | derived | agrees as printed | agrees under the consistent reading | note |\n",
    );
    out.push_str("|---|---|---|---|---|---|\n");
    for e in errata {
        let m = e.as_object().context("an errata entry must be an object")?;
        let eq = m.get("equation").map(scalar_text).unwrap_or_default();
        let mut agree = yes_no(m.get("agree"));
        let mut evidence = Vec::new();
        if let Some(p) = m.get("points").filter(|v| !v.is_null()) {
            evidence.push(format!("{} points", scalar_text(p)));
        }
        if let Some(d) = m.get("max_abs_diff").filter(|v| !v.is_null()) {
            evidence.push(format!("max abs diff {}", scalar_text(d)));
        }
        if !evidence.is_empty() {
            write!(agree, " ({})", evidence.join(", ")).unwrap();
        }
        let mut note = String::new();
        if let Some(n) = m.get("erratum").filter(|v| !v.is_null()) {
            write!(note, "Erratum {}. ", scalar_text(n)).unwrap();
        }
        if let Some(n) = str_field(m, "note") {
            note.push_str(n.trim());
        }
        if let Some(false) = m.get("matches_expectation").and_then(Value::as_bool) {
            note.push_str(" **Contradicts the stated expectation.**");
        }
        let mut conv = m
            .get("consistent")
            .and_then(|c| c.get("text"))
            .map(scalar_text)
            .unwrap_or_else(|| "-".into());
        if let Some(c) = m.get("consistent").and_then(Value::as_object) {
            let mut ev = Vec::new();
            if let Some(p) = c.get("points").filter(|v| !v.is_null()) {
                ev.push(format!("{} points", scalar_text(p)));
            }
            if let Some(d) = c.get("max_abs_diff").filter(|v| !v.is_null()) {
                ev.push(format!("max abs diff {}", scalar_text(d)));
            }
            if !ev.is_empty()
                && c.get("corrections")
                    .and_then(Value::as_array)
                    .is_some_and(|a| !a.is_empty())
            {
                write!(conv, " ({})", ev.join(", ")).unwrap();
            }
        }
        let kind = str_field(m, "kind").filter(|k| *k != "printed");
        let eq_cell = match kind {
            Some(k) => format!("{} ({k})", label_text(&eq)),
            None => label_text(&eq),
        };
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            cell(&eq_cell),
            math_cell(m.get("printed")),
            math_cell(m.get("derived")),
            cell(&agree),
            cell(&conv),
            cell(note.trim())
        )
        .unwrap();
    }
    let with_readings: Vec<&Value> = errata
        .iter()
        .filter(|e| {
            e.get("readings")
                .and_then(Value::as_array)
                .is_some_and(|r| !r.is_empty())
        })
        .collect();
    if !with_readings.is_empty() {
        out.push_str("\n## Readings\n\n");
        out.push_str(
            "Agreement of each printed equation under each reading of the seed's conventions.\n\n",
        );
        out.push_str(
            "| equation | reading | agree | points | max abs diff |\n|---|---|---|---|---|\n",
        );
        for e in with_readings {
            let eq = e.get("equation").map(scalar_text).unwrap_or_default();
            for r in e["readings"].as_array().unwrap() {
                writeln!(
                    out,
                    "| {} | {} | {} | {} | {} |",
                    cell(&label_text(&eq)),
                    cell(&r.get("convention").map(scalar_text).unwrap_or_default()),
                    yes_no(r.get("agree")),
                    r.get("points")
                        .map(scalar_text)
                        .unwrap_or_else(|| "-".into()),
                    r.get("max_abs_diff")
                        .map(scalar_text)
                        .unwrap_or_else(|| "-".into()),
                )
                .unwrap();
            }
        }
    }
    if !verdicts.is_empty() {
        out.push_str("\n## Verdicts on the suspected errata\n\n");
        for v in verdicts {
            let n = v.get("erratum").map(scalar_text).unwrap_or_default();
            let text = v.get("verdict").map(scalar_text).unwrap_or_default();
            writeln!(out, "- **Erratum {n}.** {}", text.trim()).unwrap();
        }
    }
    Ok(finish(out))
}

/// `(file name, content)` for every derivations file.
pub fn emit_derivations(report: &Value, hash: &str) -> Result<Vec<(String, String)>> {
    let root = report
        .as_object()
        .context("report.json must be an object")?;
    let sections = root
        .get("sections")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    let errata = root
        .get("errata")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    let mut files = Vec::new();
    let mut index = header(hash);
    index.push_str("\n# Derivations\n\n");
    index.push_str(
        "Rendered from `generated/ir/report.json` by `cargo xtask gen`; the same models are \
         generated as Rust kernels in `generated/src/`.\n\n",
    );
    let mut ids = std::collections::BTreeSet::new();
    for s in sections {
        let m = s.as_object().context("a section must be an object")?;
        let id = str_field(m, "id").context("report.json: section without \"id\"")?;
        check_file_id(id)?;
        ensure!(
            ids.insert(id.to_string()),
            "report.json: section id `{id}` is repeated"
        );
        let title = str_field(m, "title").unwrap_or(id);
        writeln!(index, "- [{title}]({id}.md)").unwrap();
        files.push((format!("{id}.md"), render_section(m, hash)?));
    }
    writeln!(index, "- [Errata and conventions](errata.md)").unwrap();
    if let Some(intro) = str_field(root, "intro") {
        write!(index, "\n{}\n", intro.trim()).unwrap();
    }
    let verdicts = root
        .get("errata_verdicts")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    files.push((
        "errata.md".to_string(),
        render_errata(errata, verdicts, hash)?,
    ));
    files.push(("README.md".to_string(), finish(index)));
    files.sort();
    Ok(files)
}
