//! `dfl design`: LQ weights for the multimachine closed loop.
//!
//! Each machine keeps its decentralized LQ gains, designed on its own DFL-compensated
//! chain (4.11)-(4.13) from weights `Q = diag(q)`, `R = r` ([`crate::controller`]); the
//! design chooses the weights, common to every machine, that raise the smallest damping
//! ratio of the electromechanical modes of the whole closed loop, linearized at an
//! equilibrium with the law in the loop ([`crate::eig`]), to the target, and among
//! those that reach it the ones closest to the case's own. The search is a coordinate
//! search on `log10 q` (three coordinates, `r = 1`: only the ratios matter), from the
//! case's own weights, halving its step when no coordinate move improves, until the
//! step is below a twentieth of a decade or the evaluation budget is spent, each weight
//! within [`WEIGHT_RANGE`]. A design
//! that misses the target says which mode limits it.
//!
//! Why common weights and a search rather than LQ on the multimachine linear model: the
//! laws are decentralized (each machine measures only its own quantities), and the
//! multimachine model's couplings are what the per-machine design leaves out; keeping
//! the per-machine structure keeps what the laws can implement, and judging the weights
//! on the full closed loop puts the couplings back where the decision is made.

use crate::case::{ControllerMachine, GainDesign, LqWeights};
use crate::controller::lq_design;
use crate::eig::{self, EigStage, Mode};
use crate::error::{Error, Result};
use crate::scenario::{Prepared, SimSpec};

/// Participation share of the rotor angles and speeds above which a mode counts as
/// electromechanical.
pub const EM_SHARE: f64 = 0.2;

/// The range of each weight `q` (`r = 1`): wide enough for every shipped case's
/// design, narrow enough that the gains stay those of a field voltage with limits
/// (`k_delta` up to about `sqrt(1e5)`, some fourteen times the seed's).
pub const WEIGHT_RANGE: [f64; 2] = [1e-4, 1e5];

/// Evaluations (closed-loop eigenvalue problems, one per law) a design spends at most
/// by default.
pub const MAX_EVALUATIONS: usize = 120;

/// The closed loop's spectrum as the design judges it.
#[derive(Clone, Debug)]
pub struct Judged {
    /// The electromechanical modes (upper half plane), least damped first.
    pub em_modes: Vec<Mode>,
    /// The rightmost eigenvalue's real part other than the common rotation.
    pub max_real: f64,
    /// The smallest damping ratio of the electromechanical modes (`-inf` when the
    /// closed loop has an unstable real mode, 1 when none oscillates).
    pub min_damping: f64,
}

/// A finished design.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The weights `q` (with `r = 1`) of every machine.
    pub q: [f64; 3],
    pub before: Judged,
    pub after: Judged,
    /// Whether `after.min_damping` reaches the target.
    pub reached: bool,
    pub evaluations: usize,
    /// The controller table (the case's limits, `design = "lq"`, the weights).
    pub controller: crate::case::Controller,
}

/// Judge a spectrum: its electromechanical modes (participation of the `delta_*` and
/// `omega_dev_*` states at least [`EM_SHARE`]) and stability.
pub fn judge(modes: &[Mode], state_names: &[String]) -> Judged {
    let em_state: Vec<bool> = state_names
        .iter()
        .map(|n| n.starts_with("delta_") || n.starts_with("omega_dev_"))
        .collect();
    let scale = modes
        .iter()
        .map(|m| m.eigenvalue.norm())
        .fold(1.0, f64::max);
    let nonzero = |m: &&Mode| m.eigenvalue.norm() > eig::ZERO_EIGENVALUE * scale;
    let max_real = modes
        .iter()
        .filter(nonzero)
        .map(|m| m.eigenvalue.re)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut em_modes: Vec<Mode> = modes
        .iter()
        .filter(nonzero)
        .filter(|m| m.eigenvalue.im > 1e-6)
        .filter(|m| {
            let share: f64 = m
                .participation
                .iter()
                .zip(&em_state)
                .filter(|(_, e)| **e)
                .map(|(p, _)| p)
                .sum();
            share >= EM_SHARE
        })
        .cloned()
        .collect();
    em_modes.sort_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio));
    // No oscillatory electromechanical mode: every one is overdamped.
    let mut min_damping = em_modes.first().map_or(1.0, |m| m.damping_ratio);
    if max_real > 0.0 && em_modes.iter().all(|m| m.eigenvalue.re <= 0.0) {
        // An unstable real (or non-electromechanical) mode: worse than any damping.
        min_damping = f64::NEG_INFINITY;
    }
    Judged {
        em_modes,
        max_real,
        min_damping,
    }
}

/// The closed loops of `specs` (one per law, each prepared in `preps`) with weights `q`
/// (`r = 1`) on every machine, judged together: the worst law's damping and stability.
fn evaluate(preps: &[Prepared], specs: &[SimSpec], stage: EigStage, q: [f64; 3]) -> Result<Judged> {
    // The gains depend on the machines' data and the weights only, not on the law.
    let case = &preps
        .first()
        .ok_or_else(|| Error::BadInput("a design needs at least one law".into()))?
        .case;
    let gains = (0..case.machines.len())
        .map(|i| lq_design(case, i, q, 1.0).map(|d| d.k).map_err(Error::from))
        .collect::<Result<Vec<_>>>()?;
    let mut worst: Option<Judged> = None;
    for (prep, spec) in preps.iter().zip(specs) {
        let mut spec = spec.clone();
        spec.gains = Some(gains.clone());
        let an = eig::analyze_prepared(prep, &spec, stage)?;
        let j = judge(&an.modes, &an.state_names);
        worst = Some(match worst {
            None => j,
            Some(w) => {
                let max_real = w.max_real.max(j.max_real);
                let mut keep = if j.min_damping < w.min_damping { j } else { w };
                keep.max_real = max_real;
                keep
            }
        });
    }
    worst.ok_or_else(|| Error::BadInput("a design needs at least one law".into()))
}

/// Order of two candidates (larger is better): the damping ratio up to the target
/// first, then the distance in `log10 q` from the case's own weights (smaller is
/// better), so that among the weights that reach the target the ones closest to the
/// case's win, not stiffer gains than the target needs.
fn score(j: &Judged, x: &[f64; 3], x0: &[f64; 3], target: f64) -> (f64, f64) {
    let dist = x
        .iter()
        .zip(x0)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    (j.min_damping.min(target), -dist)
}

fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 > b.0 + 1e-9 || (a.0 >= b.0 - 1e-9 && a.1 > b.1 + 1e-9)
}

/// Design the weights for `specs` (one per law, on one case and plant; each prepared in
/// `preps`) at the `stage` equilibrium, aiming at `min_damping` for every law at once,
/// in at most `max_evaluations` closed-loop evaluations (the case's weights count as
/// one).
pub fn design(
    preps: &[Prepared],
    specs: &[SimSpec],
    stage: EigStage,
    min_damping: f64,
    max_evaluations: usize,
) -> Result<Outcome> {
    let case = &preps
        .first()
        .ok_or_else(|| Error::BadInput("a design needs at least one law".into()))?
        .case;
    let start = case
        .machines
        .first()
        .and_then(|m| case.controller.machine(&m.name))
        .and_then(|c| c.lq)
        .filter(|w| w.r > 0.0 && w.q.iter().all(|v| *v > 0.0))
        .map_or([500.0, 10.0, 1.0], |w| w.q.map(|v| v / w.r));
    let x0 = start.map(f64::log10);
    let mut x = x0;
    let before = evaluate(preps, specs, stage, start)?;
    let mut best = before.clone();
    let mut evaluations = 1;
    let mut step = 1.0;
    while step >= 0.05 && evaluations < max_evaluations {
        let mut moved = false;
        for c in 0..3 {
            for dir in [1.0, -1.0] {
                if evaluations >= max_evaluations {
                    break;
                }
                let mut t = x;
                t[c] = (t[c] + dir * step).clamp(WEIGHT_RANGE[0].log10(), WEIGHT_RANGE[1].log10());
                if t[c] == x[c] {
                    continue;
                }
                evaluations += 1;
                // A weight vector whose closed loop cannot be analyzed (no equilibrium,
                // a CARE failure) is not a move.
                let Ok(j) = evaluate(preps, specs, stage, t.map(|v| 10f64.powf(v))) else {
                    continue;
                };
                if better(
                    score(&j, &t, &x0, min_damping),
                    score(&best, &x, &x0, min_damping),
                ) {
                    best = j;
                    x = t;
                    moved = true;
                }
            }
        }
        if !moved {
            step /= 2.0;
        }
    }
    let q = x.map(|v| 10f64.powf(v));
    let mut controller = case.controller.clone();
    controller.design = GainDesign::Lq;
    controller.machines = case
        .machines
        .iter()
        .map(|m| {
            let old = case.controller.machine(&m.name);
            ControllerMachine {
                machine: m.name.clone(),
                gains: None,
                lq: Some(LqWeights { q, r: 1.0 }),
                e_f_min: old.and_then(|c| c.e_f_min),
                e_f_max: old.and_then(|c| c.e_f_max),
            }
        })
        .collect();
    Ok(Outcome {
        q,
        reached: best.min_damping >= min_damping,
        before,
        after: best,
        evaluations,
        controller,
    })
}

/// The controller file of `o`: a comment saying how it was made, then the
/// `[controller]` table (`dfl case import --controller` takes it).
pub fn controller_file(o: &Outcome, command: &str) -> Result<String> {
    #[derive(serde::Serialize)]
    struct File<'a> {
        controller: &'a crate::case::Controller,
    }
    let body = toml::to_string(&File {
        controller: &o.controller,
    })
    .map_err(|e| Error::BadInput(format!("controller table: {e}")))?;
    let fmt = |v: f64| format!("{v:.4}");
    Ok(format!(
        "# Designed by\n#   {command}\n\
         # LQ weights Q = diag({}, {}, {}), R = 1 on [delta - delta_0 (rad), omega_dev (rad/s),\n\
         #   P_e - P_m (p.u.)] for every machine: the smallest damping ratio of the closed loop's\n\
         #   electromechanical modes {} before, {} after ({}).\n\
         # Field-voltage limits: the case's.\n\n{body}",
        fmt(o.q[0]),
        fmt(o.q[1]),
        fmt(o.q[2]),
        fmt(o.before.min_damping),
        fmt(o.after.min_damping),
        if o.reached {
            "target reached"
        } else {
            "target not reached"
        },
    ))
}
