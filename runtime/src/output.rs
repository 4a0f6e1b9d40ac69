//! Output files: written to a temporary file beside the target and renamed into place,
//! so a failed run never leaves partial output or overwrites a good file with a bad one.

use crate::error::IoError;
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically (temporary file in the same directory, then rename).
/// On failure the temporary file is removed and the error names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// Write `path` atomically with `fill` writing the content into the temporary file (for
/// output produced by a library that writes to a path, and for tests that simulate a
/// failing write).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !dir.exists() {
        std::fs::create_dir_all(&dir)
            .map_err(|e| IoError::new(path, format!("creating directory {}", dir.display()), e))?;
    }
    let Some(name) = path.file_name() else {
        return Err(IoError::new(
            path,
            "the output path has no file name",
            std::io::Error::from(std::io::ErrorKind::InvalidInput),
        ));
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let mut f = std::fs::File::create(&tmp)
        .map_err(|e| IoError::new(path, format!("creating {}", tmp.display()), e))?;
    let written = fill(&mut f)
        .and_then(|()| f.sync_all())
        .map_err(|e| IoError::new(path, "writing", e));
    rename_into_place(&tmp, path, written)
}

/// After writing the temporary file `tmp` (`written`): rename it to `path`, or on any
/// failure remove it and return the error.
pub(crate) fn rename_into_place(
    tmp: &Path,
    path: &Path,
    written: Result<(), IoError>,
) -> Result<(), IoError> {
    let result = written.and_then(|()| {
        std::fs::rename(tmp, path).map_err(|e| IoError::new(path, "renaming into place", e))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Write a table as CSV to `path` atomically ([`csv_string`], [`write_atomic`]).
pub fn write_csv(path: &Path, header: &[String], rows: &[Vec<f64>]) -> Result<(), IoError> {
    let text = csv_string(header, rows)
        .map_err(|e| IoError::new(path, "formatting CSV", std::io::Error::other(e)))?;
    write_atomic(path, text.as_bytes())
}

/// CSV text of a table: header line then rows, numbers in shortest round-trip form.
pub fn csv_string(header: &[String], rows: &[Vec<f64>]) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    let mut rec: Vec<String> = Vec::with_capacity(header.len());
    for r in rows {
        rec.clear();
        rec.extend(r.iter().map(|v| format!("{v}")));
        w.write_record(&rec)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))?;
    String::from_utf8(bytes)
        .map_err(|e| csv::Error::from(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("dfl-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_failed_write_names_the_path_and_leaves_no_file() {
        // A disk that fills up half-way through: the writer fails after some bytes.
        let dir = tmp_dir("full");
        let out = dir.join("traj.csv");
        let full = |f: &mut std::fs::File| {
            f.write_all(b"t,delta_1_deg\n0,")?;
            Err(std::io::Error::from_raw_os_error(libc::ENOSPC))
        };
        let e = write_atomic_with(&out, full).unwrap_err();
        assert_eq!(e.path, out);
        let msg = e.to_string();
        assert!(msg.contains(&out.display().to_string()), "{msg}");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "a file was left"
        );
        // Over an existing good file: the good file stays as it was.
        std::fs::write(&out, "GOOD\n").unwrap();
        assert!(write_atomic_with(&out, full).is_err());
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "GOOD\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // And a write that succeeds replaces it.
        write_atomic(&out, b"NEW\n").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "NEW\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
