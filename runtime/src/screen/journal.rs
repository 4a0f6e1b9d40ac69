//! The streamed record of a screen writing `OUT`: every finished ranking run and CCT
//! search is appended to `OUT.part` as it finishes (in the order they finish), so a
//! killed screen loses only the runs in flight. `OUT.part` starts with a line naming
//! the screen (operating point, options, laws); [`Journal::resume`] checks it against
//! the screen being resumed, drops a torn last line and returns what is recorded, and
//! the screen runs the rest. The complete result is written to `OUT` at the end and
//! `OUT.part` removed.

use super::{Contingency, Ranked, ScreenRow};
use crate::error::{Error, IoError, Result};
use crate::models::Law;
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// What is recorded in a journal, by contingency (and law).
#[derive(Clone, Debug, Default)]
pub struct Recorded {
    pub ranked: HashMap<Contingency, Ranked>,
    pub rows: HashMap<(Contingency, Law), ScreenRow>,
}

/// The line naming a screen in its journal: everything its rows depend on (a resumed
/// screen must be the same one).
pub fn describe_screen(
    case: &crate::case::Case,
    op: &str,
    laws: &[Law],
    opts: &super::ScreenOptions,
    ranking: Option<(f64, usize)>,
) -> String {
    let laws: Vec<&str> = laws.iter().map(|l| l.name()).collect();
    let mut s = format!(
        "dfl screen of case {} ({} buses), op {op}, laws {}, faults {:?}, branches {}, plant {}, t0 {}, tol {}, max {}, t_end {}, r_f {}, x_f {}, rtol {}, atol {}, method {}",
        case.name,
        case.buses.len(),
        laws.join(","),
        opts.faults,
        opts.branches.as_ref().map_or("all".into(), |b| b.join(",")),
        opts.plant.map_or("the case's".into(), |p| format!("{p:?}")),
        opts.t0,
        opts.tol,
        opts.max,
        opts.t_end.map_or("the case's".into(), |t| t.to_string()),
        opts.r_f,
        opts.x_f,
        opts.rtol,
        opts.atol,
        opts.method.name(),
    );
    if let Some((t1, top)) = ranking {
        s.push_str(&format!(", ranked at t1 {t1}, top {top}"));
    }
    if opts.scan > 0 {
        s.push_str(&format!(", scan {}", opts.scan));
    }
    s
}

/// How a screen's runs are done: on `threads` worker threads (0: all cores), `done`
/// called after each, each recorded in `journal`, those `recorded` by an interrupted
/// screen not run again.
#[derive(Clone, Copy)]
pub struct Workers<'a> {
    pub threads: usize,
    pub done: &'a (dyn Fn() + Sync),
    pub journal: Option<&'a Journal>,
    pub recorded: Option<&'a Recorded>,
}

const NOTHING: &(dyn Fn() + Sync) = &|| {};

impl Default for Workers<'_> {
    /// All cores, no progress, no journal.
    fn default() -> Self {
        Workers {
            threads: 0,
            done: NOTHING,
            journal: None,
            recorded: None,
        }
    }
}

impl Workers<'_> {
    /// The worker pool.
    pub(crate) fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads)
            .build()
            .map_err(|e| Error::bad_input(format!("worker threads: {e}")))
    }

    /// The recorded ranking run of `c`.
    pub fn ranked(&self, c: &Contingency) -> Option<&Ranked> {
        self.recorded?.ranked.get(c)
    }

    /// The recorded CCT search of `c` under `law`.
    pub fn row(&self, c: &Contingency, law: Law) -> Option<&ScreenRow> {
        self.recorded?.rows.get(&(c.clone(), law))
    }
}

/// An open `OUT.part`, appended to from the worker threads.
pub struct Journal {
    out: PathBuf,
    part: PathBuf,
    file: Mutex<File>,
}

/// `OUT.part`.
pub fn part_path(out: &Path) -> PathBuf {
    crate::sweep::part::part_path(out)
}

/// The failure kinds a row can carry (the static strings of [`ScreenRow::failure`]).
fn failure_of(s: &str) -> Option<Option<&'static str>> {
    match s {
        "" => Some(None),
        "islanded" => Some(Some("islanded")),
        "no solution" => Some(Some("no solution")),
        "diverged" => Some(Some("diverged")),
        _ => None,
    }
}

fn opt_f(s: &str) -> Option<Option<f64>> {
    if s.is_empty() {
        Some(None)
    } else {
        s.parse().ok().map(Some)
    }
}

fn f(v: Option<f64>) -> String {
    // `{:?}` is the shortest text that reads back to the same f64.
    v.map(|x| format!("{x:?}")).unwrap_or_default()
}

fn text(s: &Option<String>) -> String {
    s.clone().unwrap_or_default()
}

fn contingency(branch: &str, end_bus: &str) -> Contingency {
    Contingency {
        branch: (!branch.is_empty()).then(|| branch.to_string()),
        end_bus: end_bus.to_string(),
    }
}

/// One journal record from its CSV fields; `None`: not a record (a torn line).
fn parse(rec: &csv::StringRecord) -> Option<Entry> {
    let g = |k: usize| rec.get(k);
    match g(0)? {
        "rank" if rec.len() == 8 => Some(Entry::Ranked(Ranked {
            contingency: contingency(g(1)?, g(2)?),
            stable: match g(3)? {
                "" => None,
                "1" => Some(true),
                "0" => Some(false),
                _ => return None,
            },
            max_separation_deg: opt_f(g(4)?)?,
            t_unstable: opt_f(g(5)?)?,
            failure: failure_of(g(6)?)?,
            error: (!g(7)?.is_empty()).then(|| g(7).unwrap_or_default().to_string()),
        })),
        "cct" if rec.len() == 9 || rec.len() == 11 => Some(Entry::Row(ScreenRow {
            contingency: contingency(g(1)?, g(2)?),
            law: Law::ALL
                .into_iter()
                .find(|l| l.name() == g(3).unwrap_or_default())?,
            lower_s: opt_f(g(4)?)?,
            upper_s: opt_f(g(5)?)?,
            islands: match g(6)? {
                "1" => true,
                "0" => false,
                _ => return None,
            },
            failure: failure_of(g(7)?)?,
            error: (!g(8)?.is_empty()).then(|| g(8).unwrap_or_default().to_string()),
            // The scan's two fields, written by every record (a record without them
            // still reads).
            non_monotone: if rec.len() == 11 {
                match (opt_f(g(9)?)?, opt_f(g(10)?)?) {
                    (Some(unstable_s), Some(stable_s)) => Some(crate::cct::NonMonotone {
                        unstable_s,
                        stable_s,
                    }),
                    (None, None) => None,
                    _ => return None,
                }
            } else {
                None
            },
        })),
        _ => None,
    }
}

enum Entry {
    Ranked(Ranked),
    Row(ScreenRow),
}

impl Journal {
    /// Start `OUT.part` afresh (replacing any) with the line naming the screen.
    pub fn create(out: &Path, screen: &str) -> Result<Journal, IoError> {
        let part = part_path(out);
        let mut file = File::create(&part)
            .map_err(|e| IoError::new(out, format!("creating {}", part.display()), e))?;
        writeln!(file, "# {screen}")
            .map_err(|e| IoError::new(out, format!("writing {}", part.display()), e))?;
        Ok(Journal {
            out: out.to_path_buf(),
            part,
            file: Mutex::new(file),
        })
    }

    /// Continue `OUT.part` of the same screen (`screen`, as [`Journal::create`] was
    /// given): what it records, a torn last line dropped (the file rewritten without it).
    pub fn resume(out: &Path, screen: &str) -> Result<(Journal, Recorded)> {
        let part = part_path(out);
        let f = File::open(&part).map_err(|e| {
            Error::bad_input(format!(
                "{}: cannot read the record of the interrupted screen: {e}",
                part.display()
            ))
        })?;
        let mut lines: Vec<String> = Vec::new();
        let mut r = BufReader::new(f);
        let mut buf = String::new();
        loop {
            buf.clear();
            let n = r
                .read_line(&mut buf)
                .map_err(|e| Error::bad_input(format!("{}: {e}", part.display())))?;
            if n == 0 {
                break;
            }
            // A line without its newline was torn by the kill: dropped.
            if buf.ends_with('\n') {
                lines.push(buf.trim_end_matches('\n').to_string());
            }
        }
        let first = lines.first().cloned().unwrap_or_default();
        if first != format!("# {screen}") {
            return Err(Error::bad_input(format!(
                "{}:1: the record is of another screen ({:?}; this one is {:?}): give the same options, or start afresh without --resume",
                part.display(),
                first.trim_start_matches("# "),
                screen
            )));
        }
        let mut recorded = Recorded::default();
        let mut kept = vec![first];
        for (k, line) in lines.iter().enumerate().skip(1) {
            let mut rd = csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(line.as_bytes());
            let entry = rd
                .records()
                .next()
                .and_then(|r| r.ok())
                .and_then(|r| parse(&r));
            match entry {
                Some(Entry::Ranked(x)) => {
                    recorded.ranked.insert(x.contingency.clone(), x);
                }
                Some(Entry::Row(x)) => {
                    recorded.rows.insert((x.contingency.clone(), x.law), x);
                }
                None if k + 1 == lines.len() => continue,
                None => {
                    return Err(Error::bad_input(format!(
                        "{}:{}: not a record of a screen: {line:?}",
                        part.display(),
                        k + 1
                    )));
                }
            }
            kept.push(line.clone());
        }
        let mut text = kept.join("\n");
        text.push('\n');
        std::fs::write(&part, text)
            .map_err(|e| IoError::new(out, format!("rewriting {}", part.display()), e))?;
        let file = OpenOptions::new()
            .append(true)
            .open(&part)
            .map_err(|e| IoError::new(out, format!("opening {}", part.display()), e))?;
        Ok((
            Journal {
                out: out.to_path_buf(),
                part,
                file: Mutex::new(file),
            },
            recorded,
        ))
    }

    fn append(&self, fields: &[String]) -> Result<(), IoError> {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        let line = w
            .write_record(fields)
            .ok()
            .and_then(|_| w.into_inner().ok())
            .unwrap_or_default();
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(&line)
            .and_then(|_| f.flush())
            .map_err(|e| IoError::new(&self.out, format!("writing {}", self.part.display()), e))
    }

    /// Record a finished ranking run.
    pub fn ranked(&self, r: &Ranked) -> Result<(), IoError> {
        self.append(&[
            "rank".into(),
            r.contingency.branch.clone().unwrap_or_default(),
            r.contingency.end_bus.clone(),
            r.stable.map(|s| (s as u8).to_string()).unwrap_or_default(),
            f(r.max_separation_deg),
            f(r.t_unstable),
            r.failure.unwrap_or_default().into(),
            text(&r.error),
        ])
    }

    /// Record a finished CCT search.
    pub fn row(&self, r: &ScreenRow) -> Result<(), IoError> {
        self.append(&[
            "cct".into(),
            r.contingency.branch.clone().unwrap_or_default(),
            r.contingency.end_bus.clone(),
            r.law.name().into(),
            f(r.lower_s),
            f(r.upper_s),
            (r.islands as u8).to_string(),
            r.failure.unwrap_or_default().into(),
            text(&r.error),
            f(r.non_monotone.as_ref().map(|n| n.unstable_s)),
            f(r.non_monotone.as_ref().map(|n| n.stable_s)),
        ])
    }

    /// The screen is complete (its output written): remove `OUT.part`.
    pub fn finish(self) -> Result<(), IoError> {
        drop(self.file);
        std::fs::remove_file(&self.part)
            .map_err(|e| IoError::new(&self.out, format!("removing {}", self.part.display()), e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(fields: &[&str]) -> csv::StringRecord {
        csv::StringRecord::from(fields.to_vec())
    }

    #[test]
    fn a_cct_record_reads_back_with_and_without_the_scan_fields() {
        let base = ["cct", "7-5", "7", "none", "0.25", "0.251", "0", "", ""];
        let Some(Entry::Row(r)) = parse(&record(&base)) else {
            panic!("a nine-field record")
        };
        assert!(r.non_monotone.is_none());
        let mut with = base.to_vec();
        with.extend(["0.263", "0.344"]);
        let Some(Entry::Row(r)) = parse(&record(&with)) else {
            panic!("an eleven-field record")
        };
        let n = r.non_monotone.expect("the scan's finding");
        assert_eq!((n.unstable_s, n.stable_s), (0.263, 0.344));
        let mut none = base.to_vec();
        none.extend(["", ""]);
        let Some(Entry::Row(r)) = parse(&record(&none)) else {
            panic!("an eleven-field record without a finding")
        };
        assert!(r.non_monotone.is_none());
        // One of the two, or a torn number: not a record.
        let mut half = base.to_vec();
        half.extend(["0.263", ""]);
        assert!(parse(&record(&half)).is_none());
        let mut torn = base.to_vec();
        torn.extend(["0.263", "0.3x"]);
        assert!(parse(&record(&torn)).is_none());
    }
}
