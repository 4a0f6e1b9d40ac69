//! Each control block against its closed form (the fixtures `block_*` of modelgen's
//! `controls/fixtures.py`: one block each, driven by the test input `u`), simulated through
//! the component bank's exact limit events and consistent restarts: step and ramp
//! responses, the instant a limit is reached and the instant it is released.

use dfl_model_api::ComponentModel;
use dfl_runtime::control::driven::{Driven, Input, Trace, run};
use dfl_runtime::control::{Bank, Instance, SignalSrc};

fn fixture(name: &str) -> &'static ComponentModel {
    dfl_generated::BLOCK_FIXTURES
        .iter()
        .find(|m| m.name == name)
        .copied()
        .unwrap_or_else(|| panic!("no fixture {name}"))
}

/// Parameters by name, in the model's order.
fn params(m: &ComponentModel, named: &[(&str, f64)]) -> Vec<f64> {
    m.params
        .iter()
        .map(|p| {
            named
                .iter()
                .find(|(n, _)| *n == p.name)
                .unwrap_or_else(|| panic!("{}: give {}", m.name, p.name))
                .1
        })
        .collect()
}

struct Run {
    trace: Trace,
    /// Index in `y` of the output and of each variable by name.
    out: usize,
    sys_vars: Vec<(&'static str, usize)>,
}

impl Run {
    fn var(&self, name: &str) -> usize {
        self.sys_vars.iter().find(|(n, _)| *n == name).unwrap().1
    }
}

/// Simulate fixture `name` from rest at `u = 0` (its initial guess: every block of the
/// fixtures rests at zero there) with input `u(t)` for `t >= 0`.
fn simulate(name: &str, p: &[(&str, f64)], u: Input, t_end: f64, breaks: &[f64]) -> Run {
    let m = fixture(name);
    let p = params(m, p);
    let inst = Instance::new(m, p.clone(), vec![SignalSrc::External(0)]);
    let mut sys = Driven::new(
        Bank {
            instances: vec![inst],
        },
        vec![u],
    );
    let inst = &sys.bank.instances[0];
    let mut v0 = vec![0.0; m.n_x() + m.n_z()];
    (m.init_guess)(&[0.0], &p, &[0.0], &mut v0);
    let mut y0 = vec![0.0; inst.vars.len()];
    for (k, v) in v0.iter().enumerate() {
        y0[inst.vars[k]] = *v;
    }
    let mut sys_vars = Vec::new();
    for (i, s) in m.states.iter().enumerate() {
        sys_vars.push((*s, inst.vars[i]));
    }
    for (j, z) in m.algebraics.iter().enumerate() {
        sys_vars.push((*z, inst.vars[m.n_x() + j]));
    }
    let out = inst.output_index();
    let n_out = (t_end / 0.01).round() as usize;
    let times: Vec<f64> = (1..=n_out).map(|k| k as f64 * 0.01).collect();
    let trace = run(&mut sys, y0, &times, breaks, 1e-9).expect("integration");
    Run {
        trace,
        out,
        sys_vars,
    }
}

fn check(run: &Run, k: usize, exact: impl Fn(f64) -> f64, tol: f64, what: &str) {
    let mut worst: (f64, f64) = (0.0, 0.0);
    for (t, y) in run.trace.t.iter().zip(&run.trace.y) {
        let e = (y[k] - exact(*t)).abs();
        if e > worst.1 {
            worst = (*t, e);
        }
    }
    assert!(
        worst.1 <= tol,
        "{what}: largest error {:.3e} at t = {} (tolerance {tol:e})",
        worst.1,
        worst.0
    );
    assert!(run.trace.t.len() > 10, "{what}: too few output points");
}

fn step() -> Input {
    Box::new(|_t| 1.0)
}

#[test]
fn lag_step_and_ramp() {
    let (k, t) = (2.0, 0.5);
    let r = simulate("block_lag", &[("k", k), ("t", t)], step(), 3.0, &[]);
    check(&r, r.out, |s| k * (1.0 - (-s / t).exp()), 1e-7, "lag step");
    let r = simulate(
        "block_lag",
        &[("k", k), ("t", t)],
        Box::new(|s| s),
        3.0,
        &[],
    );
    check(
        &r,
        r.out,
        |s| k * (s - t * (1.0 - (-s / t).exp())),
        1e-7,
        "lag ramp",
    );
}

#[test]
fn lag_with_zero_time_constant_is_a_gain() {
    let r = simulate(
        "block_lag",
        &[("k", 3.0), ("t", 0.0)],
        Box::new(|s| (2.0 * s).sin()),
        2.0,
        &[],
    );
    // An algebraic unknown: exact at the steps (Newton to 1e-9 relative), between them
    // the collocation polynomial's dense output.
    check(&r, r.out, |s| 3.0 * (2.0 * s).sin(), 1e-6, "lag T = 0");
}

#[test]
fn lead_lag_step_and_bypass() {
    let (k, t1, t2) = (1.5, 1.0, 0.2);
    let r = simulate(
        "block_lead_lag",
        &[("k", k), ("t_1", t1), ("t_2", t2)],
        step(),
        2.0,
        &[],
    );
    check(
        &r,
        r.out,
        |s| k * (1.0 + (t1 / t2 - 1.0) * (-s / t2).exp()),
        1e-7,
        "lead-lag step",
    );
    let r = simulate(
        "block_lead_lag",
        &[("k", k), ("t_1", 0.0), ("t_2", 0.0)],
        Box::new(|s| s * s),
        1.0,
        &[],
    );
    check(
        &r,
        r.out,
        |s| k * s * s,
        1e-12,
        "lead-lag bypassed (T1 = T2 = 0)",
    );
}

#[test]
fn washout_step() {
    let (k, t) = (4.0, 0.8);
    let r = simulate("block_washout", &[("k", k), ("t", t)], step(), 3.0, &[]);
    check(&r, r.out, |s| k * (-s / t).exp(), 1e-7, "washout step");
}

#[test]
fn pi_step() {
    let r = simulate("block_pi", &[("k_p", 2.0), ("k_i", 3.0)], step(), 1.0, &[]);
    check(&r, r.out, |s| 2.0 + 3.0 * s, 1e-9, "PI step");
}

/// Integrator with non-windup limits: `y = t` reaches `hi = 0.5` at `t = 0.5`, is held
/// while the input is positive, and is released the instant the input `u = 2 - t`
/// (from `t = 1`) turns negative at `t = 2`.
#[test]
fn integrator_reaches_and_leaves_its_limit() {
    let u: Input = Box::new(|s| if s < 1.0 { 1.0 } else { 2.0 - s });
    let r = simulate(
        "block_integrator",
        &[("k", 1.0), ("lo", -10.0), ("hi", 0.5)],
        u,
        4.0,
        &[1.0],
    );
    let exact = |s: f64| {
        if s <= 0.5 {
            s
        } else if s <= 2.0 {
            0.5
        } else {
            // y(2) = 0.5, y' = 2 - t.
            0.5 + 2.0 * (s - 2.0) - (s * s - 4.0) / 2.0
        }
    };
    check(&r, r.out, exact, 1e-7, "limited integrator");
    let ev: Vec<f64> = r.trace.events.iter().map(|e| e.0).collect();
    assert_eq!(ev.len(), 2, "events {:?}", r.trace.events);
    assert!((ev[0] - 0.5).abs() < 1e-8, "limit reached at {}", ev[0]);
    assert!((ev[1] - 2.0).abs() < 1e-8, "limit released at {}", ev[1]);
}

/// The same lag, limited two ways. Input: a step `K u = 2` to `t = 2`, then the ramp
/// `K u = 4 - t`. Non-windup (limit on the lag's state): `y` reaches `hi = 1` at
/// `t = ln 2`, is held, and leaves it the instant `K u` falls below 1 (`t = 3`), then
/// `y = 5 - t - e^{-(t - 3)}`. Windup (limit on the lag's output): the state goes on
/// rising past the limit and the output leaves the limit only when the state comes back
/// below 1, later.
#[test]
fn non_windup_and_windup_limits_reach_and_release_at_their_closed_form_instants() {
    let input = || -> Input { Box::new(|s: f64| if s < 2.0 { 1.0 } else { 2.0 - 0.5 * s }) };
    let p = [("k", 2.0), ("t", 1.0), ("lo", -5.0), ("hi", 1.0)];
    let ln2 = std::f64::consts::LN_2;

    let r = simulate("block_lag_non_windup", &p, input(), 6.0, &[2.0]);
    let exact = |s: f64| {
        if s <= ln2 {
            2.0 * (1.0 - (-s).exp())
        } else if s <= 3.0 {
            1.0
        } else {
            5.0 - s - (-(s - 3.0)).exp()
        }
    };
    check(&r, r.out, exact, 1e-7, "non-windup lag");
    let ev: Vec<f64> = r.trace.events.iter().map(|e| e.0).collect();
    assert_eq!(ev.len(), 2, "events {:?}", r.trace.events);
    assert!(
        (ev[0] - ln2).abs() < 1e-8,
        "non-windup limit reached at {}",
        ev[0]
    );
    assert!(
        (ev[1] - 3.0).abs() < 1e-8,
        "non-windup limit released at {}",
        ev[1]
    );

    let r = simulate("block_lag_windup", &p, input(), 6.0, &[2.0]);
    // The lag's state: y(2) = 2 (1 - e^{-2}); for t >= 2, y = 5 - t + C e^{-(t - 2)}.
    let c = 2.0 * (1.0 - (-2.0_f64).exp()) - 3.0;
    let state = move |s: f64| {
        if s <= 2.0 {
            2.0 * (1.0 - (-s).exp())
        } else {
            5.0 - s + c * (-(s - 2.0)).exp()
        }
    };
    // Release: the state back at 1 (bisection on the closed form, t in (3, 5)).
    let (mut a, mut b) = (3.0, 5.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if state(m) > 1.0 { a = m } else { b = m }
    }
    let t_rel = 0.5 * (a + b);
    assert!(
        t_rel > 3.0 + 0.1,
        "the windup release comes later than the non-windup one"
    );
    check(&r, r.var("y"), state, 1e-7, "windup lag state");
    check(&r, r.out, |s| state(s).min(1.0), 1e-7, "windup lag output");
    let ev: Vec<f64> = r.trace.events.iter().map(|e| e.0).collect();
    assert_eq!(ev.len(), 2, "events {:?}", r.trace.events);
    assert!(
        (ev[0] - ln2).abs() < 1e-8,
        "windup limit reached at {}",
        ev[0]
    );
    assert!(
        (ev[1] - t_rel).abs() < 1e-8,
        "windup limit released at {} (closed form {t_rel})",
        ev[1]
    );
}

/// Rate limit: `T y' = K u - y` with `|y'| <= 0.5`, step `K u = 1`: `y = t / 2` until the
/// unlimited rate `1 - y` falls to 0.5 at `t = 1`, then `y = 1 - e^{-(t - 1)} / 2`.
#[test]
fn rate_limit_holds_then_releases() {
    let r = simulate(
        "block_lag_rate",
        &[("k", 1.0), ("t", 1.0), ("r_lo", -0.5), ("r_hi", 0.5)],
        step(),
        4.0,
        &[],
    );
    let exact = |s: f64| {
        if s <= 1.0 {
            0.5 * s
        } else {
            1.0 - 0.5 * (-(s - 1.0)).exp()
        }
    };
    check(&r, r.out, exact, 1e-7, "rate-limited lag");
    let ev: Vec<f64> = r.trace.events.iter().map(|e| e.0).collect();
    assert_eq!(ev.len(), 1, "events {:?}", r.trace.events);
    assert!(
        (ev[0] - 1.0).abs() < 1e-8,
        "rate limit released at {}",
        ev[0]
    );
}
