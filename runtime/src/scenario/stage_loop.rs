//! The stage-by-stage integration of one run: each network stage from a consistent
//! restart, limiter events located and restarted from, the stability criterion on
//! every output point.

use super::failure::{integrator_error, law_domain_note};
use super::limiter_restart::LimiterRestart;
use super::prepare::{
    Prepared, build_plant, build_unreduced_plant, initial_unreduced_vector, initial_vector, prepare,
};
use super::record::{AngleReference, Table};
use super::restart::restart;
use super::spec::{LawHold, SimResult, SimSpec, schedule};
use crate::case::Case;
use crate::error::{Error, Result};
use crate::integrator::Integrator;
use crate::models::Law;
use crate::plant::{Plant, StudyPlant};
use crate::profile::{
    self, Profiled, RunClock, Timed, integrate_section, output_section, restart_section,
};
use dfl_numerics::radau5::{Control, Options, OutputGrid};

/// Largest integrator step (s).
pub const H_MAX: f64 = 0.1;

/// Points per step at which the limiter event functions are tested. A brief excursion of
/// a law's `E_f` off a limit (a few ms while a fault drives `I_q` through zero) starts and
/// ends inside one step; tested only at step ends it was missed at some tolerances and
/// found at others, and the runs parted by up to 0.9 deg. Testing 8 points per step on the
/// dense output catches it (`runtime/tests/study.rs` compares with tight references). The
/// cubic that interpolates the law's value at the step's four collocation nodes does not:
/// it missed a 7 ms excursion at t = 3.49 s of the proposed-law study (0.27 deg from the
/// tight reference), so the on-limit events are still sampled.
pub const EVENT_SUBSTEPS: usize = 8;

/// Newton contraction rate up to which the integrator keeps its Jacobian.
pub const JACOBIAN_REUSE_THETA: f64 = 0.05;

/// The step-size ratios over which the sparse (unreduced-form) runs keep their LU
/// factorizations across a step-size change (`Options::lu_stale_band`): there one
/// factorization costs as much as tens of Newton iterations, and on ACTIVSg2000's 5 s
/// bus fault the band takes the factorizations from 50 to 34 (docs/numerics.md). The
/// dense runs keep RADAU5's behaviour (factorize at every change).
pub const SPARSE_LU_STALE_BAND: (f64, f64) = (0.8, 1.25);

/// Bound on limiter switches in one run (chattering guard).
pub const MAX_LIMITER_SWITCHES: usize = 10_000;

/// Largest rotor-angle separation (deg) among the machines of `y` (rotor angles at
/// indices `deltas`), with the infinite bus angle when `include_inf`.
fn separation_of(y: &[f64], deltas: &[usize], theta_inf: f64, include_inf: bool) -> f64 {
    let (mut lo, mut hi) = if include_inf {
        (theta_inf, theta_inf)
    } else {
        (f64::INFINITY, f64::NEG_INFINITY)
    };
    for &k in deltas {
        let d = y[k];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (hi - lo).to_degrees()
}

/// Run one simulation.
pub fn simulate(case: &Case, spec: &SimSpec) -> Result<SimResult> {
    let prep = prepare(case, spec)?;
    simulate_prepared(&prep, spec)
}

/// Run one simulation on a prepared case (in the network form it was prepared for).
pub fn simulate_prepared(prep: &Prepared, spec: &SimSpec) -> Result<SimResult> {
    // A profiled run wraps the plant in timers (a separate instantiation of the loop:
    // the default one reads no clock).
    if prep.unreduced.is_some() {
        let plant = build_unreduced_plant(prep, spec)?;
        let y = initial_unreduced_vector(prep, &plant);
        if spec.profile {
            run(prep, spec, Profiled::new(plant), y)
        } else {
            run(prep, spec, plant, y)
        }
    } else {
        let plant = build_plant(prep, spec)?;
        let y = initial_vector(prep, &plant);
        if spec.profile {
            run(prep, spec, Profiled::new(plant), y)
        } else {
            run(prep, spec, plant, y)
        }
    }
}

/// Run one simulation of a plant built for `prep` (e.g. by
/// [`build_plant_with_components`], possibly changed since, such as a setpoint step)
/// from `y`; also returns the unknowns at the end of the run.
pub fn simulate_plant(
    prep: &Prepared,
    spec: &SimSpec,
    plant: Plant,
    y: Vec<f64>,
) -> Result<(SimResult, Vec<f64>)> {
    if prep.unreduced.is_some() {
        return Err(Error::BadInput(
            "the case was prepared for the unreduced network form: a dense plant cannot run it"
                .into(),
        ));
    }
    if !plant.component_rest(&mut vec![0.0; plant.n()]) {
        return Err(Error::BadInput(
            "the plant's control components were not put at rest (Plant::init_components)".into(),
        ));
    }
    if spec.profile {
        run_final(prep, spec, Profiled::new(plant), y)
    } else {
        run_final(prep, spec, plant, y)
    }
}

/// The simulation loop of [`simulate_prepared`] on `plant` from `y`.
fn run<P: StudyPlant + Timed>(
    prep: &Prepared,
    spec: &SimSpec,
    plant: P,
    y: Vec<f64>,
) -> Result<SimResult> {
    run_final(prep, spec, plant, y).map(|(r, _)| r)
}

/// [`run`], also returning the unknowns at the end of the run.
fn run_final<P: StudyPlant + Timed>(
    prep: &Prepared,
    spec: &SimSpec,
    mut plant: P,
    mut y: Vec<f64>,
) -> Result<(SimResult, Vec<f64>)> {
    let mut clock = plant.plant_times().is_some().then(RunClock::start);
    let n = plant.layout().n_machines;
    let mut solver = solver_for(spec, &plant)?;
    solver.set_timing(clock.is_some());
    let mut grid = OutputGrid::uniform(0.0, spec.out_step, spec.t_end).map_err(|source| {
        Error::Integrator {
            context: "output grid".into(),
            source,
            unknown: None,
        }
    })?;
    let stab = &prep.case.stability;
    let limit = stab.max_separation_deg;
    let theta_inf = prep.theta_inf;
    let post_targets: Vec<f64> = prep.post.machines.iter().map(|m| m.delta).collect();
    let pre_targets: Vec<f64> = prep.pre.machines.iter().map(|m| m.delta).collect();

    let mut max_sep: f64 = 0.0;
    let mut t_unstable = None;
    let mut stopped = false;
    // Output points of the current stage: times and the unknown vectors, flat
    // (stride `plant.n()`), reused across stages so that the step loop does not allocate.
    let n_unknowns = plant.n();
    let mut raw_t: Vec<f64> = Vec::with_capacity(grid.points().len());
    let mut raw_y: Vec<f64> = Vec::with_capacity(grid.points().len() * n_unknowns);
    // Under a law, the last output point (time, unknowns), where a failed run examines
    // the law's domain (law_domain_note); allocated here, not in the step loop.
    let watch_law = plant.law() != Law::None;
    let mut last_point: (f64, Vec<f64>) = (
        0.0,
        Vec::with_capacity(if watch_law { n_unknowns } else { 0 }),
    );
    let mut limiter_switches = 0usize;
    let mut law_holds: Vec<LawHold> = Vec::new();
    let mut limiter_restart = LimiterRestart::new(&plant);
    // The last output point: time and rotor angles (deg), overwritten in place.
    let mut last_t: Option<f64> = None;
    let mut last_deg: Vec<f64> = Vec::with_capacity(n);
    let deltas: Vec<usize> = (0..n).map(|i| plant.layout().delta(i)).collect();
    // Without an infinite bus the criterion is the largest separation between two
    // machines (a case's include_infinite_bus has nothing to include then).
    let include_inf = stab.include_infinite_bus && prep.case.infinite_bus.is_some();
    // Reported angles: relative to the infinite bus, a reference machine, or the
    // centre of inertia (weights H_i on the system base).
    let reference = AngleReference::new(&prep.case, spec.angle_ref, theta_inf)?;
    let mut table = Table::new(&plant, spec.component_columns, grid.points().len());

    let bounds = stage_bounds(prep, spec)?;

    for (t_start, t_stop, k) in bounds {
        let stage_clock = clock.as_ref().map(|_| std::time::Instant::now());
        plant.set_stage(&prep.stages, k);
        // The controller aims at the equilibrium of the network that follows the fault.
        plant.set_targets(if k == 0 { &pre_targets } else { &post_targets });
        // A law outside its domain in this network holds its machine's field.
        if watch_law && plant.hold_outside_domain(&y) {
            for i in 0..n {
                if plant.is_held(i) {
                    law_holds.push(LawHold {
                        machine: i,
                        from_s: t_start,
                        to_s: t_stop,
                    });
                }
            }
        }
        raw_t.clear();
        raw_y.clear();
        let mut t = t_start;
        restart_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
            restart(plant, solver, t, &mut y, true)?;
            // The consistent solve evaluated the Jacobian on this stage's network: keep it.
            solver.reuse_restart_jacobian();
            limiter_restart.segment_start(solver);
            Ok::<(), Error>(())
        })?;
        loop {
            let mut unstable_now = false;
            // Per output point: the separation, the instability time and the last point
            // here; the unknown vectors are kept only to build the recorded rows after
            // the stage (which evaluates the plant, busy in the integrator here).
            let out = integrate_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
                solver.integrate(plant, t, &mut y, t_stop, &mut grid, |tt, yy| {
                    if watch_law {
                        last_point.0 = tt;
                        last_point.1.clear();
                        last_point.1.extend_from_slice(yy);
                    }
                    let sep = separation_of(yy, &deltas, theta_inf, include_inf);
                    max_sep = max_sep.max(sep);
                    last_t = Some(tt);
                    last_deg.clear();
                    let r = reference.of(yy, &deltas);
                    last_deg.extend(deltas.iter().map(|&k| (yy[k] - r).to_degrees()));
                    if spec.record_rows {
                        raw_t.push(tt);
                        raw_y.extend_from_slice(yy);
                    }
                    if sep > limit && t_unstable.is_none() {
                        t_unstable = Some(tt);
                        if spec.stop_when_unstable {
                            unstable_now = true;
                            return Control::Stop;
                        }
                    }
                    Control::Continue
                })
            });
            let outcome = out.map_err(|e| {
                let mut context =
                    format!("integration failed in stage {k} ({t_start} s to {t_stop} s)");
                if watch_law {
                    let (tp, yp) = if last_point.1.is_empty() {
                        (t, &y)
                    } else {
                        (last_point.0, &last_point.1)
                    };
                    context.push_str(&law_domain_note(&mut plant, &prep.case, tp, yp));
                }
                integrator_error(&plant, context, e)
            })?;
            if unstable_now || outcome.stopped {
                stopped = unstable_now;
                break;
            }
            match outcome.event {
                Some(_) => {
                    t = outcome.t;
                    limiter_switches += 1;
                    if limiter_switches > MAX_LIMITER_SWITCHES {
                        return Err(Error::LimiterChattering {
                            limit: MAX_LIMITER_SWITCHES,
                            t,
                        });
                    }
                    restart_section(&mut clock, &mut plant, &mut solver, |plant, solver| {
                        limiter_restart.after_event(plant, solver, t, &mut y)
                    })?;
                }
                None => break,
            }
        }
        // Recorded rows (raw_t is empty unless spec.record_rows).
        output_section(&mut clock, || {
            table.push(&mut plant, &reference, &raw_t, &raw_y);
        });
        if let (Some(c), Some(t0)) = (clock.as_mut(), stage_clock) {
            c.stage_done(k, t0);
        }
        if stopped {
            break;
        }
    }
    let t_final = last_t.ok_or(Error::NoOutput)?;
    let final_deg = last_deg;
    let profile = match (clock, plant.plant_times()) {
        (Some(c), Some(times)) => Some(profile::finish(c, *times, solver.timings())),
        _ => None,
    };
    Ok((
        SimResult {
            stable: t_unstable.is_none(),
            max_separation_deg: max_sep,
            delta0_deg: reference.equilibrium_deg(&prep.pre),
            delta_post_deg: reference.equilibrium_deg(&prep.post),
            final_deg,
            t_final,
            header: table.header,
            rows: table.rows,
            stats: solver.stats(),
            method: solver.method(),
            limiter_switches,
            profile,
            guard_hits: plant.guard_hits(),
            limited_samples: table.limited_samples,
            t_unstable,
            law_holds,
        },
        y,
    ))
}

/// The stages of the run with their time spans, `(start, stop, stage index)`: from the
/// spec's switching times (the prepared networks do not depend on them, so one
/// preparation serves every clearing time); stage k runs from its start to the next
/// start (or `t_end`), and a stage starting at or after `t_end` does not run.
fn stage_bounds(prep: &Prepared, spec: &SimSpec) -> Result<Vec<(f64, f64, usize)>> {
    let schedule = schedule(&prep.case, spec)?;
    if schedule.len() != prep.stages.len() {
        return Err(Error::StageMismatch {
            prepared: prep.stages.len(),
            sequence: schedule.len(),
        });
    }
    let mut bounds: Vec<(f64, f64, usize)> = Vec::new();
    for (k, st) in schedule.iter().enumerate() {
        if st.t_start_s >= spec.t_end {
            break;
        }
        let t_stop = schedule
            .get(k + 1)
            .map(|s| s.t_start_s)
            .unwrap_or(spec.t_end)
            .min(spec.t_end);
        bounds.push((st.t_start_s, t_stop, k));
    }
    Ok(bounds)
}

/// The integrator of `spec`'s method for `plant` ([`crate::integrator::Method::Auto`] by its Jacobian's
/// form and events), with the run's options.
fn solver_for<P: StudyPlant>(spec: &SimSpec, plant: &P) -> Result<Integrator> {
    let opts = Options {
        rtol: spec.rtol,
        atol: spec.atol.into(),
        h_max: H_MAX,
        event_substeps: EVENT_SUBSTEPS,
        // Start each stage with Hairer's starting-step estimate, not a fixed tiny step: a
        // stage begins at every switching and limiter event, and a ramp-up from 1e-6
        // costs about ten steps each time.
        auto_h0: true,
        // Keep the Jacobian while the Newton contraction stays below 0.05: RADAU5's
        // default 0.001 re-evaluates it at about every other step of these runs, at the
        // same accuracy.
        jacobian_reuse_theta: JACOBIAN_REUSE_THETA,
        lu_stale_band: if plant.jacobian_pattern().is_some() {
            SPARSE_LU_STALE_BAND
        } else {
            Options::default().lu_stale_band
        },
        ..Options::default()
    };
    let method = spec
        .method
        .resolve(plant.jacobian_pattern().is_some(), plant.n_events() > 0);
    Integrator::new(method, plant.n(), plant.n_diff(), opts).map_err(|source| Error::Integrator {
        context: format!("integrator {}", method.name()),
        source,
        unknown: None,
    })
}
