//! `cargo xtask compare-report --system S`: the comparison a control researcher
//! publishes, the DFL laws against the system's own AVR + PSS (`--law none`), written as
//! one generated page per system, `docs/compare-<S>.md` ([`page_path`]), with its plots
//! beside it (`docs/compare-<S>-<k>.svg`, one per run of [`System::runs`]).
//!
//! Each run of a system is one `dfl screen --laws ...` (release build; every branch end
//! faulted and cleared by opening the branch, CCT by bisection) and one `dfl eig --law L
//! --stage pre --json` per law. The page gives, per run: the commands, the screen's
//! per-law summary lines, the least-damped oscillatory mode per law and the whole CCT
//! table (contingency by law), and links the screen's plot. The page is written
//! atomically (a temporary file renamed over it) after every run has finished.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use crate::bench_compare::build_dfl;

/// One screen of a system: its label, the extra `dfl` arguments (a plant override, a
/// controller) and the laws.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub label: &'static str,
    pub args: &'static [&'static str],
    pub laws: &'static str,
}

/// A system of the comparison: its name on the command line, title, case file
/// (relative to the repository root), what its `--law none` is, and its runs.
#[derive(Debug, Clone, Copy)]
pub struct System {
    pub name: &'static str,
    pub title: &'static str,
    pub case: &'static str,
    pub conventional: &'static str,
    /// What the runs leave out and why (empty: nothing).
    pub note: &'static str,
    pub runs: &'static [Run],
}

/// The systems, in command-line order.
pub const SYSTEMS: [System; 3] = [
    System {
        name: "kundur",
        title: "Kundur's two-area system, full",
        case: "runtime/cases/kundur/kundur_full.toml",
        conventional: "EXDC2 exciters (no stabilizer), TGOV1 governors",
        note: "The seed's laws (existing, alternative, proposed) are derived for a source behind x'_d and run on two-axis machines only: the second run reads the machines as two-axis, the case's own control included.",
        runs: &[
            Run {
                label: "GENROU machines",
                args: &[],
                laws: "none,exact",
            },
            Run {
                label: "two-axis machines",
                args: &["--plant", "two-axis"],
                laws: "none,existing,alternative,proposed,exact",
            },
        ],
    },
    System {
        name: "ieee14",
        title: "IEEE 14-bus system, full",
        case: "runtime/cases/ieee14/ieee14.toml",
        conventional: "ESST3A and EXST1 exciters, IEEEST and ST2CUT stabilizers, TGOV1 and IEEEG1 governors",
        note: "Only the exact law is compared here: the seed's laws run on one-axis and two-axis machines only, and on two-axis machines the case's own ESST3A exciters cannot run (they read the terminal voltage's d and q components, which the two-axis model does not provide), so there is no `none` to compare with.",
        runs: &[Run {
            label: "GENROU machines",
            args: &["--controller", "runtime/cases/ieee14/lq_controller.toml"],
            laws: "none,exact",
        }],
    },
    System {
        name: "ieee39",
        title: "IEEE 39-bus New England system, full",
        case: "runtime/cases/ieee39/ieee39_full.toml",
        conventional: "IEEEX1 exciters, IEEEST stabilizers, TGOV1 governors (machines two-axis)",
        note: "The machines are two-axis (`runtime/cases/README.md` says why), so every law runs.",
        runs: &[Run {
            label: "two-axis machines",
            args: &[],
            laws: "none,existing,alternative,proposed,exact",
        }],
    },
];

/// The system named `name`.
pub fn system(name: &str) -> Result<&'static System> {
    SYSTEMS.iter().find(|s| s.name == name).ok_or_else(|| {
        let names: Vec<&str> = SYSTEMS.iter().map(|s| s.name).collect();
        anyhow::anyhow!(
            "--system {name}: no such system (one of {})",
            names.join(", ")
        )
    })
}

/// The page of system `name`, relative to the repository root.
pub fn page_path(name: &str) -> String {
    format!("docs/compare-{name}.md")
}

/// The plot of run `k` (0-based) of system `name`, relative to the repository root.
pub fn plot_path(name: &str, k: usize) -> String {
    format!("docs/compare-{name}-{}.svg", k + 1)
}

/// Fault inception time of the screens (`dfl screen`'s default `--t0`), s.
pub const T0: f64 = 0.1;

/// One row of a screen's CSV (`dfl screen --out`).
#[derive(Debug, Clone, PartialEq)]
pub struct CctRow {
    pub branch: String,
    pub end_bus: String,
    pub law: String,
    pub lower_s: Option<f64>,
    pub upper_s: Option<f64>,
    pub islands: bool,
    /// Why there is no CCT (`no solution`, `diverged`), with the search's message.
    pub failure: Option<String>,
    pub error: Option<String>,
}

impl CctRow {
    /// The table cell: the CCT (the last stable clearing time t1, s from t = 0, as `dfl
    /// screen` and `dfl cct` report it), or what there is instead.
    pub fn cell(&self) -> String {
        if self.islands {
            return "islands".into();
        }
        if self.error.is_some() {
            return match &self.failure {
                Some(f) => format!("failed ({f})"),
                None => "failed".into(),
            };
        }
        match (self.lower_s, self.upper_s) {
            (Some(l), Some(_)) => format!("{l:.3}"),
            (Some(l), None) => format!("≥ {l:.3}"),
            (None, Some(_)) => "unstable at once".into(),
            (None, None) => "n/a".into(),
        }
    }
}

/// The rows of a screen's CSV text.
pub fn parse_screen_csv(text: &str) -> Result<Vec<CctRow>> {
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let header = rd.headers()?.clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("screen CSV has no column {name}"))
    };
    let (b, e, l, lo, up, is, fa, er) = (
        col("branch")?,
        col("end_bus")?,
        col("law")?,
        col("lower_s")?,
        col("upper_s")?,
        col("islands")?,
        col("failure")?,
        col("error")?,
    );
    let num = |s: &str| -> Option<f64> { s.trim().parse::<f64>().ok() };
    let mut out = Vec::new();
    for rec in rd.records() {
        let rec = rec?;
        out.push(CctRow {
            branch: rec[b].to_string(),
            end_bus: rec[e].to_string(),
            law: rec[l].to_string(),
            lower_s: num(&rec[lo]),
            upper_s: num(&rec[up]),
            islands: &rec[is] == "1",
            failure: (!rec[fa].is_empty()).then(|| rec[fa].to_string()),
            error: (!rec[er].is_empty()).then(|| rec[er].to_string()),
        });
    }
    Ok(out)
}

/// A state name `<state>_<k>` (machine `k`, 1-based, as `dfl eig` numbers them, with an
/// optional ` (component)` after it) with the machine's name from `machines` instead of
/// its number: `omega_dev_3` -> `omega_dev (G32)`, `x_f_2 (ieeex1)` -> `x_f (G31 ieeex1)`.
pub fn named_state(state: &str, machines: &[String]) -> String {
    let (base, comp) = match state.split_once(' ') {
        Some((b, c)) => (b, Some(c.trim_matches(|ch| ch == '(' || ch == ')'))),
        None => (state, None),
    };
    let named = base.rsplit_once('_').and_then(|(name, k)| {
        let k: usize = k.parse().ok()?;
        Some((name, machines.get(k.checked_sub(1)?)?))
    });
    match (named, comp) {
        (Some((name, m)), Some(c)) => format!("{name} ({m} {c})"),
        (Some((name, m)), None) => format!("{name} ({m})"),
        (None, _) => state.to_string(),
    }
}

/// The least-damped oscillatory mode of a `dfl eig --json` analysis (upper half plane,
/// damping ratio defined): `(re, im, freq_hz, damping_ratio, dominant states)`, the
/// states named by machine ([`named_state`]).
pub fn least_damped(eig: &Value) -> Option<(f64, f64, f64, f64, Vec<String>)> {
    let modes = eig.get("eigenvalues")?.as_array()?;
    let machines: Vec<String> = eig
        .get("machines")
        .and_then(Value::as_array)
        .map(|m| {
            m.iter()
                .filter_map(|s| s.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    modes
        .iter()
        .filter_map(|m| {
            let (re, im) = (m.get("re")?.as_f64()?, m.get("im")?.as_f64()?);
            let z = m.get("damping_ratio")?.as_f64()?;
            let hz = m.get("freq_hz")?.as_f64()?;
            let dom = m
                .get("dominant")
                .and_then(Value::as_array)
                .map(|d| {
                    d.iter()
                        .filter_map(|s| s.as_str().map(|s| named_state(s, &machines)))
                        .collect()
                })
                .unwrap_or_default();
            (im > 0.0).then_some((re, im, hz, z, dom))
        })
        .min_by(|a, b| a.3.total_cmp(&b.3))
}

/// The CCT table of `rows` (contingencies in their first order, one column per law in
/// `laws`) as Markdown.
pub fn cct_table(rows: &[CctRow], laws: &[&str]) -> String {
    let mut order: Vec<(String, String)> = Vec::new();
    let mut cells: BTreeMap<(String, String, String), String> = BTreeMap::new();
    for r in rows {
        let key = (r.branch.clone(), r.end_bus.clone());
        if !order.contains(&key) {
            order.push(key.clone());
        }
        cells.insert((key.0, key.1, r.law.clone()), r.cell());
    }
    let mut s = String::from("| branch | faulted end |");
    for l in laws {
        s += &format!(" {l} |");
    }
    s += "\n|---|---|";
    s += &"---|".repeat(laws.len());
    s += "\n";
    for (b, e) in &order {
        s += &format!("| {b} | {e} |");
        for l in laws {
            let c = cells
                .get(&(b.clone(), e.clone(), l.to_string()))
                .map_or("", String::as_str);
            s += &format!(" {c} |");
        }
        s += "\n";
    }
    s
}

/// What one run produced: the screen's commands and summary lines, the modes per law
/// (`None`: the analysis failed, with its message), the CCT rows.
pub struct RunResult {
    pub screen_cmd: String,
    pub summary: Vec<String>,
    pub eig_cmd: String,
    pub modes: Vec<(String, std::result::Result<Value, String>)>,
    pub rows: Vec<CctRow>,
}

/// The whole page of `sys` from its runs' results.
pub fn render(sys: &System, results: &[RunResult]) -> String {
    let mut s = format!(
        "# {}: the DFL laws against its own AVR + PSS\n\n\
         Generated by `cargo xtask compare-report --system {}` (release `dfl`; do not edit).\n\
         Case `{}`. `none` is the case's own conventional control: {}; every law\n\
         replaces the exciter and stabilizer of each machine its controller covers and keeps\n\
         the governors ([case.md, \"What runs\"](case.md#exciters-governors-and-stabilizers)).\n\
         Every branch end is faulted (bolted) at t0 = {T0} s and cleared by opening the branch;\n\
         a CCT is the critical clearing time t1 (s from t = 0, as `dfl screen` and `dfl cct`\n\
         report it; the fault lasts t1 - t0), found by bisection (`≥`: stable to the search's\n\
         limit). The laws and their designs: [laws.md](laws.md).\n",
        sys.title, sys.name, sys.case, sys.conventional
    );
    if !sys.note.is_empty() {
        s += &format!("\n{}\n", sys.note);
    }
    for (k, (run, res)) in sys.runs.iter().zip(results).enumerate() {
        let laws: Vec<&str> = run.laws.split(',').collect();
        s += &format!(
            "\n## {}\n\n```sh\n{}\n{}\n```\n\n",
            run.label, res.screen_cmd, res.eig_cmd
        );
        s += "Least-damped oscillatory mode at the pre-fault operating point, per law:\n\n";
        s += "| law | eigenvalue (1/s) | frequency (Hz) | damping ratio | dominant states |\n|---|---|---|---|---|\n";
        for (law, m) in &res.modes {
            match m.as_ref().map(least_damped) {
                Ok(Some((re, im, hz, z, dom))) => {
                    s += &format!(
                        "| {law} | {re:.4} ± {im:.4}i | {hz:.3} | {z:.4} | {} |\n",
                        dom.join(", ")
                    );
                }
                Ok(None) => s += &format!("| {law} | no oscillatory mode | | | |\n"),
                Err(e) => s += &format!("| {law} | analysis failed: {e} | | | |\n"),
            }
        }
        s += "\nThe screen's summary, per law against `none`:\n\n```\n";
        for l in &res.summary {
            s += l;
            s += "\n";
        }
        s += "```\n\n";
        let plot = plot_path(sys.name, k);
        let file = Path::new(&plot)
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        s += &format!(
            "CCT per contingency and law (bars: [{file}]({file}); hollow: stable to the limit; ×: islands; no bar: unstable at once):\n\n![CCT per contingency and law, {}]({file})\n\n",
            run.label
        );
        s += &cct_table(&res.rows, &laws);
    }
    s
}

/// Run `dfl` with `args` from `root`; its stdout, or an error with its stderr.
fn dfl_out(dfl: &Path, root: &Path, args: &[String]) -> std::result::Result<String, String> {
    let o = Command::new(dfl)
        .args(args)
        .current_dir(root)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", dfl.display()))?;
    if !o.status.success() {
        return Err(crate::python::tail(&o, 3));
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The command line as the page shows it.
fn shown(args: &[String]) -> String {
    format!("dfl {}", args.join(" "))
}

/// Run every screen and analysis of `sys` and write its page and plots.
pub fn run(root: &Path, sys: &System) -> Result<PathBuf> {
    let dfl = build_dfl(root)?;
    let tmp = std::env::temp_dir().join(format!("dfl-compare-{}-{}", sys.name, std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let mut results = Vec::new();
    for (k, run) in sys.runs.iter().enumerate() {
        let csv_path = tmp.join(format!("screen-{k}.csv"));
        let mut args: Vec<String> = ["screen", "--case", sys.case]
            .iter()
            .map(|s| s.to_string())
            .collect();
        args.extend(run.args.iter().map(|s| s.to_string()));
        args.extend(["--laws".to_string(), run.laws.to_string()]);
        let mut full = args.clone();
        full.extend([
            "--out".to_string(),
            csv_path.to_string_lossy().into_owned(),
            "--plot".to_string(),
            plot_path(sys.name, k),
        ]);
        eprintln!("{}", shown(&full));
        let out =
            dfl_out(&dfl, root, &full).map_err(|e| anyhow::anyhow!("{}: {e}", shown(&full)))?;
        let summary = out
            .lines()
            .filter(|l| l.starts_with("law ") || l.starts_with("failed") || l.contains(" vs none"))
            .map(str::to_string)
            .collect();
        let rows = parse_screen_csv(&std::fs::read_to_string(&csv_path)?)?;
        let mut modes = Vec::new();
        let mut eig_args: Vec<String> = ["eig", "--case", sys.case]
            .iter()
            .map(|s| s.to_string())
            .collect();
        eig_args.extend(run.args.iter().map(|s| s.to_string()));
        for law in run.laws.split(',') {
            let mut a = eig_args.clone();
            a.extend(["--law", law, "--stage", "pre", "--json"].map(String::from));
            eprintln!("{}", shown(&a));
            let m = dfl_out(&dfl, root, &a).and_then(|t| {
                serde_json::from_str::<Value>(&t).map_err(|e| format!("bad JSON: {e}"))
            });
            modes.push((law.to_string(), m));
        }
        let mut shown_screen = args.clone();
        shown_screen.extend(["--plot".to_string(), plot_path(sys.name, k)]);
        let mut shown_eig = eig_args.clone();
        shown_eig.extend(["--law", "L", "--stage", "pre", "--json"].map(String::from));
        results.push(RunResult {
            screen_cmd: shown(&shown_screen),
            summary,
            eig_cmd: format!(
                "{}   # L in {}",
                shown(&shown_eig),
                run.laws.replace(',', ", ")
            ),
            modes,
            rows,
        });
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let page = root.join(page_path(sys.name));
    let text = render(sys, &results);
    if results.iter().all(|r| r.rows.is_empty()) {
        bail!("{}: no screen rows", sys.name);
    }
    let part = page.with_extension("md.part");
    std::fs::write(&part, text).with_context(|| format!("cannot write {}", part.display()))?;
    std::fs::rename(&part, &page).with_context(|| format!("cannot write {}", page.display()))?;
    Ok(page)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "branch,end_bus,law,lower_s,upper_s,islands,failure,error\n\
        7-8,7,none,0.25,0.251,0,,\n\
        7-8,7,exact,0.2,0.201,0,,\n\
        8-9,8,none,,0.1,0,,\n\
        8-9,8,exact,1.1,,0,,\n\
        9-10,9,none,,,1,islanded,\n\
        9-10,9,exact,,,0,diverged,\"fault at bus 9: failed\"\n";

    #[test]
    fn screen_rows_become_a_table_of_ccts() {
        let rows = parse_screen_csv(CSV).unwrap();
        assert_eq!(rows.len(), 6);
        let t = cct_table(&rows, &["none", "exact"]);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "| branch | faulted end | none | exact |");
        assert_eq!(lines[2], "| 7-8 | 7 | 0.250 | 0.200 |");
        assert_eq!(lines[3], "| 8-9 | 8 | unstable at once | ≥ 1.100 |");
        assert_eq!(lines[4], "| 9-10 | 9 | islands | failed (diverged) |");
    }

    #[test]
    fn the_least_damped_mode_is_the_oscillatory_one_of_smallest_ratio() {
        let eig: Value = serde_json::json!({"eigenvalues": [
            {"re": -0.1, "im": 0.0, "freq_hz": 0.0, "damping_ratio": 1.0, "dominant": []},
            {"re": -0.2, "im": 4.0, "freq_hz": 0.64, "damping_ratio": 0.05, "dominant": ["delta_1"]},
            {"re": -0.2, "im": -4.0, "freq_hz": 0.64, "damping_ratio": 0.05, "dominant": ["delta_1"]},
            {"re": -1.0, "im": 2.0, "freq_hz": 0.32, "damping_ratio": 0.45, "dominant": ["delta_2"]},
            {"re": 0.0, "im": 0.0, "freq_hz": 0.0, "damping_ratio": null, "dominant": []}
        ]});
        let (re, im, hz, z, dom) = least_damped(&eig).unwrap();
        assert_eq!((re, im, hz, z), (-0.2, 4.0, 0.64, 0.05));
        assert_eq!(dom, vec!["delta_1".to_string()]);
        let mut named = eig.clone();
        named["machines"] = serde_json::json!(["G30", "G31"]);
        assert_eq!(
            least_damped(&named).unwrap().4,
            vec!["delta (G30)".to_string()]
        );
        let ms = ["G30".to_string(), "G31".to_string()];
        assert_eq!(named_state("x_f_2 (ieeex1)", &ms), "x_f (G31 ieeex1)");
        assert_eq!(named_state("omega_dev_3", &ms), "omega_dev_3");
    }
}
