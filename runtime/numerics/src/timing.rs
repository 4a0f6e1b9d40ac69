//! Optional wall-clock accounting of an integrator's own work: matrix factorizations,
//! linear solves and event location. Off by default, and then no clock is read (one
//! branch per timed call). Switched on by `set_timing` of [`crate::Radau5`],
//! [`crate::Rodas5P`] and [`crate::Bdf`] and read back by their `timings`; the caller times the system's
//! own calls (residuals, Jacobians) itself.

use std::time::Instant;

/// Cumulative wall time (s) and call counts of the timed parts, since the timing was
/// switched on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Factorizations of iteration matrices (and of the algebraic block of the
    /// consistency solves).
    pub factor_s: f64,
    pub factorizations: u64,
    /// Solves with the factored matrices.
    pub solve_s: f64,
    pub solves: u64,
    /// Event location on accepted steps: the event functions at the test points and
    /// the root refinement (system calls for the event functions included).
    pub events_s: f64,
    /// Accepted steps on which events were tested.
    pub event_steps: u64,
}

/// Which timed part a measurement belongs to.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Part {
    Factor,
    Solve,
    Events,
}

/// A running measurement: `None` when timing is off.
pub(crate) type Tick = Option<Instant>;

/// Start a measurement if `on`.
#[inline]
pub(crate) fn tick(on: bool) -> Tick {
    if on { Some(Instant::now()) } else { None }
}

impl Timings {
    /// Add the time since `t` (if timing) to `part`.
    #[inline]
    pub(crate) fn add(&mut self, t: Tick, part: Part) {
        if let Some(t0) = t {
            let s = t0.elapsed().as_secs_f64();
            let (acc, n) = match part {
                Part::Factor => (&mut self.factor_s, &mut self.factorizations),
                Part::Solve => (&mut self.solve_s, &mut self.solves),
                Part::Events => (&mut self.events_s, &mut self.event_steps),
            };
            *acc += s;
            *n += 1;
        }
    }
}
