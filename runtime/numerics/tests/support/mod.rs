//! Fixtures shared by the integrator tests (`rodas.rs`, `bdf.rs`): problems with known
//! solutions, an oscillator with a zero-crossing event, the limiter DAE of the Radau5
//! event tests.
#![allow(dead_code)]

use dfl_numerics::radau5::*;
use nalgebra::DMatrix;

pub type Fun = Box<dyn FnMut(f64, &[f64], &mut [f64])>;
pub type Jac = Box<dyn FnMut(f64, &[f64], &mut DMatrix<f64>)>;

/// A DAE defined by closures: residual, Jacobian, optional `∂F/∂t`, optional events.
pub struct FnSys {
    pub n: usize,
    pub nd: usize,
    pub r: Fun,
    pub j: Jac,
    pub dt: Option<Fun>,
    pub m: usize,
    pub g: Option<Fun>,
    pub component: Option<usize>,
}

impl DaeSystem for FnSys {
    fn n(&self) -> usize {
        self.n
    }
    fn n_diff(&self) -> usize {
        self.nd
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        (self.r)(t, y, f);
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        (self.j)(t, y, jac);
        Ok(())
    }
    fn time_derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dfdt: &mut [f64],
    ) -> Result<bool, SystemError> {
        match &mut self.dt {
            Some(d) => {
                d(t, y, dfdt);
                Ok(true)
            }
            None => Ok(false),
        }
    }
    fn n_events(&self) -> usize {
        self.m
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        if let Some(g_fn) = &mut self.g {
            g_fn(t, y, g);
        }
        Ok(())
    }
    fn event_components(&self, components: &mut [Option<usize>]) {
        if let Some(k) = self.component {
            components[0] = Some(k);
        }
    }
}

pub fn sys(n: usize, nd: usize, r: Fun, j: Jac, dt: Option<Fun>) -> FnSys {
    FnSys {
        n,
        nd,
        r,
        j,
        dt,
        m: 0,
        g: None,
        component: None,
    }
}

/// Manufactured non-autonomous nonlinear ODE with exact solution `y1 = cos t`,
/// `y2 = e^{-t}`: `y1' = -y1 y2 + s1(t)`, `y2' = y1^2 - y2 + s2(t)`.
pub fn manufactured() -> FnSys {
    let s1 = |t: f64| -t.sin() + t.cos() * (-t).exp();
    let s2 = |t: f64| -(-t).exp() - t.cos().powi(2) + (-t).exp();
    let ds1 = |t: f64| -t.cos() - t.sin() * (-t).exp() - t.cos() * (-t).exp();
    let ds2 = |t: f64| 2.0 * t.cos() * t.sin();
    sys(
        2,
        2,
        Box::new(move |t, y, f| {
            f[0] = -y[0] * y[1] + s1(t);
            f[1] = y[0] * y[0] - y[1] + s2(t);
        }),
        Box::new(|_, y, j| {
            j[(0, 0)] = -y[1];
            j[(0, 1)] = -y[0];
            j[(1, 0)] = 2.0 * y[0];
            j[(1, 1)] = -1.0;
        }),
        Some(Box::new(move |t, _, d| {
            d[0] = ds1(t);
            d[1] = ds2(t);
        })),
    )
}

/// The index-1 DAE of the Radau5 tests: `y' = -y + z`, `0 = z^3 + z - (w^3 + w)`,
/// `w = 2 cos t - sin t - y`; exact `z = w`, `y = cos t + (y0 - 1) e^{-2t}`.
pub fn dae1() -> FnSys {
    sys(
        2,
        1,
        Box::new(|t, y, f| {
            let w = 2.0 * t.cos() - t.sin() - y[0];
            f[0] = -y[0] + y[1];
            f[1] = y[1].powi(3) + y[1] - (w * w * w + w);
        }),
        Box::new(|t, y, j| {
            let w = 2.0 * t.cos() - t.sin() - y[0];
            j[(0, 0)] = -1.0;
            j[(0, 1)] = 1.0;
            j[(1, 0)] = 3.0 * w * w + 1.0;
            j[(1, 1)] = 3.0 * y[1] * y[1] + 1.0;
        }),
        Some(Box::new(|t, y, d| {
            let w = 2.0 * t.cos() - t.sin() - y[0];
            let dw = -2.0 * t.sin() - t.cos();
            d[0] = 0.0;
            d[1] = -(3.0 * w * w + 1.0) * dw;
        })),
    )
}

pub fn dae1_exact(t: f64, y0: f64) -> (f64, f64) {
    let y = t.cos() + (y0 - 1.0) * (-2.0 * t).exp();
    (y, 2.0 * t.cos() - t.sin() - y)
}

pub fn opts(rtol: f64, atol: f64) -> Options {
    Options {
        rtol,
        atol: Tolerance::Scalar(atol),
        ..Options::default()
    }
}

pub fn no_out(_: f64, _: &[f64]) -> Control {
    Control::Continue
}

/// y1' = y2, y2' = −ω² y1 with the event g = y1 (a component event when `component`).
pub fn oscillator_events(omega: f64, component: bool) -> FnSys {
    let w2 = omega * omega;
    let mut s = sys(
        2,
        2,
        Box::new(move |_, y, f| {
            f[0] = y[1];
            f[1] = -w2 * y[0];
        }),
        Box::new(move |_, _, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = -w2;
        }),
        None,
    );
    s.m = 1;
    s.g = Some(Box::new(|_, y, g| g[0] = y[0]));
    s.component = component.then_some(0);
    s
}

/// The limiter DAE of the Radau5 event tests: `y' = -y + z`, `z = min(u, z_max)` with
/// `u = 2 + 3 sin t - y` (mode switched at events), solved piecewise.
pub struct Limiter {
    pub limited: bool,
}

pub const ZMAX: f64 = 2.0;

pub fn u_law(t: f64, y: f64) -> f64 {
    2.0 + 3.0 * t.sin() - y
}

impl DaeSystem for Limiter {
    fn n(&self) -> usize {
        2
    }
    fn n_diff(&self) -> usize {
        1
    }
    fn residual(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), SystemError> {
        f[0] = -y[0] + y[1];
        f[1] = if self.limited {
            y[1] - ZMAX
        } else {
            y[1] - u_law(t, y[0])
        };
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], j: &mut DMatrix<f64>) -> Result<(), SystemError> {
        j[(0, 0)] = -1.0;
        j[(0, 1)] = 1.0;
        j[(1, 1)] = 1.0;
        if !self.limited {
            j[(1, 0)] = 1.0;
        }
        Ok(())
    }
    fn time_derivative(&mut self, t: f64, _y: &[f64], d: &mut [f64]) -> Result<bool, SystemError> {
        d[0] = 0.0;
        d[1] = if self.limited { 0.0 } else { -3.0 * t.cos() };
        Ok(true)
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), SystemError> {
        g[0] = u_law(t, y[0]) - ZMAX;
        Ok(())
    }
    fn event_directions(&self, dirs: &mut [i8]) {
        dirs[0] = if self.limited { -1 } else { 1 };
    }
}
