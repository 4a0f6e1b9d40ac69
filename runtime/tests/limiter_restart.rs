//! The restart rules of the field-voltage limiters (`Plant::clamp_free_limiters`,
//! `Plant::time_to_limit`) on the study plant under the proposed law: a just-freed
//! limiter a hair outside its limit stays free only while its `E_f` moves inward; the
//! first step after a release is bounded by the time to the next limit.

use dfl_runtime::case::Case;
use dfl_runtime::plant::{KNIFE_EDGE, Law, LimitMode, ModelKind, Plant};
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare};

/// The study plant (op II, proposed law) at its pre-fault point, the E_f rows of the
/// algebraic rates' index, and machine 0's law value there.
fn plant() -> (Plant, Vec<f64>, usize, f64) {
    let case = Case::default_study();
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let spec = SimSpec::new(&case, "II", fault, Law::Proposed, ModelKind::OneAxis);
    let prep = prepare(&case, &spec).unwrap();
    let mut p = build_plant(&prep, &spec).unwrap();
    let y = initial_vector(&prep, &p);
    let ef = p.layout.ef.unwrap() - p.layout.n_diff;
    // The law's value at y (settle from the pre-fault point: every limiter free).
    assert!(!p.settle_limiters(&y));
    let u = p.signals[0].u_law;
    (p, y, ef, u)
}

/// Rates of the algebraic unknowns with machine 0's E_f rate `r` (others 0).
fn rates(p: &Plant, ef: usize, r: f64) -> Vec<f64> {
    let mut v = vec![0.0; p.layout.n - p.layout.n_diff];
    v[ef] = r;
    v
}

#[test]
fn a_knife_edge_release_stays_free_only_while_moving_inward() {
    let (mut p, y, ef, u) = plant();
    let hair = 1e-3 * KNIFE_EDGE * (1.0 + u.abs());
    // Upper limit just below the law's value: a hair outside.
    p.control[0].e_f_max = u - hair;
    // Moving inward (down) fast enough to be back within 1 µs: stays free.
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, -1.0))));
    assert_eq!(p.limiter[0], LimitMode::Free);
    // Moving outward: re-clamped.
    assert!(p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    assert_eq!(p.limiter[0], LimitMode::AtMax);
    // Without the rates: re-clamped.
    p.limiter[0] = LimitMode::Free;
    assert!(p.clamp_free_limiters(&y, None));
    assert_eq!(p.limiter[0], LimitMode::AtMax);
    // Inward but too slow to be back within KNIFE_EDGE_S: re-clamped.
    p.limiter[0] = LimitMode::Free;
    assert!(p.clamp_free_limiters(&y, Some(&rates(&p, ef, -1e-6))));
    // Inward but further out than KNIFE_EDGE: re-clamped.
    p.limiter[0] = LimitMode::Free;
    p.control[0].e_f_max = u - 10.0 * KNIFE_EDGE * (1.0 + u.abs());
    assert!(p.clamp_free_limiters(&y, Some(&rates(&p, ef, -1e6))));
    assert_eq!(p.limiter[0], LimitMode::AtMax);
    // The lower limit, mirrored.
    p.limiter[0] = LimitMode::Free;
    p.control[0].e_f_max = u + 1.0;
    p.control[0].e_f_min = u + hair;
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    assert!(p.clamp_free_limiters(&y, Some(&rates(&p, ef, -1.0))));
    assert_eq!(p.limiter[0], LimitMode::AtMin);
}

/// Machine 0's limiter events `[upper, lower]` at `y` (the plant's event functions).
fn events(p: &mut Plant, y: &[f64]) -> [f64; 2] {
    use dfl_numerics::radau5::DaeSystem;
    let mut g = vec![0.0; p.n_events()];
    p.events(0.0, y, &mut g).unwrap();
    [g[0], g[1]]
}

/// A limiter left free a hair outside its limit (moving inward) must still see a later
/// outward turn: its event function starts inside (the threshold moved out by twice the
/// excess), not on the wrong side where the crossing could never be found (the law
/// would then drive E_f through the limit unseen: WSCC 9, two-axis, proposed law, with
/// a first step capped at 7.4e-8 s, ran E_f_1 to -212 and the step size to underflow).
#[test]
fn a_knife_edge_release_keeps_its_event_armed() {
    let (mut p, y, ef, u) = plant();
    // The event functions read the unknown E_f, equal to the law's value only at a
    // consistent point; here (the pre-fault vector) they differ, as they do by the
    // consistency tolerance after a restart.
    let e_f = y[p.layout.ef.unwrap()];
    let shift = |excess: f64, limit: f64| 2.0 * excess + 4.0 * f64::EPSILON * (1.0 + limit.abs());
    let hair = 1e-3 * KNIFE_EDGE * (1.0 + u.abs());
    p.control[0].e_f_max = u + 1.0;
    // The lower limit a hair above the law's value: free, moving up (inward).
    let lo_lim = u + hair;
    p.control[0].e_f_min = lo_lim;
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    assert_eq!(p.limiter[0], LimitMode::Free);
    let [up, lo] = events(&mut p, &y);
    // Unshifted, g_lo = E_f - E_f,min (-hair at a consistent point: the wrong side of a
    // falling event); shifted by twice the larger excess, it starts inside.
    let want = (e_f - lo_lim) + shift(hair.max(lo_lim - e_f), lo_lim);
    assert!(
        lo > 0.0 && (lo - want).abs() < 1e-12,
        "g_lo = {lo}, want {want}"
    );
    assert_eq!(up, e_f - (u + 1.0), "the other limit's event is unchanged");
    // The upper limit, mirrored.
    p.control[0].e_f_min = u - 1.0;
    let up_lim = u - hair;
    p.control[0].e_f_max = up_lim;
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, -1.0))));
    let [up, lo] = events(&mut p, &y);
    let want = (e_f - up_lim) - shift(hair.max(e_f - up_lim), up_lim);
    assert!(
        up < 0.0 && (up - want).abs() < 1e-12,
        "g_up = {up}, want {want}"
    );
    assert_eq!(lo, e_f - (u - 1.0));
    // A re-clamp, or a later switch, drops the shift.
    assert!(p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    assert_eq!(p.limiter[0], LimitMode::AtMax);
    p.control[0].e_f_max = u + 1.0;
    p.limiter[0] = LimitMode::Free;
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    assert_eq!(events(&mut p, &y), [e_f - (u + 1.0), e_f - (u - 1.0)]);
    p.control[0].e_f_min = lo_lim;
    assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 1.0))));
    p.switch_limiter(1);
    assert_eq!(p.limiter[0], LimitMode::AtMin);
    p.limiter[0] = LimitMode::Free;
    assert_eq!(
        events(&mut p, &y)[1],
        e_f - lo_lim,
        "switched: no shift left"
    );
}

/// The law inside its limits but the unknown E_f (what the events read) on or a hair
/// beyond one, as after a consistent restart to the solve's tolerance (WSCC 9, two-axis,
/// proposed law: law -2.9999999999995, E_f -3.0000000000000018 at E_f,min = -3): the
/// limiter stays free and its event starts armed, strictly inside.
#[test]
fn a_free_limiter_whose_e_f_sits_on_its_limit_is_armed() {
    let (mut p, y, ef, u) = plant();
    let e_f = y[p.layout.ef.unwrap()];
    assert!(u != e_f, "the fixture needs E_f apart from the law's value");
    for excess in [0.0, 1e-12] {
        p.limiter[0] = LimitMode::Free;
        if u > e_f {
            // E_f at or below the lower limit, the law above it.
            p.control[0].e_f_max = u + 1.0;
            p.control[0].e_f_min = e_f + excess;
            assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 0.0))));
            assert_eq!(p.limiter[0], LimitMode::Free);
            let lo = events(&mut p, &y)[1];
            assert!(lo > 0.0, "excess {excess}: g_lo = {lo}");
        } else {
            p.control[0].e_f_min = u - 1.0;
            p.control[0].e_f_max = e_f - excess;
            assert!(!p.clamp_free_limiters(&y, Some(&rates(&p, ef, 0.0))));
            assert_eq!(p.limiter[0], LimitMode::Free);
            let up = events(&mut p, &y)[0];
            assert!(up < 0.0, "excess {excess}: g_up = {up}");
        }
    }
}

#[test]
fn time_to_limit_is_the_distance_over_the_rate_of_the_free_limiters() {
    let (mut p, y, ef, _) = plant();
    let e = y[p.layout.ef.unwrap()];
    let (lo, hi) = (p.control[0].e_f_min, p.control[0].e_f_max);
    // Only machine 0 moves.
    let t_up = p.time_to_limit(&y, &rates(&p, ef, 2.0)).unwrap();
    assert!((t_up - (hi - e) / 2.0).abs() <= 1e-12 * t_up, "{t_up}");
    let t_down = p.time_to_limit(&y, &rates(&p, ef, -4.0)).unwrap();
    assert!(
        (t_down - (e - lo) / 4.0).abs() <= 1e-12 * t_down,
        "{t_down}"
    );
    assert_eq!(p.time_to_limit(&y, &rates(&p, ef, 0.0)), None);
    // A limiter on a limit does not move.
    p.limiter[0] = LimitMode::AtMax;
    assert_eq!(p.time_to_limit(&y, &rates(&p, ef, 2.0)), None);
}
