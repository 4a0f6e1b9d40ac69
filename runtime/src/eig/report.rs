//! The small-signal table of `dfl reproduce`: the least-damped mode per operating point
//! and law at the post-fault equilibrium.

use super::{EigStage, analyze};
use crate::case::{Case, FaultScenario, ModelKind};
use crate::error::Result;
use crate::models::Law;
use crate::scenario::SimSpec;
use std::fmt::Write;

/// Markdown section: per operating point and law, the least-damped eigenvalue of the
/// closed loop linearized at the post-fault equilibrium of `fault` with every machine on
/// model `plant`.
pub fn least_damped_section(
    case: &Case,
    ops: &[&str],
    fault: &FaultScenario,
    plant: ModelKind,
) -> Result<String> {
    // `writeln!` into a `String` cannot fail.
    let mut s = Text::default();
    writeln!(
        s,
        "## Small-signal: least-damped mode at the post-fault equilibrium, {} plant\n",
        plant.name()
    );
    writeln!(
        s,
        "`dfl eig --stage post` on the {} plant, line {} circuit {} open: the closed loop linearized at the \
         post-fault equilibrium (the algebraic unknowns eliminated exactly), the mode with the smallest \
         damping ratio per law. A machine whose `E_f` sits on a limit there has its law out of the loop.\n",
        plant.name(),
        fault.line,
        fault.circuit
    );
    writeln!(
        s,
        "| op | law | eigenvalue (1/s) | frequency (Hz) | damping ratio | dominant states | E_f on a limit |"
    );
    writeln!(s, "|---|---|---|---|---|---|---|");
    for op in ops {
        for law in Law::SEED {
            if law != Law::None && !plant.has_field() {
                continue;
            }
            let spec = SimSpec::new(case, op, fault.clone(), law, Some(plant));
            let an = analyze(case, &spec, EigStage::Post)?;
            let limits = if an.on_limit.is_empty() {
                "-".to_string()
            } else {
                an.on_limit
                    .iter()
                    .map(|l| {
                        let at = match l.limit {
                            super::Limit::Max => "max",
                            super::Limit::Min => "min",
                        };
                        format!("{} at {at}", l.machine)
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            if let Some(m) = an.least_damped() {
                writeln!(
                    s,
                    "| {op} | {} | {} | {:.4} | {:.4} | {} | {limits} |",
                    law.name(),
                    if m.eigenvalue.im != 0.0 {
                        format!("{:.4} ± {:.4}i", m.eigenvalue.re, m.eigenvalue.im.abs())
                    } else {
                        format!("{:.4}", m.eigenvalue.re)
                    },
                    m.freq_hz,
                    m.damping_ratio,
                    m.dominant.join(", ")
                );
            }
        }
    }
    writeln!(s);
    Ok(s.0)
}

/// Markdown text; `writeln!` into it cannot fail (it is a `String`).
#[derive(Default)]
struct Text(String);

impl Text {
    fn write_fmt(&mut self, args: std::fmt::Arguments) {
        let _ = self.0.write_fmt(args);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_has_a_row_per_operating_point_and_law() {
        let case = Case::default_study();
        let fault = case.faults[0].clone();
        let s = least_damped_section(&case, &["I", "II"], &fault, ModelKind::OneAxis).unwrap();
        let rows: Vec<&str> = s
            .lines()
            .filter(|l| l.starts_with("| I |") || l.starts_with("| II |"))
            .collect();
        assert_eq!(rows.len(), 2 * Law::SEED.len(), "{s}");
        for r in rows {
            let cells: Vec<&str> = r.split('|').map(str::trim).collect();
            let zeta: f64 = cells[5].parse().unwrap();
            assert!((-1.0..=1.0).contains(&zeta), "{r}");
        }
    }
}
