//! `cargo xtask bench-compare --peer andes`: IEEE 39, all machines classical, one fault,
//! 5 s (issue 11, "Speed"): dfl's time next to ANDES' time for the same run, at equal
//! accuracy.
//!
//! The run is `ieee39_bus4_zf_cleared` of the ANDES reference (`runtime/cases/reference/
//! andes/`): a fault through j0.02 p.u. at bus 4 at 1.0 s, cleared at 1.12 s (no branch
//! opened), to 6.0 s, constant-impedance loads. (A bolted fault is not used: ANDES needs a
//! non-zero fault impedance, and its stock settings fail on the reference's x_f = 1e-7.) Equal accuracy is established against one reference
//! trajectory, dfl at rtol 1e-10, atol 1e-12 (which agrees with ANDES' committed 1 ms
//! reference to the validation test's numbers): every run's accuracy is its largest
//! deviation, over the 0.01 s output grid and the ten machines, of the rotor angle to the
//! centre of inertia from it. For each ANDES setting the table names dfl's loosest tolerance
//! (of [`DFL_TOLERANCES`], atol = rtol/10) whose deviation is at most ANDES' deviation.
//!
//! Timings: dfl is the wall clock of the whole `dfl simulate` process (reading the RAW and
//! DYR files, load flow, network reductions, the simulation and writing the CSV), median of
//! `--repeat` runs; ANDES is the median wall clock of its `TDS.run()` alone (loading the
//! case, set-up and the load flow excluded), from `modelgen/bench/andes/bench_ieee39.py`,
//! run with the ANDES venv of `modelgen/bench/andes/` (`README.md` there says how to create
//! it; not on CI's path).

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

#[derive(Debug, Clone)]
pub struct AndesOptions {
    pub root: PathBuf,
    /// Timed `dfl simulate` processes per tolerance.
    pub repeat: usize,
    /// Timed ANDES runs per setting.
    pub andes_repeat: usize,
    /// ANDES fixed steps (s) besides its stock settings.
    pub andes_steps: Vec<f64>,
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

/// Runs `dfl simulate` once; returns its wall time (s).
fn simulate(dfl: &Path, root: &Path, rtol: f64, atol: f64, out: &Path) -> Result<f64> {
    let t0 = Instant::now();
    let o = Command::new(dfl)
        .args(scenario_args(root))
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

fn andes_python(root: &Path) -> Result<PathBuf> {
    let dir = root.join("modelgen").join("bench").join("andes");
    let py = dir.join(".venv").join("bin").join("python");
    if !py.exists() {
        bail!(
            "{} not found: create the ANDES venv first (modelgen/bench/andes/README.md: \
             python3 -m venv .venv && .venv/bin/pip install -r requirements.txt)",
            py.display()
        );
    }
    Ok(py)
}

/// `cargo xtask bench-compare --peer andes`.
pub fn run(o: &AndesOptions) -> Result<()> {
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
    let mut dfl_runs = Vec::new();
    for &rtol in &DFL_TOLERANCES {
        let out = tmp.0.join(format!("dfl-{}.csv", tol(rtol)));
        // A warm-up run (page cache), then the timed ones.
        let atol = atol_for(rtol);
        simulate(&dfl, root, rtol, atol, &out)?;
        let mut walls = Vec::new();
        for _ in 0..o.repeat {
            walls.push(simulate(&dfl, root, rtol, atol, &out)?);
        }
        let err = max_deviation(&read_angles(&std::fs::read_to_string(&out)?)?, &ref_angles)?;
        eprintln!(
            "dfl rtol {}: {:.1} ms, {err:.2e} deg",
            tol(rtol),
            median(walls.clone()) * 1e3
        );
        dfl_runs.push(DflRun {
            rtol,
            median_s: median(walls),
            max_err_deg: err,
        });
    }
    let steps: Vec<String> = o.andes_steps.iter().map(|h| h.to_string()).collect();
    eprintln!(
        "running modelgen/bench/andes/bench_ieee39.py (ANDES stock and fixed steps {}; {} runs each) ...",
        steps.join(", "),
        o.andes_repeat
    );
    let dir = root.join("modelgen").join("bench").join("andes");
    let out = Command::new(&py)
        .arg("bench_ieee39.py")
        .arg(&reference)
        .args(["--scenario", SCENARIO])
        .args(["--repeat", &o.andes_repeat.to_string()])
        .args(["--steps", &steps.join(",")])
        .current_dir(&dir)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .with_context(|| format!("cannot run {}", py.display()))?;
    if !out.status.success() {
        bail!(
            "bench_ieee39.py failed ({}):\n{}",
            out.status,
            tail(&out, 20)
        );
    }
    let v: Value = serde_json::from_slice(&out.stdout).context("bench_ieee39.py output")?;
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
}
