//! DYR records of the component library (exciters, governors, stabilizers) to the case's
//! `[machines.exciter]`, `[machines.governor]`, `[machines.stabilizer]` entries.
//!
//! A record maps to the library model that implements it
//! ([`crate::control::model_for_record`]); each parameter is read at its `dyr` position
//! (1-based among the record's values after `bus 'MODEL' id`), a parameter the record
//! does not carry takes the model's default. A record whose model is outside the library
//! keeps the parser's warning. A value that fails the parameter's check, a record with
//! too few values, a second component of the same role on one machine: errors naming the
//! file, line, record and field.

use dfl_import::{Dyr, OtherRecord};
use dfl_model_api::{ComponentModel, Role};

use crate::case::{ComponentEntry, Machine};

/// The parameters of `model` from the values `fields` of a DYR record (after
/// `bus 'MODEL' id`), in the model's order; `Err((field, why))` names the first field
/// that is missing, not a number, or fails its check.
pub fn params_from_dyr(
    model: &ComponentModel,
    fields: &[String],
) -> Result<Vec<(String, f64)>, (String, String)> {
    let mut out = Vec::with_capacity(model.params.len());
    for p in model.params {
        let field = match p.dyr {
            Some(k) => format!("{} (value {k})", p.name),
            None => p.name.to_string(),
        };
        let v = match (p.dyr, p.default) {
            (Some(k), _) => {
                let Some(text) = fields.get(k - 1) else {
                    return Err((
                        field,
                        format!(
                            "missing: the record has {} values, {} reads {}",
                            fields.len(),
                            model.name,
                            max_position(model)
                        ),
                    ));
                };
                match dfl_import::parse_number(text) {
                    Some(v) => v,
                    None => return Err((field, format!("= '{}': not a number", text.trim()))),
                }
            }
            (None, Some(d)) => d,
            (None, None) => {
                return Err((
                    field,
                    "not in the record and without a default: give it in the case file".into(),
                ));
            }
        };
        if !p.check.allows(v) {
            return Err((field, format!("= {v}: {}", p.check.requirement())));
        }
        out.push((p.name.to_string(), v));
    }
    Ok(out)
}

/// The largest DYR position `model` reads.
fn max_position(model: &ComponentModel) -> usize {
    model.params.iter().filter_map(|p| p.dyr).max().unwrap_or(0)
}

/// `file:line: MODEL record for bus B id 'I'`.
fn at(file: &str, r: &OtherRecord) -> String {
    format!(
        "{file}:{}: {} record for bus {} id '{}'",
        r.line, r.model, r.bus, r.id
    )
}

/// Attach the library components of `dyr` to `machines` (the in-service generators'
/// `(bus, id)` in `keys`, same order). `components`: whether to import them; when not,
/// each such record is warned about as left out. Returns the warnings of these records
/// (the caller drops the parser's for them).
pub(super) fn attach(
    dyr: &Dyr,
    keys: &[(i64, String)],
    machines: &mut [Machine],
    components: bool,
) -> Result<Vec<String>, String> {
    let mut warnings = Vec::new();
    // Per machine and role: the line of the record that set it.
    let mut set_at: Vec<[Option<usize>; 3]> = vec![[None; 3]; machines.len()];
    for r in &dyr.others {
        let Some(model) = crate::control::model_for_record(&r.model) else {
            continue;
        };
        let role = model.role.name();
        if !components {
            warnings.push(format!(
                "{}:{}: {} ({role}) at bus {} id '{}': left out (the import was asked for no components)",
                dyr.file, r.line, r.model, r.bus, r.id
            ));
            continue;
        }
        let Some(i) = keys
            .iter()
            .position(|(b, id)| *b == r.bus && id.trim() == r.id.trim())
        else {
            warnings.push(format!(
                "{}:{}: {} ({role}) at bus {} id '{}': no in-service generator there: skipped",
                dyr.file, r.line, r.model, r.bus, r.id
            ));
            continue;
        };
        let m = &mut machines[i];
        let params = params_from_dyr(model, &r.fields).map_err(|(field, why)| {
            format!(
                "{} (machine {}): {} {field} {why}",
                at(&dyr.file, r),
                m.name,
                model.name
            )
        })?;
        let slot = match model.role {
            Role::Exciter => 0,
            Role::Governor => 1,
            Role::Stabilizer => 2,
        };
        if let Some(first) = set_at[i][slot] {
            return Err(format!(
                "{} (machine {}): a second {role}: the machine already has one ({}:{first})",
                at(&dyr.file, r),
                m.name,
                dyr.file
            ));
        }
        set_at[i][slot] = Some(r.line);
        // A remote bus the model does not read (it takes the machine's own signals).
        for (p, (name, v)) in model.params.iter().zip(&params) {
            if p.check == dfl_model_api::ParamCheck::RemoteBus && *v != 0.0 && *v != r.bus as f64 {
                warnings.push(format!(
                    "{} (machine {}): {} {name} = {v}: a remote bus is not modelled; the {role} \
                     reads machine {}'s own signals",
                    at(&dyr.file, r),
                    m.name,
                    model.name,
                    m.name
                ));
            }
        }
        let entry = Some(ComponentEntry {
            model: model.name.to_string(),
            params,
        });
        match model.role {
            Role::Exciter => m.exciter = entry,
            Role::Governor => m.governor = entry,
            Role::Stabilizer => m.stabilizer = entry,
        }
    }
    Ok(warnings)
}
