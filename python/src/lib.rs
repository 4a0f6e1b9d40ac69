//! `dfl._native`: the Python binding of the `dfl_runtime` library. Thin by design: every
//! check, run and output field is the library's (the same functions the `dfl` binary
//! calls, `dfl_runtime::study`), named with the Python argument names (`lam`, `t_end`).
//! The pandas/numpy shaping lives in the pure-Python package `dfl` (`python/dfl/`).
//!
//! Every run releases the GIL (`Python::detach`) and is wrapped in `catch_unwind`, so a
//! Rust panic comes back as `dfl.NumericalError("internal error: ...")`, never as an
//! abort or a `PanicException`.

use dfl_runtime::case::Case as RtCase;
use dfl_runtime::case::ModelKind;
use dfl_runtime::error::{Error, ErrorKind};
use dfl_runtime::fault_rules::FaultDatum;
use dfl_runtime::integrator::Method;
use dfl_runtime::models::Law;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::output::csv_string;
use dfl_runtime::scenario::{SimResult, simulate};
use dfl_runtime::study::{self, BusFaultOptions, Field, RunOptions};
use dfl_runtime::sweep::run_outcomes;
use pyo3::IntoPyObjectExt;
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::panic::{AssertUnwindSafe, catch_unwind};

create_exception!(
    dfl,
    InputError,
    PyValueError,
    "Bad input: a case file, an argument or a grid value (the message names the field and value)."
);
create_exception!(
    dfl,
    NumericalError,
    PyRuntimeError,
    "The input was accepted but the computation failed (load flow, network reduction, integrator, controller design)."
);

/// The Python argument name of a run option (the library's messages use it).
fn arg_name(f: Field) -> &'static str {
    match f {
        Field::Op => "op",
        Field::Line => "line",
        Field::Circuit => "circuit",
        Field::Fault(FaultDatum::T0) => "t0",
        Field::Fault(FaultDatum::T1) => "t1",
        Field::Fault(FaultDatum::T2) => "t2",
        Field::Fault(FaultDatum::Lambda) => "lam",
        Field::Fault(FaultDatum::Horizon) => "t_end",
        Field::Rtol => "rtol",
        Field::Atol => "atol",
        Field::OutStep => "out_step",
        Field::Tol => "tol",
        Field::Max => "max",
        Field::Machine => "machine",
        Field::Q => "q",
        Field::R => "r",
        Field::FaultBus => "fault_bus",
        Field::FaultR => "r_f",
        Field::FaultX => "x_f",
        Field::Open => "open",
        Field::Disturbance => "disturbance",
        Field::AngleRef => "angle_ref",
        Field::Network => "network",
        Field::Law => "law",
        Field::Plant => "plant",
        Field::Branches => "branches",
        Field::Top => "top",
        Field::RankT1 => "rank_t1",
    }
}

/// The library's error as a Python exception of its kind, with its message.
fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e.kind() {
        ErrorKind::BadInput => InputError::new_err(msg),
        ErrorKind::Numerical => NumericalError::new_err(msg),
        ErrorKind::Io => PyOSError::new_err(msg),
    }
}

/// Run `f` without the GIL; a panic becomes a `NumericalError`.
fn run<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, Error> + Send) -> PyResult<T> {
    let r = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match r {
        Ok(r) => r.map_err(to_py),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic".into());
            Err(NumericalError::new_err(format!("internal error: {what}")))
        }
    }
}

fn parse_law(s: &str) -> PyResult<Law> {
    Law::ALL.into_iter().find(|l| l.name() == s).ok_or_else(|| {
        let names: Vec<&str> = Law::ALL.iter().map(|l| l.name()).collect();
        InputError::new_err(format!("law {s:?}: expected one of {}", names.join(", ")))
    })
}

/// The integration method (`--method`): `radau5`, `rodas5p`, ...
fn parse_method(s: &str) -> PyResult<Method> {
    Method::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Method::CHOICES.iter().map(|m| m.name()).collect();
        InputError::new_err(format!(
            "method {s:?}: expected one of {}",
            names.join(", ")
        ))
    })
}

/// The network form (`--network`): `reduced`, `unreduced` or `auto`.
fn parse_network(s: &str) -> PyResult<NetworkForm> {
    NetworkForm::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = NetworkForm::ALL.iter().map(|f| f.name()).collect();
        InputError::new_err(format!(
            "network {s:?}: expected one of {}",
            names.join(", ")
        ))
    })
}

/// The plant override: `None` keeps the case's per-machine models.
fn parse_plant(s: Option<&str>) -> PyResult<Option<ModelKind>> {
    let Some(s) = s else { return Ok(None) };
    ModelKind::ALL
        .into_iter()
        .find(|p| p.name() == s)
        .map(Some)
        .ok_or_else(|| {
            let names: Vec<&str> = ModelKind::ALL.iter().map(|p| p.name()).collect();
            InputError::new_err(format!(
                "plant {s:?}: expected one of {} (or None: the case's models)",
                names.join(", ")
            ))
        })
}

#[allow(clippy::too_many_arguments)]
fn options(
    law: &str,
    plant: Option<&str>,
    t2: Option<f64>,
    t0: f64,
    line: Option<String>,
    circuit: usize,
    t_end: Option<f64>,
    out_step: Option<f64>,
    rtol: f64,
    atol: f64,
    method: &str,
    network: &str,
) -> PyResult<RunOptions> {
    Ok(RunOptions {
        law: parse_law(law)?,
        method: parse_method(method)?,
        network: parse_network(network)?,
        plant: parse_plant(plant)?,
        t2,
        t0,
        line,
        circuit,
        t_end,
        rtol,
        atol,
        out_step,
        ..RunOptions::default()
    })
}

/// `o` with a bus fault, a case disturbance or an angle reference (as the `dfl` flags
/// `--fault-bus B --r-f R --x-f X --open A-B,...`, `--disturbance NAME`, `--angle-ref M`).
fn with_events(
    mut o: RunOptions,
    fault_bus: Option<String>,
    r_f: f64,
    x_f: f64,
    open: Option<Vec<String>>,
    disturbance: Option<String>,
    angle_ref: Option<String>,
) -> PyResult<RunOptions> {
    if fault_bus.is_none() && open.as_ref().is_some_and(|v| !v.is_empty()) {
        return Err(InputError::new_err(
            "open: branches are opened with a bus fault (give fault_bus)",
        ));
    }
    if disturbance.is_some() && (fault_bus.is_some() || o.line.is_some()) {
        return Err(InputError::new_err(
            "disturbance: its timed events replace the fault (no fault_bus or line with it)",
        ));
    }
    o.bus_fault = fault_bus.map(|bus| BusFaultOptions {
        bus,
        r_f,
        x_f,
        open: open.unwrap_or_default(),
    });
    o.disturbance = disturbance;
    o.angle_ref = angle_ref;
    Ok(o)
}

/// The columns of a sweep: `stable`, `max_separation_deg` (both `None` where the scenario
/// failed) and `error` (`None` where it ran).
type SweepColumns = (Vec<Option<bool>>, Vec<Option<f64>>, Vec<Option<String>>);

/// A case: network, machines, operating points, controller, faults.
#[pyclass(frozen, module = "dfl._native")]
struct Case {
    inner: RtCase,
}

#[pymethods]
impl Case {
    /// The seed's study system (the case `dfl` uses without `--case`).
    #[staticmethod]
    fn default() -> Case {
        Case {
            inner: RtCase::default_study(),
        }
    }

    /// Read, parse and validate a case file (TOML).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Case> {
        let inner = run(py, || Ok(RtCase::load(&path)?))?;
        Ok(Case { inner })
    }

    /// Import a MATPOWER (`.m`) or PSS/E RAW (`.raw`) file, with its DYR, as `dfl case
    /// import` does (the same options under the Python names). Returns the case, the
    /// import's warnings and the machines without dynamic data (`load-flow only`).
    #[staticmethod]
    #[pyo3(signature = (path, dyr = None, model = None, frequency = None, controller = None, no_components = false, no_q_limits = false, default_dynamics = None))]
    #[allow(clippy::too_many_arguments)]
    fn import_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        dyr: Option<std::path::PathBuf>,
        model: Option<&str>,
        frequency: Option<f64>,
        controller: Option<std::path::PathBuf>,
        no_components: bool,
        no_q_limits: bool,
        default_dynamics: Option<&str>,
    ) -> PyResult<(Case, Vec<String>, Vec<String>)> {
        use dfl_runtime::import::{DefaultDynamics, DetailedAs, ImportOptions};
        let detailed_as = match model {
            None => DetailedAs::Native,
            Some("two-axis") => DetailedAs::TwoAxis,
            Some("one-axis") => DetailedAs::OneAxis,
            Some(m) => {
                return Err(InputError::new_err(format!(
                    "model = {m:?}: must be None (GENROU and GENSAL as they are), \"two-axis\" or \"one-axis\""
                )));
            }
        };
        let default_dynamics = match default_dynamics {
            None => None,
            Some("classical") => Some(DefaultDynamics::Classical),
            Some("one-axis") => Some(DefaultDynamics::OneAxis),
            Some(d) => {
                return Err(InputError::new_err(format!(
                    "default_dynamics = {d:?}: must be None, \"classical\" or \"one-axis\""
                )));
            }
        };
        let opts = ImportOptions {
            dyr,
            detailed_as,
            frequency_hz: frequency,
            controller,
            no_components,
            no_q_limits,
            default_dynamics,
        };
        let imp = run(py, || Ok(dfl_runtime::import::import_file(&path, &opts)?))?;
        Ok((Case { inner: imp.case }, imp.warnings, imp.missing))
    }

    /// Parse and validate a case from TOML text.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: String) -> PyResult<Case> {
        let inner = run(py, || Ok(RtCase::from_toml_str_checked(&text)?))?;
        Ok(Case { inner })
    }

    /// The case as TOML text (`Case.from_toml(case.to_toml())` is the same case).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner)
            .map_err(|e| NumericalError::new_err(format!("writing the case as TOML: {e}")))
    }

    /// Names of the operating points.
    #[getter]
    fn operating_points(&self) -> Vec<String> {
        self.inner
            .operating_points
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// Names of the machines, in case order.
    #[getter]
    fn machines(&self) -> Vec<String> {
        self.inner.machines.iter().map(|m| m.name.clone()).collect()
    }

    /// `dfl loadflow --json` as JSON text.
    #[pyo3(signature = (op, plant = None))]
    fn loadflow_json(&self, py: Python<'_>, op: &str, plant: Option<&str>) -> PyResult<String> {
        let plant = parse_plant(plant)?;
        let v = run(py, || {
            study::loadflow_report(&self.inner, op, plant, &arg_name)
        })?;
        Ok(v.to_string())
    }

    /// One simulation; the result holds the trajectory table and the summary.
    #[pyo3(signature = (op, lam, t1, t2 = None, law = "none", plant = None, t0 = 0.1, line = None, circuit = 1, t_end = None, out_step = None, rtol = 1e-6, atol = 1e-7, fault_bus = None, r_f = 0.0, x_f = 0.0, open = None, disturbance = None, angle_ref = None, method = "auto", network = "auto"))]
    #[allow(clippy::too_many_arguments)]
    fn simulate(
        &self,
        py: Python<'_>,
        op: &str,
        lam: Option<f64>,
        t1: f64,
        t2: Option<f64>,
        law: &str,
        plant: Option<&str>,
        t0: f64,
        line: Option<String>,
        circuit: usize,
        t_end: Option<f64>,
        out_step: Option<f64>,
        rtol: f64,
        atol: f64,
        fault_bus: Option<String>,
        r_f: f64,
        x_f: f64,
        open: Option<Vec<String>>,
        disturbance: Option<String>,
        angle_ref: Option<String>,
        method: &str,
        network: &str,
    ) -> PyResult<Run> {
        let o = with_events(
            options(
                law, plant, t2, t0, line, circuit, t_end, out_step, rtol, atol, method, network,
            )?,
            fault_bus,
            r_f,
            x_f,
            open,
            disturbance,
            angle_ref,
        )?;
        let case = &self.inner;
        let (r, summary, library_seconds) = run(py, || {
            let start = std::time::Instant::now();
            let spec = study::spec_from(case, op, &o, lam, t1, &arg_name)?;
            let r = simulate(case, &spec)?;
            let seconds = start.elapsed().as_secs_f64();
            let summary = study::simulate_report(case, spec.law, &r);
            Ok((r, summary, seconds))
        })?;
        Ok(Run {
            r,
            summary,
            library_seconds,
        })
    }

    /// `dfl cct --json` as JSON text.
    #[pyo3(signature = (op, lam, tol = 1e-4, max = 3.0, scan = 8, t2 = None, law = "none", plant = None, t0 = 0.1, line = None, circuit = 1, t_end = None, rtol = 1e-6, atol = 1e-7, fault_bus = None, r_f = 0.0, x_f = 0.0, open = None, method = "auto", network = "auto"))]
    #[allow(clippy::too_many_arguments)]
    fn cct_json(
        &self,
        py: Python<'_>,
        op: &str,
        lam: Option<f64>,
        tol: f64,
        max: f64,
        scan: usize,
        t2: Option<f64>,
        law: &str,
        plant: Option<&str>,
        t0: f64,
        line: Option<String>,
        circuit: usize,
        t_end: Option<f64>,
        rtol: f64,
        atol: f64,
        fault_bus: Option<String>,
        r_f: f64,
        x_f: f64,
        open: Option<Vec<String>>,
        method: &str,
        network: &str,
    ) -> PyResult<String> {
        let o = with_events(
            options(
                law, plant, t2, t0, line, circuit, t_end, None, rtol, atol, method, network,
            )?,
            fault_bus,
            r_f,
            x_f,
            open,
            None,
            None,
        )?;
        let case = &self.inner;
        let b = run(py, || {
            study::cct_checked(case, op, lam, &o, tol, max, scan, &arg_name)
        })?;
        serde_json::to_string(&b).map_err(|e| NumericalError::new_err(e.to_string()))
    }

    /// `dfl lq --json` as JSON text.
    #[pyo3(signature = (machine, q = None, r = 1.0))]
    fn lq_json(
        &self,
        py: Python<'_>,
        machine: usize,
        q: Option<Vec<f64>>,
        r: f64,
    ) -> PyResult<String> {
        let case = &self.inner;
        let v = run(py, || {
            study::lq_report(case, machine, q.as_deref(), r, &arg_name)
        })?;
        Ok(v.to_string())
    }

    /// `dfl eig --json` of one law as JSON text: the modes at the `stage` equilibrium
    /// (`pre` or `post`: the faulted circuit of `line` opened, or reclosed).
    #[pyo3(signature = (op, law = "none", plant = None, stage = "post", line = None, circuit = 1, reclosed = false))]
    #[allow(clippy::too_many_arguments)]
    fn eig_json(
        &self,
        py: Python<'_>,
        op: &str,
        law: &str,
        plant: Option<&str>,
        stage: &str,
        line: Option<String>,
        circuit: usize,
        reclosed: bool,
    ) -> PyResult<String> {
        let law = parse_law(law)?;
        let plant = parse_plant(plant)?;
        let stage = match stage {
            "pre" => dfl_runtime::eig::EigStage::Pre,
            "post" => dfl_runtime::eig::EigStage::Post,
            other => {
                return Err(InputError::new_err(format!(
                    "stage {other:?}: expected \"pre\" or \"post\""
                )));
            }
        };
        let case = &self.inner;
        let v = run(py, || {
            study::check_op(case, op, &arg_name)?;
            let (specs, _) = dfl_runtime::eig::linearization_specs(
                case,
                op,
                &[law],
                plant,
                stage,
                line,
                circuit,
                reclosed,
                &arg_name,
            )?;
            let an = dfl_runtime::eig::analyze(case, &specs[0], stage)?;
            Ok(an.to_json())
        })?;
        Ok(v.to_string())
    }

    /// `dfl screen --json` as JSON text: the CCT of a fault at each branch end (`faults
    /// = "line-ends"`, of `branches` or all) or at every bus (`"bus"`) per law (`none`
    /// always), ranked by the uncontrolled CCT, on `threads` Rust threads.
    #[pyo3(signature = (op, laws, faults = "line-ends", branches = None, plant = None, t0 = 0.1, tol = 1e-3, max = 1.0, t_end = None, r_f = 0.0, x_f = 0.0, rtol = 1e-6, atol = 1e-7, method = "auto", threads = None, top = None, rank_t1 = None, scan = 0))]
    #[allow(clippy::too_many_arguments)]
    fn screen_json(
        &self,
        py: Python<'_>,
        op: &str,
        laws: Vec<String>,
        faults: &str,
        branches: Option<Vec<String>>,
        plant: Option<&str>,
        t0: f64,
        tol: f64,
        max: f64,
        t_end: Option<f64>,
        r_f: f64,
        x_f: f64,
        rtol: f64,
        atol: f64,
        method: &str,
        threads: Option<usize>,
        top: Option<usize>,
        rank_t1: Option<f64>,
        scan: usize,
    ) -> PyResult<String> {
        use dfl_runtime::screen::{self, FaultSet, ScreenOptions, report};
        if rank_t1.is_some() && top.is_none() {
            return Err(InputError::new_err(
                "rank_t1 is the clearing time of a ranking screen: give top too",
            ));
        }
        if threads == Some(0) {
            return Err(InputError::new_err("threads 0: need at least one thread"));
        }
        let faults = match faults {
            "line-ends" => FaultSet::LineEnds,
            "bus" => FaultSet::Bus,
            other => {
                return Err(InputError::new_err(format!(
                    "faults {other:?}: expected \"line-ends\" or \"bus\""
                )));
            }
        };
        let laws = laws
            .iter()
            .map(|l| parse_law(l))
            .collect::<PyResult<Vec<_>>>()?;
        let opts = ScreenOptions {
            faults,
            branches,
            plant: parse_plant(plant)?,
            t0,
            tol,
            max,
            t_end,
            r_f,
            x_f,
            rtol,
            atol,
            method: parse_method(method)?,
            scan,
        };
        let case = &self.inner;
        let v = run(py, || {
            let ranking = top.map(|top| screen::Ranking {
                top,
                t1_s: rank_t1.unwrap_or(t0 + 0.1),
            });
            let plan = screen::plan(case, op, &laws, &opts, ranking, &arg_name)?;
            let workers = screen::Workers {
                threads: threads.unwrap_or(0),
                ..Default::default()
            };
            let screened = screen::run(case, op, &plan, &opts, workers, &())?;
            Ok(report::json_rows(&screened.output_rows(), scan > 0))
        })?;
        Ok(v.to_string())
    }

    /// A sweep: one scenario per `(op, law, lam, t1, t2, plant, fault_bus, open)` (a bus
    /// fault when `fault_bus` is given, `lam` then unused; else a line fault at `lam`), run in parallel on
    /// `threads` Rust threads (`None`: all cores). Returns `(stable, max_separation_deg,
    /// error)` lists in scenario order: a scenario that failed (its operating point's load
    /// flow, its fault's preparation, its simulation) has `None, None, message`, one that
    /// ran `stable, max_separation_deg, None`. Bad input fails before anything runs: the
    /// first bad scenario raises `InputError` naming its row (0-based) and field.
    #[pyo3(signature = (scenarios, threads = None, t0 = 0.1, line = None, circuit = 1, t_end = None, rtol = 1e-6, atol = 1e-7, method = "auto", network = "auto"))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn sweep(
        &self,
        py: Python<'_>,
        scenarios: Vec<(
            String,
            String,
            Option<f64>,
            f64,
            Option<f64>,
            Option<String>,
            Option<String>,
            Option<Vec<String>>,
        )>,
        threads: Option<usize>,
        t0: f64,
        line: Option<String>,
        circuit: usize,
        t_end: Option<f64>,
        rtol: f64,
        atol: f64,
        method: &str,
        network: &str,
    ) -> PyResult<SweepColumns> {
        if threads == Some(0) {
            return Err(InputError::new_err("threads 0: need at least one thread"));
        }
        let case = &self.inner;
        let mut jobs = Vec::with_capacity(scenarios.len());
        for (k, (op, law, lam, t1, t2, plant, fault_bus, open)) in scenarios.iter().enumerate() {
            let within = |e: PyErr| InputError::new_err(format!("grid row {k}: {}", e.value(py)));
            let o = options(
                law,
                plant.as_deref(),
                *t2,
                t0,
                line.clone(),
                circuit,
                t_end,
                None,
                rtol,
                atol,
                method,
                network,
            )
            .and_then(|o| with_events(o, fault_bus.clone(), 0.0, 0.0, open.clone(), None, None))
            .map_err(within)?;
            let mut spec = study::spec_from(case, op, &o, *lam, *t1, &arg_name)
                .map_err(|e| to_py(e.within(format!("grid row {k}"))))?;
            spec.stop_when_unstable = true;
            spec.record_rows = false;
            jobs.push(spec);
        }
        let outcomes = run(py, || {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
                .map_err(|e| Error::bad_input(format!("threads: {e}")))?;
            Ok(run_outcomes(
                case,
                &jobs,
                &pool,
                &indicatif::ProgressBar::hidden(),
            ))
        })?;
        Ok((
            outcomes
                .iter()
                .map(|o| o.as_ref().ok().map(|c| c.stable))
                .collect(),
            outcomes
                .iter()
                .map(|o| o.as_ref().ok().map(|c| c.max_separation_deg))
                .collect(),
            outcomes
                .iter()
                .map(|o| o.as_ref().err().map(|e| e.to_string()))
                .collect(),
        ))
    }
}

/// The result of one simulation (wrapped by `dfl.SimulationResult`).
#[pyclass(frozen, module = "dfl._native")]
struct Run {
    r: SimResult,
    /// The `dfl simulate --json` object.
    summary: serde_json::Value,
    library_seconds: f64,
}

#[pymethods]
impl Run {
    /// Column names of the trajectory (the `dfl simulate --out` CSV header).
    #[getter]
    fn header(&self) -> Vec<String> {
        self.r.header.clone()
    }

    /// Wall-clock seconds the library spent on this run (preparing and simulating, timed in
    /// Rust without the GIL): the Python call's overhead is the rest (`python/bench/overhead.py`).
    #[getter]
    fn library_seconds(&self) -> f64 {
        self.library_seconds
    }

    /// Number of output rows.
    #[getter]
    fn n_rows(&self) -> usize {
        self.r.rows.len()
    }

    /// The table, row-major, as little-endian f64 bytes (for `numpy.frombuffer`).
    fn rows_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let mut b = Vec::with_capacity(self.r.rows.len() * self.r.header.len() * 8);
        for row in &self.r.rows {
            for v in row {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        PyBytes::new(py, &b)
    }

    /// `dfl simulate --json` as JSON text.
    fn summary_json(&self) -> String {
        self.summary.to_string()
    }

    /// `dfl simulate --json` as a Python dict (what `json.loads(summary_json())` gives,
    /// built directly: no text in between).
    fn summary_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.summary)
    }

    /// The `dfl simulate --out` CSV text.
    fn csv_text(&self) -> PyResult<String> {
        csv_string(&self.r.header, &self.r.rows)
            .map_err(|e| NumericalError::new_err(format!("formatting CSV: {e}")))
    }
}

/// A JSON value as the Python object `json.loads` makes of its text (numbers as `int`
/// where the JSON has an integer, else `float`: the same `f64`).
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    match v {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)
            } else if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)
            }
        }
        Value::String(s) => s.into_bound_py_any(py),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            Ok(list.into_any())
        }
        Value::Object(m) => {
            let dict = PyDict::new(py);
            for (k, x) in m {
                dict.set_item(k, json_to_py(py, x)?)?;
            }
            Ok(dict.into_any())
        }
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Case>()?;
    m.add_class::<Run>()?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("NumericalError", m.py().get_type::<NumericalError>())?;
    Ok(())
}
