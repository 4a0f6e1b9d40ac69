//! PSS/E RAW, revisions 32 and 33: the case identification (base MVA, revision, base
//! frequency), bus, load, fixed shunt, generator, branch and two-winding transformer data,
//! switched shunts at their initial susceptance; the other sections are read to their
//! terminating `0` record and, where they hold devices the import does not model (DC
//! lines, FACTS, GNE, multi-section lines, induction machines), reported as warnings.
//!
//! Record layouts (PSS/E Program Operation Manual, "Power Flow Raw Data File Contents",
//! rev. 32/33; as read by ANDES `andes/io/psse.py` and PowerModels' PSS/E parser):
//! - case id: `IC, SBASE, REV, XFRRAT, NXFRAT, BASFRQ`, then two title lines;
//! - bus: `I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA, NVHI, NVLO, EVHI, EVLO`;
//! - load: `I, ID, STATUS, AREA, ZONE, PL, QL, IP, IQ, YP, YQ, OWNER, SCALE[, INTRPT]`;
//! - fixed shunt: `I, ID, STATUS, GL, BL`;
//! - generator: `I, ID, PG, QG, QT, QB, VS, IREG, MBASE, ZR, ZX, RT, XT, GTAP, STAT,
//!   RMPCT, PT, PB, O1, F1, ...`;
//! - branch: `I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST, MET, LEN, ...`;
//! - transformer (two-winding, four lines): `I, J, K, CKT, CW, CZ, CM, MAG1, MAG2, NMETR,
//!   'NAME', STAT, ...` / `R1-2, X1-2, SBASE1-2` / `WINDV1, NOMV1, ANG1, RATA1, ...` /
//!   `WINDV2, NOMV2`;
//! - switched shunt: `I, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, ...`.

use crate::error::{ImportError, Problem, Warning};
use crate::network::{Branch, Bus, BusType, Generator, Network, SourceFormat, Transformer2W};
use crate::record::{Record, split_free_format};

/// The data sections after the case identification, in file order.
const SECTIONS: [&str; 19] = [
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
        lines: text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect(),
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
    if rev != 32 && rev != 33 {
        return Err(head.error(
            "REV",
            Problem::Unsupported(format!(
                "PSS/E revision {rev}; revisions 32 and 33 are supported"
            )),
        ));
    }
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
        format: SourceFormat::PsseRaw {
            version: rev as u32,
        },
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
    'sections: for section in SECTIONS {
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
            match section {
                "bus" => read_bus(&mut net, &rec)?,
                "load" => read_load(&mut net, &rec)?,
                "fixed shunt" => read_fixed_shunt(&mut net, &rec)?,
                "generator" => read_generator(&mut net, &rec)?,
                "branch" => read_branch(&mut net, &rec)?,
                "transformer" => {
                    let mut more = Vec::new();
                    for _ in 0..3 {
                        match lines.next() {
                            Some((l, t)) => {
                                last_line = l;
                                more.push(Record::new(file, l, section, split_free_format(t).0));
                            }
                            None => {
                                return Err(rec.error("", Problem::CutRecord { lines: 4 }));
                            }
                        }
                    }
                    read_transformer(&mut net, &rec, &more)?;
                }
                "switched shunt" => read_switched_shunt(&mut net, &rec)?,
                _ => {}
            }
        }
        note_skipped(&mut net, section, count, first_record_line);
    }
    Ok(net)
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

fn read_load(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
    let bus = rec.int(0, "I")?;
    let k = bus_index(net, rec, "I", bus)?;
    let pl = rec.num_or(5, "PL", 0.0)?;
    let ql = rec.num_or(6, "QL", 0.0)?;
    let ip = rec.num_or(7, "IP", 0.0)?;
    let iq = rec.num_or(8, "IQ", 0.0)?;
    let yp = rec.num_or(9, "YP", 0.0)?;
    let yq = rec.num_or(10, "YQ", 0.0)?;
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
    b.pd_mw += pl + ip;
    b.qd_mvar += ql + iq;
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

fn read_branch(net: &mut Network, rec: &Record) -> Result<(), ImportError> {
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
    let in_service = in_service(rec, 13, "ST")?;
    if in_service {
        let (gi, bi) = (rec.num_or(9, "GI", 0.0)?, rec.num_or(10, "BI", 0.0)?);
        let (gj, bj) = (rec.num_or(11, "GJ", 0.0)?, rec.num_or(12, "BJ", 0.0)?);
        add_line_shunt(net, kf, gi, bi);
        add_line_shunt(net, kt, gj, bj);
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

fn read_transformer(net: &mut Network, rec: &Record, more: &[Record]) -> Result<(), ImportError> {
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
