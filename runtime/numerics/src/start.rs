//! The start of every method's `integrate` call, shared: the input checks, the grid
//! points at or before `t0`, the first step size (fixed, one-shot, given, `1e-6` or
//! Hairer's starting-step heuristic) and the step-attempt guard of the loop.

use crate::init::check_finite;
pub(crate) use crate::init::check_shape;
use crate::method::Core;
use crate::problem::{
    Control, DaeSystem, IntegratorError, Options, Outcome, OutputGrid, Stats, UROUND,
};

/// Check a call from `t0` to `t_end` on `y`, and report the pending grid points at or
/// before `t0` (`p == t0` with `y`). `Some(outcome)` when the call is over at once: the
/// output stopped at `t0`, or `t_end == t0`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn begin<S, O>(
    sys: &S,
    n: usize,
    nd: usize,
    t0: f64,
    y: &[f64],
    t_end: f64,
    grid: &mut OutputGrid,
    out: &mut O,
) -> Result<Option<Outcome>, IntegratorError>
where
    S: DaeSystem + ?Sized,
    O: FnMut(f64, &[f64]) -> Control,
{
    check_shape(sys, n, nd, y)?;
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(IntegratorError::InvalidInput(format!(
            "need finite t0 <= t_end (t0 = {t0}, t_end = {t_end})"
        )));
    }
    check_finite(t0, y)?;
    while let Some(p) = grid.peek() {
        if p < t0 {
            grid.advance();
        } else if p == t0 {
            grid.advance();
            if out(p, y) == Control::Stop {
                return Ok(Some(Outcome {
                    t: t0,
                    stopped: true,
                    event: None,
                }));
            }
        } else {
            break;
        }
    }
    if t_end == t0 {
        return Ok(Some(Outcome {
            t: t0,
            stopped: false,
            event: None,
        }));
    }
    Ok(None)
}

/// How a call starts: over at once, or with its first step.
pub(crate) enum Begin {
    Done(Outcome),
    Run(FirstStep),
}

impl Core {
    /// The start of a call shared by every method: forget the last call's events,
    /// check the input and report the grid points at or before `t0` ([`begin`]), choose
    /// the linear solver's form for `sys`, and the [`FirstStep`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn begin<S, O>(
        &mut self,
        sys: &S,
        t0: f64,
        y: &[f64],
        t_end: f64,
        grid: &mut OutputGrid,
        out: &mut O,
    ) -> Result<Begin, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> Control,
    {
        let (n, nd) = (self.lin.n(), self.lin.n_diff());
        self.ev.clear_fired();
        if let Some(done) = begin(sys, n, nd, t0, y, t_end, grid, out)? {
            return Ok(Begin::Done(done));
        }
        self.lin
            .prepare(sys)
            .map_err(IntegratorError::InvalidInput)?;
        let first = first_step(&self.opts, &mut self.h_next, n, nd, t0, t_end);
        Ok(Begin::Run(first))
    }
}

/// The first step of a call over `[t0, t_end]`, before the heuristic.
pub(crate) struct FirstStep {
    /// Largest step: `h_max`, at most the interval.
    pub hmax: f64,
    /// The step: `fixed_step`, else the one-shot `h_once`, else `h0`, else `1e-6`
    /// (clipped to `hmax`).
    pub h: f64,
    /// Estimate it with [`starting_step`] instead (`auto_h0` and nothing given).
    pub auto: bool,
    /// Components in the error norm (the algebraic ones unless
    /// `Options::algebraic_in_error` is false).
    pub n_err: usize,
}

/// The [`FirstStep`] of a call; `h_once` is the one-shot step (taken).
pub(crate) fn first_step(
    opts: &Options,
    h_once: &mut Option<f64>,
    n: usize,
    nd: usize,
    t0: f64,
    t_end: f64,
) -> FirstStep {
    let fixed = opts.fixed_step;
    let n_err = if opts.algebraic_in_error || nd == 0 {
        n
    } else {
        nd
    };
    let hmax = opts.h_max.min(t_end - t0);
    let h_once = h_once.take();
    let auto = fixed.is_none() && h_once.is_none() && opts.h0.is_none() && opts.auto_h0;
    let h = fixed
        .or(h_once)
        .or(opts.h0)
        .unwrap_or(1e-6)
        .min(hmax)
        .min(t_end - t0);
    FirstStep {
        hmax,
        h,
        auto,
        n_err,
    }
}

/// A step `h` from `x` that would end within `0.0001 h` of `t_end` ends there: the
/// step and whether it is the last.
pub(crate) fn clip_to_end(x: f64, h: f64, t_end: f64) -> (f64, bool) {
    if x + h * 1.0001 >= t_end {
        (t_end - x, true)
    } else {
        (h, false)
    }
}

/// The one-step methods' rule for a step too small to take: `h` below the rounding of
/// `x`, or below `h_min` unless it is the last step.
pub(crate) fn too_small(opts: &Options, x: f64, h: f64, last: bool) -> bool {
    0.1 * h.abs() <= x.abs() * UROUND || (h < opts.h_min && !last)
}

/// Count one step attempt (`nsteps` of this call); too many steps, or a step the
/// method finds too small (`too_small`), is an error (non-finite values when the last
/// attempts were non-finite). `worst` is the component the error names.
#[allow(clippy::too_many_arguments)]
pub(crate) fn count_step(
    opts: &Options,
    stats: &mut Stats,
    nsteps: &mut usize,
    x: f64,
    h: f64,
    too_small: bool,
    nonfinite: bool,
    worst: usize,
) -> Result<(), IntegratorError> {
    let max_steps = opts.max_steps;
    *nsteps += 1;
    stats.steps += 1;
    if *nsteps > max_steps {
        return Err(IntegratorError::TooManySteps {
            t: x,
            h,
            component: worst,
            max_steps,
        });
    }
    if too_small {
        if nonfinite {
            return Err(IntegratorError::NonFinite {
                t: x,
                h,
                component: worst,
            });
        }
        return Err(IntegratorError::StepSizeUnderflow {
            t: x,
            h,
            component: worst,
        });
    }
    Ok(())
}

/// Hairer's starting-step heuristic (`HINIT` of `DOP853`; Hairer, Nørsett & Wanner,
/// *Solving ODE I*, Sect. II.4) on the differential components (the first `nd`), with
/// `fy = F(x, y)` and the error weights `scal`; `expo` is `1 / (q + 1)` for an error
/// estimate of order `q`. One residual evaluation into the scratch `tmp`, `tmp2`.
/// Shared by Radau5 (exponent 1/4) and Rodas5P (1/5).
#[allow(clippy::too_many_arguments)]
pub(crate) fn starting_step<S: DaeSystem + ?Sized>(
    sys: &mut S,
    x: f64,
    y: &[f64],
    fy: &[f64],
    scal: &[f64],
    nd: usize,
    hmax: f64,
    expo: f64,
    tmp: &mut [f64],
    tmp2: &mut [f64],
    stats: &mut Stats,
) -> Result<f64, IntegratorError> {
    if nd == 0 {
        return Ok(1e-6f64.min(hmax));
    }
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..nd {
        dnf += (fy[i] / scal[i]).powi(2);
        dny += (y[i] / scal[i]).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    // Explicit Euler step on the differential part (algebraic part kept).
    for i in 0..y.len() {
        tmp[i] = if i < nd { y[i] + h * fy[i] } else { y[i] };
    }
    sys.residual(x + h, tmp, tmp2)
        .map_err(|source| IntegratorError::System { t: x, h, source })?;
    stats.rhs_evals += 1;
    let mut der2 = 0.0;
    for i in 0..nd {
        der2 += ((tmp2[i] - fy[i]) / scal[i]).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if !der12.is_finite() {
        1e-6
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(expo)
    };
    Ok((100.0 * h).min(h1).min(hmax))
}
