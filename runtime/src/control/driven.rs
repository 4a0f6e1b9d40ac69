//! A bank of components driven by prescribed signals (functions of time): the DAE of a
//! component's response to a test input, through the same limit events and restarts as
//! in the plant. Used to check each block against its closed form and to show a
//! component's step response.

use dfl_numerics::radau5::{
    ConsistencyOptions, Control, DaeSystem, IntegratorError, Options, OutputGrid, SystemError,
    Tolerance,
};
use nalgebra::DMatrix;

use super::{Bank, External};
use crate::integrator::{Integrator, Method};

/// A prescribed signal.
pub type Input = Box<dyn Fn(f64) -> f64>;

/// A bank whose external signals are functions of time.
pub struct Driven {
    pub bank: Bank,
    inputs: Vec<Input>,
    ext: Vec<f64>,
    rows: DMatrix<f64>,
    n: usize,
    n_diff: usize,
}

impl Driven {
    /// The DAE of `bank` (instances not yet placed) with external signal `k` equal to
    /// `inputs[k](t)`.
    pub fn new(mut bank: Bank, inputs: Vec<Input>) -> Self {
        let n_diff = bank.n_diff();
        let (mut d, mut a) = (0, n_diff);
        bank.place(&mut d, &mut a);
        let n = a;
        let n_ext = inputs.len();
        Driven {
            bank,
            inputs,
            ext: vec![0.0; n_ext],
            rows: DMatrix::zeros(n_ext, n),
            n,
            n_diff,
        }
    }

    fn set_inputs(&mut self, t: f64) {
        for (e, f) in self.ext.iter_mut().zip(&self.inputs) {
            *e = f(t);
        }
    }
}

impl DaeSystem for Driven {
    fn n(&self) -> usize {
        self.n
    }
    fn n_diff(&self) -> usize {
        self.n_diff
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        self.set_inputs(t);
        let ext = External {
            values: &self.ext,
            rows: None,
        };
        self.bank.residual(y, &ext, f);
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        self.set_inputs(t);
        let mut f = vec![0.0; self.n];
        let ext = External {
            values: &self.ext,
            rows: Some(crate::control::ExtRows::Dense(&self.rows)),
        };
        self.bank.residual_jacobian(y, &ext, &mut f, jac);
        Ok(())
    }
    fn n_events(&self) -> usize {
        self.bank.n_events()
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        self.bank.event_directions(dirs);
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        self.set_inputs(t);
        let ext = External {
            values: &self.ext,
            rows: None,
        };
        self.bank.events(y, &ext, g);
        Ok(())
    }
}

/// What a driven run records.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Output times and the unknowns there.
    pub t: Vec<f64>,
    pub y: Vec<Vec<f64>>,
    /// Located limit events: time and event index (two per limit: upper, lower).
    pub events: Vec<(f64, usize)>,
}

/// Integrate `sys` from `y0` at `t = 0` to the last output time with Radau IIA (the
/// inputs are functions of time, and Radau IIA needs no time derivative), restarting
/// consistently at each limit event and at each input breakpoint `breaks` (where an
/// input is not smooth). `y0`'s algebraic unknowns are made consistent first.
pub fn run(
    sys: &mut Driven,
    mut y: Vec<f64>,
    out_times: &[f64],
    breaks: &[f64],
    rtol: f64,
) -> Result<Trace, IntegratorError> {
    let opts = Options {
        rtol,
        atol: Tolerance::Scalar(rtol * 1e-2),
        h_max: 0.05,
        ..Options::default()
    };
    let mut solver = Integrator::new(Method::Radau5, sys.n, sys.n_diff, opts)?;
    let t_end = *out_times.last().unwrap_or(&0.0);
    let mut trace = Trace::default();
    restart(sys, &mut solver, 0.0, &mut y)?;
    let mut grid = OutputGrid::new(out_times.to_vec())?;
    let mut t = 0.0;
    let mut stops: Vec<f64> = breaks
        .iter()
        .copied()
        .filter(|b| *b > 0.0 && *b < t_end)
        .collect();
    stops.push(t_end);
    for stop in stops {
        while t < stop {
            let out = solver.integrate(sys, t, &mut y, stop, &mut grid, |tt, yy| {
                trace.t.push(tt);
                trace.y.push(yy.to_vec());
                Control::Continue
            })?;
            t = out.t;
            if out.event.is_some() {
                let fired: Vec<usize> = solver.fired_events().iter().map(|e| e.index).collect();
                for e in fired {
                    trace.events.push((t, e));
                    sys.bank.switch(e);
                }
            }
            if out.event.is_some() || t >= stop {
                restart(sys, &mut solver, t, &mut y)?;
            }
        }
    }
    Ok(trace)
}

/// Consistent algebraic unknowns at `t` and settled limit modes.
fn restart(
    sys: &mut Driven,
    solver: &mut Integrator,
    t: f64,
    y: &mut [f64],
) -> Result<(), IntegratorError> {
    for _ in 0..8 {
        sys.bank.apply_resets(y);
        if sys.n > sys.n_diff {
            solver.solve_algebraic(sys, t, y, &ConsistencyOptions::default())?;
        }
        sys.set_inputs(t);
        let ext = External {
            values: &sys.ext,
            rows: None,
        };
        if !sys.bank.settle(y, &ext) {
            return Ok(());
        }
    }
    Ok(())
}
