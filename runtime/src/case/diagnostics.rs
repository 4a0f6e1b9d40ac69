//! Problems found in a case and how they are reported: [`Issue`], [`CaseError`],
//! locating a field path in the TOML source (span and line), parse-error context and
//! nearest-name suggestions for unknown keys.

use std::fmt;
use std::ops::Range;
use std::path::PathBuf;

/// One problem found in a case: which field, its value, and what is wrong.
///
/// `field` is a path into the case such as `machines[0].h_s` (0-based indices, in file
/// order); `value` is the offending value as written (or as parsed); `span` is a byte
/// range in the source file when known.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// Path of the field, e.g. `lines[2].x_pu`.
    pub field: String,
    /// The offending value, rendered for humans.
    pub value: String,
    /// What is wrong.
    pub message: String,
    /// Byte range in the source text, when known.
    pub span: Option<Range<usize>>,
    /// 1-based line in the source text, when known.
    pub line: Option<usize>,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.message)
    }
}

/// Errors reading, parsing or validating a case.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{}: cannot read case file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML or does not match the case schema (unknown key,
    /// missing field, wrong type).
    #[error("{}: {message}", origin(file))]
    Parse {
        /// The file, if the case came from one.
        file: Option<PathBuf>,
        /// The parser's message (it names the key and usually the line).
        message: String,
        /// Byte range in the source text, when known.
        span: Option<Range<usize>>,
    },
    /// The case parsed but failed validation.
    #[error("{}", invalid_text(file, issues))]
    Invalid {
        /// The file, if the case came from one.
        file: Option<PathBuf>,
        /// All problems found (at least one).
        issues: Vec<Issue>,
    },
    /// No name was given and the case has several candidates.
    #[error("the case has several {kind}s ({known}): name one")]
    Ambiguous {
        /// What was looked up (`operating point`).
        kind: &'static str,
        /// The names the case has, comma separated.
        known: String,
    },
    /// A name given by the caller (operating point, fault, machine...) is not in the case.
    #[error("unknown {kind} `{name}` (known: {known})")]
    Unknown {
        /// What was looked up (`operating point`, `fault`, ...).
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names the case has, comma separated.
        known: String,
    },
    /// A dynamic study of a case whose machines (some or all) are load-flow sources only.
    #[error(
        "{} of {total} machines have no dynamic data (load-flow sources only): {}; \
         a dynamic study needs them: import the network with a DYR file's machine records, \
         or with the import's stated default dynamics (docs/import.md), \
         or write x_d_pu, x_d_prime_pu, t_do_prime_s, h_s, d_pu for each",
        machines.len(),
        list_some(machines)
    )]
    NoDynamics {
        /// The machines without dynamic data.
        machines: Vec<String>,
        /// How many machines the case has.
        total: usize,
    },
}

/// Up to ten names, then how many more.
fn list_some(names: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut s = names
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(" and {} more", names.len() - SHOWN));
    }
    s
}

fn origin(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => p.display().to_string(),
        None => "<case>".to_string(),
    }
}

/// `invalid case FILE (N problems):` then one `FILE:LINE: field = value: message` line
/// per issue (the line is left out when unknown).
fn invalid_text(file: &Option<PathBuf>, issues: &[Issue]) -> String {
    let o = origin(file);
    let n = issues.len();
    let mut s = format!(
        "invalid case {o} ({n} problem{}):",
        if n == 1 { "" } else { "s" }
    );
    for i in issues {
        match i.line {
            Some(l) => s.push_str(&format!("\n  {o}:{l}: {i}")),
            None => s.push_str(&format!("\n  {o}: {i}")),
        }
    }
    s
}

/// `line L, column C: message`, the key of that line when the parser's message does not
/// name it (`duplicate key`, `invalid type: ...`), and the line itself.
pub(super) fn located_parse_message(text: &str, line: usize, col: usize, message: &str) -> String {
    let src = text
        .lines()
        .nth(line.saturating_sub(1))
        .unwrap_or("")
        .trim_end();
    let key = src
        .split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| {
            !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        })
        .filter(|k| !message.contains(&format!("`{k}`")));
    let key_part = match key {
        Some(k) if message == "duplicate key" => format!(" `{k}`"),
        Some(k) => format!(" (key `{k}`)"),
        None => String::new(),
    };
    let shown: String = src.chars().take(120).collect();
    let ellipsis = if src.chars().count() > 120 {
        " ..."
    } else {
        ""
    };
    format!("line {line}, column {col}: {message}{key_part}\n    {line} | {shown}{ellipsis}")
}

/// 1-based line and column (in bytes) of byte offset `pos` in `text`.
pub(super) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..pos.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    (line, before.len() - start + 1)
}

/// Fill in each issue's span and line from its field path, looked up in the TOML
/// document `text`.
pub(super) fn locate_issues(text: &str, issues: &mut [Issue]) {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return;
    };
    for i in issues {
        if let Some(span) = field_span(doc.get_ref(), &i.field) {
            i.line = Some(line_col(text, span.start).0);
            i.span = Some(span);
        }
    }
}

/// Span of the field path `field` (`machines[1].h_s`, `controller.machines[0].lq.q[2]`)
/// in the parsed document: the value's span when the field is written, else the span of
/// the deepest enclosing element that is (e.g. the `[[faults]]` table of a fault whose
/// `t2_s` is missing). `None` when not even the first key is in the file.
fn field_span(root: &toml::de::DeTable<'_>, field: &str) -> Option<Range<usize>> {
    use toml::de::DeValue;
    let mut table = Some(root);
    let mut best: Option<Range<usize>> = None;
    'segments: for seg in field.split('.') {
        let (key, rest) = match seg.find('[') {
            Some(i) => (&seg[..i], &seg[i..]),
            None => (seg, ""),
        };
        let Some(t) = table else { break };
        let Some((_, mut node)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        best = Some(node.span());
        for idx in rest
            .split(['[', ']'])
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>())
        {
            let (Ok(idx), DeValue::Array(a)) = (idx, node.get_ref()) else {
                break 'segments;
            };
            let Some(e) = a.get(idx) else {
                break 'segments;
            };
            node = e;
            best = Some(node.span());
        }
        table = match node.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    best
}

/// serde's "unknown field `x`, expected one of `a`, `b`" with the nearest valid name
/// appended as a suggestion (edit distance at most 3).
pub(super) fn with_suggestion(message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_string();
    };
    let Some((field, tail)) = rest.split_once('`') else {
        return message.to_string();
    };
    let candidates: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
    let best = candidates
        .iter()
        .map(|c| (edit_distance(field, c), *c))
        .min_by_key(|(d, c)| (*d, c.len()));
    match best {
        Some((d, c)) if d <= 3 && d < field.len().max(1) => {
            format!("{message} (did you mean `{c}`?)")
        }
        _ => message.to_string(),
    }
}

/// Levenshtein distance over chars.
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod suggestion_tests {
    use super::*;
    use crate::case::{Case, DEFAULT_CASE};

    #[test]
    fn unknown_field_gets_the_nearest_name() {
        let text = DEFAULT_CASE.replacen("h_s = 4.0", "hs = 4.0", 1);
        let err = Case::from_toml_str(&text).unwrap_err().to_string();
        assert!(err.contains("unknown field `hs`"), "{err}");
        assert!(err.contains("did you mean `h_s`?"), "{err}");
    }

    #[test]
    fn far_names_get_no_suggestion() {
        assert_eq!(
            with_suggestion("unknown field `zzzzzzzz`, expected `h_s`"),
            "unknown field `zzzzzzzz`, expected `h_s`"
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
