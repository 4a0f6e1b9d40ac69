//! The rules a fault's data obey, in one place: `0 <= t0 < t1 < t2` (all finite; `t2`
//! only for a reclosing sequence), `0 <= lambda <= 1`, and a horizon after `t0`. The case
//! check and the front door ([`crate::study::validate`]) call [`violations`] and differ
//! only in how they name the data (`faults[2].t1_s`, `t1` in Python, `--t1`).

/// One datum of a fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultDatum {
    /// Fault inception time.
    T0,
    /// Clearing time.
    T1,
    /// Reclosing time.
    T2,
    /// Fault location along the circuit.
    Lambda,
    /// End of the simulation.
    Horizon,
}

/// A datum that breaks a rule: which one, its value and the rule (a sentence that names
/// the other data the way the caller does).
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    pub datum: FaultDatum,
    pub value: f64,
    pub rule: String,
}

/// Every rule the fault data break, in the order t0, t1, t2, lambda, horizon.
/// `name` gives the caller's name of a datum; `t_end` is checked when given.
pub fn violations(
    t0: f64,
    t1: f64,
    t2: Option<f64>,
    lambda: f64,
    t_end: Option<f64>,
    name: impl Fn(FaultDatum) -> String,
) -> Vec<Violation> {
    use FaultDatum::*;
    let mut v = Vec::new();
    let mut push = |datum, value, rule: String| v.push(Violation { datum, value, rule });
    if !(t0 >= 0.0 && t0.is_finite()) {
        push(
            T0,
            t0,
            "the fault inception time must be finite and >= 0 (s)".into(),
        );
    }
    if !(t1 > t0 && t1.is_finite()) {
        push(
            T1,
            t1,
            format!(
                "the clearing time must be after the fault inception {} = {t0} (s)",
                name(T0)
            ),
        );
    }
    if let Some(t2) = t2
        && !(t2 > t1 && t2.is_finite())
    {
        push(
            T2,
            t2,
            format!(
                "the reclosing time must be after the clearing time {} = {t1} (s)",
                name(T1)
            ),
        );
    }
    if !(0.0..=1.0).contains(&lambda) {
        push(
            Lambda,
            lambda,
            "the fault location must be in [0, 1] (fraction of the circuit from its from-bus)"
                .into(),
        );
    }
    if let Some(t_end) = t_end
        && !(t_end > t0 && t_end.is_finite())
    {
        push(
            Horizon,
            t_end,
            format!(
                "the horizon must be after the fault inception {} = {t0} (s)",
                name(T0)
            ),
        );
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(d: FaultDatum) -> String {
        format!("{d:?}")
    }

    #[test]
    fn each_rule_names_its_datum() {
        assert!(violations(0.1, 0.2, Some(0.3), 0.5, Some(5.0), plain).is_empty());
        let data = |v: Vec<Violation>| v.iter().map(|x| x.datum).collect::<Vec<_>>();
        use FaultDatum::*;
        assert_eq!(data(violations(-1.0, 0.2, None, 0.5, None, plain)), [T0]);
        assert_eq!(data(violations(0.1, 0.1, None, 0.5, None, plain)), [T1]);
        assert_eq!(
            data(violations(0.1, f64::INFINITY, None, 0.5, None, plain)),
            [T1]
        );
        assert_eq!(
            data(violations(0.1, 0.2, Some(0.2), 0.5, None, plain)),
            [T2]
        );
        assert_eq!(
            data(violations(0.1, 0.2, None, f64::NAN, None, plain)),
            [Lambda]
        );
        assert_eq!(
            data(violations(0.1, 0.2, None, 0.5, Some(0.1), plain)),
            [Horizon]
        );
        let v = violations(0.1, 0.05, None, 0.5, None, |_| "--t0".into());
        assert!(v[0].rule.contains("--t0 = 0.1"), "{}", v[0].rule);
    }
}
