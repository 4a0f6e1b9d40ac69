//! Event detection and location on a step's continuous extension, for an integrator
//! that supplies the extension as a closure: the semantics of the module docs of
//! [`crate::problem`] (section *Events*), with the direction filter, disarming of
//! events at zero, component events tested at the critical points of their
//! polynomial, and the Illinois location to the right end of the final bracket.
//!
//! Used by every method: [`crate::radau5::Radau5`] (on its collocation polynomial),
//! [`crate::rodas::Rodas5P`] and [`crate::bdf::Bdf`]; each pushes its component events'
//! critical points, the roots of its own polynomial's derivative.

use crate::problem::{DaeSystem, EventInfo, IntegratorError, UROUND};

/// Whether an event with value `old` at the step start and `new` at a later
/// point has fired: `old ≠ 0` and `new` is zero or of the opposite sign, in
/// the allowed direction (`dir`: 0 both, > 0 rising only, < 0 falling only).
/// An event with `old == 0` is disarmed until it moves away from zero.
pub(crate) fn crossed(old: f64, new: f64, dir: i8) -> bool {
    if old == 0.0 || !(new == 0.0 || (new > 0.0) != (old > 0.0)) {
        return false;
    }
    match dir {
        0 => true,
        d if d > 0 => old < 0.0,
        _ => old > 0.0,
    }
}

/// The buffers and configuration of the event functions during one `integrate` call.
/// Sized by [`EventTracker::start`], outside the step loop; allocation-free after.
#[derive(Debug, Clone, Default)]
pub(crate) struct EventTracker {
    /// g at the step start (reference signs).
    old: Vec<f64>,
    /// g at the left end of the current sub-interval.
    left: Vec<f64>,
    /// g at the step end; during location, g at the current right bracket end.
    new: Vec<f64>,
    trial: Vec<f64>,
    dir: Vec<i8>,
    fired: Vec<EventInfo>,
    /// The unknown of each component event.
    comp: Vec<Option<usize>>,
    /// Some event is general (not a component event).
    general: bool,
    /// Interior test points of the current step, ascending.
    pub(crate) points: Vec<f64>,
    /// Dense-output state for event evaluation.
    ye: Vec<f64>,
    /// Uniform test points per step while some event is general.
    substeps: usize,
    /// Absolute location tolerance (`Options::event_tol`).
    tol: f64,
}

impl EventTracker {
    /// Number of event functions of the current call.
    pub fn m(&self) -> usize {
        self.old.len()
    }

    /// The component events' unknowns (`None`: a general event).
    pub fn components(&self) -> &[Option<usize>] {
        &self.comp
    }

    /// Events fired at the time of the last located event, sorted by index.
    pub fn fired(&self) -> &[EventInfo] {
        &self.fired
    }

    /// Forget the fired events (an output stop before the event).
    pub fn clear_fired(&mut self) {
        self.fired.clear();
    }

    /// Size the buffers for `sys`, read its directions and components, and evaluate
    /// `g(x, y)` (the reference signs of the first step).
    #[allow(clippy::too_many_arguments)]
    pub fn start<S: DaeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        x: f64,
        y: &[f64],
        h: f64,
        substeps: usize,
        tol: f64,
    ) -> Result<(), IntegratorError> {
        let m = sys.n_events();
        let n = y.len();
        self.fired.clear();
        for v in [
            &mut self.old,
            &mut self.new,
            &mut self.trial,
            &mut self.left,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        self.dir.clear();
        self.dir.resize(m, 0);
        self.fired.reserve(m);
        self.comp.clear();
        self.comp.resize(m, None);
        self.ye.resize(n, 0.0);
        self.substeps = substeps.max(1);
        self.tol = tol;
        if m > 0 {
            sys.event_components(&mut self.comp);
        }
        if let Some(k) = self.comp.iter().flatten().find(|&&k| k >= n) {
            return Err(IntegratorError::InvalidInput(format!(
                "event component {k} out of range (n = {n})"
            )));
        }
        self.general = self.comp.iter().any(Option::is_none);
        self.points.clear();
        // Component events: at most 3 critical points each (a quartic extension).
        self.points.reserve(3 * m + self.substeps);
        if m > 0 {
            sys.event_directions(&mut self.dir);
            sys.events(x, y, &mut self.old)
                .map_err(|source| IntegratorError::System { t: x, h, source })?;
            if let Some(index) = self.old.iter().position(|v| !v.is_finite()) {
                return Err(IntegratorError::EventNonFinite { t: x, index });
            }
        }
        Ok(())
    }

    /// Start the interior test points of the step `(x_prev, x)`: the uniform
    /// sub-step points while some event is general. The integrator then pushes each
    /// component event's critical points into [`EventTracker::points`] (only those
    /// strictly inside the step), and calls [`EventTracker::step`].
    pub fn begin_points(&mut self, x_prev: f64, x: f64) {
        self.points.clear();
        if self.general {
            let k_sub = self.substeps;
            for k in 1..k_sub {
                self.points
                    .push(x_prev + (x - x_prev) * (k as f64) / (k_sub as f64));
            }
        }
    }

    /// Events over the accepted step `(x_prev, x]` (of size `h`, end state `y_end`,
    /// continuous extension `dense(t, out)`), after the test points are set: `g` at
    /// `x` and at the test points, the earliest bracket refined by Illinois. The event
    /// time, with the fired events in [`EventTracker::fired`]; otherwise `g(x)` becomes
    /// the reference of the next step.
    pub fn step<S, D>(
        &mut self,
        sys: &mut S,
        x_prev: f64,
        x: f64,
        h: f64,
        y_end: &[f64],
        dense: &D,
    ) -> Result<Option<f64>, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        D: Fn(f64, &mut [f64]),
    {
        let m = self.m();
        sys.events(x, y_end, &mut self.new)
            .map_err(|source| IntegratorError::System { t: x, h, source })?;
        if let Some(index) = self.new.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::EventNonFinite { t: x, index });
        }
        self.points.sort_unstable_by(f64::total_cmp);
        self.points.dedup();
        let mut event_t = None;
        let mut a = x_prev;
        if !self.points.is_empty() {
            // Interior points first: the earliest bracket wins.
            self.left.copy_from_slice(&self.old);
            for p in 0..self.points.len() {
                let s = self.points[p];
                self.eval_dense(sys, s, h, dense)?;
                let fired = (0..m).any(|i| crossed(self.left[i], self.trial[i], self.dir[i]));
                if fired {
                    self.old.copy_from_slice(&self.left);
                    self.new.copy_from_slice(&self.trial);
                    event_t = self.locate(sys, a, s, h, dense)?;
                    break;
                }
                self.left.copy_from_slice(&self.trial);
                a = s;
            }
            if event_t.is_none() {
                // Last sub-interval (a, x]; `new` still holds g(x).
                self.old.copy_from_slice(&self.left);
            }
        }
        if event_t.is_none() {
            event_t = self.locate(sys, a, x, h, dense)?;
        }
        if event_t.is_none() {
            self.old.copy_from_slice(&self.new);
        }
        Ok(event_t)
    }

    /// `g` on the continuous extension at `t` into `trial`.
    fn eval_dense<S, D>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        dense: &D,
    ) -> Result<(), IntegratorError>
    where
        S: DaeSystem + ?Sized,
        D: Fn(f64, &mut [f64]),
    {
        dense(t, &mut self.ye);
        sys.events(t, &self.ye, &mut self.trial)
            .map_err(|source| IntegratorError::System { t, h, source })?;
        if let Some(index) = self.trial.iter().position(|v| !v.is_finite()) {
            return Err(IntegratorError::EventNonFinite { t, index });
        }
        Ok(())
    }

    /// On `(a0, b_end]`, with `old = g(a0)` and `new = g(b_end)`: the earliest event
    /// time (if any fires), leaving `new = g(t_event)` and the fired events listed.
    fn locate<S, D>(
        &mut self,
        sys: &mut S,
        a0: f64,
        b_end: f64,
        h: f64,
        dense: &D,
    ) -> Result<Option<f64>, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        D: Fn(f64, &mut [f64]),
    {
        let m = self.m();
        let mut b = b_end;
        let mut any = false;
        for i in 0..m {
            let go = self.old[i];
            // `new` holds g at the current right end `b`.
            if !crossed(go, self.new[i], self.dir[i]) {
                continue;
            }
            any = true;
            b = self.illinois(sys, i, a0, go, b, h, dense)?;
        }
        if !any {
            return Ok(None);
        }
        self.fired.clear();
        for i in 0..m {
            let go = self.old[i];
            if crossed(go, self.new[i], self.dir[i]) {
                self.fired.push(EventInfo {
                    index: i,
                    t: b,
                    direction: if go < 0.0 { 1 } else { -1 },
                });
            }
        }
        debug_assert!(!self.fired.is_empty());
        Ok(Some(b))
    }

    /// Illinois (modified regula falsi) for event `i` on `[a, b]` with `g_i(a) = fa ≠
    /// 0` and `g_i(b) = new[i]` zero or of the opposite sign; forced bisection when
    /// three iterations did not halve the bracket. The right end of the final bracket.
    #[allow(clippy::too_many_arguments)]
    fn illinois<S, D>(
        &mut self,
        sys: &mut S,
        i: usize,
        mut a: f64,
        mut fa: f64,
        mut b: f64,
        h: f64,
        dense: &D,
    ) -> Result<f64, IntegratorError>
    where
        S: DaeSystem + ?Sized,
        D: Fn(f64, &mut [f64]),
    {
        const MAX_ITER: usize = 500;
        let positive = fa > 0.0;
        let mut fb = self.new[i];
        let mut side = 0i8;
        let mut bisect = false;
        let mut width_ref = b - a;
        for iter in 1..=MAX_ITER {
            let tol = self.tol.max(4.0 * UROUND * (b.abs() + h.abs()));
            if b - a <= tol || self.new[i] == 0.0 {
                break;
            }
            let half = 0.5 * tol;
            let c = if bisect {
                0.5 * (a + b)
            } else {
                b - fb * (b - a) / (fb - fa)
            };
            let c = if c.is_finite() { c } else { 0.5 * (a + b) };
            let c = c.clamp(a + half, b - half);
            self.eval_dense(sys, c, h, dense)?;
            let fc = self.trial[i];
            if fc == 0.0 || (fc > 0.0) != positive {
                b = c;
                fb = fc;
                self.new.copy_from_slice(&self.trial);
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
            bisect = false;
            if iter % 3 == 0 {
                bisect = b - a > 0.5 * width_ref;
                width_ref = b - a;
            }
        }
        Ok(b)
    }
}

/// The roots in `(0, 1)` of `p(s) = e0 + e1 s + e2 s^2 + e3 s^3`, pushed through `push`
/// (unordered, possibly one twice): `(0, 1)` is cut at the roots of `p'` into pieces on
/// which `p` is monotone, and each piece whose end values differ in sign is bisected to
/// rounding level. Used for the critical points of a quartic continuous extension.
pub(crate) fn cubic_roots_in_unit(e: [f64; 4], mut push: impl FnMut(f64)) {
    let p = |s: f64| e[0] + s * (e[1] + s * (e[2] + s * e[3]));
    // p'(s) = e1 + 2 e2 s + 3 e3 s^2: its roots in (0, 1), ascending.
    let (q0, q1, q2) = (e[1], 2.0 * e[2], 3.0 * e[3]);
    let mut cuts = [0.0, 1.0, 1.0, 1.0];
    let mut nc = 1;
    let add = |s: f64, cuts: &mut [f64; 4], nc: &mut usize| {
        if s.is_finite() && s > 0.0 && s < 1.0 {
            cuts[*nc] = s;
            *nc += 1;
        }
    };
    if q2 == 0.0 {
        if q1 != 0.0 {
            add(-q0 / q1, &mut cuts, &mut nc);
        }
    } else {
        let disc = q1 * q1 - 4.0 * q2 * q0;
        if disc >= 0.0 {
            let q = -0.5 * (q1 + q1.signum() * disc.sqrt());
            if q != 0.0 {
                add(q / q2, &mut cuts, &mut nc);
                add(q0 / q, &mut cuts, &mut nc);
            }
        }
    }
    cuts[nc] = 1.0;
    nc += 1;
    cuts[..nc].sort_unstable_by(f64::total_cmp);
    for w in cuts[..nc].windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (p(a), p(b));
        if fa == 0.0 {
            if a > 0.0 {
                push(a);
            }
            continue;
        }
        if fb == 0.0 || (fa > 0.0) == (fb > 0.0) {
            continue;
        }
        let pos = fa > 0.0;
        // Bisection to the spacing of f64 near the root (at most ~60 halvings).
        for _ in 0..64 {
            let c = 0.5 * (a + b);
            if c <= a || c >= b {
                break;
            }
            let fc = p(c);
            if fc == 0.0 {
                a = c;
                b = c;
                break;
            }
            if (fc > 0.0) == pos {
                a = c;
            } else {
                b = c;
            }
        }
        push(0.5 * (a + b));
    }
}

#[cfg(test)]
mod tests {
    use super::cubic_roots_in_unit;

    fn roots(e: [f64; 4]) -> Vec<f64> {
        let mut v = Vec::new();
        cubic_roots_in_unit(e, |s| v.push(s));
        v.sort_by(f64::total_cmp);
        v
    }

    #[test]
    fn cubic_roots_of_a_product() {
        // (s - 0.2)(s - 0.5)(s - 0.9) = s^3 - 1.6 s^2 + 0.73 s - 0.09
        let r = roots([-0.09, 0.73, -1.6, 1.0]);
        assert_eq!(r.len(), 3, "{r:?}");
        for (a, b) in r.iter().zip([0.2, 0.5, 0.9]) {
            assert!((a - b).abs() < 1e-14, "{r:?}");
        }
        // Outside (0, 1) and complex roots: (s - 1.5)(s^2 + 1).
        assert!(roots([-1.5, 1.0, -1.5, 1.0]).is_empty());
        // Linear and quadratic degenerate cases.
        let r = roots([-0.3, 1.0, 0.0, 0.0]);
        assert!(r.len() == 1 && (r[0] - 0.3).abs() < 1e-15);
        let r = roots([0.06, -0.5, 1.0, 0.0]);
        assert!(r.len() == 2 && (r[0] - 0.2).abs() < 1e-14 && (r[1] - 0.3).abs() < 1e-14);
    }
}
