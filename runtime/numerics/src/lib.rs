//! Numerics: implicit DAE integration and Riccati equations. Knows nothing about power systems.
//!
//! The integrators share one core, and a method file holds its coefficients and its step:
//!
//! * [`problem`] — the problem API every method implements: [`DaeSystem`], [`Options`],
//!   [`OutputGrid`], [`Outcome`], [`EventInfo`], [`Stats`], [`IntegratorError`], and the
//!   semantics of output grids and events across consecutive calls.
//! * [`method`] — [`Stepper`], the trait over the methods (a caller holds a
//!   `Box<dyn Stepper>`).
//! * `init` — the consistent-initialization Newton solve and the algebraic rates, over
//!   the linear solver (dense or sparse), used by every method.
//! * `start` — the start of every `integrate` call: input checks, the grid points at
//!   `t0`, the first step (and Hairer's starting-step heuristic), the step-attempt guard.
//! * `stepsize` — Gustafsson's predictive step-size controller of the one-step methods.
//! * `events` — the event tracker every method uses: test points, sign changes, Illinois
//!   location on the method's continuous extension.
//! * `output` — the end of an accepted step: its output points and how a call ends
//!   (output stop, event, `t_end`).
//! * `linsolve` — the Jacobian and the iteration matrices with their LU, dense
//!   (singleton rows eliminated, `reduced`, `lu`) or sparse ([`refactor_lu`]).
//!
//! The methods, and the rest of the crate:
//!
//! * [`radau5`] — 3-stage Radau IIA (order 5) integrator for semi-explicit
//!   index-1 DAEs `M y' = F(t, y)` with analytic Jacobian, error control and
//!   dense output, after Hairer & Wanner's `RADAU5`.
//! * [`rodas`] — Rodas5P, an 8-stage linearly implicit Rosenbrock method (order
//!   5(4), stiffly accurate) for the same problem class and the same API, with its
//!   own dense output; one Jacobian and one LU per step, no Newton iteration.
//! * [`bdf`] — variable-step, variable-order (1–5) BDF/NDF (Shampine & Reichelt,
//!   `ode15s`; scipy's difference-array form) for the same problem class and API:
//!   simplified Newton with Jacobian and LU reuse across steps.
//! * [`care`] — continuous algebraic Riccati equation by the matrix sign
//!   function, with the LQ gain and closed-loop eigenvalues.
//! * [`sparse`] — the CSC pattern of a sparse Jacobian (the integrator then uses a
//!   sparse LU, [`refactor_lu`], with the ordering and the pivot sequence reused across
//!   steps).
//! * [`refactor_lu`] — the sparse LU of the iteration matrices (real and complex): a
//!   left-looking LU with threshold partial pivoting that keeps its pivot sequence and
//!   the structure of its factors and refactors the values only, the AMD ordering
//!   shared by every solver on a pattern.
//! * [`sparse_lu`] — a real sparse LU on a fixed pattern for callers outside the
//!   integrator (faer's, COLAMD ordering), and the fill-in of its factors.
//! * [`timing`] — optional wall-clock accounting of the integrators' factorizations,
//!   solves and event location (for profiles; off by default).
//! * [`fit`] — least-squares fits of measured series (the exponent of a power law).

pub mod bdf;
pub mod care;
mod events;
pub mod fit;
mod init;
mod linsolve;
mod lu;
pub mod method;
mod output;
pub mod problem;
pub mod radau5;
mod reduced;
pub mod refactor_lu;
pub mod rodas;
pub mod sparse;
pub mod sparse_lu;
mod start;
mod stepsize;
#[cfg(test)]
mod test_rng;
pub mod timing;

pub use bdf::Bdf;
pub use care::{CareError, CareOptions, CareSolution, solve_care, solve_care_with};
pub use method::Stepper;
pub use problem::{
    ConsistencyOptions, Control, DaeSystem, EventInfo, IntegratorError, Options, Outcome,
    OutputGrid, Stats, SystemError, Tolerance,
};
pub use radau5::Radau5;
pub use rodas::Rodas5P;
pub use sparse::SparsePattern;
pub use sparse_lu::{SparseLu, SparseLuError, lu_fill};
pub use timing::Timings;
