//! Running modelgen (Python + CasADi) and managing `modelgen/.venv`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use anyhow::{Context, Result, bail};
use sha2::{Digest, Sha256};

use crate::ir::{IrSet, hex};

/// Stamp in the venv recording the hash of the requirements it was installed from.
const STAMP: &str = ".xtask-requirements.sha256";

pub fn venv_dir(root: &Path) -> PathBuf {
    root.join("modelgen").join(".venv")
}

pub fn venv_python(root: &Path) -> PathBuf {
    venv_dir(root).join("bin").join("python")
}

fn requirements(root: &Path) -> Result<String> {
    let p = root.join("modelgen").join("requirements.txt");
    std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))
}

/// The `casadi==X` pin of `modelgen/requirements.txt`.
pub fn pinned_casadi(root: &Path) -> Result<String> {
    let reqs = requirements(root)?;
    reqs.lines()
        .filter_map(|l| l.split('#').next())
        .map(str::trim)
        .find_map(|l| l.strip_prefix("casadi==").map(|v| v.trim().to_string()))
        .context("modelgen/requirements.txt does not pin casadi (casadi==X.Y.Z)")
}

/// Last `n` lines of a process's stderr (or stdout if stderr is empty).
pub fn tail(out: &Output, n: usize) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    let text = if err.trim().is_empty() {
        String::from_utf8_lossy(&out.stdout).into_owned()
    } else {
        err.into_owned()
    };
    let lines: Vec<&str> = text.trim_end().lines().collect();
    let start = lines.len().saturating_sub(n);
    lines[start..]
        .iter()
        .map(|l| format!("    {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A Python that can run modelgen without installing anything: `modelgen/.venv/bin/python`
/// if it exists, else a `python3` on PATH whose `casadi.__version__` is the pinned one.
pub fn find_existing_python(root: &Path) -> Option<PathBuf> {
    let venv = venv_python(root);
    if venv.exists() {
        return Some(venv);
    }
    let pinned = pinned_casadi(root).ok()?;
    let out = Command::new("python3")
        .args(["-c", "import casadi; print(casadi.__version__)"])
        .output()
        .ok()?;
    (out.status.success() && String::from_utf8_lossy(&out.stdout).trim() == pinned)
        .then(|| PathBuf::from("python3"))
}

/// Creates `modelgen/.venv` if missing and (re)installs `modelgen/requirements.txt` when it
/// changed since the last install. Returns the venv's interpreter.
pub fn ensure_venv(root: &Path) -> Result<PathBuf> {
    let venv = venv_dir(root);
    let py = venv_python(root);
    if !py.exists() {
        let probe = Command::new("python3").arg("--version").output();
        if !probe.as_ref().is_ok_and(|o| o.status.success()) {
            bail!(
                "python3 not found on PATH; cargo xtask gen needs Python 3.10+ with venv to run modelgen \
                 (Debian/Ubuntu: `sudo apt-get install python3 python3-venv`; macOS: `brew install python`; \
                 or https://www.python.org/downloads/). Without Python, `cargo xtask gen --from-ir generated/ir` \
                 regenerates from the committed IR."
            );
        }
        println!("creating {} (python3 -m venv) ...", rel(root, &venv));
        let out = Command::new("python3")
            .arg("-m")
            .arg("venv")
            .arg(&venv)
            .output()
            .context("cannot run python3")?;
        if !out.status.success() {
            let _ = std::fs::remove_dir_all(&venv);
            bail!(
                "`python3 -m venv {}` failed (on Debian/Ubuntu install python3-venv):\n{}",
                rel(root, &venv),
                tail(&out, 20)
            );
        }
    }
    let reqs = requirements(root)?;
    let want = hex(&Sha256::digest(reqs.as_bytes()));
    let stamp = venv.join(STAMP);
    if std::fs::read_to_string(&stamp)
        .ok()
        .as_deref()
        .map(str::trim)
        != Some(want.as_str())
    {
        println!(
            "installing modelgen/requirements.txt into {} (pip) ...",
            rel(root, &venv)
        );
        let out = Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--disable-pip-version-check",
                "--quiet",
                "-r",
                "requirements.txt",
            ])
            .current_dir(root.join("modelgen"))
            .output()
            .with_context(|| format!("cannot run {}", py.display()))?;
        if !out.status.success() {
            bail!(
                "pip install -r modelgen/requirements.txt failed:\n{}",
                tail(&out, 20)
            );
        }
        std::fs::write(&stamp, format!("{want}\n"))?;
    }
    Ok(py)
}

fn rel(root: &Path, p: &Path) -> String {
    p.strip_prefix(root).unwrap_or(p).display().to_string()
}

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(prefix: &str) -> Result<TempDir> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let p = std::env::temp_dir().join(format!("{prefix}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&p).with_context(|| format!("cannot create {}", p.display()))?;
        Ok(TempDir(p))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `python -m dfl_modelgen --out <tmp>` in `modelgen/`, then reads the IR it wrote.
pub fn run_modelgen(root: &Path, python: &Path) -> Result<IrSet> {
    let tmp = TempDir::new("dfl-modelgen")?;
    let modelgen = root.join("modelgen");
    let out = Command::new(python)
        .args(["-m", "dfl_modelgen", "--out"])
        .arg(&tmp.0)
        .current_dir(&modelgen)
        .env("PYTHONPATH", &modelgen)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !out.status.success() {
        bail!(
            "modelgen failed ({}; `cd modelgen && {} -m dfl_modelgen --out DIR`), generated/ left untouched:\n{}",
            out.status,
            python.display(),
            tail(&out, 20)
        );
    }
    IrSet::read_dir(&tmp.0).context("reading the IR written by modelgen")
}
