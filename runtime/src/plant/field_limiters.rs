//! The field-voltage limiters of the machines a law drives, one set of rules for both
//! network forms ([`crate::plant::Plant`], [`crate::network_dae::UnreducedPlant`]):
//! settling at a restart, re-clamping a free limiter whose law left its limits
//! (knife-edge releases and arming), the transit time to the next limit, the switch at an
//! event, and the two event functions per machine with their components and
//! directions. A plant gives its limiter modes, release shifts, laws' values, limits and
//! which machines' limiters are live; the rules are here.

use super::{KNIFE_EDGE, KNIFE_EDGE_S, LimitMode, arming_shift};

/// A plant with a field-voltage limiter per machine (live where a law drives the field).
pub(crate) trait FieldLimiters {
    /// Position of the first machine's `E_f` unknown (`None`: no law's field unknowns,
    /// no limiters).
    fn field_unknowns(&self) -> Option<usize>;
    /// Number of differential unknowns (the algebraic rates are indexed after them).
    fn differential_unknowns(&self) -> usize;
    /// Number of machines.
    fn machines(&self) -> usize;
    fn modes(&self) -> &[LimitMode];
    fn modes_mut(&mut self) -> &mut [LimitMode];
    /// Each limiter's event threshold shift outward until the next restart.
    fn release_shifts(&self) -> &[f64];
    fn release_shifts_mut(&mut self) -> &mut [f64];
    /// The law's unlimited field voltage of machine `i` at the last law evaluation.
    fn law_value(&self, i: usize) -> f64;
    /// `(E_f,min, E_f,max)` of machine `i`.
    fn field_limits(&self, i: usize) -> (f64, f64);
    /// Whether a law drives machine `i`'s field now (not held): its limiter is live.
    fn limiter_live(&self, i: usize) -> bool;
    /// Evaluate the laws' values at `y` ([`FieldLimiters::law_value`]).
    fn evaluate_laws(&mut self, y: &[f64]);

    /// At a restart from a consistent `y`: put each live limiter in the mode its law
    /// value calls for. Returns whether any mode changed (then re-solve the algebraic
    /// unknowns and call again).
    fn settle_field_limiters(&mut self, y: &[f64]) -> bool {
        if self.field_unknowns().is_none() {
            return false;
        }
        self.evaluate_laws(y);
        self.release_shifts_mut().fill(0.0);
        let mut changed = false;
        for i in 0..self.machines() {
            if !self.limiter_live(i) {
                continue;
            }
            let u = self.law_value(i);
            let (e_f_min, e_f_max) = self.field_limits(i);
            let m = if u >= e_f_max {
                LimitMode::AtMax
            } else if u <= e_f_min {
                LimitMode::AtMin
            } else {
                LimitMode::Free
            };
            changed |= m != self.modes()[i];
            self.modes_mut()[i] = m;
        }
        changed
    }

    /// Put every free limiter whose law value at `y` lies outside its limits on the
    /// violated limit, unless it is moving back inside; returns whether any changed.
    /// After a limiter event the restart point can leave a just-freed machine's law
    /// value a rounding step beyond the limit it left. If the law only touched the
    /// limit and turns back, its event function would start on the wrong side and no
    /// later crossing would be seen, so `E_f` would follow the law through the limit
    /// unnoticed: re-clamp. If it is moving inward (a knife-edge release: the release is
    /// right and only the restart point is a hair outside), keep it free, which saves
    /// a release and re-clamp at once (two restarts).
    ///
    /// `y` is consistent and `alg_rates` are the rates of the algebraic unknowns there
    /// along the solution ([`dfl_numerics::radau5::Radau5::algebraic_rates`], indexed
    /// from the first algebraic unknown); without them every limiter outside is
    /// re-clamped. "Moving inward" needs the excess within [`KNIFE_EDGE`] and the
    /// machine's `E_f` rate pointing inside.
    ///
    /// A limiter left free that way has its event threshold moved outward by twice the
    /// excess until the next restart (the release shift, used by the event functions),
    /// so its event function starts inside: if the law turns outward again right after
    /// the release, the crossing is still found (at most `2 KNIFE_EDGE (1 + |u|)` beyond
    /// the limit) instead of `E_f` following the law through the limit unseen. Likewise
    /// a free limiter whose law is inside but whose unknown `E_f` (what the event
    /// functions read; equal to the law to the consistency tolerance) sits on or beyond
    /// a limit.
    fn clamp_free_field_limiters(&mut self, y: &[f64], alg_rates: Option<&[f64]>) -> bool {
        let Some(eo) = self.field_unknowns() else {
            return false;
        };
        self.evaluate_laws(y);
        self.release_shifts_mut().fill(0.0);
        let nd = self.differential_unknowns();
        let mut changed = false;
        for i in 0..self.machines() {
            if self.modes()[i] != LimitMode::Free || !self.limiter_live(i) {
                continue;
            }
            let u = self.law_value(i);
            let (e_f_min, e_f_max) = self.field_limits(i);
            let e = y[eo + i];
            let rate = alg_rates.map(|r| r[eo + i - nd]);
            // The rate towards the inside.
            let (m, excess, inward) = if u > e_f_max {
                (LimitMode::AtMax, u - e_f_max, rate.map_or(0.0, |r| -r))
            } else if u < e_f_min {
                (LimitMode::AtMin, e_f_min - u, rate.unwrap_or(0.0))
            } else {
                // The law is inside, but the event functions read the unknown `E_f`,
                // which equals the law only to the consistency solve's tolerance: on or
                // a hair beyond a limit, its event would start disarmed (zero) or on
                // the wrong side. Arm it.
                if e >= e_f_max {
                    self.release_shifts_mut()[i] = arming_shift(e - e_f_max, e_f_max);
                } else if e <= e_f_min {
                    self.release_shifts_mut()[i] = -arming_shift(e_f_min - e, e_f_min);
                }
                continue;
            };
            if inward > 0.0
                && excess <= KNIFE_EDGE * (1.0 + u.abs())
                && excess <= KNIFE_EDGE_S * inward
            {
                self.release_shifts_mut()[i] = if m == LimitMode::AtMax {
                    arming_shift(excess.max(e - e_f_max), e_f_max)
                } else {
                    -arming_shift(excess.max(e_f_min - e), e_f_min)
                };
                continue;
            }
            self.modes_mut()[i] = m;
            changed = true;
        }
        changed
    }

    /// The shortest time in which a free limiter's `E_f` would reach the limit it moves
    /// towards at its present rate (`alg_rates` as in
    /// [`FieldLimiters::clamp_free_field_limiters`], `y` consistent): a bound for the
    /// first step after a restart, so that a fast swing of the law from one limit to the
    /// other is crossed in one or two steps instead of being found by a cascade of
    /// failed large steps. `None` when no free limiter moves.
    fn field_time_to_limit(&self, y: &[f64], alg_rates: &[f64]) -> Option<f64> {
        let eo = self.field_unknowns()?;
        let nd = self.differential_unknowns();
        let mut best: Option<f64> = None;
        for i in 0..self.machines() {
            if self.modes()[i] != LimitMode::Free || !self.limiter_live(i) {
                continue;
            }
            let (e, r) = (y[eo + i], alg_rates[eo + i - nd]);
            let (e_f_min, e_f_max) = self.field_limits(i);
            let (gap, limit) = if r > 0.0 {
                (e_f_max - e, e_f_max)
            } else if r < 0.0 {
                (e - e_f_min, e_f_min)
            } else {
                continue;
            };
            // A limiter just released at the limit it heads back to (a knife edge) sits
            // there already: that limit is its own next event, not a transit to cap the
            // step by (its tau would be ~0, and a first step of 1e-15 s underflows).
            if gap <= KNIFE_EDGE * (1.0 + limit.abs()) {
                continue;
            }
            let tau = gap / r.abs();
            if tau.is_finite() && tau > 0.0 {
                best = Some(best.map_or(tau, |b: f64| b.min(tau)));
            }
        }
        best
    }

    /// Number of field-voltage limiter event functions (a plant's first event
    /// functions; its components' follow).
    fn n_field_events(&self) -> usize {
        if self.field_unknowns().is_some() {
            2 * self.machines()
        } else {
            0
        }
    }

    /// Switch the limiter of field event `index` (`< n_field_events`; 2 per machine:
    /// upper, lower limit).
    fn switch_field_limiter(&mut self, index: usize) {
        let i = index / 2;
        self.release_shifts_mut()[i] = 0.0;
        let upper = index.is_multiple_of(2);
        let m = self.modes()[i];
        self.modes_mut()[i] = match (m, upper) {
            (LimitMode::Free, true) => LimitMode::AtMax,
            (LimitMode::Free, false) => LimitMode::AtMin,
            (LimitMode::AtMax, true) | (LimitMode::AtMin, false) => LimitMode::Free,
            (m, _) => m,
        };
    }

    /// Whether any limiter sits on a limit (the event functions then need the laws'
    /// values at the point).
    fn any_field_limited(&self) -> bool {
        self.modes().iter().any(|m| *m != LimitMode::Free)
    }

    /// The limiter event functions `g[..2 n]`: `u - E_f,max` and `u - E_f,min` per
    /// machine, `u` the law's unlimited field voltage. On a free limiter `u` is the
    /// unknown `E_f` itself (its threshold shifted by the release shift); on a limit, the
    /// law's value at the point (evaluated by the caller when
    /// [`FieldLimiters::any_field_limited`]). A machine without a live limiter is
    /// strictly inside, never crossing.
    fn field_events(&self, y: &[f64], g: &mut [f64]) {
        let Some(eo) = self.field_unknowns() else {
            return;
        };
        for i in 0..self.machines() {
            if !self.limiter_live(i) {
                g[2 * i] = -1.0;
                g[2 * i + 1] = 1.0;
                continue;
            }
            let (u, shift) = match self.modes()[i] {
                LimitMode::Free => (y[eo + i], self.release_shifts()[i]),
                _ => (self.law_value(i), 0.0),
            };
            let (e_f_min, e_f_max) = self.field_limits(i);
            g[2 * i] = u - e_f_max - shift.max(0.0);
            g[2 * i + 1] = u - e_f_min - shift.min(0.0);
        }
    }

    /// The field events' components: a free live limiter's events are those of its `E_f`
    /// unknown (tested exactly on the continuous extension); on a limit, sampled.
    fn field_event_components(&self, components: &mut [Option<usize>]) {
        let Some(eo) = self.field_unknowns() else {
            return;
        };
        for i in 0..self.machines() {
            if self.modes()[i] == LimitMode::Free && self.limiter_live(i) {
                components[2 * i] = Some(eo + i);
                components[2 * i + 1] = Some(eo + i);
            }
        }
    }

    /// The field events' directions: a free limiter reaches its upper limit rising and
    /// its lower one falling; a limited one is released moving back inside.
    fn field_event_directions(&self, dirs: &mut [i8]) {
        if self.field_unknowns().is_none() {
            return;
        }
        for i in 0..self.machines() {
            let (up, lo) = match self.modes()[i] {
                LimitMode::Free => (1, -1),
                LimitMode::AtMax => (-1, -1),
                LimitMode::AtMin => (1, 1),
            };
            dirs[2 * i] = up;
            dirs[2 * i + 1] = lo;
        }
    }
}
