//! Step-size control shared by the one-step methods (Radau IIA, Rodas5P): Gustafsson's
//! predictive controller (Hairer & Wanner, *Solving ODE II*, Sect. IV.8, as in `RADAU5`).

use crate::problem::Options;

/// The accepted steps of a call so far, and the last one's size and error.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Predictive {
    accepted: usize,
    h_acc: f64,
    err_acc: f64,
}

impl Predictive {
    /// At the start of a call with first step `h`.
    pub(crate) fn new(h: f64) -> Self {
        Predictive {
            accepted: 0,
            h_acc: h,
            err_acc: 1.0,
        }
    }

    /// After an accepted step `h` of error `err` whose standard proposal is `hnew = h /
    /// quot` (error exponent `expo`): the proposal, Gustafsson's when
    /// [`Options::predictive_controller`] is on.
    pub(crate) fn accept(
        &mut self,
        opts: &Options,
        h: f64,
        err: f64,
        quot: f64,
        hnew: f64,
        expo: f64,
    ) -> f64 {
        self.accepted += 1;
        if !opts.predictive_controller {
            return hnew;
        }
        let safe = opts.safety;
        let facl = 1.0 / opts.fac_min;
        let facr = 1.0 / opts.fac_max;
        let mut hnew = hnew;
        if self.accepted > 1 {
            let facgus = (self.h_acc / h) * (err * err / self.err_acc).powf(expo) / safe;
            let facgus = facr.max(facl.min(facgus));
            hnew = h / quot.max(facgus);
        }
        self.h_acc = h;
        self.err_acc = err.max(1e-2);
        hnew
    }
}
