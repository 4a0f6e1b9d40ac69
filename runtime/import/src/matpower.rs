//! MATPOWER case files, version 2 (`mpc.version = '2'`): `mpc.baseMVA`, `mpc.bus`,
//! `mpc.gen`, `mpc.branch`, and the generators' fuel from the optional `mpc.genfuel`
//! (for stated default dynamics); `mpc.gencost` and every other field are ignored.
//!
//! Column layouts as in MATPOWER's `caseformat` (`help caseformat`):
//! - bus (13, or 17 with OPF results): `bus_i type Pd Qd Gs Bs area Vm Va baseKV zone Vmax
//!   Vmin`;
//! - gen (10, 21, or 25 with OPF results): `bus Pg Qg Qmax Qmin Vg mBase status Pmax Pmin
//!   ...`;
//! - branch (13, or 17/21 with power-flow/OPF results): `fbus tbus r x b rateA rateB rateC
//!   ratio angle status angmin angmax ...`; `ratio = 0` means a line (1).

use crate::error::{ImportError, Problem};
use crate::network::{Branch, Bus, BusType, Generator, Network, SourceFormat};
use crate::record::parse_number;

const BUS_COLUMNS: [&str; 13] = [
    "bus_i", "type", "Pd", "Qd", "Gs", "Bs", "area", "Vm", "Va", "baseKV", "zone", "Vmax", "Vmin",
];
const GEN_COLUMNS: [&str; 10] = [
    "bus", "Pg", "Qg", "Qmax", "Qmin", "Vg", "mBase", "status", "Pmax", "Pmin",
];
const BRANCH_COLUMNS: [&str; 13] = [
    "fbus", "tbus", "r", "x", "b", "rateA", "rateB", "rateC", "ratio", "angle", "status", "angmin",
    "angmax",
];

/// One matrix row as written: its line and cells.
struct Row {
    line: usize,
    cells: Vec<String>,
}

/// `mpc.NAME = value;` statements: scalars and strings as text, matrices as rows.
enum Value {
    Scalar {
        line: usize,
        text: String,
    },
    Matrix {
        line: usize,
        rows: Vec<Row>,
    },
    /// A cell array of strings (`mpc.genfuel = { 'coal'; ... };`), each with its line.
    Cells {
        line: usize,
        items: Vec<(usize, String)>,
    },
}

/// Removes a `%` comment (outside single-quoted strings).
fn strip_comment(line: &str) -> &str {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '\'' => quoted = !quoted,
            '%' if !quoted => return &line[..i],
            _ => {}
        }
    }
    line
}

fn statements(text: &str, file: &str) -> Result<(String, Vec<(String, Value)>), ImportError> {
    let mut title = String::new();
    let mut out = Vec::new();
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    let mut i = 0;
    while i < lines.len() {
        let (line, raw) = lines[i];
        i += 1;
        let code = strip_comment(raw).trim();
        if code.is_empty() {
            continue;
        }
        if let Some(rest) = code.strip_prefix("function") {
            title = rest
                .split('=')
                .next_back()
                .unwrap_or("")
                .trim()
                .trim_end_matches(';')
                .to_string();
            continue;
        }
        let Some(rest) = code.strip_prefix("mpc.") else {
            continue;
        };
        let Some((name, value)) = rest.split_once('=') else {
            continue;
        };
        let name = name.trim().to_string();
        let value = value.trim();
        let open = value.chars().next();
        if open == Some('[') || open == Some('{') {
            let close = if open == Some('[') { ']' } else { '}' };
            // Collect the body up to the closing bracket, with each piece's line.
            let mut body: Vec<(usize, String)> = vec![(line, value[1..].to_string())];
            let mut closed = body[0].1.contains(close);
            while !closed {
                let Some(&(l, r)) = lines.get(i) else {
                    return Err(ImportError::at(
                        file,
                        line,
                        format!("mpc.{name}"),
                        "",
                        Problem::Unclosed { close },
                    ));
                };
                i += 1;
                let c = strip_comment(r).to_string();
                closed = c.contains(close);
                body.push((l, c));
            }
            if close == '}' {
                // Quoted strings in order (`'ng'; 'coal'`); anything else is skipped.
                let mut items = Vec::new();
                for (l, piece) in &body {
                    let piece = piece.split('}').next().unwrap_or("");
                    let mut parts = piece.split('\'');
                    parts.next();
                    while let Some(text) = parts.next() {
                        items.push((*l, text.trim().to_string()));
                        parts.next();
                    }
                }
                out.push((name, Value::Cells { line, items }));
                continue;
            }
            let mut rows = Vec::new();
            let mut cur = Row {
                line,
                cells: Vec::new(),
            };
            for (l, piece) in body {
                let piece = match piece.find(']') {
                    Some(k) => piece[..k].to_string(),
                    None => piece,
                };
                for (k, part) in piece.split(';').enumerate() {
                    if k > 0 && !cur.cells.is_empty() {
                        rows.push(std::mem::replace(
                            &mut cur,
                            Row {
                                line: l,
                                cells: Vec::new(),
                            },
                        ));
                    }
                    for cell in part.split(|c: char| c.is_whitespace() || c == ',') {
                        if !cell.is_empty() {
                            if cur.cells.is_empty() {
                                cur.line = l;
                            }
                            cur.cells.push(cell.to_string());
                        }
                    }
                }
                // A newline ends a row as well.
                if !cur.cells.is_empty() {
                    rows.push(std::mem::replace(
                        &mut cur,
                        Row {
                            line: l,
                            cells: Vec::new(),
                        },
                    ));
                }
            }
            out.push((name, Value::Matrix { line, rows }));
        } else {
            let text = value
                .trim_end_matches(';')
                .trim()
                .trim_matches('\'')
                .to_string();
            out.push((name, Value::Scalar { line, text }));
        }
    }
    Ok((title, out))
}

struct Cells<'a> {
    file: &'a str,
    matrix: &'a str,
    columns: &'a [&'a str],
    row: &'a Row,
}

impl Cells<'_> {
    fn field(&self, k: usize) -> String {
        match self.columns.get(k) {
            Some(name) => format!("column {} ({name})", k + 1),
            None => format!("column {}", k + 1),
        }
    }

    fn error(&self, k: usize, problem: Problem) -> ImportError {
        ImportError::at(
            self.file,
            self.row.line,
            self.matrix,
            self.field(k),
            problem,
        )
    }

    fn num(&self, k: usize) -> Result<f64, ImportError> {
        let t = &self.row.cells[k];
        parse_number(t).ok_or_else(|| self.error(k, Problem::NotANumber { value: t.clone() }))
    }

    /// A limit, where MATPOWER writes `Inf` and `-Inf`.
    fn limit(&self, k: usize) -> Result<f64, ImportError> {
        match self.row.cells[k].to_ascii_lowercase().as_str() {
            "inf" | "+inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            _ => self.num(k),
        }
    }

    fn int(&self, k: usize) -> Result<i64, ImportError> {
        let v = self.num(k)?;
        if v.fract() != 0.0 || v.abs() > 1e15 {
            return Err(self.error(
                k,
                Problem::NotAnInteger {
                    value: self.row.cells[k].clone(),
                },
            ));
        }
        Ok(v as i64)
    }

    fn positive(&self, k: usize) -> Result<f64, ImportError> {
        let v = self.num(k)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(
                k,
                Problem::OutOfRange {
                    value: self.row.cells[k].clone(),
                    expected: "a positive number".into(),
                },
            ))
        }
    }
}

fn matrix<'a>(
    file: &str,
    statements: &'a [(String, Value)],
    name: &str,
    allowed: &[usize],
) -> Result<&'a [Row], ImportError> {
    let found = statements.iter().rev().find(|(n, _)| n == name);
    let rows = match found {
        Some((_, Value::Matrix { line, rows })) => {
            if rows.is_empty() {
                return Err(ImportError::at(
                    file,
                    *line,
                    format!("mpc.{name}"),
                    "",
                    Problem::Missing(format!("mpc.{name} has no rows")),
                ));
            }
            rows
        }
        Some((_, Value::Scalar { line, text })) => {
            return Err(ImportError::at(
                file,
                *line,
                format!("mpc.{name}"),
                "",
                Problem::Unsupported(format!("'{text}' is not a matrix")),
            ));
        }
        Some((_, Value::Cells { line, .. })) => {
            return Err(ImportError::at(
                file,
                *line,
                format!("mpc.{name}"),
                "",
                Problem::Unsupported("a cell array is not a matrix".to_string()),
            ));
        }
        None => {
            return Err(ImportError::at(
                file,
                1,
                format!("mpc.{name}"),
                "",
                Problem::Missing(format!("the file has no mpc.{name} matrix")),
            ));
        }
    };
    for row in rows {
        if !allowed.contains(&row.cells.len()) {
            let list: Vec<String> = allowed.iter().map(|n| n.to_string()).collect();
            return Err(ImportError::at(
                file,
                row.line,
                format!("mpc.{name}"),
                "",
                Problem::ColumnCount {
                    found: row.cells.len(),
                    expected: list.join(" or "),
                },
            ));
        }
    }
    Ok(rows)
}

/// Parses a MATPOWER version-2 case file's text; `file` names it in errors.
pub fn parse_matpower(text: &str, file: &str) -> Result<Network, ImportError> {
    let (title, st) = statements(text, file)?;
    let scalar = |name: &str| {
        st.iter().rev().find_map(|(n, v)| match v {
            Value::Scalar { line, text } if n == name => Some((*line, text.clone())),
            _ => None,
        })
    };
    match scalar("version") {
        Some((_, v)) if v == "2" => {}
        Some((line, v)) => {
            return Err(ImportError::at(
                file,
                line,
                "mpc.version",
                "",
                Problem::Unsupported(format!(
                    "MATPOWER case format version '{v}'; version 2 is supported"
                )),
            ));
        }
        None => {
            return Err(ImportError::at(
                file,
                1,
                "mpc.version",
                "",
                Problem::Missing(
                    "the file has no mpc.version (a MATPOWER version-2 case file sets mpc.version = '2')".into(),
                ),
            ));
        }
    }
    let base_mva = match scalar("baseMVA") {
        Some((line, t)) => match parse_number(&t) {
            Some(v) if v > 0.0 => v,
            _ => {
                return Err(ImportError::at(
                    file,
                    line,
                    "mpc.baseMVA",
                    "",
                    Problem::NotANumber { value: t },
                ));
            }
        },
        None => {
            return Err(ImportError::at(
                file,
                1,
                "mpc.baseMVA",
                "",
                Problem::Missing("the file has no mpc.baseMVA".into()),
            ));
        }
    };
    let mut net = Network {
        file: file.to_string(),
        format: SourceFormat::Matpower,
        base_mva,
        base_frequency_hz: None,
        title,
        buses: Vec::new(),
        generators: Vec::new(),
        branches: Vec::new(),
        transformers: Vec::new(),
        warnings: Vec::new(),
    };
    for row in matrix(file, &st, "bus", &[13, 17])? {
        let c = Cells {
            file,
            matrix: "mpc.bus",
            columns: &BUS_COLUMNS,
            row,
        };
        let number = c.int(0)?;
        if number <= 0 {
            return Err(c.error(
                0,
                Problem::OutOfRange {
                    value: row.cells[0].clone(),
                    expected: "a positive bus number".into(),
                },
            ));
        }
        if let Some(b) = net.buses.iter().find(|b| b.number == number) {
            return Err(c.error(
                0,
                Problem::DuplicateBus {
                    bus: number,
                    first_line: b.line,
                },
            ));
        }
        let kind = BusType::from_code(c.int(1)?).ok_or_else(|| {
            c.error(
                1,
                Problem::OutOfRange {
                    value: row.cells[1].clone(),
                    expected: "1 (PQ), 2 (PV), 3 (reference) or 4 (isolated)".into(),
                },
            )
        })?;
        net.buses.push(Bus {
            number,
            name: String::new(),
            kind,
            pd_mw: c.num(2)?,
            qd_mvar: c.num(3)?,
            gs_mw: c.num(4)?,
            bs_mvar: c.num(5)?,
            vm_pu: c.positive(7)?,
            va_deg: c.num(8)?,
            base_kv: c.num(9)?,
            line: row.line,
        });
    }
    for row in matrix(file, &st, "gen", &[10, 21, 25])? {
        let c = Cells {
            file,
            matrix: "mpc.gen",
            columns: &GEN_COLUMNS,
            row,
        };
        let bus = c.int(0)?;
        if net.bus(bus).is_none() {
            return Err(c.error(
                0,
                Problem::UnknownBus {
                    bus,
                    network_file: file.to_string(),
                },
            ));
        }
        let id = (net.generators.iter().filter(|g| g.bus == bus).count() + 1).to_string();
        // mBase is information only to MATPOWER's load flow; 0 (as some distributed
        // files have) is the system base.
        let mut mbase_mva = c.num(6)?;
        if mbase_mva.is_nan() || mbase_mva <= 0.0 {
            net.warnings.push(crate::Warning {
                file: file.to_string(),
                line: row.line,
                message: format!(
                    "mpc.gen: generator at bus {bus}: mBase = {}: not positive, the system base {} MVA is used",
                    row.cells[6], net.base_mva
                ),
            });
            mbase_mva = net.base_mva;
        }
        net.generators.push(Generator {
            bus,
            id,
            pg_mw: c.num(1)?,
            qg_mvar: c.num(2)?,
            qmax_mvar: c.limit(3)?,
            qmin_mvar: c.limit(4)?,
            vg_pu: c.positive(5)?,
            mbase_mva,
            in_service: c.num(7)? > 0.0,
            zsource: None,
            pmax_mw: c.limit(8)?,
            pmin_mw: c.limit(9)?,
            fuel: None,
            line: row.line,
        });
    }
    for row in matrix(file, &st, "branch", &[13, 17, 21])? {
        let c = Cells {
            file,
            matrix: "mpc.branch",
            columns: &BRANCH_COLUMNS,
            row,
        };
        let from = c.int(0)?;
        let to = c.int(1)?;
        for (k, bus) in [(0, from), (1, to)] {
            if net.bus(bus).is_none() {
                return Err(c.error(
                    k,
                    Problem::UnknownBus {
                        bus,
                        network_file: file.to_string(),
                    },
                ));
            }
        }
        let (r, x) = (c.num(2)?, c.num(3)?);
        if r == 0.0 && x == 0.0 {
            return Err(c.error(
                3,
                Problem::OutOfRange {
                    value: row.cells[3].clone(),
                    expected: "a nonzero impedance (r = x = 0 is not supported)".into(),
                },
            ));
        }
        let tap = c.num(8)?;
        let angle = c.num(9)?;
        if tap < 0.0 {
            return Err(c.error(
                8,
                Problem::OutOfRange {
                    value: row.cells[8].clone(),
                    expected: "0 (a line) or a positive ratio".into(),
                },
            ));
        }
        let circuit = (net
            .branches
            .iter()
            .filter(|b| (b.from, b.to) == (from, to) || (b.from, b.to) == (to, from))
            .count()
            + 1)
        .to_string();
        net.branches.push(Branch {
            from,
            to,
            circuit,
            r,
            x,
            b: c.num(4)?,
            ratio: if tap == 0.0 { 1.0 } else { tap },
            angle_deg: angle,
            in_service: c.num(10)? > 0.0,
            transformer: tap != 0.0 || angle != 0.0,
            line: row.line,
        });
    }
    // The generators' fuel (MATPOWER's optional `mpc.genfuel`, one per gen row).
    if let Some((_, Value::Cells { line, items })) = st.iter().rev().find(|(n, _)| n == "genfuel") {
        if items.len() == net.generators.len() {
            for (g, (_, fuel)) in net.generators.iter_mut().zip(items) {
                g.fuel = Some(fuel.clone());
            }
        } else {
            net.warnings.push(crate::Warning {
                file: file.to_string(),
                line: *line,
                message: format!(
                    "mpc.genfuel has {} entries for {} generators: not used",
                    items.len(),
                    net.generators.len()
                ),
            });
        }
    }
    Ok(net)
}
