//! An in-memory file tree compared against (and written to) a directory on disk.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// Relative path (with `/`) -> content.
pub type Tree = BTreeMap<String, Vec<u8>>;

#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Diff {
    /// On disk with different content.
    pub stale: Vec<String>,
    /// Not on disk.
    pub missing: Vec<String>,
    /// On disk but not generated.
    pub extra: Vec<String>,
    pub unchanged: Vec<String>,
}

impl Diff {
    pub fn is_clean(&self) -> bool {
        self.stale.is_empty() && self.missing.is_empty() && self.extra.is_empty()
    }
}

/// All files under `root`, relative, `/`-separated, sorted.
pub fn list_files(root: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    if root.exists() {
        walk(root, root, &mut out)?;
    }
    out.sort();
    Ok(out)
}

fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) -> Result<()> {
    for e in fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let e = e?;
        let path = e.path();
        let ty = e.file_type()?;
        if ty.is_dir() {
            walk(root, &path, out)?;
        } else {
            let rel = path.strip_prefix(root).unwrap();
            let rel: Vec<_> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            out.push(rel.join("/"));
        }
    }
    Ok(())
}

/// Compares `tree` with the files under `root`.
pub fn diff(tree: &Tree, root: &Path) -> Result<Diff> {
    let mut d = Diff::default();
    for (rel, content) in tree {
        let path = root.join(rel);
        match fs::read(&path) {
            Ok(disk) if &disk == content => d.unchanged.push(rel.clone()),
            Ok(_) => d.stale.push(rel.clone()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => d.missing.push(rel.clone()),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        }
    }
    for rel in list_files(root)? {
        if !tree.contains_key(&rel) {
            d.extra.push(rel);
        }
    }
    Ok(d)
}

/// Writes stale and missing files (atomically: temp file + rename), removes extra files
/// and then-empty directories; unchanged files are not touched.
pub fn apply(tree: &Tree, root: &Path, d: &Diff) -> Result<()> {
    for rel in d.stale.iter().chain(&d.missing) {
        write_atomic(&root.join(rel), &tree[rel])?;
    }
    for rel in &d.extra {
        let path = root.join(rel);
        fs::remove_file(&path).with_context(|| format!("cannot remove {}", path.display()))?;
        let mut dir = path.parent().map(Path::to_path_buf);
        while let Some(p) = dir {
            if p == root || fs::remove_dir(&p).is_err() {
                break;
            }
            dir = p.parent().map(Path::to_path_buf);
        }
    }
    Ok(())
}

pub fn write_atomic(path: &Path, content: &[u8]) -> Result<()> {
    let dir = path.parent().context("path without parent")?;
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let name = path.file_name().unwrap().to_string_lossy();
    let tmp: PathBuf = dir.join(format!(".{name}.xtask-tmp-{}", std::process::id()));
    fs::write(&tmp, content).with_context(|| format!("cannot write {}", tmp.display()))?;
    fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}
