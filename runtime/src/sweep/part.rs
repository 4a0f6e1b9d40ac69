//! The streamed output of a sweep: rows are appended to `OUT.part` (the output's file
//! name with `.part` appended) in grid order as they finish, flushed in batches, and the
//! file is renamed to `OUT` when the last row is written, so `OUT` is never half
//! written. A killed sweep leaves a prefix of the final file in `OUT.part` (its last line
//! possibly torn); [`PartWriter::resume`] checks that prefix against the grid, drops a
//! torn last line and appends the rest, giving the file an uninterrupted run writes.

use super::{HEADER, Outcome, Point, SHARD_INDEX_COLUMN, row_fields};
use crate::error::{Error, IoError, Result};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Rows buffered at most before they are written out (default of
/// [`PartWriter::with_flush_rows`]).
pub const FLUSH_ROWS: usize = 1024;
/// Longest time a finished row waits in the buffer.
const FLUSH_AFTER: Duration = Duration::from_millis(500);

/// `OUT.part`: where the rows of a sweep writing `out` go until it completes.
pub fn part_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    out.with_file_name(name)
}

/// A shard's place in its grid (`dfl sweep --shard K/N`).
#[derive(Clone, Copy, Debug)]
pub struct ShardOf {
    pub k: usize,
    pub n: usize,
    /// Scenarios in the whole grid.
    pub total: usize,
}

/// The header fields of a sweep's CSV (a shard's starts with [`SHARD_INDEX_COLUMN`]).
fn header(shard: Option<ShardOf>) -> Vec<&'static str> {
    let mut h = Vec::with_capacity(HEADER.len() + 1);
    if shard.is_some() {
        h.push(SHARD_INDEX_COLUMN);
    }
    h.extend_from_slice(&HEADER);
    h
}

/// A row read back from a `.part` file: the verdict it records.
#[derive(Clone, Debug, PartialEq)]
pub enum Recorded {
    /// The scenario ran: stable or not.
    Ran(bool),
    /// The scenario failed with this message.
    Failed(String),
}

/// Appends the rows of a sweep to `OUT.part`, and renames it to `OUT` at the end.
pub struct PartWriter {
    out: PathBuf,
    part: PathBuf,
    w: csv::Writer<File>,
    shard: Option<ShardOf>,
    pending: usize,
    flush_rows: usize,
    last_flush: Instant,
}

impl PartWriter {
    /// Start `OUT.part` afresh (replacing any) with the header.
    pub fn create(out: &Path, shard: Option<ShardOf>) -> Result<Self, IoError> {
        let part = part_path(out);
        if let Some(dir) = out.parent()
            && !dir.as_os_str().is_empty()
            && !dir.exists()
        {
            std::fs::create_dir_all(dir).map_err(|e| {
                IoError::new(out, format!("creating directory {}", dir.display()), e)
            })?;
        }
        let f = File::create(&part)
            .map_err(|e| IoError::new(out, format!("creating {}", part.display()), e))?;
        let mut pw = PartWriter::on(out, part, f, shard);
        pw.w.write_record(header(shard))
            .map_err(|e| pw.io_error(e))?;
        pw.flush()?;
        Ok(pw)
    }

    fn on(out: &Path, part: PathBuf, f: File, shard: Option<ShardOf>) -> Self {
        PartWriter {
            out: out.to_path_buf(),
            part,
            w: csv::WriterBuilder::new()
                .buffer_capacity(1 << 16)
                .flexible(true)
                .from_writer(f),
            shard,
            pending: 0,
            flush_rows: FLUSH_ROWS,
            last_flush: Instant::now(),
        }
    }

    /// Write the buffered rows out after at most `n` rows (at least 1; default
    /// [`FLUSH_ROWS`]), or [`FLUSH_AFTER`] after the last flush, whichever comes first:
    /// fewer rows lost to a kill, more writes.
    pub fn with_flush_rows(mut self, n: usize) -> Self {
        self.flush_rows = n.max(1);
        self
    }

    /// Continue the `OUT.part` of an interrupted sweep of scenarios `range` (whose
    /// points `point(i)` gives): its header and every complete row must be this grid's,
    /// in order (the error names the file and line otherwise); a torn last line is
    /// dropped. `seen(recorded)` gets each kept row's verdict, in order. Returns the
    /// writer, positioned after the kept rows, and their number.
    pub fn resume<'g>(
        out: &Path,
        shard: Option<ShardOf>,
        range: std::ops::Range<usize>,
        point: impl Fn(usize) -> Point<'g>,
        mut seen: impl FnMut(Recorded),
    ) -> Result<(Self, usize)> {
        let part = part_path(out);
        let name = part.display().to_string();
        let f = File::open(&part).map_err(|e| {
            let hint = if e.kind() == std::io::ErrorKind::NotFound && out.exists() {
                format!(" ({} exists: that sweep is complete)", out.display())
            } else {
                String::new()
            };
            Error::bad_input(format!("cannot read {name}: {e}{hint}"))
        })?;
        let bad = |line: usize, m: String| Error::bad_input(format!("{name}: line {line}: {m}"));
        let want_header = super::csv_text([header(shard)]);
        let mut r = BufReader::with_capacity(1 << 16, f);
        let mut line = Vec::new();
        // Bytes of the complete, kept lines.
        let mut kept: u64 = 0;
        let mut rows = 0usize;
        let mut line_no = 0usize;
        let mut fresh = false;
        loop {
            line.clear();
            let n = r
                .read_until(b'\n', &mut line)
                .map_err(|e| Error::bad_input(format!("reading {name}: {e}")))?;
            if n == 0 || line.last() != Some(&b'\n') {
                // End of the file, or a torn last line: dropped.
                if line_no == 0 {
                    fresh = true;
                }
                break;
            }
            line_no += 1;
            let text =
                std::str::from_utf8(&line).map_err(|_| bad(line_no, "not UTF-8 text".into()))?;
            if line_no == 1 {
                if text != want_header {
                    return Err(bad(
                        1,
                        format!(
                            "header `{}` is not this sweep's `{}` (resume with the flags of the interrupted run)",
                            text.trim_end(),
                            want_header.trim_end()
                        ),
                    ));
                }
                kept += n as u64;
                continue;
            }
            if shard.is_some() && text.starts_with("# shard ") {
                // The trailer of a finished shard not yet renamed: written again.
                break;
            }
            let i = range.start + rows;
            if i >= range.end {
                return Err(bad(
                    line_no,
                    format!(
                        "more rows than the {} scenarios of this grid (resume with the flags of the interrupted run)",
                        range.len()
                    ),
                ));
            }
            let rec = check_row(text, shard.map(|_| i), &point(i)).map_err(|m| {
                bad(
                    line_no,
                    format!("{m} (resume with the flags of the interrupted run)"),
                )
            })?;
            seen(rec);
            rows += 1;
            kept += n as u64;
        }
        drop(r);
        let f = OpenOptions::new()
            .write(true)
            .open(&part)
            .map_err(|e| IoError::new(out, format!("opening {name}"), e))?;
        f.set_len(kept)
            .map_err(|e| IoError::new(out, format!("truncating {name}"), e))?;
        let mut f = f;
        std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0))
            .map_err(|e| IoError::new(out, format!("seeking {name}"), e))?;
        let mut pw = PartWriter::on(out, part, f, shard);
        if fresh {
            pw.w.write_record(header(shard))
                .map_err(|e| pw.io_error(e))?;
            pw.flush()?;
        }
        Ok((pw, rows))
    }

    fn io_error(&self, e: impl Into<std::io::Error>) -> IoError {
        IoError::new(
            &self.out,
            format!(
                "writing {} (the rows written so far stay there: free the space and resume the sweep)",
                self.part.display()
            ),
            e.into(),
        )
    }

    /// Append the row of scenario `i` (its index in the whole grid) at point `p`.
    pub fn write(&mut self, i: usize, p: &Point, outcome: &Outcome) -> Result<(), IoError> {
        let fields = row_fields(p, outcome);
        let r = if self.shard.is_some() {
            let idx = i.to_string();
            self.w.write_record(
                std::iter::once(idx.as_str()).chain(fields.iter().map(String::as_str)),
            )
        } else {
            self.w.write_record(&fields)
        };
        r.map_err(|e| self.io_error(e))?;
        self.pending += 1;
        if self.pending >= self.flush_rows || self.last_flush.elapsed() >= FLUSH_AFTER {
            self.flush()?;
        }
        Ok(())
    }

    /// Write the buffered rows out to `OUT.part`.
    pub fn flush(&mut self) -> Result<(), IoError> {
        self.w.flush().map_err(|e| self.io_error(e))?;
        self.pending = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// The sweep is complete: a shard's `# shard K/N of TOTAL` last line, everything on
    /// disk, `OUT.part` renamed to `OUT`.
    pub fn finish(mut self) -> Result<(), IoError> {
        if let Some(s) = self.shard {
            // One field without a comma or quote: written as is.
            let line = format!("# shard {}/{} of {}", s.k, s.n, s.total);
            self.w.write_record([line]).map_err(|e| self.io_error(e))?;
        }
        self.flush()?;
        self.w.get_ref().sync_all().map_err(|e| self.io_error(e))?;
        std::fs::rename(&self.part, &self.out).map_err(|e| {
            IoError::new(
                &self.out,
                format!("renaming {} into place", self.part.display()),
                e,
            )
        })
    }
}

/// Check one complete line of a `.part` file against scenario `index` (a shard's
/// `scenario` column, when it has one) at point `p`: the verdict it records, or what is
/// wrong with it.
fn check_row(line: &str, index: Option<usize>, p: &Point) -> std::result::Result<Recorded, String> {
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let rec = match rd.records().next() {
        Some(Ok(r)) => r,
        _ => return Err(format!("not a CSV row: `{}`", line.trim_end())),
    };
    let mut f: Vec<&str> = rec.iter().collect();
    if let Some(i) = index {
        if f.first().copied() != Some(i.to_string().as_str()) {
            return Err(format!(
                "`{}`: expected scenario {i} of this grid",
                line.trim_end()
            ));
        }
        f.remove(0);
    }
    if f.len() != HEADER.len() {
        return Err(format!(
            "`{}`: {} fields, expected {}",
            line.trim_end(),
            f.len(),
            HEADER.len()
        ));
    }
    let want = [
        p.op.to_string(),
        p.law.name().to_string(),
        p.lambda.to_string(),
        p.t1.to_string(),
    ];
    if f[..4] != want {
        return Err(format!(
            "row `{}` is not this grid's next scenario (op {}, law {}, lambda {}, t1 {})",
            line.trim_end(),
            want[0],
            want[1],
            want[2],
            want[3]
        ));
    }
    match (f[4], f[5], f[6]) {
        ("0" | "1", sep, "") if sep.parse::<f64>().is_ok() => Ok(Recorded::Ran(f[4] == "1")),
        ("", "", msg) if !msg.is_empty() => Ok(Recorded::Failed(msg.to_string())),
        _ => Err(format!(
            "`{}`: expected stable 0/1 and max_separation_deg with an empty error, or an error alone",
            line.trim_end()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Law;
    use crate::sweep::{Cell, Grid};

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dfl-part-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d.join("sweep.csv")
    }

    fn grid() -> Grid {
        Grid {
            ops: vec!["II".into()],
            laws: vec![Law::None, Law::Proposed],
            lambdas: vec![0.5],
            t1s: vec![0.2, 0.3, 0.4],
        }
    }

    fn outcome(g: &Grid, i: usize) -> Outcome {
        let p = g.point(i);
        if i == 4 {
            return Err(Error::bad_input("a failure, with a comma"));
        }
        Ok(Cell {
            op: p.op.into(),
            law: p.law,
            lambda: p.lambda,
            t1: p.t1,
            stable: i % 3 != 2,
            max_separation_deg: 10.0 * i as f64 + 0.125,
        })
    }

    fn write_all(out: &Path, g: &Grid, shard: Option<ShardOf>, range: std::ops::Range<usize>) {
        let mut w = PartWriter::create(out, shard).unwrap();
        for i in range {
            w.write(i, &g.point(i), &outcome(g, i)).unwrap();
        }
        w.finish().unwrap();
    }

    #[test]
    fn resume_after_any_cut_gives_the_same_bytes() {
        let g = grid();
        for shard in [
            None,
            Some(ShardOf {
                k: 2,
                n: 2,
                total: 6,
            }),
        ] {
            let range = if shard.is_some() { 3..6 } else { 0..6 };
            let whole = tmp("whole");
            write_all(&whole, &g, shard, range.clone());
            let bytes = std::fs::read(&whole).unwrap();
            assert!(!part_path(&whole).exists());
            // Cut the file at every byte: a kill at any point of the writing.
            for cut in 0..bytes.len() {
                let out = tmp("cut");
                std::fs::write(part_path(&out), &bytes[..cut]).unwrap();
                let mut seen = Vec::new();
                let (mut w, done) = PartWriter::resume(
                    &out,
                    shard,
                    range.clone(),
                    |i| g.point(i),
                    |r| seen.push(r),
                )
                .unwrap_or_else(|e| panic!("cut {cut}: {e}"));
                assert_eq!(seen.len(), done);
                for i in range.start + done..range.end {
                    w.write(i, &g.point(i), &outcome(&g, i)).unwrap();
                }
                w.finish().unwrap();
                assert_eq!(std::fs::read(&out).unwrap(), bytes, "cut at byte {cut}");
            }
        }
    }

    #[test]
    fn resume_refuses_another_grid_naming_the_line() {
        let g = grid();
        let out = tmp("other");
        write_all(&out, &g, None, 0..6);
        std::fs::rename(&out, part_path(&out)).unwrap();
        let mut other = grid();
        other.t1s[1] = 0.35;
        let e = PartWriter::resume(&out, None, 0..6, |i| other.point(i), |_| {})
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains(&format!(
                "{}: line 3: row `II,none,0.5,0.3,",
                part_path(&out).display()
            )),
            "{e}"
        );
        assert!(e.contains("(op II, law none, lambda 0.5, t1 0.35)"), "{e}");
        // Fewer scenarios than rows.
        let e = PartWriter::resume(&out, None, 0..4, |i| g.point(i), |_| {})
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("line 6: more rows than the 4 scenarios"), "{e}");
        // A shard's header is not a whole grid's.
        let e = PartWriter::resume(
            &out,
            Some(ShardOf {
                k: 1,
                n: 1,
                total: 6,
            }),
            0..6,
            |i| g.point(i),
            |_| {},
        )
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("line 1: header `op,law,"), "{e}");
        // The error row is read back as a failure.
        let mut seen = Vec::new();
        PartWriter::resume(&out, None, 0..6, |i| g.point(i), |r| seen.push(r)).unwrap();
        assert_eq!(seen[4], Recorded::Failed("a failure, with a comma".into()));
        assert_eq!(seen[2], Recorded::Ran(false));
        // No .part at all.
        let gone = tmp("gone");
        let e = PartWriter::resume(&gone, None, 0..6, |i| g.point(i), |_| {})
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
    }
}
