//! `dfl case import`: a MATPOWER (`.m`) or PSS/E RAW (`.raw`) network, with machine
//! dynamics from a DYR file, to an ordinary case ([`Case`]), following the naming and
//! conversion contract of docs/import.md: buses named by their number (`"7"`), branches `"FROM-TO"` (`"FROM-TO#CKT"`
//! for parallel circuits), machines in the source file's generator order, machine data
//! on their own MVA base (`mva_base`), loads constant power in the load flow, the slack
//! bus's first generator the slack machine, the base frequency from the RAW header
//! (MATPOWER: 60 Hz unless given).
//!
//! Parsing is `dfl_import`'s job; this module only converts. Every simplification is a
//! warning; machine data the files do not have are listed in [`Imported::missing`] (the
//! case is then load-flow only, the missing numbers are NaN and validation names them).

pub mod components;
pub mod defaults;
pub mod machines;
pub mod names;

use std::path::{Path, PathBuf};

use dfl_import::{BusType, Dyr, ImportError, Network, NetworkFormat, SourceFormat};

use crate::case::{
    Bus, BusKind, Case, Controller, Line, Load, LoadModel, Machine, MachineSetpoint, ModelKind,
    OperatingPoint, Simulation, SlackMachine, Stability, Transformer,
};
pub use defaults::DefaultDynamics;
pub use machines::DetailedAs;
use machines::{MachineData, Model, map_machine};

/// MATPOWER files carry no frequency.
pub const MATPOWER_DEFAULT_FREQUENCY_HZ: f64 = 60.0;

/// The name of the single operating point of an imported case.
pub const OPERATING_POINT: &str = "base";

/// Import options (the flags of `dfl case import`).
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// DYR file with the machine models.
    pub dyr: Option<PathBuf>,
    /// What GENROU/GENSAL become (`--model two-axis|one-axis`).
    pub detailed_as: DetailedAs,
    /// Base frequency (`--frequency`): MATPOWER's (default 60 Hz); for RAW it overrides
    /// the header's, with a warning when they differ.
    pub frequency_hz: Option<f64>,
    /// A TOML file with a `[controller]` table (the case schema's) that replaces the
    /// imported case's default controller (`--controller`): gains or LQ weights and
    /// field-voltage limits per machine for the control laws.
    pub controller: Option<PathBuf>,
    /// Leave the DYR's exciters, governors and stabilizers out of the case
    /// (`--no-components`; each is warned about): by default each record of the
    /// component library becomes the machine's `exciter`, `governor` or `stabilizer`.
    pub no_components: bool,
    /// Leave the generators' reactive limits out of the case (`--no-q-limits`): its
    /// load flow then holds every PV bus's voltage, as ANDES's does by default.
    pub no_q_limits: bool,
    /// Stated typical dynamics for the machines without data (`--default-dynamics`;
    /// [`defaults`]); without it they stay load-flow sources.
    pub default_dynamics: Option<DefaultDynamics>,
}

/// The `--controller` file: one `[controller]` table.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    controller: Controller,
}

/// An imported case with what the import had to say about it.
#[derive(Debug, Clone)]
pub struct Imported {
    pub case: Case,
    /// Every simplification and skipped record, `file:line: message`.
    pub warnings: Vec<String>,
    /// Machine data the source files do not have (empty: the case can be simulated).
    pub missing: Vec<String>,
    /// The files read, for the header of the written case.
    pub sources: Vec<String>,
    /// The leading comment lines of the `--controller` file (where its weights and
    /// limits come from), repeated in the written case's header.
    pub controller_notes: Vec<String>,
    /// The machines given stated default dynamics ([`ImportOptions::default_dynamics`]),
    /// one line per kind of unit: the values, their source, the machines.
    pub assumed: Vec<String>,
}

/// An import failure: a parse error (file, line, field, value) or a network the case
/// format cannot represent.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    #[error(transparent)]
    Parse(#[from] ImportError),
    #[error("{file}: {message}")]
    Network { file: String, message: String },
    /// The `--controller` file cannot be read, parsed, or does not fit the case.
    #[error("{file}: {message}")]
    Controller { file: String, message: String },
    /// A machine record's parameter is out of range (`file:line: record: field`).
    #[error("{0}")]
    Machine(String),
    /// An import option is out of range (the field and value).
    #[error("{0}")]
    Option(String),
}

impl From<ConvertError> for crate::error::Error {
    /// Every import failure is bad input (a file that cannot be read included): the
    /// message names the file, line, field and value.
    fn from(e: ConvertError) -> Self {
        crate::error::Error::bad_input(e.to_string())
    }
}

/// Is this a path the importers read (`.m`, `.raw`)?
pub fn is_importable(path: &Path) -> bool {
    NetworkFormat::from_path(path).is_some()
}

/// Reads and converts `path` (and `opts.dyr`).
pub fn import_file(path: &Path, opts: &ImportOptions) -> Result<Imported, ConvertError> {
    if let Some(f) = opts.frequency_hz
        && !(f.is_finite() && f > 0.0)
    {
        return Err(ConvertError::Option(format!(
            "frequency {f} Hz: must be a positive number of Hz"
        )));
    }
    let net = dfl_import::read_network(path)?;
    let dyr = match &opts.dyr {
        Some(d) => Some(dfl_import::read_dyr(d)?),
        None => None,
    };
    let mut imp = convert(&net, dyr.as_ref(), opts)?;
    if let Some(c) = &opts.controller {
        imp.set_controller(c)?;
    }
    Ok(imp)
}

/// Replace `case`'s controller by the `[controller]` table of the TOML file `path` (as
/// `dfl design` writes it) and validate the result: machine names, gains or LQ weights
/// for every machine, limits. Returns the file's leading comment lines. On an error
/// (naming the file, and the line or field) `case` is left as it was.
pub fn apply_controller_file(case: &mut Case, path: &Path) -> Result<Vec<String>, ConvertError> {
    let file = path.display().to_string();
    let fail = |message: String| ConvertError::Controller {
        file: file.clone(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let parsed: ControllerFile = toml::from_str(&text).map_err(|e| {
        let at = e
            .span()
            .map(|s| {
                let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                format!("line {line}: ")
            })
            .unwrap_or_default();
        fail(format!("{at}{}", e.message().trim_end()))
    })?;
    let mut with = case.clone();
    with.controller = parsed.controller;
    with.validate()
        .map_err(|e| fail(format!("the controller does not fit the case: {e}")))?;
    *case = with;
    Ok(text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .map(|l| l.trim_start_matches('#').trim_end().to_string())
        .collect())
}

impl Imported {
    /// Replace the case's controller by the `[controller]` table of the TOML file `path`
    /// ([`apply_controller_file`]; its leading comment lines go into the written case's
    /// header).
    pub fn set_controller(&mut self, path: &Path) -> Result<(), ConvertError> {
        self.controller_notes = apply_controller_file(&mut self.case, path)?;
        self.sources
            .push(format!("{} (controller data)", path.display()));
        Ok(())
    }
}

fn pu(x: f64, base: f64) -> f64 {
    x / base
}

/// Converts a parsed network (and machine records) to a case.
pub fn convert(
    net: &Network,
    dyr: Option<&Dyr>,
    opts: &ImportOptions,
) -> Result<Imported, ConvertError> {
    let fail = |message: String| ConvertError::Network {
        file: net.file.clone(),
        message,
    };
    let mut warnings: Vec<String> = net.warnings.iter().map(|w| w.to_string()).collect();
    let mut sources = vec![format!(
        "{} ({})",
        net.file,
        match net.format {
            SourceFormat::Matpower => "MATPOWER case, version 2".to_string(),
            SourceFormat::PsseRaw { version } => format!("PSS/E RAW, revision {version}"),
        }
    )];
    let by_gen = match dyr {
        Some(d) => {
            warnings.extend(dyr_warnings(d));
            sources.push(format!("{} (PSS/E DYR)", d.file));
            dfl_import::match_machines(net, d)?
        }
        None => vec![None; net.generators.len()],
    };
    let frequency_hz = frequency_of(net, opts, &mut warnings);

    // Generators in service, in file order, are the machines.
    let gens: Vec<usize> = (0..net.generators.len())
        .filter(|&k| {
            let g = &net.generators[k];
            if !g.in_service {
                warnings.push(format!(
                    "{}:{}: generator at bus {} id '{}' is out of service: not imported",
                    net.file, g.line, g.bus, g.id
                ));
            }
            g.in_service
        })
        .collect();
    let in_service: Vec<dfl_import::Generator> =
        gens.iter().map(|&k| net.generators[k].clone()).collect();
    let machine_names = names::machine_names(&in_service);

    let (buses, loads, isolated, slack_bus) = buses_and_loads(net, &in_service, &mut warnings)?;
    let (lines, transformers) = branches(net, &isolated);
    let Machines {
        machines,
        setpoints,
        missing,
        assumed,
    } = machines_of(
        net,
        dyr,
        opts,
        &in_service,
        &gens,
        &by_gen,
        &machine_names,
        &mut warnings,
    )?;
    let slack_machine = in_service
        .iter()
        .position(|g| g.bus == slack_bus)
        .ok_or_else(|| {
            fail(format!(
                "the reference bus {slack_bus} has no in-service generator"
            ))
        })?;
    let slack_angle = net.bus(slack_bus).map_or(0.0, |b| b.va_deg);
    let stem = Path::new(&net.file)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("imported")
        .to_string();
    // The file's name without its directory: the case does not depend on where it was read.
    let file_name = Path::new(&net.file)
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or(&net.file)
        .to_string();
    let case = Case {
        name: stem,
        description: if net.title.is_empty() {
            format!("imported from {file_name}")
        } else {
            format!("imported from {file_name}: {}", net.title)
        },
        base_mva: net.base_mva,
        frequency_hz: Some(frequency_hz),
        omega_0_rad_s: None,
        buses,
        lines,
        transformers,
        loads,
        machines,
        infinite_bus: None,
        slack: Some(SlackMachine {
            machine: machine_names[slack_machine].clone(),
            angle_deg: slack_angle,
        }),
        operating_points: vec![OperatingPoint {
            name: OPERATING_POINT.to_string(),
            description: format!("dispatch and voltage set points of {file_name}"),
            machines: setpoints,
        }],
        controller: Controller::default(),
        faults: Vec::new(),
        disturbances: Vec::new(),
        simulation: Simulation::default(),
        // A slack machine, no infinite bus: the criterion is the largest separation
        // between two machines, which is what the runtime applies.
        stability: Stability {
            include_infinite_bus: false,
            ..Stability::default()
        },
    };
    let assumed = assumed_lines(assumed, opts);
    Ok(Imported {
        case,
        warnings,
        missing,
        sources,
        controller_notes: Vec::new(),
        assumed,
    })
}

/// The DYR file's own warnings, but those of the records the component library reads
/// (they give their own).
fn dyr_warnings(d: &Dyr) -> Vec<String> {
    let library: Vec<usize> = d
        .others
        .iter()
        .filter(|r| crate::control::model_for_record(&r.model).is_some())
        .map(|r| r.line)
        .collect();
    d.warnings
        .iter()
        .filter(|w| !library.contains(&w.line))
        .map(|w| w.to_string())
        .collect()
}

/// The base frequency: the given one (a warning where it overrides the file's header),
/// the header's, or MATPOWER's default.
fn frequency_of(net: &Network, opts: &ImportOptions, warnings: &mut Vec<String>) -> f64 {
    match (net.base_frequency_hz, opts.frequency_hz) {
        (Some(h), Some(f)) if h != f => {
            warnings.push(format!(
                "{}: the given frequency {f} Hz overrides the header's base frequency {h} Hz",
                net.file
            ));
            f
        }
        (Some(h), _) => h,
        (None, Some(f)) => f,
        (None, None) => MATPOWER_DEFAULT_FREQUENCY_HZ,
    }
}

/// The buses and loads of a network, the numbers of its isolated buses (left out) and
/// its reference bus.
type BusesAndLoads = (Vec<Bus>, Vec<Load>, Vec<i64>, i64);

/// The buses and loads of the network (isolated buses left out, their numbers
/// returned) and the reference bus.
fn buses_and_loads(
    net: &Network,
    in_service: &[dfl_import::Generator],
    warnings: &mut Vec<String>,
) -> Result<BusesAndLoads, ConvertError> {
    let fail = |message: String| ConvertError::Network {
        file: net.file.clone(),
        message,
    };
    let base = net.base_mva;
    let mut buses = Vec::new();
    let mut loads = Vec::new();
    let mut isolated = Vec::new();
    let mut slack_bus = None;
    for b in &net.buses {
        if b.kind == BusType::Isolated {
            warnings.push(format!(
                "{}:{}: bus {} is isolated (type 4): not imported, nor its branches",
                net.file, b.line, b.number
            ));
            isolated.push(b.number);
            continue;
        }
        let has_machine = in_service.iter().any(|g| g.bus == b.number);
        match b.kind {
            BusType::Slack => {
                if let Some(first) = slack_bus {
                    return Err(fail(format!(
                        "buses {first} and {} are both reference (slack) buses; one is supported",
                        b.number
                    )));
                }
                slack_bus = Some(b.number);
            }
            BusType::Pv if !has_machine => warnings.push(format!(
                "{}:{}: bus {} is a PV bus without an in-service generator: imported as a PQ bus",
                net.file, b.line, b.number
            )),
            BusType::Pq if has_machine => warnings.push(format!(
                "{}:{}: bus {} is a PQ bus with a generator: its generator is imported as a PV machine at Vg",
                net.file, b.line, b.number
            )),
            _ => {}
        }
        buses.push(Bus {
            name: names::bus_name(b.number),
            kind: if has_machine {
                BusKind::Terminal
            } else {
                BusKind::Ht
            },
            base_kv: (b.base_kv > 0.0).then_some(b.base_kv),
            g_shunt_pu: pu(b.gs_mw, base),
            b_shunt_pu: pu(b.bs_mvar, base),
        });
        if b.pd_mw != 0.0 || b.qd_mvar != 0.0 {
            loads.push(Load {
                name: None,
                bus: names::bus_name(b.number),
                p_pu: pu(b.pd_mw, base),
                q_pu: pu(b.qd_mvar, base),
                model: LoadModel::Power,
            });
        }
    }
    let slack_bus = slack_bus.ok_or_else(|| fail("no reference (slack, type 3) bus".into()))?;

    Ok((buses, loads, isolated, slack_bus))
}

/// The lines and transformers of the network, but those to an isolated bus.
fn branches(net: &Network, isolated: &[i64]) -> (Vec<Line>, Vec<Transformer>) {
    let branch_names = names::branch_names(&net.branches);
    let mut lines = Vec::new();
    let mut transformers = Vec::new();
    for (br, name) in net.branches.iter().zip(branch_names) {
        if isolated.contains(&br.from) || isolated.contains(&br.to) {
            continue;
        }
        let (from, to) = (names::bus_name(br.from), names::bus_name(br.to));
        if br.transformer {
            transformers.push(Transformer {
                name,
                from,
                to,
                x_pu: br.x,
                r_pu: br.r,
                b_shunt_pu: br.b,
                tap_ratio: br.ratio,
                phase_shift_deg: br.angle_deg,
                in_service: br.in_service,
            });
        } else {
            lines.push(Line {
                name,
                from,
                to,
                x_pu: br.x,
                r_pu: br.r,
                b_shunt_pu: br.b,
                circuits: 1,
                in_service: br.in_service,
            });
        }
    }

    (lines, transformers)
}

/// The machines of the case with their set points, the machines without dynamic data
/// (when no default is asked for), and the default dynamics given, per kind.
struct Machines {
    machines: Vec<Machine>,
    setpoints: Vec<MachineSetpoint>,
    missing: Vec<String>,
    /// (typical data, stated default?, H and D from a GENCLS record?, machines).
    assumed: Vec<(defaults::Typical, bool, bool, Vec<String>)>,
}

/// The in-service generators `in_service` (file indices `gens`, DYR records `by_gen`)
/// as machines named `machine_names`, with their DYR components.
#[allow(clippy::too_many_arguments)]
fn machines_of(
    net: &Network,
    dyr: Option<&Dyr>,
    opts: &ImportOptions,
    in_service: &[dfl_import::Generator],
    gens: &[usize],
    by_gen: &[Option<usize>],
    machine_names: &[String],
    warnings: &mut Vec<String>,
) -> Result<Machines, ConvertError> {
    let base = net.base_mva;
    let mut missing = Vec::new();
    let dyr_file = dyr.map(|d| d.file.as_str());
    let mut machines = Vec::new();
    let mut setpoints = Vec::new();
    // Default dynamics given, per kind: (typical data, stated default?, H and D from a
    // GENCLS record?, machines).
    let mut assumed: Vec<(defaults::Typical, bool, bool, Vec<String>)> = Vec::new();
    for ((g, &k), name) in in_service.iter().zip(gens).zip(machine_names) {
        let rec = by_gen[k].and_then(|i| dyr.map(|d| &d.machines[i]));
        let mapped = map_machine(name, g, rec, opts.detailed_as, dyr_file);
        if let Some(e) = mapped.error {
            return Err(ConvertError::Machine(e));
        }
        warnings.extend(mapped.warnings);
        let data = match mapped.data {
            Ok(d) => Some(d),
            Err(m) => {
                if opts.default_dynamics.is_none() {
                    missing.extend(m);
                }
                None
            }
        };
        let mut m = machine(name, g, data.as_ref());
        if let (None, Some(model)) = (&data, opts.default_dynamics) {
            let (t, stated) = defaults::typical_for(g.fuel.as_deref());
            defaults::apply(&mut m, model, &t);
            // A GENCLS record without x'_d (a MATPOWER network): its own H and D.
            let gencls = match rec.map(|r| (&r.model, r.line)) {
                Some((dfl_import::MachineModel::Gencls(c), line)) => {
                    if !(c.h > 0.0 && c.h.is_finite() && c.d >= 0.0) {
                        return Err(ConvertError::Machine(format!(
                            "{}:{line}: GENCLS record for bus {} id '{}' (machine {name}): H = {}, D = {}: H must be > 0, D >= 0",
                            dyr_file.unwrap_or("dyr"),
                            g.bus,
                            g.id,
                            c.h,
                            c.d
                        )));
                    }
                    m.h_s = c.h;
                    m.d_pu = c.d;
                    true
                }
                _ => false,
            };
            match assumed
                .iter_mut()
                .find(|a| a.0 == t && a.1 == stated && a.2 == gencls)
            {
                Some(a) => a.3.push(name.clone()),
                None => assumed.push((t, stated, gencls, vec![name.clone()])),
            }
        }
        if opts.no_q_limits {
            m.q_max_mvar = None;
            m.q_min_mvar = None;
        }
        machines.push(m);
        setpoints.push(MachineSetpoint {
            machine: name.clone(),
            p_m_pu: pu(g.pg_mw, base),
            v_t_pu: g.vg_pu,
            delta_deg: None,
            q_pu: Some(pu(g.qg_mvar, base)),
        });
    }
    if let Some(d) = dyr {
        let keys: Vec<(i64, String)> = in_service.iter().map(|g| (g.bus, g.id.clone())).collect();
        let w = components::attach(d, &keys, &mut machines, !opts.no_components)
            .map_err(ConvertError::Machine)?;
        warnings.extend(w);
    }
    Ok(Machines {
        machines,
        setpoints,
        missing,
        assumed,
    })
}

/// The case header's lines on the default dynamics given.
fn assumed_lines(
    assumed: Vec<(defaults::Typical, bool, bool, Vec<String>)>,
    opts: &ImportOptions,
) -> Vec<String> {
    let model_name = match opts.default_dynamics {
        Some(DefaultDynamics::OneAxis) => "one-axis",
        _ => "classical",
    };
    assumed
        .into_iter()
        .map(|(t, stated, gencls, names)| {
            let what = if stated {
                "no fuel a synchronous unit has (none given, wind, solar): the stated default, a"
            } else {
                "by fuel: a"
            };
            let h = if gencls {
                "H and D from the GENCLS record".to_string()
            } else {
                format!("H = {} s, D = 0", t.h_s)
            };
            let data = match opts.default_dynamics {
                Some(DefaultDynamics::OneAxis) => format!(
                    "{h}, x_d = x_q = {}, x'_d = {}, T'do = {} s",
                    t.x_d_pu, t.x_d_prime_pu, t.t_do_prime_s
                ),
                _ => format!("{h}, x'_d = {}", t.x_d_prime_pu),
            };
            format!(
                "{model_name}, {what} {}: {data} on the machine's mva_base ({} machines): {}",
                t.kind,
                names.len(),
                names.join(", ")
            )
        })
        .collect()
}

/// The case's machine record; without data `d`, a load-flow source (no dynamic data,
/// none written). Reactive limits from the generator record where it has them.
fn machine(name: &str, g: &dfl_import::Generator, d: Option<&MachineData>) -> Machine {
    let m = machine_data(name, g, d);
    Machine {
        q_max_mvar: g.qmax_mvar.is_finite().then_some(g.qmax_mvar),
        q_min_mvar: g.qmin_mvar.is_finite().then_some(g.qmin_mvar),
        ..m
    }
}

fn machine_data(name: &str, g: &dfl_import::Generator, d: Option<&MachineData>) -> Machine {
    let nan = crate::case::NOT_GIVEN;
    let Some(d) = d else {
        return Machine {
            name: name.to_string(),
            bus: names::bus_name(g.bus),
            model: ModelKind::Classical,
            x_d_pu: nan,
            x_d_prime_pu: nan,
            r_a_pu: 0.0,
            x_q_pu: None,
            x_q_prime_pu: None,
            t_do_prime_s: nan,
            t_qo_prime_s: None,
            h_s: nan,
            d_pu: nan,
            k_e: 1.0,
            x_d_dprime_pu: None,
            x_l_pu: None,
            t_do_dprime_s: None,
            t_qo_dprime_s: None,
            s_1_0: None,
            s_1_2: None,
            x_ad_pu: None,
            mva_base: Some(g.mbase_mva),
            q_max_mvar: None,
            q_min_mvar: None,
            exciter: None,
            governor: None,
            stabilizer: None,
        };
    };
    match d.model {
        // Classical (GENCLS has no x_d, x_q, T'do): x_d = x_q = x'_q = x'_d, so that the
        // one- and two-axis plants at constant E_f behave exactly as the classical model
        // (E'_q and E'_d stay constant); T'_do = CLASSICAL_T_DO_S is a placeholder that
        // matters only if a control law drives E_f on a classical machine.
        Model::Classical => Machine {
            name: name.to_string(),
            bus: names::bus_name(g.bus),
            model: ModelKind::Classical,
            x_d_pu: d.x_d_prime_pu,
            x_d_prime_pu: d.x_d_prime_pu,
            r_a_pu: d.r_a_pu,
            x_q_pu: Some(d.x_d_prime_pu),
            x_q_prime_pu: Some(d.x_d_prime_pu),
            t_do_prime_s: CLASSICAL_T_DO_S,
            t_qo_prime_s: None,
            h_s: d.h_s,
            d_pu: d.d_pu,
            k_e: 1.0,
            x_d_dprime_pu: None,
            x_l_pu: None,
            t_do_dprime_s: None,
            t_qo_dprime_s: None,
            s_1_0: None,
            s_1_2: None,
            x_ad_pu: None,
            mva_base: Some(d.mbase_mva),
            q_max_mvar: None,
            q_min_mvar: None,
            exciter: None,
            governor: None,
            stabilizer: None,
        },
        Model::OneAxis | Model::TwoAxis | Model::Genrou | Model::Gensal => Machine {
            name: name.to_string(),
            bus: names::bus_name(g.bus),
            model: match d.model {
                Model::TwoAxis => ModelKind::TwoAxis,
                Model::Genrou => ModelKind::Genrou,
                Model::Gensal => ModelKind::Gensal,
                _ => ModelKind::OneAxis,
            },
            x_d_pu: d.x_d_pu.unwrap_or(nan),
            x_d_prime_pu: d.x_d_prime_pu,
            r_a_pu: d.r_a_pu,
            x_q_pu: d.x_q_pu,
            x_q_prime_pu: d.x_q_prime_pu,
            t_do_prime_s: d.t_do_prime_s.unwrap_or(nan),
            t_qo_prime_s: d.t_qo_prime_s,
            h_s: d.h_s,
            d_pu: d.d_pu,
            k_e: 1.0,
            x_d_dprime_pu: d.sub.as_ref().map(|s| s.x_d_dprime_pu),
            x_l_pu: d.sub.as_ref().map(|s| s.x_l_pu),
            t_do_dprime_s: d.sub.as_ref().map(|s| s.t_do_dprime_s),
            t_qo_dprime_s: d.sub.as_ref().map(|s| s.t_qo_dprime_s),
            s_1_0: d.sub.as_ref().map(|s| s.s_1_0),
            s_1_2: d.sub.as_ref().map(|s| s.s_1_2),
            x_ad_pu: None,
            mva_base: Some(d.mbase_mva),
            q_max_mvar: None,
            q_min_mvar: None,
            exciter: None,
            governor: None,
            stabilizer: None,
        },
    }
}

/// `t_do_prime_s` written for GENCLS machines (see [`machine`]).
pub const CLASSICAL_T_DO_S: f64 = 1.0;

impl Imported {
    /// The case as TOML with a header naming the sources, the warnings and what is
    /// missing. [`Case::from_toml_str`] of it gives back the same case.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        let mut s = String::new();
        s.push_str("# Imported by `dfl case import` from\n");
        for src in &self.sources {
            s.push_str(&format!("#   {src}\n"));
        }
        s.push_str(
            "# Buses are named by their number, branches FROM-TO (FROM-TO#CKT where parallel),\n\
             # machines G<bus> in the source's generator order; machine data on their own MVA\n\
             # base (mva_base); loads constant power in the load flow.\n",
        );
        if self.case.machines.iter().any(|m| m.r_a_pu != 0.0) {
            s.push_str(
                "# Stator resistance r_a_pu from the RAW generator's source impedance ZSORCE R\n\
                 # (GENCLS, GENROU, GENSAL alike; machine base): the EMF sits behind r_a + j x'_d.\n",
            );
        }
        if self
            .case
            .machines
            .iter()
            .any(|m| m.model == ModelKind::Classical && m.h_s.is_finite())
        {
            s.push_str(&format!(
                "# GENCLS has no x_d, x_q, T'do: x_d = x_q = x'_q = x'_d (the one- and two-axis\n\
                 # plants then behave as classical at constant E_f); t_do_prime_s = {CLASSICAL_T_DO_S} is a\n\
                 # placeholder that matters only if a law drives E_f on such a machine.\n"
            ));
        }
        if !self.controller_notes.is_empty() {
            s.push_str("# Controller data:\n");
            for n in &self.controller_notes {
                s.push_str(&format!("#  {n}\n"));
            }
        }
        if !self.assumed.is_empty() {
            s.push_str(
                "# DEFAULT DYNAMICS, ASSUMED, NOT DATA (`--default-dynamics`; typical values,\n\
                 # docs/import.md \"Default dynamics\"): the source has no dynamic data for\n",
            );
            for a in &self.assumed {
                s.push_str(&format!("#   {a}\n"));
            }
        }
        if !self.missing.is_empty() {
            s.push_str(
                "# LOAD-FLOW ONLY: machines without dynamic data (PV sources in the load flow;\n\
                 # the dynamic commands refuse the case until they have data):\n",
            );
            for m in &self.missing {
                s.push_str(&format!("#   {m}\n"));
            }
        }
        if !self.warnings.is_empty() {
            s.push_str("# Warnings:\n");
            for w in &self.warnings {
                s.push_str(&format!("#   {w}\n"));
            }
        }
        s.push('\n');
        s.push_str(&toml::to_string(&self.case)?);
        Ok(s)
    }
}
