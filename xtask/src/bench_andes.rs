//! `cargo xtask bench-compare --peer andes`: dfl's time next to ANDES' time for the same
//! run, at equal accuracy, on one of two systems (`--system`).
//!
//! **`ieee39`** (default): IEEE 39, all machines classical, one fault, 5 s. The run is
//! `ieee39_bus4_zf_cleared` of the ANDES reference (`runtime/cases/reference/andes/`): a
//! fault through j0.02 p.u. at bus 4 at 1.0 s, cleared at 1.12 s (no branch opened), to
//! 6.0 s, constant-impedance loads. (A bolted fault is not used: ANDES needs a non-zero
//! fault impedance, and its stock settings fail on the reference's x_f = 1e-7.) Equal
//! accuracy is established against one reference trajectory, dfl at rtol 1e-10, atol 1e-12
//! (which agrees with ANDES' committed 1 ms reference to the validation test's numbers):
//! every run's accuracy is its largest deviation, over the 0.01 s output grid and the ten
//! machines, of the rotor angle to the centre of inertia from it. For each ANDES setting
//! the table names dfl's loosest tolerance (of [`DFL_TOLERANCES`], atol = rtol/10) whose
//! deviation is at most ANDES' deviation. ANDES' side: `modelgen/bench/andes/bench_ieee39.py`.
//!
//! **`ieee14-full`**: the full IEEE 14 (`runtime/cases/ieee14/ieee14.toml`: GENROU machines
//! with their exciters, governors and stabilizers), the scenario [`FULL_SCENARIO`] of
//! `runtime/cases/reference/andes/full/manifest.json` as `runtime/tests/andes_full.rs`
//! replays it (a three-phase fault at bus 4 through ANDES' default impedance at 1.0 s,
//! cleared at 1.1 s, no branch opened, to 10 s). ANDES (`modelgen/bench/andes/
//! bench_ieee14_full.py`) runs it on the same `ieee14.raw` + `ieee14.dyr` with the
//! reference's settings at [`FULL_ANDES_STEPS`] (and with its stock TDS settings). ANDES'
//! accuracy is its largest deviation of the rotor angles to the centre of inertia (ANDES'
//! inertias) from its own finest step (the committed 1.25 ms reference trajectory), and,
//! reported beside it, from dfl's tight run; dfl's is its deviation from its own tight run
//! (rtol [`FULL_REFERENCE_TOL`]). For each ANDES setting dfl runs at its loosest tolerance
//! (of [`FULL_TOLERANCES`]) whose deviation is at most the smaller of ANDES' two; the
//! target is dfl at least [`FULL_TARGET_RATIO`] times faster.
//!
//! Timings: dfl is the wall clock of the whole `dfl simulate` process (reading the case,
//! load flow, initialization, the simulation and writing the CSV), median of `--dfl-runs`
//! runs after one warm-up run; ANDES is the median wall clock of its `TDS.run()` alone
//! (loading the case, set-up, the load flow and `TDS.init()` excluded), `--andes-repeat`
//! runs, with the ANDES venv of `modelgen/bench/andes/` (`README.md` there says how to
//! create it; not on CI's path).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use crate::bench_compare::{atol_for, build_dfl, machine_description, sci, tol};
use crate::python::{TempDir, tail};

/// The scenario of `modelgen/bench/andes/reference.py` that [`scenario_args`] replays.
pub const SCENARIO: &str = "ieee39_bus4_zf_cleared";

/// dfl's relative tolerances tried (atol = rtol / 10, [`atol_for`]), loose to tight.
pub const DFL_TOLERANCES: [f64; 6] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8];
/// The tight reference's tolerances.
pub const REFERENCE_TOL: (f64, f64) = (1e-10, 1e-12);

/// The system of the comparison (`--system`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerSystem {
    /// IEEE 39, all machines classical, 5 s.
    Ieee39,
    /// The full IEEE 14 (GENROU, exciters, governors, stabilizers), 10 s.
    Ieee14Full,
}

impl PeerSystem {
    /// The `--system` names.
    pub const NAMES: [&'static str; 2] = ["ieee39", "ieee14-full"];

    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "ieee39" => Ok(Self::Ieee39),
            "ieee14-full" => Ok(Self::Ieee14Full),
            _ => bail!("unknown system {s:?}: one of {}", Self::NAMES.join(", ")),
        }
    }
}

#[derive(Debug, Clone)]
pub struct AndesOptions {
    pub root: PathBuf,
    pub system: PeerSystem,
    /// Timed `dfl simulate` processes per tolerance.
    pub repeat: usize,
    /// Timed ANDES runs per setting.
    pub andes_repeat: usize,
    /// ANDES fixed steps (s) besides its stock settings (IEEE 39; the full IEEE 14 runs
    /// [`FULL_ANDES_STEPS`] unless given).
    pub andes_steps: Option<Vec<f64>>,
}

/// The scenario's `dfl simulate` arguments (without tolerances and output).
fn scenario_args(root: &Path) -> Vec<String> {
    let dir = root.join("runtime").join("cases").join("ieee39");
    let p = |f: &str| dir.join(f).to_string_lossy().into_owned();
    [
        "simulate".to_string(),
        "--case".into(),
        p("ieee39_gencls.raw"),
        "--dyr".into(),
        p("ieee39_gencls.dyr"),
        "--fault-bus".into(),
        "4".into(),
        "--x-f".into(),
        "0.02".into(),
        "--t0".into(),
        "1".into(),
        "--t1".into(),
        "1.12".into(),
        "--tend".into(),
        "6".into(),
    ]
    .to_vec()
}

/// Runs `dfl simulate` once with `args` (the scenario) and the tolerances; returns the
/// process's wall time (s), spawn to exit.
fn simulate_with(dfl: &Path, args: &[String], rtol: f64, atol: f64, out: &Path) -> Result<f64> {
    let t0 = Instant::now();
    let o = Command::new(dfl)
        .args(args)
        .args(["--rtol", &tol(rtol), "--atol", &tol(atol), "--out"])
        .arg(out)
        .output()
        .with_context(|| format!("cannot run {}", dfl.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    if !o.status.success() {
        bail!("dfl simulate failed ({}):\n{}", o.status, tail(&o, 20));
    }
    Ok(wall)
}

/// [`simulate_with`] on the IEEE 39 scenario.
fn simulate(dfl: &Path, root: &Path, rtol: f64, atol: f64, out: &Path) -> Result<f64> {
    simulate_with(dfl, &scenario_args(root), rtol, atol, out)
}

/// Output rows `(t, angles)` of a run, as [`read_angles`] reads them.
type Angles = Vec<(f64, Vec<f64>)>;

/// dfl on the scenario `args` at each relative tolerance of `tolerances` (atol from
/// [`atol_for`]): a warm-up run (page cache), then `repeat` timed runs (median wall
/// time), and the largest deviation of its angles, as `angles` maps them, from
/// `reference`'s. The CSVs go into `dir`.
fn time_dfl(
    dfl: &Path,
    args: &[String],
    tolerances: &[f64],
    repeat: usize,
    dir: &Path,
    reference: &[(f64, Vec<f64>)],
    angles: &dyn Fn(Angles) -> Result<Angles>,
) -> Result<Vec<DflRun>> {
    let mut runs = Vec::new();
    for &rtol in tolerances {
        let out = dir.join(format!("dfl-{}.csv", tol(rtol)));
        let atol = atol_for(rtol);
        simulate_with(dfl, args, rtol, atol, &out)?;
        let mut walls = Vec::new();
        for _ in 0..repeat {
            walls.push(simulate_with(dfl, args, rtol, atol, &out)?);
        }
        let run = angles(read_angles(&std::fs::read_to_string(&out)?)?)?;
        let err = max_deviation(&run, reference)?;
        eprintln!(
            "dfl rtol {}: {:.1} ms, {err:.2e} deg",
            tol(rtol),
            median(walls.clone()) * 1e3
        );
        runs.push(DflRun {
            rtol,
            median_s: median(walls),
            max_err_deg: err,
        });
    }
    Ok(runs)
}

/// Runs the ANDES script `script` of `modelgen/bench/andes/` with the ANDES venv's
/// `python` on the dfl reference CSV `reference`, `extra` arguments, `--repeat` and
/// `--steps`; returns its JSON output.
fn run_andes_script(
    python: &Path,
    root: &Path,
    script: &str,
    reference: &Path,
    extra: &[&str],
    repeat: usize,
    steps: &[String],
) -> Result<Value> {
    let out = Command::new(python)
        .arg(script)
        .arg(reference)
        .args(extra)
        .args(["--repeat", &repeat.to_string()])
        .args(["--steps", &steps.join(",")])
        .current_dir(root.join("modelgen").join("bench").join("andes"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !out.status.success() {
        bail!("{script} failed ({}):\n{}", out.status, tail(&out, 20));
    }
    serde_json::from_slice(&out.stdout).with_context(|| format!("{script} output"))
}

/// `t` and the `delta_k_deg` columns of a `dfl simulate` CSV.
pub fn read_angles(text: &str) -> Result<Vec<(f64, Vec<f64>)>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("empty CSV")?.split(',').collect();
    let cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("delta_") && h.ends_with("_deg"))
        .map(|(k, _)| k)
        .collect();
    if header.first() != Some(&"t") || cols.is_empty() {
        bail!("CSV header {header:?}: no t, delta_k_deg columns");
    }
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse::<f64>().with_context(|| format!("`{x}`")))
                .collect::<Result<_>>()?;
            Ok((v[0], cols.iter().map(|&c| v[c]).collect()))
        })
        .collect()
}

/// Largest |difference| of the angles at common output times (deg).
pub fn max_deviation(a: &[(f64, Vec<f64>)], b: &[(f64, Vec<f64>)]) -> Result<f64> {
    let key = |t: f64| (t * 1e6).round() as i64;
    let bt: std::collections::BTreeMap<i64, &Vec<f64>> =
        b.iter().map(|(t, d)| (key(*t), d)).collect();
    let mut worst = 0.0f64;
    let mut matched = 0;
    for (t, d) in a {
        if let Some(e) = bt.get(&key(*t)) {
            matched += 1;
            for (x, y) in d.iter().zip(e.iter()) {
                worst = worst.max((x - y).abs());
            }
        }
    }
    if matched != a.len() || matched != b.len() {
        bail!(
            "output grids differ ({matched} of {} / {} points)",
            a.len(),
            b.len()
        );
    }
    Ok(worst)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One dfl tolerance: rtol, median wall (s), steps-free deviation (deg).
#[derive(Debug, Clone, PartialEq)]
pub struct DflRun {
    pub rtol: f64,
    pub median_s: f64,
    pub max_err_deg: f64,
}

/// One ANDES setting from the script's JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct AndesRun {
    pub setting: String,
    pub median_s: f64,
    pub steps: u64,
    pub max_err_deg: f64,
}

pub fn andes_runs(v: &Value) -> Result<Vec<AndesRun>> {
    let mut out = Vec::new();
    for r in v["results"].as_array().context("no results")? {
        let s = &r["settings"];
        let setting = if r["setup"] == "stock" {
            format!(
                "ANDES stock TDS ({}, tstep {}, fixt {})",
                s["method"].as_str().unwrap_or("?"),
                s["tstep"],
                s["fixt"]
            )
        } else {
            format!(
                "ANDES trapezoid, fixed h = {} ms, network re-solved after events",
                r["step_s"].as_f64().unwrap_or(f64::NAN) * 1e3
            )
        };
        out.push(AndesRun {
            setting,
            median_s: r["median_s"].as_f64().context("median_s")?,
            steps: r["steps"].as_u64().unwrap_or(0),
            max_err_deg: r["max_err_deg"].as_f64().context("max_err_deg")?,
        });
    }
    Ok(out)
}

/// dfl's loosest tolerance (`dfl` is loose to tight) whose deviation is at most `err`:
/// the setting at equal (or better) accuracy. Chosen by tolerance, not by the measured
/// time, so that timing noise between tolerances does not pick the setting.
pub fn loosest_within(dfl: &[DflRun], err: f64) -> Option<&DflRun> {
    dfl.iter().find(|d| d.max_err_deg <= err)
}

/// The printed table: each ANDES setting next to dfl at equal (or better) accuracy.
pub fn table(dfl: &[DflRun], andes: &[AndesRun]) -> String {
    let mut s = String::from(
        "| ANDES setting | ANDES time | ANDES steps | ANDES max dev (deg) | dfl at equal accuracy | dfl time | dfl max dev (deg) | ANDES / dfl |\n|---|---|---|---|---|---|---|---|\n",
    );
    for a in andes {
        let (d_set, d_t, d_e, ratio) = match loosest_within(dfl, a.max_err_deg) {
            Some(d) => (
                format!("rtol {}, atol {}", tol(d.rtol), tol(atol_for(d.rtol))),
                format!("{:.1} ms", d.median_s * 1e3),
                sci(Some(d.max_err_deg)),
                format!("{:.0}x", a.median_s / d.median_s),
            ),
            None => (
                "none as accurate".into(),
                "-".into(),
                "-".into(),
                "-".into(),
            ),
        };
        s.push_str(&format!(
            "| {} | {:.2} s | {} | {} | {d_set} | {d_t} | {d_e} | {ratio} |\n",
            a.setting,
            a.median_s,
            a.steps,
            sci(Some(a.max_err_deg)),
        ));
    }
    s
}

/// The dfl tolerance table.
pub fn dfl_table(dfl: &[DflRun]) -> String {
    let mut s =
        String::from("| dfl rtol (atol = rtol/10) | time | max dev (deg) |\n|---|---|---|\n");
    for d in dfl {
        s.push_str(&format!(
            "| {} | {:.1} ms | {} |\n",
            tol(d.rtol),
            d.median_s * 1e3,
            sci(Some(d.max_err_deg))
        ));
    }
    s
}

/// How to create the ANDES venv (modelgen/bench/andes/README.md).
pub const VENV_HOWTO: &str = "cd modelgen/bench/andes && python3 -m venv .venv && \
                              .venv/bin/pip install -r requirements.txt";

/// The ANDES venv's interpreter, `modelgen/bench/andes/.venv/bin/python`.
pub fn venv_python(root: &Path) -> PathBuf {
    root.join("modelgen")
        .join("bench")
        .join("andes")
        .join(".venv")
        .join("bin")
        .join("python")
}

fn andes_python(root: &Path) -> Result<PathBuf> {
    let py = venv_python(root);
    if !py.exists() {
        bail!(
            "{} not found: create the ANDES venv first ({VENV_HOWTO})",
            py.display()
        );
    }
    Ok(py)
}

/// `cargo xtask bench-compare --peer andes`.
pub fn run(o: &AndesOptions) -> Result<()> {
    match o.system {
        PeerSystem::Ieee39 => run_ieee39(o),
        PeerSystem::Ieee14Full => {
            let c = collect_full(o)?;
            print!("{}", full_report(&c));
            Ok(())
        }
    }
}

/// `--system ieee39`.
fn run_ieee39(o: &AndesOptions) -> Result<()> {
    let root = &o.root;
    let py = andes_python(root)?;
    let dfl = build_dfl(root)?;
    let tmp = TempDir::new("dfl-bench-andes")?;
    let reference = tmp.0.join("reference.csv");
    eprintln!(
        "dfl reference run (rtol {}, atol {}) ...",
        tol(REFERENCE_TOL.0),
        tol(REFERENCE_TOL.1)
    );
    simulate(&dfl, root, REFERENCE_TOL.0, REFERENCE_TOL.1, &reference)?;
    let ref_angles = read_angles(&std::fs::read_to_string(&reference)?)?;
    let dfl_runs = time_dfl(
        &dfl,
        &scenario_args(root),
        &DFL_TOLERANCES,
        o.repeat,
        &tmp.0,
        &ref_angles,
        &|a| Ok(a),
    )?;
    let steps: Vec<String> = o
        .andes_steps
        .as_deref()
        .unwrap_or(&[0.01, 0.001])
        .iter()
        .map(|h| h.to_string())
        .collect();
    eprintln!(
        "running modelgen/bench/andes/bench_ieee39.py (ANDES stock and fixed steps {}; {} runs each) ...",
        steps.join(", "),
        o.andes_repeat
    );
    let v = run_andes_script(
        &py,
        root,
        "bench_ieee39.py",
        &reference,
        &["--scenario", SCENARIO],
        o.andes_repeat,
        &steps,
    )?;
    let andes = andes_runs(&v)?;
    println!(
        "bench-compare --peer andes: IEEE 39 (ieee39_gencls.raw/.dyr), all machines classical, \
         constant-impedance loads; fault through j0.02 p.u. at bus 4 at 1.0 s, cleared at 1.12 s \
         (no branch opened), to 6.0 s (5 s after the fault)"
    );
    println!("machine: {}", machine_description());
    println!(
        "ANDES {}, python {}, numpy {}",
        v["versions"]["andes"].as_str().unwrap_or("?"),
        v["versions"]["python"].as_str().unwrap_or("?"),
        v["versions"]["numpy"].as_str().unwrap_or("?")
    );
    println!();
    print!("{}", table(&dfl_runs, &andes));
    println!();
    print!("{}", dfl_table(&dfl_runs));
    println!();
    println!(
        "max dev: largest |delta - delta_ref| of the rotor angles to the centre of inertia over the \
         0.01 s grid and the ten machines, against dfl at rtol {}, atol {}. dfl time: the whole \
         `dfl simulate` process (RAW/DYR import, load flow, reductions, simulation, CSV), median of {}; \
         ANDES time: TDS.run() alone (case loading, set-up and load flow excluded), median of {}.",
        tol(REFERENCE_TOL.0),
        tol(REFERENCE_TOL.1),
        o.repeat,
        o.andes_repeat
    );
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The full IEEE 14 (`--system ieee14-full`)
// ---------------------------------------------------------------------------------------

/// The scenario of `runtime/cases/reference/andes/full/manifest.json` that the full
/// comparison replays (as `runtime/tests/andes_full.rs` does).
pub const FULL_SCENARIO: &str = "ieee14_bus4_cleared";
/// dfl's relative tolerances tried (atol = rtol / 10), loose to tight.
pub const FULL_TOLERANCES: [f64; 7] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8];
/// dfl's tight run, the reference of dfl's deviations.
pub const FULL_REFERENCE_TOL: (f64, f64) = (1e-10, 1e-12);
/// ANDES' fixed steps (s) with the reference's settings: the reference's check step.
pub const FULL_ANDES_STEPS: [f64; 1] = [0.005];
/// dfl at least this many times faster than ANDES at equal accuracy.
pub const FULL_TARGET_RATIO: f64 = 300.0;

/// The full IEEE 14 scenario as `dfl simulate` runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct FullScenario {
    /// `dfl simulate` arguments, without tolerances and output.
    pub args: Vec<String>,
    /// Inertias M_i (system base, ANDES' GENROU.M) in case order: the centre-of-inertia
    /// weights.
    pub weights: Vec<f64>,
    pub description: String,
}

/// [`FULL_SCENARIO`] from the manifest, on the shipped case `case`.
pub fn full_scenario(manifest: &Value, case: &Path) -> Result<FullScenario> {
    let s = manifest["scenarios"]
        .as_array()
        .context("manifest: no scenarios")?
        .iter()
        .find(|s| s["name"] == FULL_SCENARIO)
        .with_context(|| format!("manifest: no scenario {FULL_SCENARIO}"))?;
    if s["open_branches"].as_array().is_some_and(|b| !b.is_empty()) {
        bail!("{FULL_SCENARIO}: opens branches; the comparison replays a bus fault cleared alone");
    }
    let system = s["system"].as_str().context("scenario system")?;
    let weights: Vec<f64> = manifest["systems"][system]["machines"]
        .as_array()
        .context("manifest: no machines")?
        .iter()
        .map(|m| m["m_s_system_base"].as_f64().context("m_s_system_base"))
        .collect::<Result<_>>()?;
    let num = |k: &str| {
        s[k].as_f64()
            .with_context(|| format!("{FULL_SCENARIO}: {k}"))
    };
    let mut args: Vec<String> = vec![
        "simulate".into(),
        "--case".into(),
        case.to_string_lossy().into_owned(),
        "--fault-bus".into(),
        s["fault_bus"].to_string(),
    ];
    for (flag, k) in [
        ("--r-f", "r_f_pu"),
        ("--x-f", "x_f_pu"),
        ("--t0", "t_fault_s"),
        ("--t1", "t_clear_s"),
        ("--tend", "t_end_s"),
    ] {
        args.push(flag.into());
        args.push(num(k)?.to_string());
    }
    args.push("--out-step".into());
    args.push("0.01".into());
    Ok(FullScenario {
        args,
        weights,
        description: s["description"].as_str().unwrap_or("").to_string(),
    })
}

/// The angles of `rows` (deg) relative to the centre of inertia with the weights `w`.
pub fn to_coi(rows: &[(f64, Vec<f64>)], w: &[f64]) -> Result<Vec<(f64, Vec<f64>)>> {
    let sum: f64 = w.iter().sum();
    rows.iter()
        .map(|(t, d)| {
            if d.len() != w.len() {
                bail!("{} angles, {} machines", d.len(), w.len());
            }
            let coi = d.iter().zip(w).map(|(a, m)| a * m).sum::<f64>() / sum;
            Ok((*t, d.iter().map(|a| a - coi).collect()))
        })
        .collect()
}

/// One ANDES set-up of `bench_ieee14_full.py`.
#[derive(Debug, Clone, PartialEq)]
pub struct FullAndesRun {
    pub setting: String,
    /// The reference's settings at a fixed step (`Some(h)`), or ANDES' stock settings.
    pub step_s: Option<f64>,
    pub median_s: f64,
    pub steps: u64,
    /// Against ANDES' finest step (the committed reference trajectory).
    pub max_err_deg: f64,
    /// Against dfl's tight run.
    pub max_err_vs_dfl_deg: f64,
}

impl FullAndesRun {
    /// The accuracy dfl has to match: the smaller of the two deviations.
    pub fn accuracy(&self) -> f64 {
        self.max_err_deg.min(self.max_err_vs_dfl_deg)
    }
}

pub fn full_andes_runs(v: &Value) -> Result<Vec<FullAndesRun>> {
    let mut out = Vec::new();
    for r in v["results"].as_array().context("no results")? {
        let s = &r["settings"];
        let step_s = if r["setup"] == "stock" {
            None
        } else {
            Some(r["step_s"].as_f64().context("step_s")?)
        };
        let setting = match step_s {
            None => format!(
                "ANDES stock TDS ({}, tstep {}, fixt {}, tol {}, honest {})",
                s["method"].as_str().unwrap_or("?"),
                s["tstep"]
                    .as_f64()
                    .map_or_else(|| s["tstep"].to_string(), |h| format!("{h:.4}")),
                s["fixt"],
                s["tol"],
                s["honest"]
            ),
            Some(h) => format!(
                "ANDES trapezoid, fixed h = {} ms, Newton tol 1e-10, fresh Jacobians, network re-solved after events",
                h * 1e3
            ),
        };
        out.push(FullAndesRun {
            setting,
            step_s,
            median_s: r["median_s"].as_f64().context("median_s")?,
            steps: r["steps"].as_u64().unwrap_or(0),
            max_err_deg: r["max_err_deg"].as_f64().context("max_err_deg")?,
            max_err_vs_dfl_deg: r["max_err_vs_dfl_deg"]
                .as_f64()
                .context("max_err_vs_dfl_deg")?,
        });
    }
    Ok(out)
}

/// One row of the full comparison: an ANDES set-up, dfl at equal accuracy, the ratio.
#[derive(Debug, Clone, PartialEq)]
pub struct FullRow {
    pub andes: FullAndesRun,
    pub dfl: Option<DflRun>,
    pub ratio: Option<f64>,
}

pub fn full_rows(dfl: &[DflRun], andes: &[FullAndesRun]) -> Vec<FullRow> {
    andes
        .iter()
        .map(|a| {
            let d = loosest_within(dfl, a.accuracy()).cloned();
            let ratio = d
                .as_ref()
                .filter(|d| d.median_s > 0.0)
                .map(|d| a.median_s / d.median_s);
            FullRow {
                andes: a.clone(),
                dfl: d,
                ratio,
            }
        })
        .collect()
}

/// The row the target is judged on: ANDES with the reference's settings at its largest
/// fixed step (the 5 ms check step), else the first row.
pub fn headline(rows: &[FullRow]) -> Option<&FullRow> {
    rows.iter()
        .filter(|r| r.andes.step_s.is_some())
        .max_by(|a, b| a.andes.step_s.unwrap().total_cmp(&b.andes.step_s.unwrap()))
        .or(rows.first())
}

/// "met" or "missed (X % of the target)" for a ratio against [`FULL_TARGET_RATIO`].
pub fn ratio_verdict(ratio: Option<f64>) -> String {
    match ratio {
        None => "not measured (no dfl tolerance as accurate)".into(),
        Some(r) if r >= FULL_TARGET_RATIO => format!("met (≥ {FULL_TARGET_RATIO:.0}×)"),
        Some(r) => format!(
            "missed ({:.0} % of the {FULL_TARGET_RATIO:.0}× target)",
            100.0 * r / FULL_TARGET_RATIO
        ),
    }
}

/// The table of the full comparison.
pub fn full_table(rows: &[FullRow]) -> String {
    let mut s = String::from(
        "| ANDES setting | ANDES TDS.run() | ANDES steps | ANDES max dev vs its 1.25 ms run (deg) | ANDES max dev vs dfl tight (deg) | dfl at equal accuracy | dfl whole process | dfl max dev vs dfl tight (deg) | ANDES / dfl | ≥ 300× |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let a = &r.andes;
        let (d_set, d_t, d_e) = match &r.dfl {
            Some(d) => (
                format!("rtol {}, atol {}", tol(d.rtol), tol(atol_for(d.rtol))),
                format!("{:.1} ms", d.median_s * 1e3),
                sci(Some(d.max_err_deg)),
            ),
            None => ("none as accurate".into(), "-".into(), "-".into()),
        };
        s.push_str(&format!(
            "| {} | {:.2} s | {} | {} | {} | {d_set} | {d_t} | {d_e} | {} | {} |\n",
            a.setting,
            a.median_s,
            a.steps,
            sci(Some(a.max_err_deg)),
            sci(Some(a.max_err_vs_dfl_deg)),
            r.ratio.map_or("-".into(), |x| format!("{x:.0}×")),
            ratio_verdict(r.ratio),
        ));
    }
    s
}

/// Everything the full comparison measured.
#[derive(Debug, Clone)]
pub struct FullComparison {
    pub scenario: FullScenario,
    pub dfl: Vec<DflRun>,
    pub rows: Vec<FullRow>,
    /// `bench_ieee14_full.py`'s JSON.
    pub andes_json: Value,
    pub dfl_repeat: usize,
    pub andes_repeat: usize,
    pub machine: String,
}

/// The command line that reproduces a full comparison with these options.
pub fn full_command(dfl_repeat: usize, andes_repeat: usize) -> String {
    format!(
        "cargo xtask bench-compare --peer andes --system ieee14-full --dfl-runs {dfl_repeat} --andes-repeat {andes_repeat}"
    )
}

/// Runs the full IEEE 14 comparison (dfl tolerances, then `bench_ieee14_full.py`).
pub fn collect_full(o: &AndesOptions) -> Result<FullComparison> {
    let root = &o.root;
    let py = andes_python(root)?;
    let manifest_path = root.join("runtime/cases/reference/andes/full/manifest.json");
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(&manifest_path)
            .with_context(|| format!("cannot read {}", manifest_path.display()))?,
    )
    .context("manifest.json")?;
    let sc = full_scenario(&manifest, &root.join("runtime/cases/ieee14/ieee14.toml"))?;
    let dfl = build_dfl(root)?;
    let tmp = TempDir::new("dfl-bench-andes-full")?;
    let reference = tmp.0.join("reference.csv");
    eprintln!(
        "dfl reference run, full IEEE 14 (rtol {}, atol {}) ...",
        tol(FULL_REFERENCE_TOL.0),
        tol(FULL_REFERENCE_TOL.1)
    );
    simulate_with(
        &dfl,
        &sc.args,
        FULL_REFERENCE_TOL.0,
        FULL_REFERENCE_TOL.1,
        &reference,
    )?;
    let ref_coi = to_coi(
        &read_angles(&std::fs::read_to_string(&reference)?)?,
        &sc.weights,
    )?;
    let dfl_runs = time_dfl(
        &dfl,
        &sc.args,
        &FULL_TOLERANCES,
        o.repeat,
        &tmp.0,
        &ref_coi,
        &|a| to_coi(&a, &sc.weights),
    )?;
    let steps: Vec<String> = o
        .andes_steps
        .as_deref()
        .unwrap_or(&FULL_ANDES_STEPS)
        .iter()
        .map(|h| h.to_string())
        .collect();
    eprintln!(
        "running modelgen/bench/andes/bench_ieee14_full.py (ANDES at fixed steps {} and stock; {} runs each; about 30 s per run at 5 ms) ...",
        steps.join(", "),
        o.andes_repeat
    );
    let v = run_andes_script(
        &py,
        root,
        "bench_ieee14_full.py",
        &reference,
        &[],
        o.andes_repeat,
        &steps,
    )?;
    let andes = full_andes_runs(&v)?;
    Ok(FullComparison {
        rows: full_rows(&dfl_runs, &andes),
        scenario: sc,
        dfl: dfl_runs,
        andes_json: v,
        dfl_repeat: o.repeat,
        andes_repeat: o.andes_repeat,
        machine: machine_description(),
    })
}

/// The printed report of the full comparison: heading, table, dfl's tolerances, legend.
pub fn full_report(c: &FullComparison) -> String {
    let v = &c.andes_json;
    let mut s = format!(
        "bench-compare --peer andes --system ieee14-full: IEEE 14, full models \
         (runtime/cases/ieee14/ieee14.toml; ANDES: runtime/cases/reference/ieee14.raw + .dyr), \
         scenario {FULL_SCENARIO}: {}, to 10 s\n\n",
        c.scenario.description
    );
    s.push_str(&format!("machine: {}\n\n", c.machine));
    s.push_str(&format!(
        "ANDES {}, python {}, numpy {}\n\n",
        v["versions"]["andes"].as_str().unwrap_or("?"),
        v["versions"]["python"].as_str().unwrap_or("?"),
        v["versions"]["numpy"].as_str().unwrap_or("?")
    ));
    s.push_str(&full_table(&c.rows));
    s.push('\n');
    s.push_str(&dfl_table(&c.dfl));
    s.push('\n');
    if let Some(h) = headline(&c.rows) {
        s.push_str(&format!(
            "target (judged on ANDES with the reference's settings at its largest step): dfl ≥ \
             {FULL_TARGET_RATIO:.0}× faster than ANDES ({}) at equal accuracy: {} — {}\n",
            h.andes.setting,
            h.ratio.map_or("-".into(), |r| format!("{r:.0}×")),
            ratio_verdict(h.ratio)
        ));
    }
    s.push_str(&format!(
        "\nmax dev: largest |delta - delta_ref| of the rotor angles to the centre of inertia \
         (ANDES' inertias) over the 0.01 s grid and the five machines. ANDES against its own \
         finest step ({}, {} ms) and against dfl at rtol {}, atol {}; dfl against that tight \
         dfl run, which differs from ANDES' finest step by {} deg (the two models' agreement). \
         dfl runs at its loosest tolerance whose deviation is at most the smaller of ANDES' \
         two. dfl time: the whole `dfl simulate` process (case, load flow, initialization, \
         simulation, CSV), median of {} after a warm-up; ANDES time: TDS.run() alone (case \
         loading, set-up, load flow and TDS.init() excluded), median of {}.\n",
        v["andes_reference"]["csv"].as_str().unwrap_or("?"),
        v["andes_reference"]["step_s"].as_f64().unwrap_or(f64::NAN) * 1e3,
        tol(FULL_REFERENCE_TOL.0),
        tol(FULL_REFERENCE_TOL.1),
        sci(v["dfl_reference_vs_andes_reference_deg"].as_f64()),
        c.dfl_repeat,
        c.andes_repeat
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn angles_deviation_and_selection() {
        let a = read_angles("t,delta_1_deg,delta_2_deg,omega_1\n0,1,2,0\n0.01,1.5,2,0\n").unwrap();
        let b =
            read_angles("t,delta_1_deg,delta_2_deg,omega_1\n0,1,2.1,0\n0.01,1.5,2,0\n").unwrap();
        assert!((max_deviation(&a, &b).unwrap() - 0.1).abs() < 1e-12);
        let c = read_angles("t,delta_1_deg,delta_2_deg\n0,1,2\n").unwrap();
        assert!(max_deviation(&a, &c).is_err());
        assert!(read_angles("x,y\n1,2\n").is_err());

        let dfl = vec![
            DflRun {
                rtol: 1e-3,
                median_s: 0.05,
                max_err_deg: 0.3,
            },
            DflRun {
                rtol: 1e-5,
                median_s: 0.08,
                max_err_deg: 0.01,
            },
            DflRun {
                rtol: 1e-7,
                median_s: 0.12,
                max_err_deg: 1e-4,
            },
        ];
        assert_eq!(loosest_within(&dfl, 0.02).unwrap().rtol, 1e-5);
        assert_eq!(loosest_within(&dfl, 0.5).unwrap().rtol, 1e-3);
        assert!(loosest_within(&dfl, 1e-5).is_none());
        let v = json!({"results": [
            {"setup": "stock", "settings": {"method": "trapezoid", "tstep": 0.0333, "fixt": 1},
             "median_s": 2.0, "steps": 180, "max_err_deg": 0.5},
            {"setup": "fixed", "step_s": 0.001, "settings": {}, "median_s": 40.0, "steps": 6001,
             "max_err_deg": 1e-5}
        ]});
        let andes = andes_runs(&v).unwrap();
        assert_eq!(andes.len(), 2);
        let t = table(&dfl, &andes);
        assert!(t.contains("| ANDES stock TDS (trapezoid, tstep 0.0333, fixt 1) | 2.00 s | 180 | 5.00e-1 | rtol 1e-3, atol 1e-4 | 50.0 ms | 3.00e-1 | 40x |"), "{t}");
        assert!(
            t.contains("fixed h = 1 ms") && t.contains("none as accurate"),
            "{t}"
        );
    }

    #[test]
    fn full_scenario_from_the_manifest() {
        let m = json!({
            "systems": {"ieee14": {"machines": [
                {"m_s_system_base": 8.0}, {"m_s_system_base": 13.0}]}},
            "scenarios": [
                {"name": "ieee14_bus4_open_2-4", "system": "ieee14", "open_branches": [{"from": 2}]},
                {"name": "ieee14_bus4_cleared", "system": "ieee14", "fault_bus": 4,
                 "r_f_pu": 0.0, "x_f_pu": 0.0001, "t_fault_s": 1.0, "t_clear_s": 1.1,
                 "t_end_s": 10.0, "open_branches": [], "description": "fault at bus 4"}
            ]
        });
        let sc = full_scenario(&m, Path::new("/c/ieee14.toml")).unwrap();
        assert_eq!(
            sc.args.join(" "),
            "simulate --case /c/ieee14.toml --fault-bus 4 --r-f 0 --x-f 0.0001 --t0 1 --t1 1.1 --tend 10 --out-step 0.01"
        );
        assert_eq!(sc.weights, vec![8.0, 13.0]);
        assert_eq!(sc.description, "fault at bus 4");
        // The real manifest has the scenario, five machines and no branch opening.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let text =
            std::fs::read_to_string(root.join("runtime/cases/reference/andes/full/manifest.json"))
                .unwrap();
        let sc = full_scenario(&serde_json::from_str(&text).unwrap(), Path::new("c")).unwrap();
        assert_eq!(sc.weights.len(), 5);
        assert!(
            sc.args
                .windows(2)
                .any(|w| w[0] == "--fault-bus" && w[1] == "4")
        );
        // A scenario with a branch opening or a missing one is refused.
        let mut bad = m.clone();
        bad["scenarios"][1]["open_branches"] = json!([{"from": 2}]);
        assert!(full_scenario(&bad, Path::new("c")).is_err());
        assert!(full_scenario(&json!({"scenarios": []}), Path::new("c")).is_err());
    }

    #[test]
    fn full_coi_selection_and_table() {
        // Centre of inertia with weights 1 and 3: (0 + 3 * 4) / 4 = 3.
        let c = to_coi(&[(0.0, vec![0.0, 4.0])], &[1.0, 3.0]).unwrap();
        assert_eq!(c, vec![(0.0, vec![-3.0, 1.0])]);
        assert!(to_coi(&[(0.0, vec![0.0])], &[1.0, 3.0]).is_err());

        let v = json!({"results": [
            {"setup": "fixed", "step_s": 0.005, "settings": {}, "median_s": 30.0, "steps": 2000,
             "max_err_deg": 6e-3, "max_err_vs_dfl_deg": 9e-3},
            {"setup": "fixed", "step_s": 0.00125, "settings": {}, "median_s": 120.0,
             "steps": 8000, "max_err_deg": 0.0, "max_err_vs_dfl_deg": 4e-3},
            {"setup": "stock", "settings": {"method": "trapezoid", "tstep": 0.0333, "fixt": 1,
             "tol": 0.0001, "honest": 0}, "median_s": 3.0, "steps": 320, "max_err_deg": 0.2,
             "max_err_vs_dfl_deg": 0.21}
        ]});
        let andes = full_andes_runs(&v).unwrap();
        assert_eq!(andes.len(), 3);
        assert_eq!(andes[0].step_s, Some(0.005));
        assert_eq!(andes[2].step_s, None);
        assert!(
            andes[2]
                .setting
                .starts_with("ANDES stock TDS (trapezoid, tstep 0.0333")
        );
        // The smaller of ANDES' two deviations.
        assert_eq!(andes[0].accuracy(), 6e-3);
        assert_eq!(andes[1].accuracy(), 0.0);
        assert!(full_andes_runs(&json!({"results": [{"setup": "fixed"}]})).is_err());

        let dfl = vec![
            DflRun {
                rtol: 1e-3,
                median_s: 0.05,
                max_err_deg: 0.1,
            },
            DflRun {
                rtol: 1e-5,
                median_s: 0.08,
                max_err_deg: 5e-3,
            },
        ];
        let rows = full_rows(&dfl, &andes);
        assert_eq!(rows[0].dfl.as_ref().unwrap().rtol, 1e-5);
        assert!((rows[0].ratio.unwrap() - 375.0).abs() < 1e-9);
        // Nothing of dfl's at ANDES' own finest step (deviation 0 from itself).
        assert!(rows[1].dfl.is_none() && rows[1].ratio.is_none());
        assert_eq!(rows[2].dfl.as_ref().unwrap().rtol, 1e-3);
        // The target is judged on the largest fixed step, not the stock row.
        assert_eq!(headline(&rows).unwrap().andes.step_s, Some(0.005));
        assert_eq!(headline(&rows[2..]).unwrap().andes.step_s, None);
        assert_eq!(ratio_verdict(Some(375.0)), "met (≥ 300×)");
        assert_eq!(
            ratio_verdict(Some(150.0)),
            "missed (50 % of the 300× target)"
        );
        let t = full_table(&rows);
        assert!(
            t.contains("| 30.00 s | 2000 | 6.00e-3 | 9.00e-3 | rtol 1e-5, atol 1e-6 | 80.0 ms | 5.00e-3 | 375× | met (≥ 300×) |"),
            "{t}"
        );
        assert!(
            t.contains("| none as accurate | - | - | - | not measured"),
            "{t}"
        );
        assert_eq!(
            full_command(5, 3),
            "cargo xtask bench-compare --peer andes --system ieee14-full --dfl-runs 5 --andes-repeat 3"
        );
        assert_eq!(
            PeerSystem::parse("ieee14-full").unwrap(),
            PeerSystem::Ieee14Full
        );
        assert!(PeerSystem::parse("ieee14").is_err());
    }
}
