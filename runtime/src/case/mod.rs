//! Case files: the power system, its operating points, controller data, fault scenarios
//! and simulation settings, read from TOML.
//!
//! A case is parsed into typed structs with [`Case::from_toml_str`] and checked with
//! [`Case::validate`]; [`Case::load`] (a file) and [`Case::from_toml_str_checked`] (text)
//! do both and locate every problem: validation issues are mapped from their field path
//! (`machines[1].h_s`) to a line through the TOML span API, so a bad value reads
//! `FILE:LINE: machines[1].h_s = -5.1: must be positive and finite (s)`. Unknown keys
//! are errors, with the nearest valid name suggested.
//! The seed's study system (section 4.4) is embedded as [`DEFAULT_CASE`]
//! (`runtime/cases/study.toml`) and available as [`Case::default_study`].
//!
//! Units: per unit on the system base unless a field name carries a unit (`_s`, `_deg`,
//! `_rad_s`, `_hz`).

mod diagnostics;
mod schema;
mod validation;

pub use diagnostics::{CaseError, Issue};
pub use schema::*;
pub use validation::{MAX_OUTPUT_POINTS, excess_output_points, num};

use diagnostics::{edit_distance, line_col, locate_issues, located_parse_message, with_suggestion};
use std::path::Path;
use validation::Validator;

/// The seed's study system (section 4.4), `runtime/cases/study.toml`.
pub const DEFAULT_CASE: &str = include_str!("../../cases/study.toml");

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    it.collect::<Vec<_>>().join(", ")
}

impl Case {
    /// Parses a case from TOML text (no validation; see [`Case::validate`]).
    pub fn from_toml_str(text: &str) -> Result<Case, CaseError> {
        toml::from_str(text).map_err(|e| CaseError::Parse {
            file: None,
            message: with_suggestion(e.message().trim_end()),
            span: e.span(),
        })
    }

    /// Reads, parses and validates a case file. Errors carry the path.
    pub fn load(path: impl AsRef<Path>) -> Result<Case, CaseError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Case::from_toml_str_checked(&text).map_err(|e| match e {
            CaseError::Parse { message, span, .. } => CaseError::Parse {
                file: Some(path.to_path_buf()),
                message,
                span,
            },
            CaseError::Invalid { issues, .. } => CaseError::Invalid {
                file: Some(path.to_path_buf()),
                issues,
            },
            other => other,
        })
    }

    /// Parses and validates a case from TOML text, locating every problem in `text`:
    /// parse errors are prefixed with `line L, column C:`, and each validation
    /// [`Issue`] gets the span and line of its field (of the enclosing table when the
    /// field was left to its default). [`Case::load`] is this plus the file name.
    pub fn from_toml_str_checked(text: &str) -> Result<Case, CaseError> {
        let case = Case::from_toml_str(text).map_err(|e| match e {
            CaseError::Parse {
                file,
                message,
                span,
            } => {
                let message = match &span {
                    Some(s) => {
                        let (line, col) = line_col(text, s.start);
                        located_parse_message(text, line, col, &message)
                    }
                    None => message,
                };
                CaseError::Parse {
                    file,
                    message,
                    span,
                }
            }
            other => other,
        })?;
        case.validate().map_err(|e| match e {
            CaseError::Invalid { file, mut issues } => {
                locate_issues(text, &mut issues);
                CaseError::Invalid { file, issues }
            }
            other => other,
        })?;
        Ok(case)
    }

    /// The machines without dynamic data (load-flow sources only), case order.
    pub fn machines_without_dynamics(&self) -> Vec<&str> {
        self.machines
            .iter()
            .filter(|m| !m.has_dynamics())
            .map(|m| m.name.as_str())
            .collect()
    }

    /// `Ok` when every machine has dynamic data; otherwise [`CaseError::NoDynamics`]
    /// listing those without and how to give them. Every dynamic study (initialization,
    /// simulation, CCT, eigenvalues, screening) starts with it; the load flow does not
    /// need it.
    pub fn require_dynamics(&self) -> Result<(), CaseError> {
        let without = self.machines_without_dynamics();
        if without.is_empty() {
            return Ok(());
        }
        Err(CaseError::NoDynamics {
            machines: without.into_iter().map(str::to_string).collect(),
            total: self.machines.len(),
        })
    }

    /// This case with every machine's reactive limits removed (`q_max_mvar`,
    /// `q_min_mvar`): its load flow holds every PV bus's voltage whatever the reactive
    /// power (`--no-q-limits`).
    pub fn without_q_limits(&self) -> Case {
        let mut c = self.clone();
        for m in &mut c.machines {
            m.q_max_mvar = None;
            m.q_min_mvar = None;
        }
        c
    }

    /// Whether some machine lists an exciter, governor or stabilizer.
    pub fn has_components(&self) -> bool {
        self.machines
            .iter()
            .any(|m| m.exciter.is_some() || m.governor.is_some() || m.stabilizer.is_some())
    }

    /// The seed's study system ([`DEFAULT_CASE`]), parsed and validated.
    pub fn default_study() -> Case {
        let case = Case::from_toml_str(DEFAULT_CASE).expect("embedded study case parses (tested)");
        case.validate()
            .expect("embedded study case is valid (tested)");
        case
    }

    /// Synchronous speed `omega_0` in rad/s.
    pub fn omega_0(&self) -> f64 {
        match (self.omega_0_rad_s, self.frequency_hz) {
            (Some(w), _) => w,
            (None, Some(f)) => 2.0 * std::f64::consts::PI * f,
            (None, None) => f64::NAN,
        }
    }

    /// Index of bus `name`.
    pub fn bus_index(&self, name: &str) -> Option<usize> {
        self.buses.iter().position(|b| b.name == name)
    }

    /// Index of machine `name`.
    pub fn machine_index(&self, name: &str) -> Option<usize> {
        self.machines.iter().position(|m| m.name == name)
    }

    /// Machine `name`.
    pub fn machine(&self, name: &str) -> Option<&Machine> {
        self.machines.iter().find(|m| m.name == name)
    }

    /// Transformer `name`.
    pub fn transformer(&self, name: &str) -> Option<&Transformer> {
        self.transformers.iter().find(|t| t.name == name)
    }

    /// Disturbance `name`, or [`CaseError::Unknown`].
    pub fn disturbance(&self, name: &str) -> Result<&Disturbance, CaseError> {
        self.disturbances
            .iter()
            .find(|d| d.name == name)
            .ok_or_else(|| CaseError::Unknown {
                kind: "disturbance",
                name: name.to_string(),
                known: names(self.disturbances.iter().map(|d| d.name.as_str())),
            })
    }

    /// The branches a name refers to (empty when none): a line or transformer by exact
    /// name, or `LINE#k` for circuit `k` of a multi-circuit line; else every branch whose
    /// name without its `#k` circuit suffix is `name` (parallel circuits written as
    /// separate branches, `A-B#1` and `A-B#2`, are all of `A-B`), and either way also
    /// from the other end (`B-A` for a branch named after its ends `A-B`).
    pub fn branch_refs(&self, name: &str) -> Vec<BranchRef> {
        if let Some(r) = self.branch_ref(name) {
            return vec![r];
        }
        // The name with its ends swapped, as a branch named `FROM-TO` is named from
        // the other end.
        let reversed = |base: &str, from: &str, to: &str| {
            base == format!("{from}-{to}") && name == format!("{to}-{from}")
        };
        let base_of = |n: &str| -> String {
            match n.rsplit_once('#') {
                Some((b, k)) if !b.is_empty() && k.parse::<usize>().is_ok() => b.to_string(),
                _ => n.to_string(),
            }
        };
        let mut out = Vec::new();
        for (index, l) in self.lines.iter().enumerate() {
            let base = base_of(&l.name);
            if base == name || reversed(&base, &l.from, &l.to) {
                out.push(BranchRef::Line {
                    index,
                    circuit: None,
                });
            }
        }
        for (index, t) in self.transformers.iter().enumerate() {
            let base = base_of(&t.name);
            if base == name || reversed(&base, &t.from, &t.to) {
                out.push(BranchRef::Transformer { index });
            }
        }
        if out.is_empty()
            && let Some((q, k)) = name.rsplit_once('#')
            && let Ok(k) = k.parse::<usize>()
        {
            // `B-A#k`: circuit k of the branch `A-B`, from the other end.
            for (index, l) in self.lines.iter().enumerate() {
                if l.name == format!("{}-{}", l.from, l.to) && q == format!("{}-{}", l.to, l.from) {
                    if (1..=l.circuits).contains(&k) {
                        out.push(BranchRef::Line {
                            index,
                            circuit: Some(k),
                        });
                    }
                } else if l.name == format!("{}-{}#{k}", l.from, l.to)
                    && q == format!("{}-{}", l.to, l.from)
                {
                    out.push(BranchRef::Line {
                        index,
                        circuit: None,
                    });
                }
            }
        }
        out
    }

    /// The names of the case's branches closest to `name` (edit distance), at most
    /// `k`: for a message about a name that names no branch.
    pub fn nearest_branch_names(&self, name: &str, k: usize) -> Vec<String> {
        let mut all: Vec<String> = Vec::new();
        for l in &self.lines {
            all.push(l.name.clone());
            if l.circuits > 1 {
                all.extend((1..=l.circuits).map(|c| format!("{}#{c}", l.name)));
            }
        }
        all.extend(self.transformers.iter().map(|t| t.name.clone()));
        let mut scored: Vec<(usize, String)> = all
            .into_iter()
            .map(|n| (edit_distance(name, &n), n))
            .collect();
        scored.sort();
        scored.into_iter().take(k).map(|(_, n)| n).collect()
    }

    /// The branch a name refers to exactly: a line or transformer by name, else
    /// `LINE#k` for circuit `k` of a multi-circuit line. `None` when nothing matches
    /// (or the circuit is out of range); [`Case::branch_refs`] also finds parallel
    /// circuits and names from the other end.
    pub fn branch_ref(&self, name: &str) -> Option<BranchRef> {
        if let Some(i) = self.lines.iter().position(|l| l.name == name) {
            return Some(BranchRef::Line {
                index: i,
                circuit: None,
            });
        }
        if let Some(i) = self.transformers.iter().position(|t| t.name == name) {
            return Some(BranchRef::Transformer { index: i });
        }
        let (line, k) = name.rsplit_once('#')?;
        let k: usize = k.parse().ok()?;
        let i = self.lines.iter().position(|l| l.name == line)?;
        (k >= 1 && k <= self.lines[i].circuits).then_some(BranchRef::Line {
            index: i,
            circuit: Some(k),
        })
    }

    /// The operating point to use: `name` when given, else the case's only one
    /// (a case with one operating point needs no `--op`); [`CaseError::Unknown`]
    /// naming the choices when there are several and none is given.
    pub fn operating_point_or_only(
        &self,
        name: Option<&str>,
    ) -> Result<&OperatingPoint, CaseError> {
        match name {
            Some(n) => self.operating_point(n),
            None if self.operating_points.len() == 1 => Ok(&self.operating_points[0]),
            None => Err(CaseError::Ambiguous {
                kind: "operating point",
                known: names(self.operating_points.iter().map(|o| o.name.as_str())),
            }),
        }
    }

    /// The case with every machine's data on the system base ([`Machine::on_system_base`]);
    /// a clone when no machine has an `mva_base`.
    pub fn on_system_base(&self) -> Case {
        let mut c = self.clone();
        for m in &mut c.machines {
            *m = m.on_system_base(self.base_mva);
        }
        c
    }

    /// Line `name`.
    pub fn line(&self, name: &str) -> Option<&Line> {
        self.lines.iter().find(|l| l.name == name)
    }

    /// Operating point `name`, or [`CaseError::Unknown`].
    pub fn operating_point(&self, name: &str) -> Result<&OperatingPoint, CaseError> {
        self.operating_points
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| CaseError::Unknown {
                kind: "operating point",
                name: name.to_string(),
                known: names(self.operating_points.iter().map(|o| o.name.as_str())),
            })
    }

    /// Fault scenario `name`, or [`CaseError::Unknown`].
    pub fn fault(&self, name: &str) -> Result<&FaultScenario, CaseError> {
        self.faults
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| CaseError::Unknown {
                kind: "fault",
                name: name.to_string(),
                known: names(self.faults.iter().map(|f| f.name.as_str())),
            })
    }

    /// Checks that every name refers to something that exists, names are unique,
    /// parameters are finite and of the right sign, and the pieces fit together (one
    /// infinite bus, machines on terminal buses, every machine in every operating
    /// point...). Returns all problems found, each naming the field and its value.
    pub fn validate(&self) -> Result<(), CaseError> {
        let mut v = Validator::default();
        self.check(&mut v);
        if v.issues.is_empty() {
            Ok(())
        } else {
            Err(CaseError::Invalid {
                file: None,
                issues: v.issues,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_case_parses_and_validates() {
        let c = Case::from_toml_str(DEFAULT_CASE).unwrap();
        c.validate().unwrap();
        assert_eq!(c.machines.len(), 2);
        assert_eq!(c.omega_0(), 314.159);
        assert_eq!(c.line("H1-H2").unwrap().circuits, 2);
        assert_eq!(c.line("H1-H2").unwrap().x_pu, 1.1);
        let op = c.operating_point("II").unwrap();
        assert_eq!(op.setpoint("G2").unwrap().p_m_pu, 0.4);
        assert_eq!(c.controller.e_f_min, -3.0);
        assert_eq!(c.controller.e_f_max, 6.0);
        let g1 = c.controller.machine("G1").unwrap().gains.unwrap();
        assert_eq!(g1.k_p, 55.4999);
        assert_eq!(c.simulation.t_end_s, 5.0);
        assert_eq!(c.stability.max_separation_deg, 180.0);
        // Two-axis defaults: the assumption of docs/physics.md, "The study system".
        let m = &c.machines[0];
        assert_eq!(m.x_q(), m.x_d_pu);
        assert_eq!(m.x_q_prime(), m.x_d_prime_pu);
        assert_eq!(m.t_qo_prime(), 0.5);
        assert_eq!(c, Case::default_study());
    }

    #[test]
    fn unknown_key_is_a_parse_error() {
        let text = DEFAULT_CASE.replace("h_s = 4.0", "h_s = 4.0\nh_typo = 1.0");
        match Case::from_toml_str(&text) {
            Err(CaseError::Parse { message, span, .. }) => {
                assert!(message.contains("h_typo"), "{message}");
                assert!(span.is_some());
            }
            other => panic!("expected parse error, got {other:?}"),
        }
    }

    #[test]
    fn validation_names_field_and_value() {
        let mut c = Case::default_study();
        c.machines[1].h_s = -5.1;
        c.lines[0].to = "H9".into();
        c.faults[0].lambda = 1.5;
        c.operating_points[0].machines.pop();
        let err = c.validate().unwrap_err();
        let CaseError::Invalid { issues, .. } = &err else {
            panic!("{err}")
        };
        let find = |f: &str| issues.iter().find(|i| i.field == f).cloned();
        let h = find("machines[1].h_s").expect("h_s issue");
        assert_eq!(h.value, "-5.1");
        assert_eq!(find("lines[0].to").unwrap().value, "H9");
        assert_eq!(find("faults[0].lambda").unwrap().value, "1.5");
        assert!(find("operating_points[0].machines").is_some());
        let text = err.to_string();
        assert!(text.contains("machines[1].h_s = -5.1"), "{text}");
    }

    #[test]
    fn fault_grounding_infinite_bus_rejected() {
        let mut c = Case::default_study();
        c.faults[0].line = "H1-INF".into();
        c.faults[0].lambda = 1.0;
        assert!(c.validate().is_err());
    }

    #[test]
    fn load_reports_file_and_line() {
        let dir = std::env::temp_dir().join(format!("dfl-case-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, DEFAULT_CASE.replace("x_pu = 0.53", "x_pu = \"a\"")).unwrap();
        let err = Case::load(&path).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("bad.toml"), "{text}");
        assert!(text.contains("line "), "{text}");
        let good = dir.join("good.toml");
        std::fs::write(&good, DEFAULT_CASE).unwrap();
        assert_eq!(Case::load(&good).unwrap(), Case::default_study());
        std::fs::remove_dir_all(&dir).ok();
        assert!(matches!(
            Case::load(dir.join("missing.toml")),
            Err(CaseError::Io { .. })
        ));
    }

    #[test]
    fn unknown_names() {
        let c = Case::default_study();
        let e = c.operating_point("III").unwrap_err().to_string();
        assert!(e.contains("III") && e.contains("I, II"), "{e}");
        assert!(c.fault("near-h1-0.66").is_ok());
    }
}
