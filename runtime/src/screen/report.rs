//! The rows of a screen as `dfl screen --json` and `--out` write them (and Python's
//! `Case.screen` reads them): one per contingency and law with a CCT search, then, for a
//! ranking screen, one per contingency ranked and not searched.

use super::{Contingency, Ranked, ScreenRow};
use crate::models::Law;
use serde_json::json;

/// One output row: a CCT row, or a contingency ranked and not searched.
#[derive(Clone, Copy, Debug)]
pub struct OutRow<'a> {
    pub contingency: &'a Contingency,
    pub law: Law,
    pub cct: Option<&'a ScreenRow>,
    /// Position in the ranking (1: the worst) and the ranking run.
    pub rank: Option<(usize, &'a Ranked)>,
}

/// The fields every row has: `lower_s`, `upper_s`, `islands`, `failure`, `error`.
pub type CctFields<'a> = (
    Option<f64>,
    Option<f64>,
    bool,
    Option<&'static str>,
    Option<&'a str>,
);

impl<'a> OutRow<'a> {
    /// The CCT row's fields, or the ranking run's failure for a contingency not searched.
    pub fn cct_fields(&self) -> CctFields<'a> {
        match (self.cct, self.rank) {
            (Some(r), _) => (
                r.lower_s,
                r.upper_s,
                r.islands,
                r.failure,
                r.error.as_deref(),
            ),
            (None, Some((_, rk))) => (
                None,
                None,
                rk.failure == Some("islanded"),
                rk.failure,
                rk.error.as_deref(),
            ),
            (None, None) => (None, None, false, None, None),
        }
    }

    /// The row as a JSON object: `branch, end_bus, law, lower_s, upper_s, islands,
    /// failure, error`, with a ranking `rank, stable_at_rank_t1,
    /// max_separation_at_rank_deg, cct_searched`, and with a scan (`with_scan`)
    /// `non_monotone` (null or `{unstable_s, stable_s}`, as `dfl cct`'s).
    pub fn json(&self, with_scan: bool) -> serde_json::Value {
        let (lower, upper, islands, failure, error) = self.cct_fields();
        let mut o = json!({
            "branch": self.contingency.branch,
            "end_bus": self.contingency.end_bus,
            "law": self.law.name(),
            "lower_s": lower,
            "upper_s": upper,
            "islands": islands,
            "failure": failure,
            "error": error,
        });
        if let Some((k, rk)) = self.rank {
            o["rank"] = json!(k);
            o["stable_at_rank_t1"] = json!(rk.stable);
            o["max_separation_at_rank_deg"] = json!(rk.max_separation_deg);
            o["cct_searched"] = json!(self.cct.is_some());
        }
        if with_scan {
            o["non_monotone"] = json!(self.cct.and_then(|r| r.non_monotone.as_ref()));
        }
        o
    }
}

/// The CCT rows (in their order), each with its ranking when there is one, then the
/// ranked contingencies without a CCT search, in ranking order.
pub fn output_rows<'a>(cct_rows: &'a [ScreenRow], ranked: Option<&'a [Ranked]>) -> Vec<OutRow<'a>> {
    let key = |c: &'a Contingency| (c.branch.as_deref(), c.end_bus.as_str());
    let positions: std::collections::HashMap<(Option<&str>, &str), usize> = ranked
        .unwrap_or_default()
        .iter()
        .enumerate()
        .map(|(k, r)| (key(&r.contingency), k))
        .collect();
    let mut out: Vec<OutRow<'a>> = cct_rows
        .iter()
        .map(|r| OutRow {
            contingency: &r.contingency,
            law: r.law,
            cct: Some(r),
            rank: ranked.and_then(|rk| {
                positions
                    .get(&key(&r.contingency))
                    .map(|&k| (k + 1, &rk[k]))
            }),
        })
        .collect();
    if let Some(rk) = ranked {
        let searched: std::collections::HashSet<(Option<&str>, &str)> =
            cct_rows.iter().map(|r| key(&r.contingency)).collect();
        out.extend(
            rk.iter()
                .enumerate()
                .filter(|(_, x)| !searched.contains(&key(&x.contingency)))
                .map(|(k, x)| OutRow {
                    contingency: &x.contingency,
                    law: Law::None,
                    cct: None,
                    rank: Some((k + 1, x)),
                }),
        );
    }
    out
}

/// The rows as a JSON array ([`OutRow::json`]).
pub fn json_rows(rows: &[OutRow<'_>], with_scan: bool) -> serde_json::Value {
    serde_json::Value::Array(rows.iter().map(|r| r.json(with_scan)).collect())
}

fn fmt_s(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

/// The rows as CSV text, the JSON's columns (the ranking's when `with_rank`; the scan's,
/// `non_monotone_unstable_s` and `non_monotone_stable_s`, when `with_scan`).
pub fn csv_text(rows: &[OutRow<'_>], with_rank: bool, with_scan: bool) -> String {
    let mut text = String::from("branch,end_bus,law,lower_s,upper_s,islands,failure,error");
    if with_rank {
        text.push_str(",rank,stable_at_rank_t1,max_separation_at_rank_deg,cct_searched");
    }
    if with_scan {
        text.push_str(",non_monotone_unstable_s,non_monotone_stable_s");
    }
    text.push('\n');
    for r in rows {
        let (lower, upper, islands, failure, error) = r.cct_fields();
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{}",
            r.contingency.branch.clone().unwrap_or_default(),
            r.contingency.end_bus,
            r.law.name(),
            fmt_s(lower),
            fmt_s(upper),
            islands as u8,
            failure.unwrap_or_default(),
            error
                .map(|m| format!("\"{}\"", m.replace('"', "\"\"")))
                .unwrap_or_default()
        ));
        if with_rank {
            let (k, stable, sep) = match r.rank {
                Some((k, rk)) => (
                    k.to_string(),
                    rk.stable.map(|s| (s as u8).to_string()).unwrap_or_default(),
                    rk.max_separation_deg
                        .map(|x| format!("{x:.4}"))
                        .unwrap_or_default(),
                ),
                None => Default::default(),
            };
            text.push_str(&format!(",{k},{stable},{sep},{}", r.cct.is_some() as u8));
        }
        if with_scan {
            let nm = r.cct.and_then(|c| c.non_monotone.as_ref());
            text.push_str(&format!(
                ",{},{}",
                fmt_s(nm.map(|n| n.unstable_s)),
                fmt_s(nm.map(|n| n.stable_s))
            ));
        }
        text.push('\n');
    }
    text
}
