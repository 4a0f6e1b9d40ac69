//! PSS/E machine models to the simulator's: `GENCLS` to the classical model; `GENROU`
//! and `GENSAL` to the simulator's GENROU and GENSAL models with all their data (by
//! default), or, when asked (`--model two-axis|one-axis`), reduced to the two-axis model
//! (or to the one-axis model, seed (4.1)-(4.4)), dropping the subtransient circuits and
//! saturation, with a warning that names the machine and every dropped parameter.
//! A GENROU/GENSAL parameter out of range is an error naming the file, line, record and
//! field. Data stay on the machine's own MVA base.
//! The stator resistance `r_a` of every model is the RAW generator's source resistance
//! ZSORCE R (PSS/E's GENCLS, GENROU, GENSAL have no RA of their own; ANDES reads it the
//! same way); a MATPOWER generator has none (0).

use dfl_import::{Generator, MachineModel, MachineRecord};

/// Which model GENROU/GENSAL records become (`dfl case import --model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DetailedAs {
    /// The simulator's GENROU and GENSAL models, every parameter kept.
    #[default]
    Native,
    /// Reduced to the two-axis model.
    TwoAxis,
    /// Reduced to the one-axis model.
    OneAxis,
}

/// The simulator's model of an imported machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    Classical,
    OneAxis,
    TwoAxis,
    Genrou,
    Gensal,
}

/// Machine data as the simulator's models need them, p.u. on `mbase_mva`, times in s.
#[derive(Debug, Clone, PartialEq)]
pub struct MachineData {
    pub model: Model,
    pub mbase_mva: f64,
    pub h_s: f64,
    /// PSS/E's D (p.u. torque per p.u. speed deviation).
    pub d_pu: f64,
    pub r_a_pu: f64,
    pub x_d_prime_pu: f64,
    /// `None` for a classical machine.
    pub x_d_pu: Option<f64>,
    pub x_q_pu: Option<f64>,
    pub x_q_prime_pu: Option<f64>,
    pub t_do_prime_s: Option<f64>,
    pub t_qo_prime_s: Option<f64>,
    /// The subtransient data (GENROU, GENSAL kept as such).
    pub sub: Option<Subtransient>,
}

/// The subtransient and saturation data of a GENROU/GENSAL machine, machine base.
#[derive(Debug, Clone, PartialEq)]
pub struct Subtransient {
    pub x_d_dprime_pu: f64,
    pub x_l_pu: f64,
    pub t_do_dprime_s: f64,
    pub t_qo_dprime_s: f64,
    pub s_1_0: f64,
    pub s_1_2: f64,
}

/// The result of mapping one machine record: its data, or the list of data that are
/// missing, and the warnings (dropped parameters).
pub struct Mapped {
    pub data: Result<MachineData, Vec<String>>,
    pub warnings: Vec<String>,
    /// A parameter out of range: `file:line: record ...: field ...` (an import error).
    pub error: Option<String>,
}

/// The first PSS/E-range violation among GENROU/GENSAL parameters `params` (PSS/E
/// names), as `field = value: reason`.
fn out_of_range(params: &[(&str, f64)], genrou: bool) -> Option<String> {
    let v = |n: &str| {
        params
            .iter()
            .find(|(k, _)| *k == n)
            .map_or(f64::NAN, |p| p.1)
    };
    let mut times = vec!["T'do", "T''do", "T''qo", "H"];
    if genrou {
        times.insert(2, "T'qo");
    }
    for n in times {
        if !(v(n) > 0.0) {
            return Some(format!("{n} = {}: must be > 0", v(n)));
        }
    }
    let order: &[(&str, &str, bool)] = if genrou {
        &[
            ("X'd", "Xd", false),
            ("X'q", "Xq", false),
            ("X''d", "X'd", false),
            ("X''d", "X'q", false),
            ("Xl", "X''d", true),
        ]
    } else {
        &[
            ("X'd", "Xd", false),
            ("X''d", "X'd", false),
            ("X''d", "Xq", false),
            ("Xl", "X''d", true),
        ]
    };
    for &(lo, hi, strict) in order {
        let (a, b) = (v(lo), v(hi));
        let bad = if strict { !(a < b) } else { !(a <= b) };
        if bad {
            let rel = if strict { "<" } else { "<=" };
            return Some(format!("{lo} = {a}: must be {rel} {hi} = {b}"));
        }
    }
    for n in ["Xl", "D", "S(1.0)"] {
        if !(v(n) >= 0.0) {
            return Some(format!("{n} = {}: must be >= 0", v(n)));
        }
    }
    if !(v("X''d") > 0.0) {
        return Some(format!("X''d = {}: must be > 0", v("X''d")));
    }
    if !(v("S(1.2)") >= v("S(1.0)")) {
        return Some(format!(
            "S(1.2) = {}: must be >= S(1.0) = {}",
            v("S(1.2)"),
            v("S(1.0)")
        ));
    }
    None
}

fn list(params: &[(&str, f64)], names: &[&str]) -> String {
    params
        .iter()
        .filter(|(n, _)| names.contains(n))
        .map(|(n, v)| format!("{n} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Maps machine `name` (generator `g`, its DYR record `rec`, if any).
pub fn map_machine(
    name: &str,
    g: &Generator,
    rec: Option<&MachineRecord>,
    detailed_as: DetailedAs,
    dyr_file: Option<&str>,
) -> Mapped {
    let mut warnings = Vec::new();
    let Some(rec) = rec else {
        let why = match dyr_file {
            None => "no dynamic data file was given".to_string(),
            Some(f) => format!("{f} has no machine record for bus {} id '{}'", g.bus, g.id),
        };
        return Mapped {
            data: Err(vec![format!(
                "machine {name}: no machine model (H, D, x'_d, ...): {why}"
            )]),
            warnings,
            error: None,
        };
    };
    let params = rec.model.parameters();
    let (r_a, zx) = g.zsource.unwrap_or((0.0, f64::NAN));
    let data = match &rec.model {
        MachineModel::Gencls(m) => {
            // x'_d is the RAW generator's source reactance (ZSORCE X, machine base).
            if g.zsource.is_none() || !(zx > 0.0) {
                Err(vec![format!(
                    "machine {name}: GENCLS needs x'_d, which is the generator's source reactance ZSORCE (ZX) in a PSS/E RAW file; {} has none",
                    if g.zsource.is_none() {
                        "a MATPOWER file"
                    } else {
                        "this generator"
                    }
                )])
            } else {
                Ok(MachineData {
                    model: Model::Classical,
                    mbase_mva: g.mbase_mva,
                    h_s: m.h,
                    d_pu: m.d,
                    r_a_pu: r_a,
                    x_d_prime_pu: zx,
                    x_d_pu: None,
                    x_q_pu: None,
                    x_q_prime_pu: None,
                    t_do_prime_s: None,
                    t_qo_prime_s: None,
                    sub: None,
                })
            }
        }
        MachineModel::Genrou(m) if detailed_as == DetailedAs::Native => Ok(MachineData {
            model: Model::Genrou,
            mbase_mva: g.mbase_mva,
            h_s: m.h,
            d_pu: m.d,
            r_a_pu: if g.zsource.is_some() { r_a } else { 0.0 },
            x_d_prime_pu: m.x_d_prime,
            x_d_pu: Some(m.x_d),
            x_q_pu: Some(m.x_q),
            x_q_prime_pu: Some(m.x_q_prime),
            t_do_prime_s: Some(m.t_d0_prime),
            t_qo_prime_s: Some(m.t_q0_prime),
            sub: Some(Subtransient {
                x_d_dprime_pu: m.x_subtransient,
                x_l_pu: m.x_l,
                t_do_dprime_s: m.t_d0_subtransient,
                t_qo_dprime_s: m.t_q0_subtransient,
                s_1_0: m.s_1_0,
                s_1_2: m.s_1_2,
            }),
        }),
        MachineModel::Gensal(m) if detailed_as == DetailedAs::Native => Ok(MachineData {
            model: Model::Gensal,
            mbase_mva: g.mbase_mva,
            h_s: m.h,
            d_pu: m.d,
            r_a_pu: if g.zsource.is_some() { r_a } else { 0.0 },
            x_d_prime_pu: m.x_d_prime,
            x_d_pu: Some(m.x_d),
            x_q_pu: Some(m.x_q),
            x_q_prime_pu: None,
            t_do_prime_s: Some(m.t_d0_prime),
            t_qo_prime_s: None,
            sub: Some(Subtransient {
                x_d_dprime_pu: m.x_d_subtransient,
                x_l_pu: m.x_l,
                t_do_dprime_s: m.t_d0_subtransient,
                t_qo_dprime_s: m.t_q0_subtransient,
                s_1_0: m.s_1_0,
                s_1_2: m.s_1_2,
            }),
        }),
        MachineModel::Genrou(m) => {
            let (model, dropped): (Model, &[&str]) = match detailed_as {
                DetailedAs::TwoAxis => (
                    Model::TwoAxis,
                    &["T''do", "T''qo", "X''d", "Xl", "S(1.0)", "S(1.2)"],
                ),
                DetailedAs::OneAxis | DetailedAs::Native => (
                    Model::OneAxis,
                    &[
                        "T''do", "T'qo", "T''qo", "X'q", "X''d", "Xl", "S(1.0)", "S(1.2)",
                    ],
                ),
            };
            warnings.push(format!(
                "machine {name} (GENROU at bus {} id '{}', {}:{}): mapped to the {} model; dropped {}",
                g.bus,
                g.id,
                dyr_file.unwrap_or("dyr"),
                rec.line,
                if model == Model::TwoAxis { "two-axis" } else { "one-axis" },
                list(&params, dropped)
            ));
            Ok(MachineData {
                model,
                mbase_mva: g.mbase_mva,
                h_s: m.h,
                d_pu: m.d,
                r_a_pu: if g.zsource.is_some() { r_a } else { 0.0 },
                x_d_prime_pu: m.x_d_prime,
                x_d_pu: Some(m.x_d),
                x_q_pu: Some(m.x_q),
                x_q_prime_pu: (model == Model::TwoAxis).then_some(m.x_q_prime),
                t_do_prime_s: Some(m.t_d0_prime),
                t_qo_prime_s: (model == Model::TwoAxis).then_some(m.t_q0_prime),
                sub: None,
            })
        }
        MachineModel::Gensal(m) => {
            // A salient-pole machine has no q-axis transient circuit: x'_q = x_q, so the
            // two-axis E'_d has no forcing and stays 0; its time constant is then immaterial
            // and set to T''qo.
            let (model, dropped): (Model, &[&str]) = match detailed_as {
                DetailedAs::TwoAxis => {
                    (Model::TwoAxis, &["T''do", "X''d", "Xl", "S(1.0)", "S(1.2)"])
                }
                DetailedAs::OneAxis | DetailedAs::Native => (
                    Model::OneAxis,
                    &["T''do", "T''qo", "X''d", "Xl", "S(1.0)", "S(1.2)"],
                ),
            };
            warnings.push(format!(
                "machine {name} (GENSAL at bus {} id '{}', {}:{}): mapped to the {} model{}; dropped {}",
                g.bus,
                g.id,
                dyr_file.unwrap_or("dyr"),
                rec.line,
                if model == Model::TwoAxis { "two-axis" } else { "one-axis" },
                if model == Model::TwoAxis { " with x'_q = x_q (no q-axis transient circuit; T'_qo set to T''qo)" } else { "" },
                list(&params, dropped)
            ));
            Ok(MachineData {
                model,
                mbase_mva: g.mbase_mva,
                h_s: m.h,
                d_pu: m.d,
                r_a_pu: if g.zsource.is_some() { r_a } else { 0.0 },
                x_d_prime_pu: m.x_d_prime,
                x_d_pu: Some(m.x_d),
                x_q_pu: Some(m.x_q),
                x_q_prime_pu: (model == Model::TwoAxis).then_some(m.x_q),
                t_do_prime_s: Some(m.t_d0_prime),
                t_qo_prime_s: (model == Model::TwoAxis).then_some(m.t_q0_subtransient),
                sub: None,
            })
        }
    };
    let error = match (&rec.model, &data) {
        (MachineModel::Genrou(_) | MachineModel::Gensal(_), Ok(d)) if d.sub.is_some() => {
            let genrou = matches!(rec.model, MachineModel::Genrou(_));
            out_of_range(&params, genrou).map(|why| {
                format!(
                    "{}:{}: {} record for bus {} id '{}' (machine {name}): {why}",
                    dyr_file.unwrap_or("dyr"),
                    rec.line,
                    if genrou { "GENROU" } else { "GENSAL" },
                    g.bus,
                    g.id
                )
            })
        }
        // Every model: an inertia and a transient reactance that can be physical.
        (model, Ok(d)) => {
            let record = model.name();
            let bad = if !(d.h_s > 0.0 && d.h_s.is_finite()) {
                Some(format!("H = {}: must be > 0", d.h_s))
            } else if !(d.x_d_prime_pu > 0.0 && d.x_d_prime_pu.is_finite()) {
                Some(format!("X'd = {}: must be > 0", d.x_d_prime_pu))
            } else if !(d.d_pu >= 0.0) {
                Some(format!("D = {}: must be >= 0", d.d_pu))
            } else {
                None
            };
            bad.map(|why| {
                format!(
                    "{}:{}: {record} record for bus {} id '{}' (machine {name}): {why}",
                    dyr_file.unwrap_or("dyr"),
                    rec.line,
                    g.bus,
                    g.id
                )
            })
        }
        _ => None,
    };
    Mapped {
        data,
        warnings,
        error,
    }
}
