//! `dfl screen`: contingency screening. For every branch (or the
//! given ones) a three-phase fault at each end cleared by opening the branch
//! (`--faults line-ends`), or a fault at every bus cleared without opening anything
//! (`--faults bus`); the CCT by bisection on t1 per law, in parallel with a progress
//! bar; a table ranked by the uncontrolled CCT. Contingencies that island the network
//! or stay stable to the search limit are reported as such.

use crate::args::{CaseOpt, bad, check_tolerances, flag, op_name};
use crate::out::print_json;
use clap::Args;
use dfl_runtime::case::ModelKind;
use dfl_runtime::error::Result;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::output::write_atomic;
use dfl_runtime::scenario::LawAngleReference::CentreOfInertia;
use dfl_runtime::screen::{
    self, FaultSet, Journal, Ranked, ScreenOptions, ScreenRow, Workers, report,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ScreenArgs {
    /// Operating point name (optional when the case has only one).
    #[arg(long)]
    pub op: Option<String>,
    /// Laws to screen, comma-separated (`none` is always run: the ranking uses it).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "none")]
    pub laws: Vec<Law>,
    /// Machine model of every machine (default: each machine's model in the case).
    #[arg(long, value_enum)]
    pub plant: Option<ModelKind>,
    /// Which contingencies.
    #[arg(long, value_enum, default_value = "line-ends")]
    pub faults: FaultSet,
    /// Only these branches (line-ends), comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub branches: Option<Vec<String>>,
    /// Fault inception time (s).
    #[arg(long, default_value_t = 0.1)]
    pub t0: f64,
    /// Bisection tolerance on t1 (s).
    #[arg(long, default_value_t = 1e-3)]
    pub tol: f64,
    /// Longest fault duration searched, t1 - t0 (s).
    #[arg(long, default_value_t = 1.0)]
    pub max: f64,
    /// Fault resistance (p.u. on the system base, >= 0).
    #[arg(long = "r-f", default_value_t = 0.0)]
    pub r_f: f64,
    /// Fault reactance (p.u. on the system base); 0 with `--r-f 0`: a bolted fault.
    #[arg(long = "x-f", default_value_t = 0.0)]
    pub x_f: f64,
    /// Horizon (s); default from the case.
    #[arg(long)]
    pub tend: Option<f64>,
    /// Integrator relative tolerance.
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Integrator absolute tolerance.
    #[arg(long, default_value_t = 1e-7)]
    pub atol: f64,
    /// Integration method: auto (the default: the BDF in the unreduced network form
    /// when nothing switches, no law and no limited control component; Radau IIA
    /// otherwise), Radau IIA (the reference), the Rosenbrock method Rodas5P or the
    /// variable-order BDF (NDF).
    #[arg(long, value_enum, default_value = "auto")]
    pub method: Method,
    /// Screen a large system as operators do: run every contingency once without control
    /// cleared at `--rank-t1`, rank them (unstable first, the earliest loss of
    /// synchronism first, then the largest rotor-angle separation), and search CCTs only
    /// for the worst K. The outputs list every contingency with its ranking.
    #[arg(long, value_name = "K")]
    pub top: Option<usize>,
    /// The clearing time t1 of the ranking runs (s from t = 0; default t0 + 0.1 s).
    #[arg(long, value_name = "S", requires = "top")]
    pub rank_t1: Option<f64>,
    /// Clearing times checked below each CCT bracket for an earlier boundary, as `dfl cct
    /// --scan` (stability not monotone in t1); 0 (the default): bisection only. With N >
    /// 0 the outputs have `non_monotone` (JSON) or `non_monotone_unstable_s`,
    /// `non_monotone_stable_s` (CSV), and the table marks such a CCT.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub scan: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the results as CSV. Every finished run is recorded in F.csv.part as it
    /// finishes (a killed screen loses only the runs in flight; `--resume F.csv` goes
    /// on from there); F.csv is written when the screen is complete.
    #[arg(long, value_name = "F.csv")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted screen from F.csv.part (give the same other flags: the
    /// record names the screen and is refused for another): the recorded runs are not
    /// run again, and the outputs are those of an uninterrupted screen.
    #[arg(long, value_name = "F.csv")]
    pub resume: Option<PathBuf>,
    /// Write a bar plot (bars per contingency, one colour per law; hollow to the limit:
    /// stable to the search limit; a cross: islanding) as SVG.
    #[arg(long, value_name = "F.svg")]
    pub plot: Option<PathBuf>,
    /// Print a JSON array, one object per contingency and law:
    /// `{branch, end_bus, law, lower_s, upper_s, islands, failure, error}`,
    /// `lower_s`/`upper_s` the last stable and first unstable clearing time t1 (s from t =
    /// 0, as `dfl cct`), `upper_s` null when stable to t1 = t0 + --max, both null when the
    /// clearing islands the network or the search failed; `failure` says why there is no
    /// CCT (`islanded`, `no solution`: the post-fault network or equilibrium has none,
    /// `diverged`: the integrator failed), `error` the message. The CSV has the same
    /// columns. With `--top`, every row also has `rank` (1: the worst at the ranking
    /// clearing time), `stable_at_rank_t1`, `max_separation_at_rank_deg` and
    /// `cct_searched` (false for the contingencies outside the worst K: one row each,
    /// law none, without CCT).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub case: CaseOpt,
}

impl ScreenArgs {
    /// The library's screening options of these flags.
    fn options(&self) -> ScreenOptions {
        ScreenOptions {
            faults: self.faults,
            branches: self.branches.clone(),
            plant: self.plant,
            t0: self.t0,
            tol: self.tol,
            max: self.max,
            t_end: self.tend,
            r_f: self.r_f,
            x_f: self.x_f,
            rtol: self.rtol,
            atol: self.atol,
            method: self.method,
            scan: self.scan,
        }
    }
}

type Row = ScreenRow;

/// The CCT in words for the table: a number (the clearing time t1), `stable to t1 =
/// limit`, `islands`, or `unstable at once`.
fn cct_text(r: &Row, limit: f64) -> String {
    if r.error.is_some() {
        "failed".into()
    } else if r.islands {
        "islands".into()
    } else if r.upper_s.is_none() {
        format!("stable to {limit}")
    } else {
        let mark = if r.non_monotone.is_some() { " !" } else { "" };
        match r.lower_s {
            Some(l) => format!("{l:.4}{mark}"),
            None => format!("unstable at once{mark}"),
        }
    }
}

/// The screen's progress on stderr: one bar per phase (hidden with `--json`).
struct Bars {
    hidden: bool,
    bar: std::sync::Mutex<Option<ProgressBar>>,
}

impl screen::Progress for Bars {
    fn start(&self, phase: screen::Phase, runs: usize) {
        let b = if self.hidden {
            ProgressBar::hidden()
        } else {
            let what = match phase {
                screen::Phase::Ranking { t1_s } => format!("runs cleared at t1 = {t1_s} s"),
                screen::Phase::Cct => "CCT searches".to_string(),
            };
            let b = ProgressBar::new(runs as u64);
            b.set_style(
                ProgressStyle::with_template(&format!(
                    "{{bar:40}} {{pos}}/{{len}} {what}, eta {{eta}}"
                ))
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        };
        if let Ok(mut g) = self.bar.lock() {
            *g = Some(b);
        }
    }
    fn tick(&self) {
        if let Ok(g) = self.bar.lock()
            && let Some(b) = g.as_ref()
        {
            b.inc(1);
        }
    }
    fn finish(&self) {
        if let Ok(mut g) = self.bar.lock()
            && let Some(b) = g.take()
        {
            b.finish_and_clear();
        }
    }
}

pub fn cmd_screen(a: ScreenArgs) -> Result<i32> {
    let case = a.case.load()?;
    crate::out::note_override(&case, a.plant);
    let op = op_name(&case, &a.op)?;
    check_tolerances(a.rtol, a.atol)?;
    if let Some(0) = a.threads {
        return Err(bad("--threads 0: need at least one thread"));
    }
    let opts = a.options();
    let ranking = a.top.map(|top| screen::Ranking {
        top,
        t1_s: a.rank_t1.unwrap_or(a.t0 + 0.1),
    });
    let plan = screen::plan(&case, &op, &a.laws, &opts, ranking, &flag)?;
    let laws = plan.laws.clone();
    let threads = a.threads.unwrap_or(0);
    let out = crate::args::out_or_resume(&a.out, &a.resume)?;
    let name = screen::journal::describe_screen(
        &case,
        &op,
        &laws,
        &opts,
        ranking.map(|r| (r.t1_s, r.top)),
    );
    let (journal, recorded) = match (&out, &a.resume) {
        (Some(o), Some(_)) => {
            let (j, r) = Journal::resume(o, &name)?;
            (Some(j), Some(r))
        }
        (Some(o), None) => (Some(Journal::create(o, &name)?), None),
        (None, _) => (None, None),
    };
    if let Some(r) = &recorded
        && !a.json
    {
        eprintln!(
            "resuming: {} ranking runs and {} CCT searches recorded",
            r.ranked.len(),
            r.rows.len()
        );
    }
    let workers = Workers {
        threads,
        journal: journal.as_ref(),
        recorded: recorded.as_ref(),
        ..Default::default()
    };
    let bars = Bars {
        hidden: a.json,
        bar: std::sync::Mutex::new(None),
    };
    let screened = screen::run(&case, &op, &plan, &opts, workers, &bars)?;
    let rows = &screened.rows;
    let ranking_runs = ranking
        .zip(screened.ranked.as_ref())
        .map(|(r, ranked)| (r.t1_s, ranked));
    let out_rows = screened.output_rows();
    if let Some(p) = &out {
        let text = report::csv_text(&out_rows, ranking_runs.is_some(), a.scan > 0);
        write_atomic(p, text.as_bytes())?;
    }
    if let Some(j) = journal {
        j.finish()?;
    }
    let ranked: Vec<&Row> = rows.iter().collect();
    if let Some(p) = &a.plot {
        use dfl_runtime::plot::{Bar, BarChart, write_bar_svg};
        let chunks: Vec<&[&Row]> = ranked.chunks(laws.len()).collect();
        let categories = chunks
            .iter()
            .map(|c| {
                let k = &c[0].contingency;
                match &k.branch {
                    Some(b) => format!("{b} @{}", k.end_bus),
                    None => format!("bus {}", k.end_bus),
                }
            })
            .collect();
        let series = laws
            .iter()
            .enumerate()
            .map(|(j, l)| {
                let bars = chunks
                    .iter()
                    .map(|c| {
                        let r = c[j];
                        if r.islands || r.error.is_some() {
                            Bar::None
                        } else if r.upper_s.is_none() {
                            Bar::StableToLimit
                        } else {
                            Bar::Value(r.lower_s.unwrap_or(0.0))
                        }
                    })
                    .collect();
                (format!("law {}", l.name()), bars)
            })
            .collect();
        let chart = BarChart {
            title: format!(
                "critical clearing time per contingency, op {op}, fault at t0 = {} s (hollow: stable to t1 = {} s; x: islands)",
                a.t0,
                a.t0 + a.max
            ),
            y_label: "critical clearing time t1 (s)".into(),
            categories,
            series,
            limit: a.t0 + a.max,
        };
        write_bar_svg(p, &chart)?;
    }
    if a.json {
        print_json(&report::json_rows(&out_rows, a.scan > 0));
        return Ok(0);
    }
    println!(
        "contingency screening, op {op}: fault at t0 = {} s; CCT = the critical clearing time t1 (s from t = 0, as dfl cct) by bisection to {} s, searched to t1 = {} s; gain = CCT with the law - CCT without control",
        a.t0,
        a.tol,
        a.t0 + a.max
    );
    if let Some((t1, r)) = &ranking_runs {
        print_ranking(*t1, r, ranked.len() / laws.len());
    }
    if laws.iter().any(|l| *l != Law::None)
        && dfl_runtime::scenario::law_angle_reference(&case) == CentreOfInertia
    {
        println!(
            "law angle reference: {}",
            dfl_runtime::scenario::law_angle_reference(&case).describe()
        );
    }
    let mut head = format!("{:<12} {:>8}", "branch", "end bus");
    for l in &laws {
        head.push_str(&format!(" {:>18}", format!("CCT {} (s)", l.name())));
        if *l != Law::None {
            head.push_str(&format!(" {:>10}", "gain (s)"));
        }
    }
    println!("{head}");
    for chunk in ranked.chunks(laws.len()) {
        let c = &chunk[0].contingency;
        let mut line = format!(
            "{:<12} {:>8}",
            c.branch.clone().unwrap_or_else(|| "-".into()),
            c.end_bus
        );
        let base = chunk[0];
        for r in chunk {
            line.push_str(&format!(" {:>18}", cct_text(r, a.t0 + a.max)));
            if r.law != Law::None {
                let gain = match (r.lower_s, base.lower_s, r.upper_s, base.upper_s) {
                    (Some(x), Some(y), Some(_), Some(_)) => format!("{:+.4}", x - y),
                    _ => "-".into(),
                };
                line.push_str(&format!(" {gain:>10}"));
            }
        }
        println!("{line}");
    }
    for (j, l) in laws.iter().enumerate().skip(1) {
        let pairs: Vec<(&Row, &Row)> = ranked.chunks(laws.len()).map(|c| (c[0], c[j])).collect();
        println!("{}", summary(*l, &pairs, a.tol));
    }
    for r in ranked.iter().filter(|r| r.error.is_some()) {
        println!("failed: {}", r.error.as_deref().unwrap_or_default());
    }
    for r in ranked.iter() {
        if let Some(n) = &r.non_monotone {
            println!(
                "!: {}, law {}: {n:.4}; the CCT is the earliest boundary found",
                fault_words(&r.contingency),
                r.law.name()
            );
        }
    }
    Ok(0)
}

/// "fault at bus B cleared by opening X" (or without an opening).
fn fault_words(c: &dfl_runtime::screen::Contingency) -> String {
    match &c.branch {
        Some(b) => format!("fault at bus {} cleared by opening {b}", c.end_bus),
        None => format!("fault at bus {}", c.end_bus),
    }
}

/// The ranking in words: the counts, and the worst contingencies.
fn print_ranking(t1: f64, ranked: &[Ranked], searched: usize) {
    let unstable = ranked.iter().filter(|r| r.stable == Some(false)).count();
    let failed = ranked.iter().filter(|r| r.stable.is_none()).count();
    println!(
        "ranking: {} contingencies cleared at t1 = {t1} s without control: {unstable} unstable, {} stable, {failed} without a run (islanding, no post-fault solution, a failed integration); CCTs searched for the worst {searched}",
        ranked.len(),
        ranked.len() - unstable - failed
    );
    println!(
        "{:>6} {:<12} {:>8} {:>10} {:>22}",
        "rank", "branch", "end bus", "at t1", "max separation (deg)"
    );
    for (k, r) in ranked.iter().enumerate().take(searched.max(10)) {
        let c = &r.contingency;
        let verdict = match (r.stable, r.t_unstable) {
            (Some(true), _) => "stable".to_string(),
            (Some(false), Some(t)) => format!("lost {t:.3} s"),
            (Some(false), None) => "unstable".to_string(),
            (None, _) => r.failure.unwrap_or("failed").to_string(),
        };
        println!(
            "{:>6} {:<12} {:>8} {:>10} {:>22}",
            k + 1,
            c.branch.clone().unwrap_or_else(|| "-".into()),
            c.end_bus,
            verdict,
            r.max_separation_deg
                .map(|x| format!("{x:.2}"))
                .unwrap_or_else(|| "-".into())
        );
    }
}

/// How a law's CCT compares with the uncontrolled one on one contingency.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    Islands,
    /// Both numbers: the difference (law - none), s.
    Gain(f64),
    /// The law is stable to the search limit where no control has a CCT.
    MadeStableToLimit,
    /// The law is unstable at once where no control has a CCT or is stable to the limit.
    MadeUnstableAtOnce,
    /// No control is unstable at once; the law has a CCT or is stable to the limit.
    Rescued,
    /// Stable to the limit, or unstable at once, both with and without the law.
    Both,
    /// No control is stable to the limit, the law has a CCT.
    LostStableToLimit,
    /// The search failed for either (no comparison).
    Failed,
}

fn outcome(none: &Row, law: &Row) -> Outcome {
    // (stable to the limit, unstable at once, CCT)
    let kind = |r: &Row| match (r.upper_s, r.lower_s) {
        (None, _) => (true, false, None),
        (Some(_), None) => (false, true, None),
        (Some(_), Some(l)) => (false, false, Some(l)),
    };
    if none.islands || law.islands {
        return Outcome::Islands;
    }
    if none.error.is_some() || law.error.is_some() {
        return Outcome::Failed;
    }
    match (kind(none), kind(law)) {
        ((_, _, Some(x)), (_, _, Some(y))) => Outcome::Gain(y - x),
        ((false, false, _), (true, _, _)) => Outcome::MadeStableToLimit,
        ((false, false, _), (_, true, _)) | ((true, _, _), (_, true, _)) => {
            Outcome::MadeUnstableAtOnce
        }
        ((_, true, _), (_, false, _)) => Outcome::Rescued,
        ((true, _, _), (false, false, _)) => Outcome::LostStableToLimit,
        _ => Outcome::Both,
    }
}

/// One law's summary against no control over the non-islanding contingencies: how many
/// CCTs it lengthens, leaves (within the bisection tolerance `tol`), shortens, makes
/// stable to the limit or unstable at once, and the largest gain and loss.
fn summary(law: Law, pairs: &[(&Row, &Row)], tol: f64) -> String {
    let name = |r: &Row| {
        let c = &r.contingency;
        match &c.branch {
            Some(b) => format!("{b} at bus {}", c.end_bus),
            None => format!("bus {}", c.end_bus),
        }
    };
    let outcomes: Vec<(Outcome, &Row)> = pairs.iter().map(|(n, l)| (outcome(n, l), *l)).collect();
    let count = |f: &dyn Fn(Outcome) -> bool| outcomes.iter().filter(|(o, _)| f(*o)).count();
    let total = count(&|o| o != Outcome::Islands && o != Outcome::Failed);
    let gains: Vec<(f64, &Row)> = outcomes
        .iter()
        .filter_map(|(o, r)| match o {
            Outcome::Gain(g) => Some((*g, *r)),
            _ => None,
        })
        .collect();
    let longer = gains.iter().filter(|(g, _)| *g >= tol).count();
    let shorter = gains.iter().filter(|(g, _)| *g <= -tol).count();
    let same = gains.len() - longer - shorter;
    let best = gains.iter().max_by(|a, b| a.0.total_cmp(&b.0));
    let worst = gains.iter().min_by(|a, b| a.0.total_cmp(&b.0));
    let mut text = format!(
        "law {} vs none, {total} contingencies that do not island: CCT longer in {longer}",
        law.name()
    );
    if let Some((g, r)) = best.filter(|(g, _)| *g >= tol) {
        text.push_str(&format!(" (at most {g:+.4} s, {})", name(r)));
    }
    text.push_str(&format!(
        ", the same (within {tol} s) in {same}, shorter in {shorter}"
    ));
    if let Some((g, r)) = worst.filter(|(g, _)| *g <= -tol) {
        text.push_str(&format!(" (at most {g:+.4} s, {})", name(r)));
    }
    text.push_str(&format!(
        "; stable to the limit in {} that have a CCT without control; unstable at once in {} that are not without control; a CCT or stable to the limit in {} of the {} unstable at once without control",
        count(&|o| o == Outcome::MadeStableToLimit),
        count(&|o| o == Outcome::MadeUnstableAtOnce),
        count(&|o| o == Outcome::Rescued),
        pairs
            .iter()
            .filter(|(n, _)| {
                !n.islands && n.error.is_none() && n.upper_s.is_some() && n.lower_s.is_none()
            })
            .count()
    ));
    let failed = count(&|o| o == Outcome::Failed);
    if failed > 0 {
        text.push_str(&format!(
            "; failed (no CCT, for the law or without control) in {failed}, left out"
        ));
    }
    let lost = count(&|o| o == Outcome::LostStableToLimit);
    if lost > 0 {
        text.push_str(&format!(
            "; a CCT in {lost} that are stable to the limit without control"
        ));
    }
    text
}
