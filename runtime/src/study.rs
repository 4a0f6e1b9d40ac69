//! The seed's study scenario (operating point II, fault at `lambda = 0.005` on the case's
//! first fault line, cleared at 0.64 s, sequence II, 5 s, output every 0.01 s): the
//! scenario `dfl bench` times and the criterion benchmarks run.

use crate::case::{Case, FaultScenario, ModelKind};
use crate::error::{Error, Result};
use crate::models::Law;
use crate::scenario::SimSpec;

/// Operating point of the study run.
pub const STUDY_OP: &str = "II";
/// Fault location (fraction of the circuit from its from-bus).
pub const STUDY_LAMBDA: f64 = 0.005;
/// Fault inception (s).
pub const STUDY_T0: f64 = 0.1;
/// Clearing time (s).
pub const STUDY_T1: f64 = 0.64;
/// Horizon (s).
pub const STUDY_T_END: f64 = 5.0;
/// Output step (s).
pub const STUDY_OUT_STEP: f64 = 0.01;

/// The spec of the study run with the given law, plant and tolerances.
pub fn study_spec(
    case: &Case,
    law: Law,
    plant: Option<ModelKind>,
    rtol: f64,
    atol: f64,
) -> Result<SimSpec> {
    case.operating_point(STUDY_OP)?;
    let line = case.faults.first().map(|f| f.line.clone()).ok_or_else(|| {
        Error::bad_input("the case has no fault scenario to take the study's faulted line from")
    })?;
    let fault = FaultScenario {
        name: "study".into(),
        description: String::new(),
        operating_point: None,
        line,
        circuit: 1,
        lambda: STUDY_LAMBDA,
        t0_s: STUDY_T0,
        t1_s: STUDY_T1,
        t2_s: None,
    };
    let mut spec = SimSpec::new(case, STUDY_OP, fault, law, plant);
    spec.t_end = STUDY_T_END;
    spec.out_step = STUDY_OUT_STEP;
    spec.rtol = rtol;
    spec.atol = atol;
    Ok(spec)
}
