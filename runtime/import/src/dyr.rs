//! PSS/E dynamic data (DYR): free-format records `BUS 'MODEL' ID p1 p2 ... /`, possibly
//! over several lines. The machine models `GENCLS`, `GENSAL` and `GENROU` are read with
//! their parameters by name (PSS/E Model Library order, as ANDES `andes/io/psse-dyr.yaml`
//! maps them); every other record (exciters, governors, stabilizers, ...) is returned as a
//! [`Warning`] naming the record, bus and id, and skipped.

use crate::error::{ImportError, Problem, Warning};
use crate::network::Network;
use crate::record::{Record, split_free_format};

/// `GENCLS`: the classical machine. On the machine MVA base.
#[derive(Debug, Clone, PartialEq)]
pub struct Gencls {
    /// Inertia constant H, s.
    pub h: f64,
    /// Damping D, p.u. torque / p.u. speed deviation.
    pub d: f64,
}

/// `GENSAL`: salient-pole machine with subtransient circuits and saturation.
#[derive(Debug, Clone, PartialEq)]
pub struct Gensal {
    pub t_d0_prime: f64,
    pub t_d0_subtransient: f64,
    pub t_q0_subtransient: f64,
    pub h: f64,
    pub d: f64,
    pub x_d: f64,
    pub x_q: f64,
    pub x_d_prime: f64,
    pub x_d_subtransient: f64,
    pub x_l: f64,
    pub s_1_0: f64,
    pub s_1_2: f64,
}

/// `GENROU`: round-rotor machine with subtransient circuits and saturation.
#[derive(Debug, Clone, PartialEq)]
pub struct Genrou {
    pub t_d0_prime: f64,
    pub t_d0_subtransient: f64,
    pub t_q0_prime: f64,
    pub t_q0_subtransient: f64,
    pub h: f64,
    pub d: f64,
    pub x_d: f64,
    pub x_q: f64,
    pub x_d_prime: f64,
    pub x_q_prime: f64,
    /// X''d = X''q.
    pub x_subtransient: f64,
    pub x_l: f64,
    pub s_1_0: f64,
    pub s_1_2: f64,
}

/// PSS/E parameter names, in record order.
pub const GENCLS_PARAMETERS: [&str; 2] = ["H", "D"];
pub const GENSAL_PARAMETERS: [&str; 12] = [
    "T'do", "T''do", "T''qo", "H", "D", "Xd", "Xq", "X'd", "X''d", "Xl", "S(1.0)", "S(1.2)",
];
pub const GENROU_PARAMETERS: [&str; 14] = [
    "T'do", "T''do", "T'qo", "T''qo", "H", "D", "Xd", "Xq", "X'd", "X'q", "X''d", "Xl", "S(1.0)",
    "S(1.2)",
];

#[derive(Debug, Clone, PartialEq)]
pub enum MachineModel {
    Gencls(Gencls),
    Gensal(Gensal),
    Genrou(Genrou),
}

impl MachineModel {
    pub fn name(&self) -> &'static str {
        match self {
            MachineModel::Gencls(_) => "GENCLS",
            MachineModel::Gensal(_) => "GENSAL",
            MachineModel::Genrou(_) => "GENROU",
        }
    }

    /// Every parameter with its PSS/E name, in record order.
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        let v: Vec<f64> = match self {
            MachineModel::Gencls(m) => vec![m.h, m.d],
            MachineModel::Gensal(m) => vec![
                m.t_d0_prime,
                m.t_d0_subtransient,
                m.t_q0_subtransient,
                m.h,
                m.d,
                m.x_d,
                m.x_q,
                m.x_d_prime,
                m.x_d_subtransient,
                m.x_l,
                m.s_1_0,
                m.s_1_2,
            ],
            MachineModel::Genrou(m) => vec![
                m.t_d0_prime,
                m.t_d0_subtransient,
                m.t_q0_prime,
                m.t_q0_subtransient,
                m.h,
                m.d,
                m.x_d,
                m.x_q,
                m.x_d_prime,
                m.x_q_prime,
                m.x_subtransient,
                m.x_l,
                m.s_1_0,
                m.s_1_2,
            ],
        };
        let names: &[&'static str] = match self {
            MachineModel::Gencls(_) => &GENCLS_PARAMETERS,
            MachineModel::Gensal(_) => &GENSAL_PARAMETERS,
            MachineModel::Genrou(_) => &GENROU_PARAMETERS,
        };
        names.iter().copied().zip(v).collect()
    }
}

/// A machine record: which generator (bus, id) and its model.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineRecord {
    pub bus: i64,
    pub id: String,
    pub model: MachineModel,
    /// First line of the record.
    pub line: usize,
}

/// A record of a model other than a machine model (an exciter, governor, stabilizer or
/// anything else) at a bus: kept with its raw fields so that a converter that knows the
/// model can read it. The parser also warns that it skipped it ([`Dyr::warnings`], same
/// line).
#[derive(Debug, Clone, PartialEq)]
pub struct OtherRecord {
    /// The generator's bus.
    pub bus: i64,
    /// The generator's id.
    pub id: String,
    /// The model name, upper case and trimmed (`ESST3A`).
    pub model: String,
    /// The fields after `bus 'MODEL' id`, as written.
    pub fields: Vec<String>,
    /// First line of the record.
    pub line: usize,
}

/// A parsed DYR file: the machine records in file order, the other records at a bus, and
/// a warning per skipped record.
#[derive(Debug, Clone, PartialEq)]
pub struct Dyr {
    pub file: String,
    pub machines: Vec<MachineRecord>,
    /// Records of other models at a bus, in file order (each also warned about).
    pub others: Vec<OtherRecord>,
    pub warnings: Vec<Warning>,
}

/// What a skipped model is, for the warning (a short list of common PSS/E models).
pub fn model_class(name: &str) -> &'static str {
    const EXCITERS: [&str; 16] = [
        "EXDC1", "EXDC2", "EXST1", "ESST1A", "ESST3A", "ESST4B", "ESDC1A", "ESDC2A", "ESAC1A",
        "IEEET1", "IEEEX1", "SEXS", "SCRX", "EXAC1", "IEEET3", "REXS",
    ];
    const GOVERNORS: [&str; 9] = [
        "TGOV1", "IEEEG1", "IEEEG2", "IEEEG3", "HYGOV", "GAST", "GGOV1", "TGOV2", "WSIEG1",
    ];
    const STABILIZERS: [&str; 6] = ["IEEEST", "ST2CUT", "STAB1", "PSS2A", "PSS2B", "STAB2A"];
    if EXCITERS.contains(&name) {
        "exciter"
    } else if GOVERNORS.contains(&name) {
        "governor"
    } else if STABILIZERS.contains(&name) {
        "power system stabilizer"
    } else {
        "model"
    }
}

/// Parses a DYR file's text; `file` names it in errors and warnings.
pub fn parse_dyr(text: &str, file: &str) -> Result<Dyr, ImportError> {
    let mut dyr = Dyr {
        file: file.to_string(),
        machines: Vec::new(),
        others: Vec::new(),
        warnings: Vec::new(),
    };
    let mut fields: Vec<String> = Vec::new();
    let mut start = 0usize;
    for (i, line) in text.lines().enumerate() {
        let (f, slash) = split_free_format(line);
        if fields.is_empty() && !f.is_empty() {
            start = i + 1;
        }
        fields.extend(f);
        if slash && !fields.is_empty() {
            let rec = Record::new(file, start, "DYR", std::mem::take(&mut fields));
            read_record(&mut dyr, rec)?;
        }
    }
    if !fields.is_empty() {
        return Err(ImportError::at(
            file,
            start,
            format!("DYR '{}'", fields.get(1).map(|s| s.trim()).unwrap_or("")),
            "",
            Problem::UnterminatedRecord,
        ));
    }
    Ok(dyr)
}

fn read_record(dyr: &mut Dyr, mut rec: Record) -> Result<(), ImportError> {
    let model = rec.text_or(1, "").trim().to_ascii_uppercase();
    let id = rec.text_or(2, "1").trim().to_string();
    let bus_text = rec.text_or(0, "").trim().to_string();
    let bus = match crate::record::parse_number(&bus_text) {
        Some(b) if b.fract() == 0.0 && b > 0.0 && b < 1e15 => b as i64,
        _ => {
            dyr.warnings.push(Warning {
                file: dyr.file.clone(),
                line: rec.line,
                message: format!(
                    "record '{model}' for '{bus_text}' (not a bus number) is not a machine model: skipped"
                ),
            });
            return Ok(());
        }
    };
    let names: &[&str] = match model.as_str() {
        "GENCLS" => &GENCLS_PARAMETERS,
        "GENSAL" => &GENSAL_PARAMETERS,
        "GENROU" => &GENROU_PARAMETERS,
        _ => {
            dyr.warnings.push(Warning {
                file: dyr.file.clone(),
                line: rec.line,
                message: format!(
                    "{model} ({}) at bus {bus} id '{id}' is not modelled: skipped",
                    model_class(&model)
                ),
            });
            dyr.others.push(OtherRecord {
                bus,
                id,
                model,
                fields: rec.fields.iter().skip(3).cloned().collect(),
                line: rec.line,
            });
            return Ok(());
        }
    };
    let kind: &'static str = match model.as_str() {
        "GENCLS" => "GENCLS",
        "GENSAL" => "GENSAL",
        _ => "GENROU",
    };
    rec.kind = kind;
    let n = rec.fields.len().saturating_sub(3);
    if n != names.len() {
        return Err(rec.error(
            "",
            Problem::Unsupported(format!(
                "{kind} at bus {bus} id '{id}' has {n} parameters, expected {} ({})",
                names.len(),
                names.join(" ")
            )),
        ));
    }
    let mut p = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        p.push(rec.num(3 + k, name)?);
    }
    let model = match kind {
        "GENCLS" => MachineModel::Gencls(Gencls { h: p[0], d: p[1] }),
        "GENSAL" => MachineModel::Gensal(Gensal {
            t_d0_prime: p[0],
            t_d0_subtransient: p[1],
            t_q0_subtransient: p[2],
            h: p[3],
            d: p[4],
            x_d: p[5],
            x_q: p[6],
            x_d_prime: p[7],
            x_d_subtransient: p[8],
            x_l: p[9],
            s_1_0: p[10],
            s_1_2: p[11],
        }),
        _ => MachineModel::Genrou(Genrou {
            t_d0_prime: p[0],
            t_d0_subtransient: p[1],
            t_q0_prime: p[2],
            t_q0_subtransient: p[3],
            h: p[4],
            d: p[5],
            x_d: p[6],
            x_q: p[7],
            x_d_prime: p[8],
            x_q_prime: p[9],
            x_subtransient: p[10],
            x_l: p[11],
            s_1_0: p[12],
            s_1_2: p[13],
        }),
    };
    dyr.machines.push(MachineRecord {
        bus,
        id,
        model,
        line: rec.line,
    });
    Ok(())
}

/// Checks a DYR file against its network: every machine record names an existing bus and
/// generator (bus, id), at most once. Returns, per generator in the network's order, the
/// index of its machine record (`None`: no dynamic data for it).
pub fn match_machines(net: &Network, dyr: &Dyr) -> Result<Vec<Option<usize>>, ImportError> {
    let mut by_gen: Vec<Option<usize>> = vec![None; net.generators.len()];
    for (k, m) in dyr.machines.iter().enumerate() {
        let at = |problem| ImportError::at(&dyr.file, m.line, m.model.name(), "IBUS", problem);
        if net.bus(m.bus).is_none() {
            return Err(at(Problem::UnknownBus {
                bus: m.bus,
                network_file: net.file.clone(),
            }));
        }
        let Some(g) = net
            .generators
            .iter()
            .position(|g| g.bus == m.bus && g.id == m.id)
        else {
            return Err(ImportError::at(
                &dyr.file,
                m.line,
                m.model.name(),
                "ID",
                Problem::UnknownGenerator {
                    bus: m.bus,
                    id: m.id.clone(),
                    network_file: net.file.clone(),
                },
            ));
        };
        if let Some(first) = by_gen[g] {
            return Err(ImportError::at(
                &dyr.file,
                m.line,
                m.model.name(),
                "ID",
                Problem::DuplicateModel {
                    bus: m.bus,
                    id: m.id.clone(),
                    first_line: dyr.machines[first].line,
                },
            ));
        }
        by_gen[g] = Some(k);
    }
    Ok(by_gen)
}
