//! PSS/E RAW, revisions 32, 33 and 34: the case identification (base MVA, revision, base
//! frequency), bus, load, fixed shunt, generator, branch and two-winding transformer data,
//! revision 34's system switching devices, switched shunts at their initial susceptance;
//! the other sections are read to their terminating `0` record, record by record (a
//! multi-line record as one), and where they hold devices the import does not model (DC
//! lines, FACTS, GNE, multi-section lines, induction machines, revision 34's substation
//! node-breaker data) reported as warnings.
//!
//! The revision is the header's `REV`; a revision other than 32, 33 or 34 is refused. A
//! line beginning with `@!` is a comment (revision 34 writes the column names so).
//!
//! Record layouts (PSS/E Program Operation Manual, "Power Flow Raw Data File Contents",
//! rev. 32/33/34; as read by ANDES `andes/io/psse.py`, PowerModels' PSS/E parser and, for
//! revision 34, GridCal's `IO/raw` parser; the column comments of PSS/E 34.6's own files):
//! - case id: `IC, SBASE, REV, XFRRAT, NXFRAT, BASFRQ`, then two title lines;
//! - (34) system-wide data: records named by their first field (`GENERAL`, `GAUSS`,
//!   `NEWTON`, `ADJUST`, `TYSL`, `SOLVER`, `RATING`: solution settings and rating-set
//!   names, no network data) up to a `0` record;
//! - bus: `I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA, NVHI, NVLO, EVHI, EVLO`;
//! - load: `I, ID, STATUS, AREA, ZONE, PL, QL, IP, IQ, YP, YQ, OWNER, SCALE[, INTRPT]`,
//!   (34) then `DGENP, DGENQ, DGENF` (distributed generation netted from the load when
//!   `DGENF = 1`);
//! - fixed shunt: `I, ID, STATUS, GL, BL`;
//! - generator: `I, ID, PG, QG, QT, QB, VS, IREG, MBASE, ZR, ZX, RT, XT, GTAP, STAT,
//!   RMPCT, PT, PB, O1, F1, ..., O4, F4, WMOD, WPF` (34: `, NREG`);
//! - branch: `I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST, MET, LEN, ...`;
//!   (34) `I, J, CKT, R, X, B, 'NAME', RATE1, ..., RATE12, GI, BI, GJ, BJ, ST, MET, LEN, ...`;
//! - (34) system switching device: `I, J, CKT, X, RATE1, ..., RATE12, STAT, NSTAT, MET,
//!   STYPE, 'NAME'`;
//! - transformer (two-winding, four lines): `I, J, K, CKT, CW, CZ, CM, MAG1, MAG2, NMETR,
//!   'NAME', STAT, ...` / `R1-2, X1-2, SBASE1-2` / `WINDV1, NOMV1, ANG1, RATA1, RATB1,
//!   RATC1, COD1, CONT1, RMA1, RMI1, VMA1, VMI1, NTP1, TAB1, ...` (34: twelve ratings
//!   `RATE1-1, ..., RATE1-12` in place of three) / `WINDV2, NOMV2`;
//! - two-terminal and VSC DC lines: three lines a record; multi-terminal DC: one line,
//!   then `NCONV` converter, `NDCBS` DC bus and `NDCLN` DC link lines;
//! - impedance correction table: one line `I, T1, F1, ..., T11, F11`; (34) `I, T1,
//!   Re(F1), Im(F1), T2, ...`, continued on further lines, up to 99 points or a point
//!   `0, 0, 0`;
//! - switched shunt: `I, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, ...`;
//! - GNE device: `'NAME', 'MODEL', NTERM, BUS1, ..., BUSNTERM, NREAL, NINTG, NCHAR` /
//!   `STATUS, OWNER, NMETR` / then the reals, integers and characters ten a line;
//! - (34) substation: `IS, 'NAME', LATI, LONG, SGR`, each followed by its node, switching
//!   device (`NI, NJ, CKT, 'NAME', TYPE, STATUS, NSTAT, X, ...`) and terminal data, each
//!   ended by a `0` record.

use crate::error::{ImportError, Problem, Warning};
use crate::network::{Branch, Bus, BusType, Generator, Network, SourceFormat, Transformer2W};
use crate::record::{Record, parse_number, split_free_format};

/// The data sections after the case identification (and revision 34's system-wide
/// data), in file order.
fn sections(rev: u32) -> Vec<&'static str> {
    let mut s = vec![
        "bus",
        "load",
        "fixed shunt",
        "generator",
        "branch",
        "transformer",
        "area interchange",
        "two-terminal dc line",
        "vsc dc line",
        "impedance correction table",
        "multi-terminal dc line",
        "multi-section line",
        "zone",
        "inter-area transfer",
        "owner",
        "facts device",
        "switched shunt",
        "gne device",
        "induction machine",
    ];
    if rev >= 34 {
        s.insert(5, "system switching device");
        s.push("substation");
    }
    s
}

/// Sections whose devices change the network and are not imported: warned about.
const NOT_IMPORTED: [&str; 7] = [
    "two-terminal dc line",
    "vsc dc line",
    "multi-terminal dc line",
    "multi-section line",
    "facts device",
    "gne device",
    "induction machine",
];

/// Revision 34's system-wide data records, by their first field: solution settings and
/// rating-set names, nothing of the network.
const SYSTEM_WIDE: [&str; 7] = [
    "GENERAL", "GAUSS", "NEWTON", "ADJUST", "TYSL", "SOLVER", "RATING",
];

struct Lines<'a> {
    lines: Vec<(usize, &'a str)>,
    pos: usize,
}

impl<'a> Lines<'a> {
    fn next(&mut self) -> Option<(usize, &'a str)> {
        let l = self.lines.get(self.pos).copied();
        self.pos += 1;
        l
    }

    /// The next line as a record of `kind`, or the error `cut` when the file ends.
    fn record<'r>(
        &mut self,
        file: &'r str,
        kind: &'r str,
        cut: impl FnOnce() -> ImportError,
    ) -> Result<Record<'r>, ImportError> {
        match self.next() {
            Some((l, t)) => Ok(Record::new(file, l, kind, split_free_format(t).0)),
            None => Err(cut()),
        }
    }
}

/// Is this record a section terminator (`0` first) or the end of data (`Q`)?
fn terminator(fields: &[String]) -> Option<bool> {
    let first = fields.first().map(|s| s.trim())?;
    if first == "Q" || first == "q" {
        return Some(true);
    }
    (first == "0" || first == "0.0" || first == "00").then_some(false)
}

/// Parses a PSS/E RAW file's text; `file` names it in errors and warnings.
pub fn parse_raw(text: &str, file: &str) -> Result<Network, ImportError> {
    let mut lines = Lines {
        lines: text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l))
            .filter(|(_, l)| !l.trim_start().starts_with("@!"))
            .collect(),
        pos: 0,
    };
    let (line, header) = lines.next().ok_or_else(|| {
        ImportError::at(
            file,
            1,
            "case identification",
            "",
            Problem::Missing("the file is empty".into()),
        )
    })?;
    let head = Record::new(
        file,
        line,
        "case identification",
        split_free_format(header).0,
    );
    let ic = head.int_or(0, "IC", 0)?;
    if ic != 0 {
        return Err(head.error(
            "IC",
            Problem::Unsupported(format!(
                "IC = {ic} (a change case); only a base case (IC = 0) can be imported"
            )),
        ));
    }
    let base_mva = head.positive_or(1, "SBASE", 100.0)?;
    let rev = head.int(2, "REV")?;
    if !(32..=34).contains(&rev) {
        return Err(head.error(
            "REV",
            Problem::Unsupported(format!(
                "PSS/E revision {rev}; revisions 32, 33 and 34 are supported"
            )),
        ));
    }
    let rev = rev as u32;
    let base_frequency_hz = head.positive_or(5, "BASFRQ", 60.0)?;
    let mut title = Vec::new();
    for _ in 0..2 {
        match lines.next() {
            Some((_, t)) => title.push(t.trim().to_string()),
            None => {
                return Err(ImportError::at(
                    file,
                    line,
                    "case identification",
                    "",
                    Problem::Truncated {
                        section: "case identification".into(),
                    },
                ));
            }
        }
    }
    let mut net = Network {
        file: file.to_string(),
        format: SourceFormat::PsseRaw { version: rev },
        base_mva,
        base_frequency_hz: Some(base_frequency_hz),
        title: title
            .into_iter()
            .filter(|t| !t.is_empty())
            .collect::<Vec<_>>()
            .join(" / "),
        buses: Vec::new(),
        generators: Vec::new(),
        branches: Vec::new(),
        transformers: Vec::new(),
        warnings: Vec::new(),
    };
    let mut last_line = line;
    if rev >= 34 && !read_system_wide(&mut net, &mut lines, &mut last_line)? {
        return Ok(net);
    }
    let mut switching = SwitchingCount::default();
    let mut ended = false;
    'sections: for section in sections(rev) {
        let mut count = 0usize;
        let mut first_record_line = 0usize;
        loop {
            let Some((line, text)) = lines.next() else {
                return Err(ImportError::at(
                    file,
                    last_line,
                    section,
                    "",
                    Problem::Truncated {
                        section: section.to_string(),
                    },
                ));
            };
            last_line = line;
            let (fields, _) = split_free_format(text);
            if fields.is_empty() {
                continue;
            }
            match terminator(&fields) {
                Some(true) => {
                    note_skipped(&mut net, section, count, first_record_line);
                    note_switching(&mut net, section, count, first_record_line, &switching);
                    ended = true;
                    break 'sections;
                }
                Some(false) => break,
                None => {}
            }
            if count == 0 {
                first_record_line = line;
            }
            count += 1;
            let rec = Record::new(file, line, section, fields);
            let cut = |n: usize| rec.error("", Problem::CutRecord { lines: n });
            match section {
                "bus" => read_bus(&mut net, &rec)?,
                "load" => read_load(&mut net, &rec, rev)?,
                "fixed shunt" => read_fixed_shunt(&mut net, &rec)?,
                "generator" => read_generator(&mut net, &rec)?,
                "branch" => read_branch(&mut net, &rec, rev)?,
                "system switching device" => read_switching_device(&mut net, &rec, &mut switching)?,
                "transformer" => {
                    let mut more = Vec::new();
                    for _ in 0..3 {
                        more.push(lines.record(file, section, || cut(4))?);
                    }
                    last_line = more[2].line;
                    read_transformer(&mut net, &rec, &more, rev)?;
                }
                "two-terminal dc line" | "vsc dc line" => {
                    for _ in 0..2 {
                        last_line = lines.record(file, section, || cut(3))?.line;
                    }
                }
                "multi-terminal dc line" => {
                    let n =
                        rec.count(1, "NCONV")? + rec.count(2, "NDCBS")? + rec.count(3, "NDCLN")?;
                    for _ in 0..n {
                        last_line = lines.record(file, section, || cut(n + 1))?.line;
                    }
                }
                "impedance correction table" if rev >= 34 => {
                    last_line = read_impedance_table(&mut lines, &rec)?;
                }
                "gne device" => {
                    let nterm = rec.count(2, "NTERM")?;
                    let n = |k: usize, name| rec.count(3 + nterm + k, name).map(|v| v.div_ceil(10));
                    let more = 1 + n(0, "NREAL")? + n(1, "NINTG")? + n(2, "NCHAR")?;
                    for _ in 0..more {
                        last_line = lines.record(file, section, || cut(more + 1))?.line;
                    }
                }
                "switched shunt" => read_switched_shunt(&mut net, &rec)?,
                "substation" => last_line = read_substation(&mut lines, &rec, &mut switching)?,
                _ => {}
            }
        }
        note_skipped(&mut net, section, count, first_record_line);
        note_switching(&mut net, section, count, first_record_line, &switching);
    }
    if !ended {
        note_trailing(&mut net, &mut lines);
    }
    Ok(net)
}

/// The warnings for a system switching device or substation section just read.
fn note_switching(
    net: &mut Network,
    section: &str,
    count: usize,
    line: usize,
    switching: &SwitchingCount,
) {
    if section == "system switching device" && switching.in_service > 0 {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line,
            message: format!(
                "{} system switching device(s) in service imported as lines of their reactance X (PSS/E joins the two buses of one whose X is below its zero-impedance threshold THRSHZ)",
                switching.in_service
            ),
        });
    }
    if section == "substation" && count > 0 {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line,
            message: format!(
                "{count} substation(s) with {} node(s) and {} switching device(s), {} of them open: node-breaker data not imported, the bus and branch data are used (an open switching device that splits a bus is not modelled)",
                switching.nodes, switching.station, switching.station_open
            ),
        });
    }
}

#[derive(Default)]
struct SwitchingCount {
    in_service: usize,
    nodes: usize,
    station: usize,
    station_open: usize,
}

/// Revision 34's system-wide data, to its `0` record. Returns false when the file's
/// data end (`Q`) there. A file without the section (its first record a bus) is
/// refused: it is most likely of an older revision, its records laid out otherwise.
fn read_system_wide(
    net: &mut Network,
    lines: &mut Lines,
    last_line: &mut usize,
) -> Result<bool, ImportError> {
    let file = net.file.clone();
    let mut first = true;
    loop {
        let Some((line, text)) = lines.next() else {
            return Err(ImportError::at(
                &file,
                *last_line,
                "system-wide data",
                "",
                Problem::Truncated {
                    section: "system-wide data".into(),
                },
            ));
        };
        *last_line = line;
        let (fields, _) = split_free_format(text);
        if fields.is_empty() {
            continue;
        }
        match terminator(&fields) {
            Some(true) => return Ok(false),
            Some(false) => return Ok(true),
            None => {}
        }
        let key = fields[0].trim().to_ascii_uppercase();
        let word = parse_number(&key).is_none()
            && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if first && parse_number(&key).is_some() {
            // A bus record where revision 34 has its system-wide data: most likely a
            // file of an older revision labelled 34, whose records would be misread.
            return Err(ImportError::at(
                &file,
                line,
                "system-wide data",
                "",
                Problem::Missing(format!(
                    "revision 34 (the header's REV) has system-wide data ended by a 0 record before the bus data, and this line ('{}') is not of them: is the file of an older revision?",
                    text.trim()
                )),
            ));
        } else if word && !SYSTEM_WIDE.contains(&key.as_str()) {
            net.warnings.push(Warning {
                file: file.clone(),
                line,
                message: format!("system-wide data record '{key}' not known: skipped"),
            });
        } else if !word {
            return Err(ImportError::at(
                &file,
                line,
                "system-wide data",
                "first field",
                Problem::OutOfRange {
                    value: fields[0].clone(),
                    expected: format!("a record name ({})", SYSTEM_WIDE.join(", ")),
                },
            ));
        }
        first = false;
    }
}

/// A line with data after the last section known to the revision (before `Q`, or at
/// the end of the file): warned about, once, naming its line.
fn note_trailing(net: &mut Network, lines: &mut Lines) {
    while let Some((line, text)) = lines.next() {
        let (fields, _) = split_free_format(text);
        if fields.is_empty() {
            continue;
        }
        if terminator(&fields) == Some(true) {
            return;
        }
        net.warnings.push(Warning {
            file: net.file.clone(),
            line,
            message: "data after the last section of this revision (from this line to Q or the end of the file): not read".into(),
        });
        return;
    }
}

/// The rest of a revision 34 impedance correction table, whose points `T, Re(F), Im(F)`
/// go on over further lines up to 99 points or a point `0, 0, 0`. Returns the record's
/// last line.
fn read_impedance_table(lines: &mut Lines, rec: &Record) -> Result<usize, ImportError> {
    let mut values: Vec<f64> = Vec::new();
    let mut cur = Record::new(rec.file, rec.line, rec.kind, rec.fields.clone());
    let mut start = 1;
    loop {
        for k in start..cur.fields.len() {
            let name = format!(
                "point {} {}",
                values.len() / 3 + 1,
                ["T", "Re(F)", "Im(F)"][values.len() % 3]
            );
            values.push(cur.num(k, &name)?);
            if values.len().is_multiple_of(3) {
                let p = &values[values.len() - 3..];
                if (p[0] == 0.0 && p[1] == 0.0 && p[2] == 0.0) || values.len() == 3 * 99 {
                    return Ok(cur.line);
                }
            }
        }
        start = 0;
        let unended = |what: &str| {
            rec.error(
                "",
                Problem::Missing(format!(
                    "the {what} ends inside this impedance correction table (no point 0, 0, 0 ends it)"
                )),
            )
        };
        cur = lines.record(rec.file, rec.kind, || unended("file"))?;
        if cur.fields.len() == 1 && terminator(&cur.fields).is_some() {
            return Err(unended("section"));
        }
    }
}

/// A revision 34 substation record and its node, switching device and terminal data,
/// each to its `0` record. Returns the last line read.
fn read_substation(
    lines: &mut Lines,
    rec: &Record,
    count: &mut SwitchingCount,
) -> Result<usize, ImportError> {
    let mut last = rec.line;
    for block in [
        "substation node",
        "substation switching device",
        "substation terminal",
    ] {
        loop {
            let Some((line, text)) = lines.next() else {
                return Err(ImportError::at(
                    rec.file,
                    last,
                    block,
                    "",
                    Problem::Missing(format!(
                        "the {block} data of the substation on line {} have no terminating 0 record",
                        rec.line
                    )),
                ));
            };
            last = line;
            let (fields, _) = split_free_format(text);
            if fields.is_empty() {
                continue;
            }
            match terminator(&fields) {
                Some(true) => {
                    return Err(ImportError::at(
                        rec.file,
                        line,
                        block,
                        "",
                        Problem::Truncated {
                            section: format!("{block} data of the substation on line {}", rec.line),
                        },
                    ));
                }
                Some(false) => break,
                None => {}
            }
            let r = Record::new(rec.file, line, block, fields);
            match block {
                "substation node" => count.nodes += 1,
                "substation switching device" => {
                    count.station += 1;
                    if r.int_or(5, "STATUS", 1)? == 0 {
                        count.station_open += 1;
                    }
                }
                _ => {}
            }
        }
    }
    Ok(last)
}

fn note_skipped(net: &mut Network, section: &str, count: usize, line: usize) {
    if count > 0 && NOT_IMPORTED.contains(&section) {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line,
            message: format!("{count} {section} record(s) not imported (not modelled)"),
        });
    }
}

fn bus_index(net: &Network, rec: &Record, field: &str, bus: i64) -> Result<usize, ImportError> {
    net.buses
        .iter()
        .position(|b| b.number == bus)
        .ok_or_else(|| {
            rec.error(
                field,
                Problem::UnknownBus {
                    bus,
                    network_file: net.file.clone(),
                },
            )
        })
}

fn read_bus(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
    let number = rec.int(0, "I")?;
    if number <= 0 {
        return Err(rec.error(
            "I",
            Problem::OutOfRange {
                value: number.to_string(),
                expected: "a positive bus number".into(),
            },
        ));
    }
    if let Some(b) = net.buses.iter().find(|b| b.number == number) {
        return Err(rec.error(
            "I",
            Problem::DuplicateBus {
                bus: number,
                first_line: b.line,
            },
        ));
    }
    let ide = rec.code_or(3, "IDE", 1, &[1, 2, 3, 4])?;
    net.buses.push(Bus {
        number,
        name: rec.text_or(1, "").trim().to_string(),
        kind: BusType::from_code(ide).unwrap_or(BusType::Pq),
        pd_mw: 0.0,
        qd_mvar: 0.0,
        gs_mw: 0.0,
        bs_mvar: 0.0,
        vm_pu: rec.positive_or(7, "VM", 1.0)?,
        va_deg: rec.num_or(8, "VA", 0.0)?,
        base_kv: rec.num_or(2, "BASKV", 0.0)?,
        line: rec.line,
    });
    Ok(())
}

fn in_service(rec: &Record, index: usize, name: &str) -> Result<bool, ImportError> {
    Ok(rec.int_or(index, name, 1)? != 0)
}

fn read_load(net: &mut Network, rec: &Record, rev: u32) -> Result<(), ImportError> {
    let bus = rec.int(0, "I")?;
    let k = bus_index(net, rec, "I", bus)?;
    let pl = rec.num_or(5, "PL", 0.0)?;
    let ql = rec.num_or(6, "QL", 0.0)?;
    let ip = rec.num_or(7, "IP", 0.0)?;
    let iq = rec.num_or(8, "IQ", 0.0)?;
    let yp = rec.num_or(9, "YP", 0.0)?;
    let yq = rec.num_or(10, "YQ", 0.0)?;
    // Revision 34: distributed generation DGENP + j DGENQ behind the load, in service
    // when DGENF = 1: the bus's net load is the load less it.
    let (dgp, dgq) = if rev >= 34 && rec.code_or(16, "DGENF", 0, &[0, 1])? == 1 {
        (rec.num_or(14, "DGENP", 0.0)?, rec.num_or(15, "DGENQ", 0.0)?)
    } else {
        (0.0, 0.0)
    };
    if !in_service(rec, 2, "STATUS")? {
        return Ok(());
    }
    if ip != 0.0 || iq != 0.0 {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line: rec.line,
            message: format!(
                "load at bus {bus} id '{}': constant-current part IP = {ip}, IQ = {iq} imported as constant power",
                rec.text_or(1, "1")
            ),
        });
    }
    let b = &mut net.buses[k];
    b.pd_mw += pl + ip - dgp;
    b.qd_mvar += ql + iq - dgq;
    // YQ is positive for an inductive load: a negative shunt susceptance.
    b.gs_mw += yp;
    b.bs_mvar -= yq;
    Ok(())
}

fn read_fixed_shunt(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
    let bus = rec.int(0, "I")?;
    let k = bus_index(net, rec, "I", bus)?;
    let gl = rec.num_or(3, "GL", 0.0)?;
    let bl = rec.num_or(4, "BL", 0.0)?;
    if in_service(rec, 2, "STATUS")? {
        net.buses[k].gs_mw += gl;
        net.buses[k].bs_mvar += bl;
    }
    Ok(())
}

fn read_switched_shunt(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
    let bus = rec.int(0, "I")?;
    let k = bus_index(net, rec, "I", bus)?;
    let binit = rec.num_or(9, "BINIT", 0.0)?;
    if in_service(rec, 3, "STAT")? {
        net.buses[k].bs_mvar += binit;
        net.warnings.push(Warning {
            file: net.file.clone(),
            line: rec.line,
            message: format!(
                "switched shunt at bus {bus}: imported as a fixed susceptance of BINIT = {binit} Mvar (its voltage control is not modelled)"
            ),
        });
    }
    Ok(())
}

fn read_generator(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
    let bus = rec.int(0, "I")?;
    bus_index(net, rec, "I", bus)?;
    let id = rec.text_or(1, "1").trim().to_string();
    if let Some(g) = net.generators.iter().find(|g| g.bus == bus && g.id == id) {
        return Err(rec.error(
            "ID",
            Problem::Unsupported(format!(
                "generator '{id}' at bus {bus} is defined twice (first on line {})",
                g.line
            )),
        ));
    }
    let ireg = rec.int_or(7, "IREG", 0)?;
    if ireg != 0 && ireg != bus {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line: rec.line,
            message: format!(
                "generator at bus {bus} id '{id}' regulates remote bus {ireg}: imported as regulating its own bus"
            ),
        });
    }
    // WMOD 2 and 3 (and 4, an infeed machine): PSS/E derives the reactive limits or the
    // reactive power from PG and WPF; the import keeps QT, QB and QG as written.
    let wmod = rec.int_or(26, "WMOD", 0)?;
    if wmod > 1 {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line: rec.line,
            message: format!(
                "generator at bus {bus} id '{id}': WMOD = {wmod} (reactive power from WPF = {}) not modelled: QT, QB and QG imported as written",
                rec.text_or(27, "1.0")
            ),
        });
    }
    let rt = rec.num_or(11, "RT", 0.0)?;
    let xt = rec.num_or(12, "XT", 0.0)?;
    if rt != 0.0 || xt != 0.0 {
        return Err(rec.error(
            "XT",
            Problem::Unsupported(format!(
                "generator at bus {bus} id '{id}' has a step-up transformer in its record (RT = {rt}, XT = {xt}); model it as a transformer record"
            )),
        ));
    }
    let mut mbase_mva = rec.num_or(8, "MBASE", net.base_mva)?;
    if mbase_mva.is_nan() || mbase_mva <= 0.0 {
        net.warnings.push(Warning {
            file: rec.file.to_string(),
            line: rec.line,
            message: format!(
                "generator at bus {bus} id '{id}': MBASE = {mbase_mva}: not positive, the system base {} MVA is used",
                net.base_mva
            ),
        });
        mbase_mva = net.base_mva;
    }
    net.generators.push(Generator {
        bus,
        id,
        pg_mw: rec.num_or(2, "PG", 0.0)?,
        qg_mvar: rec.num_or(3, "QG", 0.0)?,
        qmax_mvar: rec.num_or(4, "QT", 9999.0)?,
        qmin_mvar: rec.num_or(5, "QB", -9999.0)?,
        vg_pu: rec.positive_or(6, "VS", 1.0)?,
        mbase_mva,
        zsource: Some((rec.num_or(9, "ZR", 0.0)?, rec.num_or(10, "ZX", 1.0)?)),
        in_service: in_service(rec, 14, "STAT")?,
        pmax_mw: rec.num_or(16, "PT", 9999.0)?,
        pmin_mw: rec.num_or(17, "PB", -9999.0)?,
        fuel: None,
        line: rec.line,
    });
    Ok(())
}

fn add_line_shunt(net: &mut Network, k: usize, g: f64, b: f64) {
    net.buses[k].gs_mw += g * net.base_mva;
    net.buses[k].bs_mvar += b * net.base_mva;
}

fn read_branch(net: &mut Network, rec: &Record, rev: u32) -> Result<(), ImportError> {
    // Revision 34 puts NAME and twelve ratings where 32 and 33 have three ratings.
    let gi = if rev >= 34 { 19 } else { 9 };
    let from = rec.int(0, "I")?;
    // A negative J marks the metered end; the branch is the same.
    let to = rec.int(1, "J")?.abs();
    let kf = bus_index(net, rec, "I", from)?;
    let kt = bus_index(net, rec, "J", to)?;
    let r = rec.num_or(3, "R", 0.0)?;
    let x = rec.num(4, "X")?;
    if r == 0.0 && x == 0.0 {
        return Err(rec.error(
            "X",
            Problem::OutOfRange {
                value: "0".into(),
                expected: "a nonzero impedance (R = X = 0 is a zero-impedance line, not supported)"
                    .into(),
            },
        ));
    }
    let in_service = in_service(rec, gi + 4, "ST")?;
    if in_service {
        let (g_i, b_i) = (rec.num_or(gi, "GI", 0.0)?, rec.num_or(gi + 1, "BI", 0.0)?);
        let (g_j, b_j) = (
            rec.num_or(gi + 2, "GJ", 0.0)?,
            rec.num_or(gi + 3, "BJ", 0.0)?,
        );
        add_line_shunt(net, kf, g_i, b_i);
        add_line_shunt(net, kt, g_j, b_j);
    }
    net.branches.push(Branch {
        from,
        to,
        circuit: rec.text_or(2, "1").trim().to_string(),
        r,
        x,
        b: rec.num_or(5, "B", 0.0)?,
        ratio: 1.0,
        angle_deg: 0.0,
        in_service,
        transformer: false,
        line: rec.line,
    });
    Ok(())
}

/// A revision 34 system switching device (a breaker or switch between two buses): in
/// service (`STAT = 1`), a line of reactance `X` (PSS/E's default 0.0001 p.u.).
fn read_switching_device(
    net: &mut Network,
    rec: &Record,
    count: &mut SwitchingCount,
) -> Result<(), ImportError> {
    let from = rec.int(0, "I")?;
    let to = rec.int(1, "J")?.abs();
    bus_index(net, rec, "I", from)?;
    bus_index(net, rec, "J", to)?;
    let x = rec.num_or(3, "X", 0.0001)?;
    if x == 0.0 {
        return Err(rec.error(
            "X",
            Problem::OutOfRange {
                value: rec.text_or(3, "0"),
                expected:
                    "a nonzero reactance (X = 0 is a zero-impedance connection, not supported)"
                        .into(),
            },
        ));
    }
    let in_service = rec.code_or(16, "STAT", 1, &[0, 1])? == 1;
    if in_service {
        count.in_service += 1;
    }
    net.branches.push(Branch {
        from,
        to,
        circuit: rec.text_or(2, "1").trim().to_string(),
        r: 0.0,
        x,
        b: 0.0,
        ratio: 1.0,
        angle_deg: 0.0,
        in_service,
        transformer: false,
        line: rec.line,
    });
    Ok(())
}

fn read_transformer(
    net: &mut Network,
    rec: &Record,
    more: &[Record],
    rev: u32,
) -> Result<(), ImportError> {
    let from = rec.int(0, "I")?;
    let to = rec.int(1, "J")?.abs();
    let k = rec.int_or(2, "K", 0)?;
    if k != 0 {
        return Err(rec.error(
            "K",
            Problem::Unsupported(format!(
                "three-winding transformer {from}-{to}-{k}: only two-winding transformers are imported"
            )),
        ));
    }
    let kf = bus_index(net, rec, "I", from)?;
    let kt = bus_index(net, rec, "J", to)?;
    let (l2, l3, l4) = (&more[0], &more[1], &more[2]);
    let t = Transformer2W {
        from,
        to,
        circuit: rec.text_or(3, "1").trim().to_string(),
        cw: rec.code_or(4, "CW", 1, &[1, 2, 3])?,
        cz: rec.code_or(5, "CZ", 1, &[1, 2, 3])?,
        cm: rec.code_or(6, "CM", 1, &[1, 2])?,
        mag1: rec.num_or(7, "MAG1", 0.0)?,
        mag2: rec.num_or(8, "MAG2", 0.0)?,
        in_service: in_service(rec, 11, "STAT")?,
        r12: l2.num_or(0, "R1-2", 0.0)?,
        x12: l2.num(1, "X1-2")?,
        sbase12: l2.positive_or(2, "SBASE1-2", net.base_mva)?,
        windv1: l3.num_or(0, "WINDV1", 1.0)?,
        nomv1: l3.num_or(1, "NOMV1", 0.0)?,
        ang1_deg: l3.num_or(2, "ANG1", 0.0)?,
        windv2: l4.num_or(0, "WINDV2", 1.0)?,
        nomv2: l4.num_or(1, "NOMV2", 0.0)?,
        line: rec.line,
    };
    // TAB1: revision 34 has twelve ratings on this line where 32 and 33 have three.
    let tab_at = if rev >= 34 { 22 } else { 13 };
    let tab = l3.int_or(tab_at, "TAB1", 0)?;
    if tab != 0 {
        net.warnings.push(Warning {
            file: net.file.clone(),
            line: l3.line,
            message: format!(
                "transformer {from}-{to} '{}': impedance correction table TAB1 = {tab} not applied (its impedance imported as written)",
                t.circuit
            ),
        });
    }
    let kv_i = net.buses[kf].base_kv;
    let kv_j = net.buses[kt].base_kv;
    let tap =
        |windv: f64, nomv: f64, kv: f64, field: &str, l: &Record| -> Result<f64, ImportError> {
            let v = match t.cw {
                1 => windv,
                2 => windv / kv,
                _ => windv * if nomv > 0.0 { nomv } else { kv } / kv,
            };
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(l.error(
                    field,
                    Problem::OutOfRange {
                        value: windv.to_string(),
                        expected: "a positive winding ratio (CW = 2 and 3 need the bus base kV)"
                            .into(),
                    },
                ))
            }
        };
    let t1 = tap(t.windv1, t.nomv1, kv_i, "WINDV1", l3)?;
    let t2 = tap(t.windv2, t.nomv2, kv_j, "WINDV2", l4)?;
    // Series impedance on the system base.
    let scale = net.base_mva / t.sbase12;
    let (r, x) = match t.cz {
        1 => (t.r12, t.x12),
        2 => (t.r12 * scale, t.x12 * scale),
        _ => {
            // R1-2: load loss in W; X1-2: |Z| in p.u. on the winding base.
            let r_w = t.r12 / 1e6 / t.sbase12;
            let x_w = (t.x12 * t.x12 - r_w * r_w).max(0.0).sqrt();
            (r_w * scale, x_w * scale)
        }
    };
    if r == 0.0 && x == 0.0 {
        return Err(l2.error(
            "X1-2",
            Problem::OutOfRange {
                value: "0".into(),
                expected: "a nonzero impedance".into(),
            },
        ));
    }
    // PSS/E: bus I - t1:1 - z - 1:t2 - bus J. MATPOWER's tap is at the from end only:
    // ratio t1/t2 and the impedance referred through t2 (z t2^2) give the same admittance
    // matrix.
    if t.in_service && (t.mag1 != 0.0 || t.mag2 != 0.0) {
        let (g, b) = match t.cm {
            1 => (t.mag1, t.mag2),
            _ => {
                // MAG1: no-load loss in W; MAG2: exciting current, p.u. on the winding base.
                let g = t.mag1 / 1e6 / net.base_mva;
                let i0 = t.mag2 * t.sbase12 / net.base_mva;
                (g, -(i0 * i0 - g * g).max(0.0).sqrt())
            }
        };
        add_line_shunt(net, kf, g, b);
    }
    net.branches.push(Branch {
        from,
        to,
        circuit: t.circuit.clone(),
        r: r * t2 * t2,
        x: x * t2 * t2,
        b: 0.0,
        ratio: t1 / t2,
        angle_deg: t.ang1_deg,
        in_service: t.in_service,
        transformer: true,
        line: rec.line,
    });
    net.transformers.push(t);
    Ok(())
}
