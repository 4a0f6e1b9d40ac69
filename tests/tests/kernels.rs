//! Every generated kernel against CasADi's check vectors in `generated/ir/*.json`, and every
//! Jacobian kernel against central finite differences of its base kernel.

use dfl_generated::registry::{KERNELS, Kernel, kernel};
use dfl_tests::{eval, groups};

/// Relative 1e-12 with an absolute floor of 1e-12 near zero.
fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs().max(1.0)
}

#[test]
fn registry_matches_ir() {
    let mut ir_names = Vec::new();
    let mut problems = Vec::new();
    for g in groups() {
        for f in &g.functions {
            ir_names.push((g.group.clone(), f.name.clone()));
            let Some(k) = kernel(&g.group, &f.name) else {
                problems.push(format!("IR function {}::{} has no kernel", g.group, f.name));
                continue;
            };
            let shapes = |ports: &[dfl_tests::Port]| -> Vec<(String, usize, usize)> {
                ports
                    .iter()
                    .map(|p| (p.name.clone(), p.rows, p.cols))
                    .collect()
            };
            let kshapes = |ports: &[dfl_generated::registry::Port]| -> Vec<(String, usize, usize)> {
                ports
                    .iter()
                    .map(|p| (p.name.to_string(), p.rows, p.cols))
                    .collect()
            };
            if shapes(&f.inputs) != kshapes(k.inputs) || shapes(&f.outputs) != kshapes(k.outputs) {
                problems.push(format!(
                    "{}::{}: kernel ports differ from the IR",
                    g.group, f.name
                ));
            }
            if f.jacobian_of.as_deref() != k.jacobian_of {
                problems.push(format!(
                    "{}::{}: jacobian_of differs from the IR",
                    g.group, f.name
                ));
            }
        }
    }
    for k in KERNELS {
        if !ir_names.iter().any(|(g, n)| g == k.group && n == k.name) {
            problems.push(format!("kernel {}::{} is not in the IR", k.group, k.name));
        }
    }
    assert!(
        !ir_names.is_empty(),
        "no IR functions found in generated/ir"
    );
    assert!(
        problems.is_empty(),
        "registry and generated/ir disagree (run cargo xtask gen):\n{}",
        problems.join("\n")
    );
}

#[test]
fn kernels_reproduce_casadi_check_vectors() {
    let mut failures = Vec::new();
    let mut n_checks = 0;
    for g in groups() {
        for f in &g.functions {
            let Some(k) = kernel(&g.group, &f.name) else {
                continue;
            };
            assert!(
                f.checks.len() >= 8,
                "{}::{} has only {} check points (docs/ir.md: at least 8)",
                g.group,
                f.name,
                f.checks.len()
            );
            for (ci, c) in f.checks.iter().enumerate() {
                n_checks += 1;
                let got = eval(k, &c.inputs);
                for ((port, got), want) in f.outputs.iter().zip(&got).zip(&c.outputs) {
                    for (i, (a, b)) in got.iter().zip(want).enumerate() {
                        if !close(*a, *b, 1e-12) {
                            failures.push(format!(
                                "{}::{} check {ci}: {}[{i}] = {a:e}, CasADi {b:e} (diff {:e})",
                                g.group,
                                f.name,
                                port.name,
                                (a - b).abs()
                            ));
                        }
                    }
                }
            }
        }
    }
    assert!(n_checks > 0);
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

fn find(k: &Kernel, name: &str, inputs: bool) -> usize {
    let ports = if inputs { k.inputs } else { k.outputs };
    ports
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("{}::{}: no port {name}", k.group, k.name))
}

#[test]
fn jacobians_match_central_differences() {
    let mut failures = Vec::new();
    let mut n_entries = 0usize;
    for g in groups() {
        for f in g.functions.iter().filter(|f| f.jacobian_of.is_some()) {
            let jac = kernel(&g.group, &f.name).expect("Jacobian kernel");
            let base = kernel(&g.group, f.jacobian_of.as_deref().unwrap()).expect("base kernel");
            for (ci, c) in f.checks.iter().enumerate() {
                let j = eval(jac, &c.inputs);
                for (oi, port) in jac.outputs.iter().enumerate() {
                    let (of, wrt) = port.jacobian.expect("Jacobian output has (of, wrt)");
                    let (bo, wi) = (find(base, of, false), find(base, wrt, true));
                    let rows = port.rows;
                    for col in 0..port.cols {
                        let x0 = c.inputs[wi][col];
                        let h = 1e-6 * x0.abs().max(1.0);
                        let mut plus = c.inputs.clone();
                        plus[wi][col] = x0 + h;
                        let mut minus = c.inputs.clone();
                        minus[wi][col] = x0 - h;
                        let (fp, fm) = (eval(base, &plus), eval(base, &minus));
                        for row in 0..rows {
                            n_entries += 1;
                            let fd = (fp[bo][row] - fm[bo][row]) / ((x0 + h) - (x0 - h));
                            let an = j[oi][col * rows + row];
                            // Rounding error of the difference scales with |f| / h.
                            let scale = an.abs().max(1.0).max(fp[bo][row].abs() * 1e-3);
                            if (fd - an).abs() > 1e-6 * scale {
                                failures.push(format!(
                                    "{}::{} check {ci}: d {of}[{row}] / d {wrt}[{col}] = {an:e}, central difference {fd:e}",
                                    g.group, f.name
                                ));
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(n_entries > 0, "no Jacobian kernels found");
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
