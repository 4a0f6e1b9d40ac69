//! The closed loop at one equilibrium as data: everything the plant DAE linearized by
//! [`super::analyze`] depends on (network, machine data, controller parameters, the
//! laws' angle reference, the equilibrium unknowns with their names) and what the
//! linearization found (every eigenvalue, the state names), as one JSON object.
//!
//! It lets a second, independent construction of the same closed loop (modelgen's
//! symbolic one, `modelgen/dfl_modelgen/closed_loop.py`, built from the model and law
//! declarations themselves) be checked against the hand-assembled [`crate::plant::Plant`]
//! and its linearization: `modelgen/tests/test_closed_loop.py` rebuilds the DAE from
//! committed exports and compares the spectra, and `runtime/tests/closed_loop_export.rs`
//! checks that those exports are still what the analysis computes.
//!
//! The object (`format` [`FORMAT`], `version` [`VERSION`]):
//!
//! - `law`, `stage`, `plant`: what was linearized (names as on the command line);
//! - `omega_0` (rad/s), `i_q_guard` ([`crate::plant::I_Q_GUARD`]: the laws' guarded
//!   `1 / den` is exact outside it);
//! - `network`: the stage's reduced network `g`, `b` (row-major, `(n + 1) x (n + 1)`:
//!   the machines, then the infinite bus node; its row and column are zero without an
//!   infinite bus) and `infinite_bus` `[|V|, angle]` (its source is `[|V|, 0]` at that
//!   angle);
//! - `machines`: per machine its `name`, `model`, `data` (every
//!   [`dfl_model_api::MACHINE_DATA_FIELDS`] entry: the kernels take their parameters by
//!   these names), `controller` (`k = [k_delta, k_omega, k_p]`, `delta_0`, `y_offset`,
//!   `e_f_min`, `e_f_max`, `e_f_fixed`, `law`: whether the law covers the machine) and
//!   `limiter` (`free`, `max`, `min`: its field voltage's mode at the equilibrium);
//! - `law_reference`: `{"frame": "coi", "weights": [...]}` (the laws measure angles and
//!   speeds from the centre of inertia with these weights,
//!   [`crate::plant::Plant::set_law_reference`]) or `{"frame": "network"}`;
//! - `unknowns`: `names` ([`crate::plant::Layout::name`]), `n_diff` (the leading
//!   differential unknowns) and `y` (the equilibrium);
//! - `state_names`, `eigenvalues` (`[{"re", "im"}]`, every eigenvalue of the state matrix,
//!   rightmost first).
//!
//! Plants with control components (exciters, governors, stabilizers) are not exported.

use super::{Analysis, EigError};
use crate::plant::{I_Q_GUARD, LimitMode};
use dfl_model_api::MACHINE_DATA_FIELDS;
use serde_json::{Map, Value, json};

/// The `format` field of an export.
pub const FORMAT: &str = "dfl closed loop";

/// The `version` field of an export.
pub const VERSION: u64 = 1;

/// The closed loop of `an` as a JSON object (see the module documentation).
pub fn closed_loop(an: &Analysis) -> Result<Value, EigError> {
    let p = &an.plant;
    let lay = &p.layout;
    if lay.n_diff != lay.n_machine_states || (0..lay.n).any(|k| lay.component_of(k).is_some()) {
        return Err(EigError::Export(
            "the plant has control components (exciters, governors or stabilizers), which the export does not describe".into(),
        ));
    }
    let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows())
            .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
            .collect()
    };
    let machines: Vec<Value> = (0..lay.n_machines)
        .map(|i| {
            let d = &p.machines[i];
            let mut data = Map::new();
            for f in MACHINE_DATA_FIELDS {
                data.insert((*f).to_string(), json!(d.get(f)));
            }
            let c = &p.control[i];
            json!({
                "name": an.machine_names.get(i).cloned().unwrap_or_else(|| format!("{}", i + 1)),
                "model": p.models[i].name(),
                "data": data,
                "controller": {
                    "k": c.k,
                    "delta_0": c.delta_0,
                    "y_offset": c.y_offset,
                    "e_f_min": c.e_f_min,
                    "e_f_max": c.e_f_max,
                    "e_f_fixed": c.e_f_fixed,
                    "law": c.law,
                },
                "limiter": match p.limiter[i] {
                    LimitMode::Free => "free",
                    LimitMode::AtMax => "max",
                    LimitMode::AtMin => "min",
                },
            })
        })
        .collect();
    let law_reference = match p.law_reference() {
        Some(w) => json!({"frame": "coi", "weights": w}),
        None => json!({"frame": "network"}),
    };
    Ok(json!({
        "format": FORMAT,
        "version": VERSION,
        "law": an.law.name(),
        "stage": an.stage.name(),
        "plant": an.plant_name,
        "omega_0": p.omega_0,
        "i_q_guard": I_Q_GUARD,
        "network": {
            "g": rows(&p.g),
            "b": rows(&p.b),
            "infinite_bus": p.infinite_bus,
        },
        "machines": machines,
        "law_reference": law_reference,
        "unknowns": {
            "names": (0..lay.n).map(|k| lay.name(k)).collect::<Vec<_>>(),
            "n_diff": lay.n_diff,
            "y": an.y,
        },
        "state_names": an.state_names,
        "eigenvalues": an
            .modes
            .iter()
            .map(|m| json!({"re": m.eigenvalue.re, "im": m.eigenvalue.im}))
            .collect::<Vec<_>>(),
    }))
}
