//! No import circle between the source files of the runtime library, the `dfl` binary
//! and the integrators (`dfl_numerics`): each file's module may use others only in one
//! direction, so that a file can be read (and changed) knowing what it stands on.
//!
//! A file's dependencies are the modules its code names: `crate::a::b` paths and `use`
//! trees, `super::` paths, and its own child modules named relatively (`child::item`).
//! A path resolves to the longest module prefix that is a file. Two kinds of edge are
//! aside, as the module tree of Rust has them: a module may use an ancestor (a parent's
//! `mod.rs` is its children's facade), and every module may use the error type that
//! gathers the modules' errors (`error`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use xtask::project_root;

/// Module path of a source file relative to the crate's source root (`a/b.rs` and
/// `a/b/mod.rs` are `a::b`; the crate root file is the empty path).
fn module_of(rel: &str, crate_root: &str) -> Vec<String> {
    if rel == crate_root {
        return Vec::new();
    }
    let stem = rel.trim_end_matches(".rs");
    let mut parts: Vec<String> = stem.split('/').map(str::to_owned).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The source files under `dir` (relative paths, `/`-separated), leaving out `skip`
/// subdirectories.
fn sources(dir: &Path, rel: &str, skip: &[&str], out: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        let r = if rel.is_empty() {
            name.clone()
        } else {
            format!("{rel}/{name}")
        };
        let p = e.path();
        if p.is_dir() {
            if !skip.contains(&r.as_str()) {
                sources(&p, &r, skip, out);
            }
        } else if name.ends_with(".rs") {
            out.push((r, std::fs::read_to_string(&p).unwrap_or_default()));
        }
    }
}

/// The code of a file without line comments, visibility restrictions (`pub(super)` is
/// not a use of the parent) and its `#[cfg(test)]` tail.
fn code_of(text: &str) -> String {
    let mut code = String::new();
    for line in text.lines() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        code.push_str(line);
        code.push('\n');
    }
    let code = code
        .replace("pub(super)", "pub")
        .replace("pub(crate)", "pub");
    match code.find("#[cfg(test)]") {
        Some(i) => code[..i].to_string(),
        None => code,
    }
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The paths that follow `head` (a keyword: `crate`, `super`) in `code`, as segment
/// lists; a `use` group `head::a::{b, c::d}` gives `a::b` and `a::c::d` (one level of
/// braces, which is what the tree has).
fn paths_after(code: &str, head: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut from = 0;
    while let Some(at) = code[from..].find(head) {
        let start = from + at;
        from = start + head.len();
        if start > 0 && is_ident(bytes[start - 1] as char) {
            continue;
        }
        let rest = &code[from..];
        if rest.starts_with(|c: char| is_ident(c)) {
            continue;
        }
        let mut segs = Vec::new();
        let mut r = rest;
        while let Some(after) = r.strip_prefix("::") {
            let after = after.trim_start();
            if let Some(group) = after.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let item = item.trim().trim_start_matches('{');
                    let mut p = segs.clone();
                    p.extend(
                        item.split("::")
                            .map(|s| s.trim().trim_matches(|c| c == '{' || c == '}'))
                            .take_while(|s| !s.is_empty() && s.chars().all(is_ident))
                            .filter(|s| *s != "self")
                            .map(str::to_owned),
                    );
                    out.push(p);
                }
                break;
            }
            let n = after.find(|c: char| !is_ident(c)).unwrap_or(after.len());
            if n == 0 {
                break;
            }
            segs.push(after[..n].to_string());
            r = &after[n..];
        }
        out.push(segs);
    }
    out
}

/// The module graph of one crate tree: module path -> modules it uses.
fn graph(
    files: &[(String, String)],
    crate_root: &str,
) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let modules: BTreeSet<Vec<String>> = files
        .iter()
        .map(|(r, _)| module_of(r, crate_root))
        .collect();
    let resolve = |path: &[String]| -> Option<Vec<String>> {
        (1..=path.len())
            .rev()
            .map(|k| path[..k].to_vec())
            .find(|p| modules.contains(p))
    };
    let mut g = BTreeMap::new();
    for (rel, text) in files {
        let me = module_of(rel, crate_root);
        let code = code_of(text);
        let mut deps = BTreeSet::new();
        for p in paths_after(&code, "crate") {
            deps.extend(resolve(&p));
        }
        let parent: Vec<String> = me[..me.len().saturating_sub(1)].to_vec();
        for p in paths_after(&code, "super") {
            let mut full = parent.clone();
            full.extend(p);
            deps.insert(resolve(&full).unwrap_or_else(|| parent.clone()));
        }
        for child in modules
            .iter()
            .filter(|m| m.len() == me.len() + 1 && m.starts_with(&me))
        {
            let name = format!("{}::", child[child.len() - 1]);
            let named = code.match_indices(&name).any(|(at, _)| {
                at == 0
                    || !is_ident(code.as_bytes()[at - 1] as char) && code.as_bytes()[at - 1] != b':'
            });
            if named {
                deps.insert(child.clone());
            }
        }
        deps.remove(&me);
        // Aside: ancestors (a parent is its children's facade) and the gathering error.
        deps.retain(|d| {
            !(d.len() < me.len() && me.starts_with(d)) && d.first().is_none_or(|f| f != "error")
        });
        g.insert(me, deps);
    }
    g
}

/// The circles of `g`: its strongly connected components of more than one module
/// (Tarjan), each as module names.
fn circles(g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        index: BTreeMap<&'a Vec<String>, usize>,
        low: BTreeMap<&'a Vec<String>, usize>,
        stack: Vec<&'a Vec<String>>,
        on: BTreeSet<&'a Vec<String>>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a Vec<String>) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        for w in t.g.get(v).into_iter().flatten() {
            let Some((w, _)) = t.g.get_key_value(w) else {
                continue;
            };
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(if w.is_empty() {
                    "crate".to_string()
                } else {
                    w.join("::")
                });
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn check(dir: &str, crate_root: &str, skip: &[&str]) {
    let root = project_root().join(dir);
    let mut files = Vec::new();
    sources(&root, "", skip, &mut files);
    assert!(
        files.iter().any(|(r, _)| r == crate_root),
        "{dir}: no {crate_root}"
    );
    let g = graph(&files, crate_root);
    let c = circles(&g);
    let show = |comp: &Vec<String>| {
        comp.iter()
            .map(|m| {
                let key: Vec<String> = if m == "crate" {
                    Vec::new()
                } else {
                    m.split("::").map(str::to_owned).collect()
                };
                let uses: Vec<String> = g[&key]
                    .iter()
                    .map(|d| d.join("::"))
                    .filter(|d| comp.contains(d))
                    .collect();
                format!("  {m} -> {}", uses.join(", "))
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert!(
        c.is_empty(),
        "{dir}: import circles between modules:\n{}",
        c.iter().map(show).collect::<Vec<_>>().join("\n\n")
    );
}

#[test]
fn a_circle_is_found() {
    let files = vec![
        ("lib.rs".to_string(), "mod a; mod b; mod c;".to_string()),
        ("a.rs".to_string(), "use crate::b::{X, y::Z};".to_string()),
        (
            "b.rs".to_string(),
            "fn f() { crate::a::g(); }\nuse crate::error::E;".to_string(),
        ),
        (
            "c.rs".to_string(),
            "// crate::a::g()\npub(super) fn h() {}".to_string(),
        ),
        ("error.rs".to_string(), "use crate::c::h;".to_string()),
        ("d/mod.rs".to_string(), "mod e; use e::F;".to_string()),
        ("d/e.rs".to_string(), "use super::G;".to_string()),
    ];
    let g = graph(&files, "lib.rs");
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".to_string()]]);
    // A comment, `pub(super)`, a use of the error type and a child's use of its parent
    // are no edges.
    assert!(g[&vec!["c".to_string()]].is_empty());
    assert!(g[&vec!["d".to_string(), "e".to_string()]].is_empty());
    assert_eq!(
        g[&vec!["d".to_string()]],
        BTreeSet::from([vec!["d".to_string(), "e".to_string()]])
    );
}

#[test]
fn the_runtime_library_has_no_import_circle() {
    check("runtime/src", "lib.rs", &["bin"]);
}

#[test]
fn the_dfl_binary_has_no_import_circle() {
    check("runtime/src/bin/dfl", "main.rs", &[]);
}

#[test]
fn the_integrators_have_no_import_circle() {
    check("runtime/numerics/src", "lib.rs", &[]);
}
