//! Integration tests of the simulator on the seed's study system (section 4.4-4.5):
//! the seed's stability bracket, the control laws at the unstable clearing time,
//! convergence against tight-tolerance references, energy conservation of the lossless
//! classical plant, the two-axis plant's reduction to the one-axis plant, exact stage
//! switching and output grid, the CCT bracket, determinism and the LQ design.
//!
//! Expected values come from the seed (the bracket 0.64 / 0.66 s at lambda = 0.005,
//! op II, the E_f limits, the gain table) or from exact properties of the equations; no
//! number here is copied from a simulator run.

use dfl_numerics::care::solve_care;
use dfl_numerics::radau5::{Control, Options, OutputGrid, Radau5};
use dfl_runtime::case::{Case, FaultScenario};
use dfl_runtime::cct::critical_clearing_time;
use dfl_runtime::controller::{closed_loop, compensated_model, lq_design};
use dfl_runtime::output::csv_string;
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{SimResult, SimSpec, build_plant, initial_vector, prepare, simulate};
use nalgebra::DMatrix;
use std::time::Instant;

/// The seed's fault near H1: op II, lambda = 0.005, t0 = 0.1 s, sequence II.
fn seed_fault(case: &Case, t1: f64) -> FaultScenario {
    let mut f = case.fault("near-h1-0.66").unwrap().clone();
    assert_eq!(f.lambda, 0.005, "study case: lambda of near-h1-0.66");
    assert_eq!(f.t0_s, 0.1, "study case: t0 of near-h1-0.66");
    assert_eq!(f.t2_s, None, "study case: near-h1-0.66 is sequence II");
    f.t1_s = t1;
    f
}

fn spec(case: &Case, t1: f64, law: Law, plant: ModelKind) -> SimSpec {
    SimSpec::new(case, "II", seed_fault(case, t1), law, plant)
}

fn tight(mut s: SimSpec) -> SimSpec {
    s.rtol = 1e-10;
    s.atol = 1e-12;
    s
}

fn run(case: &Case, s: &SimSpec) -> SimResult {
    let t = Instant::now();
    let r = simulate(case, s).unwrap_or_else(|e| {
        panic!(
            "simulate (law {}, plant {}, t1 {}, rtol {}): {e:#}",
            s.law.name(),
            s.plant.map_or("case models", |p| p.name()),
            s.disturbance.times().unwrap().t1_s,
            s.rtol
        )
    });
    eprintln!(
        "  [{} / {} / t1 = {} / rtol {:e}] {} steps, {:.2} s wall, max separation {:.3} deg, stable {}",
        s.law.name(),
        s.plant.map_or("case models", |p| p.name()),
        s.disturbance.times().unwrap().t1_s,
        s.rtol,
        r.stats.accepted,
        t.elapsed().as_secs_f64(),
        r.max_separation_deg,
        r.stable
    );
    r
}

fn col(r: &SimResult, name: &str) -> usize {
    r.header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", r.header))
}

/// Largest |difference| of the angle columns of two runs on the same grid.
fn max_angle_deviation(a: &SimResult, b: &SimResult) -> f64 {
    assert_eq!(a.rows.len(), b.rows.len(), "row counts differ");
    let n = a.delta0_deg.len();
    let mut worst: f64 = 0.0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(ra[0], rb[0], "output times differ");
        for i in 0..n {
            let (ca, cb) = (
                col(a, &format!("delta_{}_deg", i + 1)),
                col(b, &format!("delta_{}_deg", i + 1)),
            );
            worst = worst.max((ra[ca] - rb[cb]).abs());
        }
    }
    worst
}

// ---------------------------------------------------------------------------------
// 1. The seed's bracket without control.
// ---------------------------------------------------------------------------------

#[test]
fn seed_bracket_without_control_stable_at_064_unstable_at_066() {
    let case = Case::default_study();
    let stable = run(&case, &spec(&case, 0.64, Law::None, ModelKind::OneAxis));
    let unstable = run(&case, &spec(&case, 0.66, Law::None, ModelKind::OneAxis));
    assert!(
        stable.stable && stable.max_separation_deg <= 180.0 && stable.t_unstable.is_none(),
        "seed 4.5: stable without control at t1 = 0.64 s; max separation {} deg",
        stable.max_separation_deg
    );
    assert!(
        !unstable.stable && unstable.max_separation_deg > 180.0,
        "seed 4.5: generator 1 unstable without control at t1 = 0.66 s; max separation {} deg",
        unstable.max_separation_deg
    );
    // The first violation is after clearing and within the horizon.
    let tu = unstable
        .t_unstable
        .expect("t_unstable set for an unstable run");
    assert!(tu > 0.66 && tu <= 5.0, "t_unstable = {tu}");
    // Generator 1 is the one that loses synchronism (seed: "generator # 1 becomes unstable").
    let d1 = col(&unstable, "delta_1_deg");
    let d2 = col(&unstable, "delta_2_deg");
    let last = unstable.rows.last().unwrap();
    assert!(
        last[d1].abs() > last[d2].abs(),
        "generator 1 should run away first: final delta {:?}",
        &last[d1..=d2]
    );
    // 501 samples at 5 s / 0.01 s, full horizon (no early stop in simulate).
    assert_eq!(stable.rows.len(), 501);
    assert_eq!(unstable.rows.len(), 501);
}

// ---------------------------------------------------------------------------------
// 2. The control laws at t1 = 0.66 s.
// ---------------------------------------------------------------------------------

#[test]
fn control_laws_at_066_and_field_voltage_limits() {
    let case = Case::default_study();
    let (e_min, e_max) = (case.controller.e_f_min, case.controller.e_f_max);
    assert_eq!((e_min, e_max), (-3.0, 6.0), "seed 4.4: -3 <= E_f <= 6");
    let mut outcomes = Vec::new();
    for law in [Law::Existing, Law::Alternative, Law::Proposed] {
        let r = run(&case, &spec(&case, 0.66, law, ModelKind::OneAxis));
        for k in 1..=2 {
            let c = col(&r, &format!("e_f_{k}"));
            for row in &r.rows {
                let ef = row[c];
                assert!(
                    ef.is_finite() && ef >= e_min - 1e-9 && ef <= e_max + 1e-9,
                    "law {}: E_f{k} = {ef} at t = {} outside [{e_min}, {e_max}]",
                    law.name(),
                    row[0]
                );
            }
        }
        outcomes.push((law, r.stable, r.max_separation_deg, r.limited_samples));
        match law {
            Law::Existing | Law::Alternative => assert!(
                r.stable,
                "law {} should stabilize the t1 = 0.66 s fault on the one-axis plant (max separation {} deg)",
                law.name(),
                r.max_separation_deg
            ),
            _ => {}
        }
    }
    println!("control laws at lambda = 0.005, op II, t1 = 0.66 s, one-axis plant:");
    for (law, stable, sep, lim) in outcomes {
        println!(
            "  {:<12} {:<9} max separation {:8.3} deg, samples on an E_f limit {lim}",
            law.name(),
            if stable { "stable" } else { "UNSTABLE" },
            sep
        );
    }
}

/// Seed 4.5: the controllers bring the machines to the post-fault equilibrium (their
/// target). After a short fault (t1 = 0.11 s) the limits are left at once and the
/// existing and alternative laws, which linearize the one-axis plant, settle to it.
#[test]
fn controlled_plant_settles_to_the_post_fault_equilibrium_after_a_short_fault() {
    let case = Case::default_study();
    for law in [Law::Existing, Law::Alternative] {
        let r = run(&case, &spec(&case, 0.11, law, ModelKind::OneAxis));
        assert!(r.stable);
        let dev = r
            .final_deg
            .iter()
            .zip(&r.delta_post_deg)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "law {}: final {:?} vs post-fault equilibrium {:?} (max |difference| {dev:.2e} deg)",
            law.name(),
            r.final_deg,
            r.delta_post_deg
        );
        assert!(
            dev < 0.01,
            "law {}: {dev} deg from the target at 5 s",
            law.name()
        );
    }
}

// ---------------------------------------------------------------------------------
// 3. Default tolerances against a tight-tolerance reference.
// ---------------------------------------------------------------------------------

#[test]
fn default_tolerance_agrees_with_tight_reference() {
    let case = Case::default_study();
    // Every law on both plants, at the seed's two clearing times (stable and unstable
    // without control), including the saturating, limiter-switching runs.
    for plant in [ModelKind::OneAxis, ModelKind::TwoAxis] {
        for law in Law::ALL {
            // The synthesized two-axis law leaves its domain at this fault
            // (law_synthesis.rs: the run fails naming the machine).
            if law == Law::Exact && plant == ModelKind::TwoAxis {
                continue;
            }
            for t1 in [0.64, 0.66] {
                let s = spec(&case, t1, law, plant);
                let a = run(&case, &s);
                let b = run(&case, &tight(s));
                let dev = max_angle_deviation(&a, &b);
                println!(
                    "{} law {} t1 = {t1}: max |delta(default tol) - delta(rtol 1e-10, atol 1e-12)| = {dev:.3e} deg",
                    plant.name(),
                    law.name()
                );
                assert_eq!(a.stable, b.stable);
                if b.stable {
                    assert!(
                        dev <= 0.01,
                        "{plant:?} law {}: deviation {dev} deg > 0.01 deg",
                        law.name()
                    );
                } else {
                    // A pole-slipping run: angles grow to thousands of degrees; compare relatively.
                    let scale = b.max_separation_deg.max(180.0);
                    assert!(
                        dev <= 1e-5 * scale,
                        "{plant:?} law {} (unstable): deviation {dev} deg",
                        law.name()
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------
// 4. Energy conservation: classical plant, lossless network, D = 0.
// ---------------------------------------------------------------------------------

#[test]
fn classical_lossless_undamped_conserves_energy() {
    let mut case = Case::default_study();
    for m in &mut case.machines {
        m.d_pu = 0.0;
    }
    let s = spec(&case, 0.64, Law::None, ModelKind::Classical);
    let prep = prepare(&case, &s).unwrap();
    let mut plant = build_plant(&prep, &s).unwrap();
    // The intact reduced network (stage 0; build_plant installs it, set it explicitly).
    let (t_start, g, b) = &prep.stages[0];
    assert_eq!(*t_start, 0.0);
    plant.set_network(g, b);
    let n = plant.layout.n_machines;
    assert_eq!(n, 2);
    assert_eq!(g.nrows(), n + 1);
    // Lossless study network: the Kron-reduced conductance vanishes; B is symmetric.
    let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        gmax < 1e-12,
        "reduced G of the lossless study network: max |G_ij| = {gmax}"
    );
    for i in 0..=n {
        for j in 0..=n {
            assert!((b[(i, j)] - b[(j, i)]).abs() < 1e-12, "B not symmetric");
        }
    }
    assert_eq!(
        plant.n(),
        plant.n_diff(),
        "classical plant without law is an ODE"
    );

    let mut y = initial_vector(&prep, &plant);
    let omega_0 = plant.omega_0;
    let h: Vec<f64> = plant.machines.iter().map(|m| m.h).collect();
    let pm: Vec<f64> = plant.machines.iter().map(|m| m.p_m).collect();
    let e: Vec<f64> = plant.machines.iter().map(|m| m.e_q_prime).collect();
    let [e_inf, theta_inf] = plant.infinite_bus;
    let lay = plant.layout.clone();
    // Speed kick: a large swing that stays synchronous is not required; the energy is
    // conserved either way.
    y[lay.x(0, 1)] += 3.0;
    y[lay.x(1, 1)] -= 2.0;

    let energy = |y: &[f64]| -> (f64, f64) {
        let d = |i: usize| y[lay.x(i, 0)];
        let w = |i: usize| y[lay.x(i, 1)];
        let mut kin = 0.0;
        let mut pot = 0.0;
        for i in 0..n {
            kin += h[i] * w(i) * w(i) / omega_0;
            pot -= (pm[i] - e[i] * e[i] * g[(i, i)]) * d(i);
            for j in (i + 1)..n {
                pot -= e[i] * e[j] * b[(i, j)] * (d(i) - d(j)).cos();
            }
            pot -= e[i] * e_inf * b[(i, n)] * (d(i) - theta_inf).cos();
        }
        (kin + pot, kin)
    };
    let (w0, kin0) = energy(&y);
    assert!(kin0 > 0.01, "kinetic energy of the kick {kin0}");

    let opts = Options {
        rtol: 1e-11,
        atol: 1e-12.into(),
        h_max: 0.05,
        ..Options::default()
    };
    let mut solver = Radau5::new(plant.n(), plant.n_diff(), opts).unwrap();
    let mut grid = OutputGrid::uniform(0.0, 0.01, 5.0).unwrap();
    let mut samples = Vec::new();
    let out = solver
        .integrate(&mut plant, 0.0, &mut y, 5.0, &mut grid, |t, yy| {
            samples.push((t, yy.to_vec()));
            Control::Continue
        })
        .unwrap();
    assert_eq!(out.t, 5.0);
    assert_eq!(samples.len(), 501);
    let mut worst: f64 = 0.0;
    let mut kin_min = f64::INFINITY;
    let mut kin_max: f64 = 0.0;
    for (_, yy) in &samples {
        let (w, k) = energy(yy);
        worst = worst.max((w - w0).abs());
        kin_min = kin_min.min(k);
        kin_max = kin_max.max(k);
    }
    // The energy must actually be exchanged (otherwise the test is vacuous).
    assert!(
        kin_max - kin_min > 0.1 * kin0,
        "kinetic energy hardly varies ({kin_min}..{kin_max}): no swing"
    );
    let rel = worst / w0.abs().max(kin0);
    println!(
        "energy W(0) = {w0:.9}, kinetic {kin0:.6} (range {kin_min:.6}..{kin_max:.6}), max |W - W(0)| = {worst:.3e} (relative {rel:.3e})"
    );
    assert!(rel < 1e-6, "energy drift {worst} (relative {rel})");
}

// ---------------------------------------------------------------------------------
// 5. The two-axis plant with x_q = x'_q = x'_d reduces to the one-axis plant.
// ---------------------------------------------------------------------------------

#[test]
fn two_axis_with_round_transient_reactance_reproduces_one_axis() {
    let mut case = Case::default_study();
    for m in &mut case.machines {
        m.x_q_pu = Some(m.x_d_prime_pu);
        m.x_q_prime_pu = Some(m.x_d_prime_pu);
    }
    for (law, t1) in [(Law::None, 0.64), (Law::Alternative, 0.66)] {
        let one = run(&case, &tight(spec(&case, t1, law, ModelKind::OneAxis)));
        let two = run(&case, &tight(spec(&case, t1, law, ModelKind::TwoAxis)));
        let ed: Vec<usize> = (1..=2)
            .map(|k| col(&two, &format!("e_d_prime_{k}")))
            .collect();
        for row in &two.rows {
            for &c in &ed {
                assert!(row[c].abs() < 1e-9, "E'_d = {} at t = {}", row[c], row[0]);
            }
        }
        assert_eq!(one.delta0_deg.len(), two.delta0_deg.len());
        for (a, b) in one.delta0_deg.iter().zip(&two.delta0_deg) {
            assert!((a - b).abs() < 1e-9, "initial angles {a} vs {b}");
        }
        let dev = max_angle_deviation(&one, &two);
        println!(
            "law {} t1 = {t1}: max |delta(two-axis) - delta(one-axis)| = {dev:.3e} deg",
            law.name()
        );
        assert!(
            dev < 1e-6,
            "law {}: two-axis deviates by {dev} deg",
            law.name()
        );
        assert_eq!(one.stable, two.stable);
    }
}

// ---------------------------------------------------------------------------------
// 6. Switching instants and the output grid.
// ---------------------------------------------------------------------------------

#[test]
fn output_grid_is_exact_and_stages_switch_on_time() {
    let case = Case::default_study();
    let seq2 = run(&case, &spec(&case, 0.3, Law::None, ModelKind::OneAxis));
    assert_eq!(seq2.rows.len(), 501);
    for (k, row) in seq2.rows.iter().enumerate() {
        assert!(
            (row[0] - k as f64 * 0.01).abs() <= 1e-12,
            "row {k}: t = {} (expected {})",
            row[0],
            k as f64 * 0.01
        );
    }
    assert_eq!(seq2.rows.last().unwrap()[0], 5.0);
    assert_eq!(seq2.t_final, 5.0);

    // Before the fault the plant sits at its equilibrium: the fault-on network must not
    // act before t0, also when t0 falls between output points.
    let mut s = spec(&case, 0.3, Law::None, ModelKind::OneAxis);
    s.disturbance.line_fault_mut().unwrap().t0_s = 0.105;
    let late = run(&case, &s);
    let (d1, p1) = (col(&late, "delta_1_deg"), col(&late, "p_e_1"));
    let pm1 = case
        .operating_point("II")
        .unwrap()
        .setpoint("G1")
        .unwrap()
        .p_m_pu;
    for row in late.rows.iter().filter(|r| r[0] <= 0.1 + 1e-12) {
        assert!(
            (row[d1] - late.delta0_deg[0]).abs() < 1e-9 && (row[p1] - pm1).abs() < 1e-9,
            "t = {}: not at the pre-fault equilibrium before t0 = 0.105 (delta {}, P_e {})",
            row[0],
            row[d1],
            row[p1]
        );
    }
    let r11 = late
        .rows
        .iter()
        .find(|r| (r[0] - 0.11).abs() < 1e-12)
        .unwrap();
    assert!(
        (r11[p1] - pm1).abs() > 1e-3,
        "the fault at t0 = 0.105 s should change P_e by t = 0.11 s"
    );

    // Sequence I (reclosing at t2) against sequence II. Both integrate the same
    // equations up to t2, but sequence I's last step before t2 is shortened to land on
    // t2 (scenario h_max = 0.1 s, so that step starts after t2 - 0.1 s): rows up to that
    // step are bit-identical, rows inside it agree to the integrator tolerance, and
    // reclosing changes the trajectory after t2.
    let t1 = 0.3;
    for t2 in [1.2, 1.234] {
        let mut s1 = spec(&case, t1, Law::None, ModelKind::OneAxis);
        s1.disturbance.line_fault_mut().unwrap().t2_s = Some(t2);
        let seq1 = run(&case, &s1);
        assert_eq!(seq1.rows.len(), 501);
        let mut first_diff = None;
        let mut dev_before_t2: f64 = 0.0;
        for (ra, rb) in seq1.rows.iter().zip(&seq2.rows) {
            assert_eq!(ra[0], rb[0]);
            if ra != rb && first_diff.is_none() {
                first_diff = Some(ra[0]);
            }
            if ra[0] <= t2 - 0.1 - 1e-3 {
                assert_eq!(
                    ra, rb,
                    "t = {}: sequence I (t2 = {t2}) and II differ",
                    ra[0]
                );
            }
            if ra[0] < t2 - 1e-12 {
                for c in 1..ra.len() {
                    dev_before_t2 = dev_before_t2.max((ra[c] - rb[c]).abs());
                }
            }
        }
        println!(
            "sequence I (t2 = {t2}) vs II: first non-identical row at t = {first_diff:?}; max |difference| before t2 = {dev_before_t2:.3e}"
        );
        assert!(
            dev_before_t2 < 1e-4,
            "sequence I and II differ by {dev_before_t2} before t2"
        );
        let fd = first_diff.expect("reclosing at t2 must change the trajectory");
        assert!(fd > t2 - 0.1 - 1e-3, "first difference at {fd} s");
        let after: f64 = seq1
            .rows
            .iter()
            .zip(&seq2.rows)
            .filter(|(r, _)| r[0] > t2 + 0.1)
            .map(|(a, b)| (a[1] - b[1]).abs())
            .fold(0.0, f64::max);
        assert!(
            after > 0.1,
            "reclosing at t2 = {t2} changes delta_1 by only {after} deg"
        );
    }
}

// ---------------------------------------------------------------------------------
// 7. Critical clearing time.
// ---------------------------------------------------------------------------------

#[test]
fn cct_bracket_lies_within_the_seed_bracket() {
    let case = Case::default_study();
    let s = spec(&case, 0.2, Law::None, ModelKind::OneAxis);
    let tol = 1e-3;
    let t = Instant::now();
    let br = critical_clearing_time(&case, &s, tol, 1.0).unwrap();
    println!(
        "CCT bracket (op II, lambda 0.005, no control): [{:?}, {:?}] s, {} simulations, {:.2} s",
        br.lower_s,
        br.upper_s,
        br.simulations,
        t.elapsed().as_secs_f64()
    );
    let lo = br.lower_s.expect("a stable clearing time exists");
    let hi = br.upper_s.expect("an unstable clearing time exists");
    assert!(lo < hi);
    assert!(hi - lo <= tol + 1e-12, "bracket width {}", hi - lo);
    assert!(
        lo >= 0.64,
        "seed: stable at t1 = 0.64 s, but the CCT bracket starts at {lo}"
    );
    assert!(
        hi <= 0.66,
        "seed: unstable at t1 = 0.66 s, but the CCT bracket ends at {hi}"
    );
}

// ---------------------------------------------------------------------------------
// 8. Determinism.
// ---------------------------------------------------------------------------------

#[test]
fn identical_runs_give_identical_csv() {
    let case = Case::default_study();
    let s = spec(&case, 0.66, Law::Alternative, ModelKind::OneAxis);
    let a = run(&case, &s);
    let b = run(&case, &s);
    let ta = csv_string(&a.header, &a.rows).unwrap();
    let tb = csv_string(&b.header, &b.rows).unwrap();
    assert!(ta.lines().count() == 502, "header + 501 rows");
    assert!(ta == tb, "two identical runs produced different CSV text");
    assert_eq!(a.stats, b.stats);
}

// ---------------------------------------------------------------------------------
// 9. LQ design.
// ---------------------------------------------------------------------------------

/// Infinite-horizon cost `x0' P x0` of `v = -K x` from the Lyapunov equation
/// `Acl' P + P Acl + Q + K' R K = 0` (Kronecker form).
fn lq_cost(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: f64,
    k: &DMatrix<f64>,
    x0: &[f64],
) -> f64 {
    let n = a.nrows();
    let acl = a - b * k;
    let rhs = -(q + k.transpose() * k * r);
    let eye = DMatrix::<f64>::identity(n, n);
    let lhs = eye.kronecker(&acl.transpose()) + acl.transpose().kronecker(&eye);
    let vec_rhs = DMatrix::from_column_slice(n * n, 1, rhs.as_slice());
    let p = lhs.lu().solve(&vec_rhs).expect("Lyapunov system solvable");
    let p = DMatrix::from_column_slice(n, n, p.as_slice());
    let x = DMatrix::from_column_slice(n, 1, x0);
    (x.transpose() * p * x)[(0, 0)]
}

#[test]
fn lq_design_solves_the_care_and_is_optimal() {
    let case = Case::default_study();
    let m = &case.machines[0];
    let (q, r) = ([500.0, 10.0, 1.0], 1.0);
    let d = lq_design(&case, 0, q, r).unwrap();
    let (a, b) = compensated_model(case.omega_0(), m.h_s, m.d_pu, m.t_do_prime_s);
    let qm = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&q));
    let rm = DMatrix::from_element(1, 1, r);
    let sol = solve_care(&a, &b, &qm, &rm).unwrap();

    // CARE residual, recomputed here.
    let x = &sol.x;
    let res = a.transpose() * x + x * &a - x * &b * b.transpose() * x / r + &qm;
    let rel = res.norm() / qm.norm();
    println!(
        "LQ machine 1: K = {:?}, CARE relative residual {rel:.3e}",
        d.k
    );
    assert!(rel < 1e-9, "CARE residual {rel}");
    assert!(
        (x - x.transpose()).norm() <= 1e-9 * x.norm(),
        "X not symmetric"
    );
    assert!(x.clone().cholesky().is_some(), "X not positive definite");
    // K = R^-1 B' X is what lq_design returns.
    let k_care = b.transpose() * x / r;
    for c in 0..3 {
        assert!((k_care[(0, c)] - d.k[c]).abs() <= 1e-9 * (1.0 + d.k[c].abs()));
    }
    // A's first column vanishes (delta enters no derivative), so the (1,1) entry of the
    // CARE reads K_1^2 R = Q_11: |k_delta| = sqrt(500) exactly; the seed's table gives
    // k_delta = -22.3607 for generator 1.
    assert!(a.column(0).iter().all(|v| *v == 0.0));
    assert!(
        (d.k[0] + 500f64.sqrt()).abs() < 1e-6,
        "k_delta = {}, expected -sqrt(500) = {}",
        d.k[0],
        -500f64.sqrt()
    );
    // Closed loop in the open left half plane, and the reported eigenvalues are those of
    // A - B K.
    let kk = DMatrix::from_row_slice(1, 3, &d.k);
    let ev = (&a - &b * &kk).complex_eigenvalues();
    assert!(
        ev.iter().all(|l| l.re < 0.0),
        "closed loop eigenvalues {ev:?}"
    );
    assert_eq!(d.eigenvalues.len(), 3);
    for l in ev.iter() {
        assert!(
            d.eigenvalues
                .iter()
                .any(|m| (m - l).norm() < 1e-6 * (1.0 + l.norm())),
            "eigenvalue {l} missing from the design's {:?}",
            d.eigenvalues
        );
    }
    let cl = closed_loop(&case, 0, d.k);
    assert_eq!(cl.len(), 3);
    // Optimality: the LQ cost x0' X x0 is the Lyapunov cost of K, and perturbed
    // stabilizing gains cost more.
    for x0 in [[1.0, 0.0, 0.0], [0.1, 1.0, -0.5], [0.0, 0.0, 1.0]] {
        let j_opt = lq_cost(&a, &b, &qm, r, &kk, &x0);
        let xv = DMatrix::from_column_slice(3, 1, &x0);
        let j_care = (xv.transpose() * x * &xv)[(0, 0)];
        assert!(
            (j_opt - j_care).abs() <= 1e-6 * j_care.abs(),
            "cost {j_opt} vs x0'Xx0 {j_care}"
        );
        for c in 0..3 {
            for s in [-1.0, 1.0] {
                let mut kp = kk.clone();
                kp[(0, c)] *= 1.0 + 0.05 * s;
                let stable = (&a - &b * &kp)
                    .complex_eigenvalues()
                    .iter()
                    .all(|l| l.re < 0.0);
                if stable {
                    let j = lq_cost(&a, &b, &qm, r, &kp, &x0);
                    assert!(
                        j >= j_opt * (1.0 - 1e-9),
                        "perturbed gain costs less: {j} < {j_opt}"
                    );
                }
            }
        }
    }
}
