//! The integration method of a run ([`Method`], `--method`) and the workspace the
//! scenario runner drives ([`Integrator`]): Radau IIA (the reference), the Rosenbrock
//! method Rodas5P or the variable-order BDF/NDF, all from `dfl_numerics` with the same
//! problem class, output grid, event and restart semantics; by default ([`Method::Auto`])
//! the BDF on a sparse system without events, Radau IIA otherwise.

use dfl_numerics::bdf::Bdf;
use dfl_numerics::rodas::Rodas5P;
use dfl_numerics::{
    ConsistencyOptions, Control, DaeSystem, EventInfo, IntegratorError, Options, Outcome,
    OutputGrid, Radau5, Stats, Stepper, Timings,
};

/// Integration method.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// By the system: the BDF when its Jacobian is sparse (the unreduced network form)
    /// and nothing in it switches (no events: no law, no limited control component),
    /// where one real iteration matrix per factorization (Radau IIA factors a real and a
    /// complex one) and one solve per Newton iteration make it faster at the same
    /// accuracy; Radau IIA otherwise (docs/numerics.md, "Choosing an integrator"). The
    /// default.
    #[default]
    Auto,
    /// 3-stage Radau IIA, order 5, simplified Newton with Jacobian reuse (the reference).
    Radau5,
    /// Rodas5P, 8-stage linearly implicit Rosenbrock method, order 5(4): one Jacobian
    /// and one LU per step, no Newton iteration.
    #[value(name = "rodas5p")]
    #[serde(rename = "rodas5p")]
    Rodas5P,
    /// Variable-step, variable-order (1-5) BDF/NDF (Shampine & Reichelt, `ode15s`):
    /// simplified Newton with the Jacobian and LU kept across steps.
    Bdf,
}

impl Method {
    /// Name as used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Radau5 => "radau5",
            Method::Rodas5P => "rodas5p",
            Method::Bdf => "bdf",
        }
    }
    /// The methods that integrate, in command-line order ([`Method::Auto`] picks one).
    pub const ALL: [Method; 3] = [Method::Radau5, Method::Rodas5P, Method::Bdf];

    /// Every name `--method` takes: `auto`, then [`Method::ALL`].
    pub const CHOICES: [Method; 4] = [Method::Auto, Method::Radau5, Method::Rodas5P, Method::Bdf];

    /// The method of a name ([`Method::name`], `auto` included); `None` for any other.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::CHOICES.into_iter().find(|m| m.name() == name)
    }

    /// The method that integrates a system whose Jacobian is `sparse` (or dense) and
    /// that has `events` (or none): [`Method::Auto`] resolved, any other method itself.
    pub fn resolve(self, sparse: bool, events: bool) -> Method {
        match self {
            Method::Auto if sparse && !events => Method::Bdf,
            Method::Auto => Method::Radau5,
            m => m,
        }
    }
}

/// An integrator workspace of any method: the method's workspace behind
/// [`dfl_numerics::Stepper`], so that every operation goes through the trait.
#[derive(Debug, Clone)]
pub struct Integrator {
    method: Method,
    stepper: Box<dyn Stepper>,
}

impl Method {
    /// A workspace of this method for `n` unknowns, the first `n_diff` differential.
    fn workspace(
        self,
        n: usize,
        n_diff: usize,
        opts: Options,
    ) -> Result<Box<dyn Stepper>, IntegratorError> {
        Ok(match self.resolve(false, true) {
            Method::Radau5 | Method::Auto => Box::new(Radau5::new(n, n_diff, opts)?),
            Method::Rodas5P => Box::new(Rodas5P::new(n, n_diff, opts)?),
            Method::Bdf => Box::new(Bdf::new(n, n_diff, opts)?),
        })
    }
}

impl Integrator {
    /// A workspace of `method` for `n` unknowns, the first `n_diff` differential.
    /// [`Method::Auto`] is taken as Radau IIA: resolve it first ([`Method::resolve`])
    /// for the system at hand.
    pub fn new(
        method: Method,
        n: usize,
        n_diff: usize,
        opts: Options,
    ) -> Result<Self, IntegratorError> {
        let method = method.resolve(false, true);
        Ok(Integrator {
            method,
            stepper: method.workspace(n, n_diff, opts)?,
        })
    }

    /// The method that integrates (never [`Method::Auto`]).
    pub fn method(&self) -> Method {
        self.method
    }

    /// [`Stepper::integrate`]: from `t0` to exactly `t_end`.
    pub fn integrate<S, O>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y: &mut [f64],
        t_end: f64,
        grid: &mut OutputGrid,
        mut out: O,
    ) -> Result<Outcome, IntegratorError>
    where
        S: DaeSystem,
        O: FnMut(f64, &[f64]) -> Control,
    {
        self.stepper.integrate(sys, t0, y, t_end, grid, &mut out)
    }

    /// Consistent algebraic unknowns at `t` (the same Newton iteration for every method).
    pub fn solve_algebraic<S: DaeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &mut [f64],
        opts: &ConsistencyOptions,
    ) -> Result<usize, IntegratorError> {
        self.stepper.solve_algebraic(sys, t, y, opts)
    }

    /// [`Radau5::reuse_restart_jacobian`]; the Rosenbrock method evaluates a Jacobian
    /// every step anyway, the BDF one at the start of each call (false: nothing reused).
    pub fn reuse_restart_jacobian(&mut self) -> bool {
        self.stepper.reuse_restart_jacobian()
    }

    /// [`Radau5::algebraic_rates`]; `Ok(false)` (not available) with Rodas5P and BDF.
    pub fn algebraic_rates<S: DaeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<bool, IntegratorError> {
        self.stepper.algebraic_rates(sys, t, y, out)
    }

    pub fn fired_events(&self) -> &[EventInfo] {
        self.stepper.fired_events()
    }

    pub fn suggested_step(&self) -> Option<f64> {
        self.stepper.suggested_step()
    }

    pub fn set_initial_step(&mut self, h0: Option<f64>) {
        self.stepper.set_initial_step(h0)
    }

    /// Time the factorizations, solves and event location ([`Stepper::set_timing`]).
    pub fn set_timing(&mut self, on: bool) {
        self.stepper.set_timing(on)
    }

    /// The totals timed since [`Integrator::set_timing`].
    pub fn timings(&self) -> Timings {
        self.stepper.timings()
    }

    pub fn stats(&self) -> Stats {
        self.stepper.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::Method;

    #[test]
    fn names_round_trip() {
        for m in Method::CHOICES {
            assert_eq!(Method::from_name(m.name()), Some(m));
            let v = <Method as clap::ValueEnum>::to_possible_value(&m).unwrap();
            assert_eq!(v.get_name(), m.name());
            assert_eq!(serde_json::to_value(m).unwrap(), m.name());
        }
        assert_eq!(Method::from_name("bdf"), Some(Method::Bdf));
        assert_eq!(Method::from_name("ode15s"), None);
        assert_eq!(Method::default(), Method::Auto);
    }

    #[test]
    fn auto_is_the_bdf_on_sparse_systems_without_events_and_radau_iia_otherwise() {
        assert_eq!(Method::Auto.resolve(true, false), Method::Bdf);
        assert_eq!(Method::Auto.resolve(true, true), Method::Radau5);
        assert_eq!(Method::Auto.resolve(false, false), Method::Radau5);
        assert_eq!(Method::Auto.resolve(false, true), Method::Radau5);
        for m in Method::ALL {
            for (sparse, events) in [(false, false), (false, true), (true, false), (true, true)] {
                assert_eq!(m.resolve(sparse, events), m);
            }
        }
    }
}
