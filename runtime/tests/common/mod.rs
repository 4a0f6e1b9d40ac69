//! Helpers shared by the integration tests: running the `dfl` binary, reading its CSV,
//! and checking a plant's Jacobian.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Run `dfl` with `args`; fails the test if it panicked.
pub fn dfl(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_dfl"))
        .args(args)
        .output()
        .expect("run the dfl binary");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "dfl {args:?} panicked:\n{stderr}"
    );
    out
}

/// Standard output as UTF-8.
pub fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

/// Standard error, lossily decoded.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Header and rows of a CSV file of numbers (the `dfl simulate --out` and reference files).
pub fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Index of column `name` in `header`.
pub fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// `dF/dy` of `plant` at `y` against central differences of its residual (step
/// `1e-6 (1 + |y_c|)`, tolerance `1e-6 (1 + max(|FD|, |analytic|))`); `what` names the
/// case in a failure.
pub fn check_jacobian(plant: &mut dfl_runtime::plant::Plant, y: &[f64], what: &str) {
    let n = plant.n();
    let mut f = vec![0.0; n];
    let mut jac = nalgebra::DMatrix::from_element(n, n, f64::NAN);
    plant.eval(y, &mut f, Some(&mut jac));
    for c in 0..n {
        let h = 1e-6 * (1.0 + y[c].abs());
        let (mut yp, mut ym) = (y.to_vec(), y.to_vec());
        yp[c] += h;
        ym[c] -= h;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        plant.eval(&yp, &mut fp, None);
        plant.eval(&ym, &mut fm, None);
        for r in 0..n {
            let fd = (fp[r] - fm[r]) / (2.0 * h);
            let an = jac[(r, c)];
            let tol = 1e-6 * (1.0 + fd.abs().max(an.abs()));
            assert!(
                (fd - an).abs() <= tol,
                "{what}: dF[{}]/dy[{}] analytic {an} vs FD {fd}",
                plant.layout.name(r),
                plant.layout.name(c)
            );
        }
    }
}

/// The unreduced plant's sparse Jacobian at `y` against central differences of its
/// residual, in each of its `stages`: the largest difference relative to `1 + |entry|`
/// below 1e-6, the entry named when it is not; `what` names the case in a failure.
pub fn check_sparse_jacobian(
    plant: &mut dfl_runtime::network_dae::UnreducedPlant,
    stages: usize,
    y: &[f64],
    what: &str,
) {
    use dfl_numerics::radau5::DaeSystem;
    let n = plant.n();
    let pattern = plant.jacobian_pattern().unwrap().clone();
    for stage in 0..stages {
        plant.set_stage(stage);
        let mut vals = vec![0.0; pattern.nnz()];
        plant.sparse_jacobian(0.0, y, &mut vals).unwrap();
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        let mut worst = (0.0f64, 0, 0);
        for c in 0..n {
            let h = 1e-6 * (1.0 + y[c].abs());
            let mut yp = y.to_vec();
            yp[c] += h;
            let mut ym = y.to_vec();
            ym[c] -= h;
            plant.residual(0.0, &yp, &mut fp).unwrap();
            plant.residual(0.0, &ym, &mut fm).unwrap();
            for r in 0..n {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                let an = pattern.position(r, c).map_or(0.0, |k| vals[k]);
                let e = (fd - an).abs() / (1.0 + an.abs());
                if e > worst.0 {
                    worst = (e, r, c);
                }
            }
        }
        let (e, r, col) = worst;
        assert!(
            e < 1e-6,
            "{what}, stage {stage}: worst difference {e} at d {} / d {}",
            plant.name(r),
            plant.name(col)
        );
    }
}
