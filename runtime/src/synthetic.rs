//! Reproducible synthetic cases: `N` one-axis machines on a meshed network with
//! constant-impedance loads and an infinite bus (`dfl case --synthetic N [--seed S]`).
//!
//! Construction (all random draws from one [`SplitMix64`] stream seeded with `seed`, in
//! a fixed order, so the same `N` and seed give the same case, and the same TOML text):
//!
//! - buses `T1..TN` (terminal), `H1..HN` (HT), `INF` (infinite, 1∠0 p.u.);
//! - transformers `TRi`: `Ti`-`Hi`, `x` uniform in 0.10–0.15, `r = 0`;
//! - lines, each `x` uniform in 0.2–0.6 and `r = x/10`, no charging:
//!   a ring `H1-H2, H2-H3, ..., HN-H1` (for `N >= 3`; for `N = 2` one double-circuit
//!   line `H1-H2`), then random chords between non-adjacent HT buses until the average
//!   HT degree is about 3.5 (fewer when the graph has no room), then `N/10 + 1` ties
//!   `Hk-INF` on evenly spaced HT buses (random offset). For `N = 1` the single tie is
//!   a double circuit so that the fault scenario leaves the machine connected;
//!   with `--topology grid` ([`Topology::Grid`]; `N >= 3`) the ring and chords are
//!   replaced by a lattice: `HT i` at column `i mod c`, row `i div c` with
//!   `c = ceil(sqrt(N))`, a line to the right and one down, and with probability 0.15
//!   the down-right diagonal of the cell (planar, degree at most 6, average about 4.3
//!   for large N); the ties, loads, machines and operating point are drawn as for the
//!   random topology (the same stream, after the lattice's draws);
//! - constant-impedance loads `Li` on each HT bus with probability 0.85 (at least one),
//!   `P` uniform in 0.3–0.8, `Q` in 0.1–0.3 p.u. at 1 p.u. voltage;
//! - machines `Gi` on `Ti`, one-axis, `x_d` 1.6–2.4, `x'_d` 0.25–0.35, `T'_do` 5–8 s,
//!   `H` 3–6 s, `D` 2–5, `k_e = 1`, `x_ad = 1.712` (randomized around the study's data);
//! - operating point `I`: `P_m` drawn in 0.3–0.9 and then scaled so that the total
//!   generation is about the total load plus 3 % losses plus an export of 0.25 p.u. per
//!   tie to the infinite bus (each `P_m` clamped to 0.3–0.9 after scaling); `|V_t|`
//!   uniform in 0.95–1.05;
//! - controller: the gain table with the study's round values `k_delta = -20`,
//!   `k_omega = -8`, `k_p = 60` for every machine, `-3 <= E_f <= 6`;
//! - one fault scenario `ring-1` on the first line (the first ring line when there is a
//!   ring; on the grid the lattice line `H1-H2`, under the same name): `lambda = 0.5`,
//!   `t0 = 0.1 s`, `t1 = 0.2 s` (sequence II);
//! - simulation horizon 5 s, output step 0.01 s; stability limit 180°.
//!
//! Drawn values are rounded to 4 decimals so the TOML is readable.

use crate::case::{
    Bus, BusKind, Case, Controller, ControllerMachine, FaultScenario, GainDesign, Gains,
    InfiniteBus, Line, Load, LoadModel, Machine, MachineSetpoint, ModelKind, OperatingPoint,
    Simulation, Stability, Transformer,
};
use std::collections::BTreeSet;

/// SplitMix64 (Steele, Lea, Flood 2014; the seeding generator of `java.util.SplittableRandom`
/// and of xoshiro): a 64-bit counter advanced by the golden-ratio constant, then mixed.
/// Small, fast, good enough for test data, and fully specified here so the synthetic
/// cases do not depend on any crate's stream.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` (53 random bits).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform integer in `0..n` (`n > 0`; the modulo bias is negligible for small `n`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn r4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// The default seed of `dfl case --synthetic N`.
pub const DEFAULT_SEED: u64 = 1;

/// The HT network of a synthetic case (`dfl case --synthetic N --topology T`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Topology {
    /// A ring and random chords (the default): an expander-like graph, heavy LU fill.
    #[default]
    Random,
    /// A planar lattice with a few local diagonals: bounded degree, the LU fill of a
    /// real transmission grid.
    Grid,
}

impl Topology {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Topology::Random => "random",
            Topology::Grid => "grid",
        }
    }
}

/// Builds the synthetic case of `n` machines (`n >= 1`) from `seed` on the random
/// topology (see the module documentation for the construction).
pub fn synthetic_case(n: usize, seed: u64) -> Case {
    synthetic_case_with(n, seed, Topology::Random)
}

/// Builds the synthetic case of `n` machines (`n >= 1`) from `seed` on `topology`.
pub fn synthetic_case_with(n: usize, seed: u64, topology: Topology) -> Case {
    assert!(n >= 1, "a synthetic case needs at least one machine");
    let mut rng = SplitMix64::new(seed);
    let t = |i: usize| format!("T{}", i + 1);
    let h = |i: usize| format!("H{}", i + 1);
    let inf = "INF".to_string();

    let mut buses: Vec<Bus> = (0..n)
        .map(|i| Bus {
            name: t(i),
            kind: BusKind::Terminal,
            base_kv: None,
            g_shunt_pu: 0.0,
            b_shunt_pu: 0.0,
        })
        .collect();
    buses.extend((0..n).map(|i| Bus {
        name: h(i),
        kind: BusKind::Ht,
        base_kv: None,
        g_shunt_pu: 0.0,
        b_shunt_pu: 0.0,
    }));
    buses.push(Bus {
        name: inf.clone(),
        kind: BusKind::Infinite,
        base_kv: None,
        g_shunt_pu: 0.0,
        b_shunt_pu: 0.0,
    });

    let transformers: Vec<Transformer> = (0..n)
        .map(|i| Transformer {
            name: format!("TR{}", i + 1),
            from: t(i),
            to: h(i),
            x_pu: r4(rng.uniform(0.10, 0.15)),
            r_pu: 0.0,
            b_shunt_pu: 0.0,
            tap_ratio: 1.0,
            phase_shift_deg: 0.0,
            in_service: true,
        })
        .collect();

    let line = |rng: &mut SplitMix64, name: String, from: String, to: String, circuits| {
        let x = r4(rng.uniform(0.2, 0.6));
        Line {
            name,
            from,
            to,
            x_pu: x,
            r_pu: r4(x / 10.0),
            b_shunt_pu: 0.0,
            circuits,
            in_service: true,
        }
    };
    let mut lines = Vec::new();
    // HT-HT edges as (min, max) index pairs.
    let mut edges: BTreeSet<(usize, usize)> = BTreeSet::new();
    let mut add_edge = |rng: &mut SplitMix64, lines: &mut Vec<Line>, a: usize, b: usize, c| {
        let (a, b) = (a.min(b), a.max(b));
        if a != b && edges.insert((a, b)) {
            lines.push(line(rng, format!("{}-{}", h(a), h(b)), h(a), h(b), c));
            true
        } else {
            false
        }
    };
    if topology == Topology::Grid && n >= 3 {
        // Lattice: HT bus i at column i % cols, row i / cols; right and down
        // neighbours, and the down-right diagonal of a cell with probability 0.15 (one
        // diagonal per cell at most: the graph stays planar, degree at most 6).
        let cols = (n as f64).sqrt().ceil() as usize;
        for i in 0..n {
            if (i + 1) % cols != 0 && i + 1 < n {
                add_edge(&mut rng, &mut lines, i, i + 1, 1);
            }
            if i + cols < n {
                add_edge(&mut rng, &mut lines, i, i + cols, 1);
            }
            if (i + 1) % cols != 0 && i + cols + 1 < n && rng.next_f64() < 0.15 {
                add_edge(&mut rng, &mut lines, i, i + cols + 1, 1);
            }
        }
    } else if n == 2 {
        // Ring.
        add_edge(&mut rng, &mut lines, 0, 1, 2);
    } else if n >= 3 {
        for i in 0..n {
            add_edge(&mut rng, &mut lines, i, (i + 1) % n, 1);
        }
    }
    // Chords: average degree ~3.5, i.e. about 0.75 n chords on top of the ring.
    if n >= 4 && topology == Topology::Random {
        let target = (3 * n).div_ceil(4);
        let mut added = 0;
        let mut attempts = 0;
        while added < target && attempts < 100 * target {
            attempts += 1;
            let a = rng.below(n);
            let b = rng.below(n);
            let d = a.abs_diff(b);
            if d <= 1 || d == n - 1 {
                continue; // same bus or ring neighbours
            }
            if add_edge(&mut rng, &mut lines, a, b, 1) {
                added += 1;
            }
        }
    }
    // Ties to the infinite bus, evenly spaced with a random offset.
    let n_ties = n / 10 + 1;
    let offset = rng.below(n);
    let mut tied = BTreeSet::new();
    for k in 0..n_ties {
        let i = (offset + k * n / n_ties) % n;
        if tied.insert(i) {
            let circuits = if n == 1 { 2 } else { 1 };
            lines.push(line(
                &mut rng,
                format!("{}-INF", h(i)),
                h(i),
                inf.clone(),
                circuits,
            ));
        }
    }

    // Loads.
    let mut loads = Vec::new();
    for i in 0..n {
        let has = rng.next_f64() < 0.85;
        let p = r4(rng.uniform(0.3, 0.8));
        let q = r4(rng.uniform(0.1, 0.3));
        if has || (i == n - 1 && loads.is_empty()) {
            loads.push(Load {
                name: Some(format!("L{}", i + 1)),
                bus: h(i),
                p_pu: p,
                q_pu: q,
                model: LoadModel::Impedance,
            });
        }
    }

    // Machines.
    let machines: Vec<Machine> = (0..n)
        .map(|i| Machine {
            name: format!("G{}", i + 1),
            bus: t(i),
            model: ModelKind::OneAxis,
            x_d_pu: r4(rng.uniform(1.6, 2.4)),
            x_d_prime_pu: r4(rng.uniform(0.25, 0.35)),
            r_a_pu: 0.0,
            x_q_pu: None,
            x_q_prime_pu: None,
            t_do_prime_s: r4(rng.uniform(5.0, 8.0)),
            t_qo_prime_s: None,
            h_s: r4(rng.uniform(3.0, 6.0)),
            d_pu: r4(rng.uniform(2.0, 5.0)),
            k_e: 1.0,
            x_d_dprime_pu: None,
            x_l_pu: None,
            t_do_dprime_s: None,
            t_qo_dprime_s: None,
            s_1_0: None,
            s_1_2: None,
            x_ad_pu: Some(1.712),
            mva_base: None,
            exciter: None,
            governor: None,
            q_max_mvar: None,
            q_min_mvar: None,
            stabilizer: None,
        })
        .collect();

    // Operating point I.
    let raw: Vec<(f64, f64)> = (0..n)
        .map(|_| (rng.uniform(0.3, 0.9), rng.uniform(0.95, 1.05)))
        .collect();
    let load_p: f64 = loads.iter().map(|l| l.p_pu).sum();
    let target = 1.03 * load_p + 0.25 * tied.len() as f64;
    let raw_sum: f64 = raw.iter().map(|r| r.0).sum();
    let scale = target / raw_sum;
    let op = OperatingPoint {
        name: "I".into(),
        description: format!(
            "synthetic: P_m scaled by {:.4} to the load {:.4} p.u. + 3 % + 0.25 p.u. export per tie",
            scale, load_p
        ),
        machines: machines
            .iter()
            .zip(&raw)
            .map(|(m, &(p, v))| MachineSetpoint {
                machine: m.name.clone(),
                p_m_pu: r4((p * scale).clamp(0.3, 0.9)),
                v_t_pu: r4(v),
                delta_deg: None,
                q_pu: None,
            })
            .collect(),
    };

    let controller = Controller {
        e_f_min: -3.0,
        e_f_max: 6.0,
        design: GainDesign::Table,
        machines: machines
            .iter()
            .map(|m| ControllerMachine {
                machine: m.name.clone(),
                gains: Some(Gains {
                    k_delta: -20.0,
                    k_omega: -8.0,
                    k_p: 60.0,
                }),
                lq: None,
                e_f_min: None,
                e_f_max: None,
            })
            .collect(),
    };

    let fault = FaultScenario {
        name: "ring-1".into(),
        description: "bolted fault mid-way on the first ring line, opened at t1 (sequence II)"
            .into(),
        operating_point: Some("I".into()),
        line: lines[0].name.clone(),
        circuit: 1,
        lambda: 0.5,
        t0_s: 0.1,
        t1_s: 0.2,
        t2_s: None,
    };

    let (name, flag, mesh) = match topology {
        Topology::Random => (
            format!("synthetic-{n}-seed-{seed}"),
            String::new(),
            "meshed HT network",
        ),
        Topology::Grid => (
            format!("synthetic-grid-{n}-seed-{seed}"),
            " --topology grid".to_string(),
            "lattice HT network",
        ),
    };
    Case {
        name,
        description: format!(
            "synthetic case (dfl case --synthetic {n} --seed {seed}{flag}): {n} one-axis machines, \
             {mesh} with {} lines, {} tie(s) to the infinite bus, {} constant-impedance loads",
            lines.len(),
            tied.len(),
            loads.len()
        ),
        base_mva: 100.0,
        frequency_hz: Some(50.0),
        omega_0_rad_s: Some(314.159),
        buses,
        lines,
        transformers,
        loads,
        machines,
        infinite_bus: Some(InfiniteBus {
            bus: inf,
            v_pu: 1.0,
            angle_deg: 0.0,
        }),
        slack: None,
        operating_points: vec![op],
        controller,
        faults: vec![fault],
        disturbances: Vec::new(),
        simulation: Simulation {
            t_end_s: 5.0,
            out_step_s: 0.01,
        },
        stability: Stability {
            max_separation_deg: 180.0,
            include_infinite_bus: true,
        },
    }
}

/// The synthetic case as TOML text, with a header comment naming how it was made.
pub fn synthetic_toml(n: usize, seed: u64) -> Result<String, toml::ser::Error> {
    synthetic_toml_with(n, seed, Topology::Random)
}

/// [`synthetic_toml`] on `topology`.
pub fn synthetic_toml_with(
    n: usize,
    seed: u64,
    topology: Topology,
) -> Result<String, toml::ser::Error> {
    let case = synthetic_case_with(n, seed, topology);
    let body = toml::to_string(&case)?;
    let flag = match topology {
        Topology::Random => String::new(),
        Topology::Grid => " --topology grid".to_string(),
    };
    Ok(format!(
        "# Synthetic case generated by `dfl case --synthetic {n} --seed {seed}{flag}` \
         (runtime/src/synthetic.rs, SplitMix64).\n\n{body}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init;

    #[test]
    fn splitmix64_reference_values() {
        // Reference outputs of SplitMix64 seeded with 1234567 (from the published C code).
        let mut r = SplitMix64::new(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
    }

    #[test]
    fn deterministic() {
        for n in [1, 2, 3, 10] {
            assert_eq!(synthetic_toml(n, 7).unwrap(), synthetic_toml(n, 7).unwrap());
            assert_ne!(synthetic_toml(n, 7).unwrap(), synthetic_toml(n, 8).unwrap());
        }
    }

    #[test]
    fn validates_and_round_trips() {
        for n in [1, 2, 3, 4, 10, 30] {
            let text = synthetic_toml(n, 3).unwrap();
            let parsed = Case::from_toml_str(&text).unwrap();
            parsed.validate().unwrap();
            assert_eq!(parsed, synthetic_case(n, 3));
            assert_eq!(parsed.machines.len(), n);
        }
    }

    #[test]
    fn mesh_degree() {
        let c = synthetic_case(30, 1);
        let ht_lines = c.lines.iter().filter(|l| l.to != "INF").count();
        let avg = 2.0 * ht_lines as f64 / 30.0;
        assert!((3.0..=4.0).contains(&avg), "{avg}");
        assert_eq!(c.lines.iter().filter(|l| l.to == "INF").count(), 4);
    }

    /// The lattice: bounded degree, planar by Euler's bound, connected (its load flow
    /// converges), and a different network from the random one.
    #[test]
    fn grid_topology() {
        for n in [3, 10, 30, 100, 300] {
            let c = synthetic_case_with(n, DEFAULT_SEED, Topology::Grid);
            c.validate().unwrap();
            let ht: Vec<&Line> = c.lines.iter().filter(|l| l.to != "INF").collect();
            let mut degree = std::collections::HashMap::new();
            for l in &ht {
                *degree.entry(&l.from).or_insert(0usize) += 1;
                *degree.entry(&l.to).or_insert(0usize) += 1;
            }
            assert!(degree.values().all(|&d| d <= 6), "N = {n}");
            assert!(
                ht.len() <= 3 * n - 6 || n < 3,
                "N = {n}: {} lines",
                ht.len()
            );
            if n >= 100 {
                let avg = 2.0 * ht.len() as f64 / n as f64;
                assert!((3.5..=4.8).contains(&avg), "N = {n}: {avg}");
            }
            assert_ne!(c, synthetic_case(n, DEFAULT_SEED));
            if n > 100 {
                continue; // the TOML round trip of 1000 machines is slow in debug
            }
            let text = synthetic_toml_with(n, 3, Topology::Grid).unwrap();
            assert!(text.contains("--topology grid"));
            assert_eq!(
                Case::from_toml_str(&text).unwrap(),
                synthetic_case_with(n, 3, Topology::Grid)
            );
        }
        for n in [3, 10, 30] {
            let c = synthetic_case_with(n, DEFAULT_SEED, Topology::Grid);
            let eq = init::initialize(&c, "I").unwrap_or_else(|e| panic!("N = {n}: {e}"));
            assert_eq!(eq.machines.len(), n);
        }
    }

    #[test]
    fn load_flow_converges() {
        for n in [1, 2, 3, 10] {
            let c = synthetic_case(n, DEFAULT_SEED);
            let eq = init::initialize(&c, "I").unwrap_or_else(|e| panic!("N = {n}: {e}"));
            assert_eq!(eq.machines.len(), n);
        }
    }

    #[test]
    fn fault_scenario_simulates() {
        use crate::case::ModelKind;
        use crate::models::Law;
        use crate::scenario::{SimSpec, simulate};
        for n in [1, 2, 3] {
            let c = synthetic_case(n, DEFAULT_SEED);
            let mut spec =
                SimSpec::new(&c, "I", c.faults[0].clone(), Law::None, ModelKind::OneAxis);
            spec.t_end = 1.0;
            let r = simulate(&c, &spec).unwrap_or_else(|e| panic!("N = {n}: {e}"));
            assert!(r.max_separation_deg.is_finite());
        }
    }
}
