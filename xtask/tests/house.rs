//! The repository speaks of itself only, and its documentation's links resolve.
//!
//! - No tracked file outside `.ci/` names a work-tracker item ("issue" and a number) or a
//!   path beside the repository (the parent directory's `shared` tree): the project
//!   documents itself, and its tests read the shipped cases in `runtime/cases/`.
//! - Every relative link in a tracked Markdown file points to a file or directory that
//!   exists, and a `#anchor` into a Markdown file to one of its headings (GitHub's slugs).

use std::collections::{HashMap, HashSet};
use std::path::{Component, Path, PathBuf};
use std::process::Command;

use xtask::project_root;

/// The tracked files (`git ls-files`), relative to the repository root, or `None` with a
/// message when this is not a git checkout.
fn tracked_files(root: &Path) -> Option<Vec<String>> {
    let out = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output();
    match out {
        Ok(o) if o.status.success() => Some(
            String::from_utf8_lossy(&o.stdout)
                .split('\0')
                .filter(|f| !f.is_empty())
                .map(str::to_owned)
                .collect(),
        ),
        _ => {
            println!("skipped: `git ls-files` failed in {}", root.display());
            None
        }
    }
}

/// The text of a tracked file, or `None` for a binary file (a NUL byte, as git decides)
/// or one deleted in the work tree.
fn text_of(root: &Path, file: &str) -> Option<String> {
    let bytes = std::fs::read(root.join(file)).ok()?;
    if bytes.contains(&0) {
        return None;
    }
    Some(String::from_utf8_lossy(&bytes).into_owned())
}

/// The lines of `text` that name a work-tracker item or a path beside the repository:
/// `issue` followed by a space and a digit (any case), or the parent directory's `shared`.
fn outside_references(text: &str) -> Vec<(usize, String)> {
    let beside = concat!("..", "/shared");
    let mut hits = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lower = line.to_lowercase();
        let tracker = lower.match_indices("issue ").any(|(at, m)| {
            lower[at + m.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
        });
        if tracker || lower.contains(beside) {
            hits.push((i + 1, line.trim().chars().take(160).collect()));
        }
    }
    hits
}

#[test]
fn outside_references_are_found() {
    let beside = concat!("..", "/shared");
    // Built from pieces, so that this file itself does not match.
    let text = format!(
        "a\nsee Issue {}2, item 3\nread {beside}/cases\nan issue with no number\n",
        1
    );
    let lines: Vec<usize> = outside_references(&text).iter().map(|h| h.0).collect();
    assert_eq!(lines, [2, 3]);
}

#[test]
fn no_tracked_file_refers_to_work_items_or_paths_outside_the_repository() {
    let root = project_root();
    let Some(files) = tracked_files(&root) else {
        return;
    };
    let mut report = Vec::new();
    for file in files.iter().filter(|f| !f.starts_with(".ci/")) {
        let Some(text) = text_of(&root, file) else {
            continue;
        };
        for (line, excerpt) in outside_references(&text) {
            report.push(format!("{file}:{line}: {excerpt}"));
        }
    }
    assert!(
        report.is_empty(),
        "{} line(s) name a work-tracker item or a path outside the repository:\n{}",
        report.len(),
        report.join("\n")
    );
}

/// The lines of `text` with fenced code blocks blanked (line numbers kept).
fn unfenced_lines(text: &str) -> Vec<&str> {
    let mut fence: Option<&str> = None;
    let mut out = Vec::new();
    for line in text.lines() {
        let t = line.trim_start();
        if let Some(f) = fence {
            if t.starts_with(f) {
                fence = None;
            }
            out.push("");
        } else if let Some(f) = ["```", "~~~"].into_iter().find(|f| t.starts_with(f)) {
            fence = Some(f);
            out.push("");
        } else {
            out.push(line);
        }
    }
    out
}

/// The lines of `text` outside fenced code, inline code spans removed (a span may go on
/// over a line break, never past the end of a paragraph): links are only read from the
/// prose.
fn prose_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in unfenced_lines(text) {
        let mut s = String::new();
        if line.trim().is_empty() {
            in_code = false;
        }
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                s.push(c);
            }
        }
        out.push(s);
    }
    out
}

/// GitHub's anchor of a heading: the rendered text (link targets dropped, code marks
/// removed) in lower case, every character but letters, digits, `-`, `_` and spaces
/// dropped, spaces turned into `-`.
fn slug(heading: &str) -> String {
    let mut text = String::new();
    let mut rest = heading;
    // `[text](target)` renders as `text`.
    while let Some(open) = rest.find('[') {
        let Some(close) = rest[open..].find("](").map(|c| open + c) else {
            break;
        };
        let Some(end) = rest[close..].find(')').map(|e| close + e) else {
            break;
        };
        text.push_str(&rest[..open]);
        text.push_str(&rest[open + 1..close]);
        rest = &rest[end + 1..];
    }
    text.push_str(rest);
    text.to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown file's headings, `-1`, `-2`, ... appended to repeats.
fn anchors(text: &str) -> HashSet<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = HashSet::new();
    for line in unfenced_lines(text) {
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if !(1..=6).contains(&hashes) || !line[hashes..].starts_with([' ', '\t']) {
            continue;
        }
        let heading = line[hashes..].trim().trim_end_matches('#').trim_end();
        let s = slug(heading);
        let n = seen.entry(s.clone()).or_insert(0);
        out.insert(if *n == 0 { s } else { format!("{s}-{n}") });
        *n += 1;
    }
    out
}

/// The targets of the inline links and images of one line: `[text](target)` and
/// `[text](target "title")`.
fn link_targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let Some(end) = after.find(')') else {
            break;
        };
        let inner = after[..end].trim();
        let target = inner
            .trim_start_matches('<')
            .split(['>', ' '])
            .next()
            .unwrap_or("");
        out.push(target.to_owned());
        rest = &after[end..];
    }
    out
}

/// `base` joined with the relative `target`, `.` and `..` resolved lexically.
fn resolve(base: &Path, target: &str) -> PathBuf {
    let mut out = PathBuf::new();
    for c in base.join(target.replace("%20", " ")).components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

#[test]
fn slugs_follow_github() {
    assert_eq!(
        slug("Running disturbances (`dfl simulate`, `cct`, `screen`)"),
        "running-disturbances-dfl-simulate-cct-screen"
    );
    assert_eq!(
        slug("The study system (section 4.4)"),
        "the-study-system-section-44"
    );
    assert_eq!(
        slug("Model descriptors (`\"descriptor\"`)"),
        "model-descriptors-descriptor"
    );
    assert_eq!(slug("See [the case](case.md) & more"), "see-the-case--more");
    let a = anchors("# A\n## B\n```\n# not a heading\n```\n## B\n");
    assert_eq!(a, HashSet::from(["a".into(), "b".into(), "b-1".into()]));
    assert_eq!(
        link_targets("[x](a.md#b) and ![y](img.svg \"t\"), [z](https://e.org)"),
        ["a.md#b", "img.svg", "https://e.org"]
    );
}

#[test]
fn relative_markdown_links_resolve() {
    let root = project_root();
    let Some(files) = tracked_files(&root) else {
        return;
    };
    let mut anchor_cache: HashMap<PathBuf, HashSet<String>> = HashMap::new();
    let mut broken = Vec::new();
    for file in files.iter().filter(|f| f.ends_with(".md")) {
        let Some(text) = text_of(&root, file) else {
            continue;
        };
        let here = root.join(file);
        let dir = here.parent().unwrap().to_path_buf();
        for (i, line) in prose_lines(&text).iter().enumerate() {
            for target in link_targets(line) {
                let is_url = target.split_once(':').is_some_and(|(scheme, _)| {
                    !scheme.is_empty()
                        && scheme
                            .chars()
                            .all(|c| c.is_ascii_alphanumeric() || "+.-".contains(c))
                });
                if target.is_empty() || is_url {
                    continue;
                }
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let dest = if path.is_empty() {
                    here.clone()
                } else {
                    resolve(&dir, path)
                };
                if !dest.exists() {
                    broken.push(format!("{file}:{}: {target}: no such file", i + 1));
                    continue;
                }
                let Some(anchor) = anchor else { continue };
                if dest.extension().is_none_or(|e| e != "md") {
                    continue;
                }
                let known = anchor_cache.entry(dest.clone()).or_insert_with(|| {
                    anchors(&std::fs::read_to_string(&dest).unwrap_or_default())
                });
                if !known.contains(anchor) {
                    broken.push(format!("{file}:{}: {target}: no heading #{anchor}", i + 1));
                }
            }
        }
    }
    assert!(
        broken.is_empty(),
        "{} broken relative link(s) in Markdown files:\n{}",
        broken.len(),
        broken.join("\n")
    );
}
