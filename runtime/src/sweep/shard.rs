//! Shards of a sweep grid for batch schedulers (`dfl sweep --shard K/N`) and their merge
//! (`dfl sweep merge`).

use crate::error::Result;

/// Column of a shard's CSV with the scenario's index in the whole grid (`dfl sweep --shard`).
pub const SHARD_INDEX_COLUMN: &str = "scenario";

/// Parse `K/N` (1 <= K <= N): the K-th of N shards.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        crate::error::Error::bad_input(format!(
            "shard {s}: expected K/N with 1 <= K <= N (the K-th of N shards)"
        ))
    };
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The scenarios of shard `k` of `n` (1-based) of a grid of `total`: a contiguous block,
/// the blocks as even as they can be, so any scheduler gets the same split.
pub fn shard_range(total: usize, k: usize, n: usize) -> std::ops::Range<usize> {
    (total * (k - 1) / n)..(total * k / n)
}

/// Join shard CSVs (`(name, text)`, in any order) into the [`super::sweep_csv`] text of the whole
/// grid. Every shard of the same split must be there exactly once; errors name the part.
/// Every record of a shard is one line (error messages are written on one line).
pub fn merge_shards(parts: &[(String, String)]) -> Result<String> {
    use crate::error::Error;
    let mut split: Option<(usize, usize)> = None;
    let mut seen: Vec<Option<String>> = Vec::new();
    let mut rows: Vec<Option<String>> = Vec::new();
    let mut header: Option<String> = None;
    for (name, text) in parts {
        let bad = |m: String| Error::bad_input(format!("{name}: {m}"));
        let mut lines: Vec<&str> = text.lines().collect();
        let trailer = lines.pop().unwrap_or_default();
        let spec = trailer.strip_prefix("# shard ").ok_or_else(|| {
            bad("not a shard of a sweep grid (no `# shard K/N of TOTAL` last line)".into())
        })?;
        let (kn, total) = spec
            .split_once(" of ")
            .ok_or_else(|| bad(format!("bad shard line `{trailer}`")))?;
        let (k, n) = parse_shard(kn).map_err(|e| bad(e.to_string()))?;
        let total: usize = total
            .trim()
            .parse()
            .map_err(|_| bad(format!("bad shard line `{trailer}`")))?;
        match split {
            None => {
                split = Some((n, total));
                seen = vec![None; n];
                rows = vec![None; total];
            }
            Some((n0, t0)) if (n0, t0) != (n, total) => {
                return Err(bad(format!(
                    "shard of {n} shards of {total} scenarios, but the first part is of {n0} shards of {t0}"
                )));
            }
            _ => {}
        }
        if let Some(other) = &seen[k - 1] {
            return Err(bad(format!("shard {k}/{n} is also in {other}")));
        }
        seen[k - 1] = Some(name.clone());
        let Some((head, body)) = lines.split_first() else {
            return Err(bad("empty".into()));
        };
        let h = head
            .strip_prefix(&format!("{SHARD_INDEX_COLUMN},"))
            .ok_or_else(|| {
                bad(format!(
                    "header does not start with `{SHARD_INDEX_COLUMN},`"
                ))
            })?;
        match &header {
            None => header = Some(h.to_string()),
            Some(h0) if h0 != h => return Err(bad(format!("header `{h}` differs from `{h0}`"))),
            _ => {}
        }
        let range = shard_range(total, k, n);
        if body.len() != range.len() {
            return Err(bad(format!(
                "shard {k}/{n} should have {} rows, has {} (incomplete?)",
                range.len(),
                body.len()
            )));
        }
        for (line_no, l) in body.iter().enumerate() {
            let (idx, rest) = l.split_once(',').ok_or_else(|| {
                bad(format!(
                    "line {}: no `{SHARD_INDEX_COLUMN}` value",
                    line_no + 2
                ))
            })?;
            let idx: usize = idx
                .parse()
                .map_err(|_| bad(format!("line {}: bad index `{idx}`", line_no + 2)))?;
            if !range.contains(&idx) {
                return Err(bad(format!(
                    "line {}: scenario {idx} is not in shard {k}/{n} ({range:?})",
                    line_no + 2
                )));
            }
            rows[idx] = Some(rest.to_string());
        }
    }
    let Some((n, _)) = split else {
        return Err(Error::bad_input("no parts to merge"));
    };
    let missing: Vec<String> = (0..n)
        .filter(|k| seen[*k].is_none())
        .map(|k| format!("{}/{n}", k + 1))
        .collect();
    if !missing.is_empty() {
        return Err(Error::bad_input(format!(
            "missing shard(s) {}",
            missing.join(", ")
        )));
    }
    let mut text = format!("{}\n", header.unwrap_or_default());
    for (i, r) in rows.into_iter().enumerate() {
        let r = r.ok_or_else(|| Error::bad_input(format!("scenario {i} is in no part")))?;
        text.push_str(&r);
        text.push('\n');
    }
    Ok(text)
}

#[cfg(test)]
mod shard_tests {
    use super::*;

    #[test]
    fn shards_cover_every_scenario_once_in_order() {
        for total in [0usize, 1, 5, 12, 97] {
            for n in 1..=7 {
                let all: Vec<usize> = (1..=n).flat_map(|k| shard_range(total, k, n)).collect();
                assert_eq!(all, (0..total).collect::<Vec<_>>(), "total {total}, n {n}");
            }
        }
        assert_eq!(parse_shard("2/5").unwrap(), (2, 5));
        for bad in ["0/5", "6/5", "5", "a/b", "1/0"] {
            let e = parse_shard(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("shard {bad}: expected K/N")), "{e}");
        }
    }
}
