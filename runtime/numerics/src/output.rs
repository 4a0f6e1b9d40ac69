//! The end of an accepted step, shared by every method: the pending output points of
//! the step (up to a located event), and the outcome when the step ends the call (the
//! output stopped, an event, or `t_end`), with the rules of [`crate::problem`].

use crate::method::Core;
use crate::problem::{Control, Outcome, OutputGrid};

/// An accepted step as the output sees it.
pub(crate) struct Accepted<'a, D: Fn(f64, &mut [f64])> {
    /// The step's end and the state there.
    pub x: f64,
    pub y_end: &'a [f64],
    /// The step's continuous extension.
    pub dense: D,
    /// The event located in the step ([`crate::events::EventTracker::step`]).
    pub event_t: Option<f64>,
    /// The step ends at `t_end`.
    pub last: bool,
    pub t_end: f64,
    /// The controller's proposal for the step after it.
    pub h_suggest: f64,
    /// Record the proposal also when the output stops the call (the BDF's rule).
    pub suggest_on_stop: bool,
}

impl Core {
    /// Report the pending grid points of `step` up to its event (or its end) through
    /// `out` (`tmp`, length `n`, holds the dense values); the outcome when the call ends
    /// here, with `y` set to the state at [`Outcome::t`]. `None`: the call goes on.
    pub(crate) fn conclude<O, D>(
        &mut self,
        grid: &mut OutputGrid,
        out: &mut O,
        y: &mut [f64],
        tmp: &mut [f64],
        step: Accepted<'_, D>,
    ) -> Option<Outcome>
    where
        O: FnMut(f64, &[f64]) -> Control,
        D: Fn(f64, &mut [f64]),
    {
        let event_t = step.event_t;
        let event = event_t.map(|_| self.ev.fired()[0]);
        let upto = event_t.unwrap_or(step.x);
        while let Some(p) = grid.peek() {
            if p > upto {
                break;
            }
            grid.advance();
            // An event located exactly at a stopping output point is reported with it
            // (otherwise it would be lost on restart).
            let ev = if Some(p) == event_t { event } else { None };
            let value: &[f64] = if p == step.x {
                step.y_end
            } else {
                (step.dense)(p, tmp);
                tmp
            };
            if out(p, value) == Control::Stop {
                y.copy_from_slice(value);
                // An event at the stopping point counts; one beyond it is forgotten (it
                // is found again when the caller continues).
                if ev.is_some() {
                    self.stats.events += 1;
                } else {
                    self.ev.clear_fired();
                }
                if step.suggest_on_stop {
                    self.h_suggest = Some(step.h_suggest);
                }
                return Some(Outcome {
                    t: p,
                    stopped: true,
                    event: ev,
                });
            }
        }
        if let Some(te) = event_t {
            (step.dense)(te, y);
            self.stats.events += 1;
            self.h_suggest = Some(step.h_suggest);
            return Some(Outcome {
                t: te,
                stopped: false,
                event,
            });
        }
        if step.last {
            y.copy_from_slice(step.y_end);
            self.h_suggest = Some(step.h_suggest);
            return Some(Outcome {
                t: step.t_end,
                stopped: false,
                event: None,
            });
        }
        None
    }
}
