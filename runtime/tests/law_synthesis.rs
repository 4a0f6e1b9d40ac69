//! The law synthesized from each machine model (`--law exact`) against closed forms the
//! seed prints and against its own model:
//! - on the one-axis model it equals the alternative law (4.18) (measured current
//!   rates), and under the existing law's own-frame rate rule the existing law (4.15);
//! - on the two-axis model it equals the proposed law plus the term that law leaves
//!   uncancelled, `-(r + T'_do dr/dt) / I_q` with `r = P_e - E_q I_q = E'_d I_d +
//!   (x'_q - x_d) I_d I_q`, written out here by hand from the two-axis equations;
//! - on GENROU (Kundur's full case, with its governors) the closed loop
//!   `T'_do dP_e/dt = -(P_e - P_m) + v` holds along a simulated fault trajectory, with
//!   `dP_e/dt` from the machine model's own output Jacobian and state derivatives.

use std::path::PathBuf;

use dfl_model_api::{Buf, ControlLaw, LawGains, MachineData, MachineModel, Measurements};
use dfl_runtime::case::{Case, ModelKind};
use dfl_runtime::plant::Law;
use dfl_runtime::scenario::{SimSpec, build_plant, initial_vector, prepare, simulate_plant};

mod common;
use common::check_jacobian;

/// A small deterministic generator (xorshift), uniform in `[lo, hi)`.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random check point: machine data, measurements, gains and a state by name.
struct Point {
    data: MachineData,
    meas: Measurements,
    gains: LawGains,
    delta: f64,
    omega_dev: f64,
    e_q_prime: f64,
    e_d_prime: f64,
}

fn point(r: &mut Rng) -> Point {
    let data = MachineData {
        t_do_prime: r.uniform(2.0, 10.0),
        t_qo_prime: r.uniform(0.2, 1.5),
        x_d: r.uniform(1.0, 2.0),
        x_q: r.uniform(0.8, 1.9),
        x_d_prime: r.uniform(0.15, 0.4),
        x_q_prime: r.uniform(0.2, 0.6),
        k_e: 1.0,
        p_m: r.uniform(0.2, 1.0),
        h: r.uniform(2.0, 8.0),
        d: r.uniform(0.0, 2.0),
        omega_0: 314.159_265_358_979_3,
        ..MachineData::default()
    };
    let meas = Measurements {
        i_d: r.uniform(-1.0, 1.0),
        i_q: r.uniform(0.3, 1.2),
        j_d: r.uniform(-2.0, 2.0),
        j_q: r.uniform(-2.0, 2.0),
        p_e: r.uniform(0.2, 1.0),
        q_e: r.uniform(-0.5, 0.5),
    };
    let gains = LawGains {
        k_delta: r.uniform(-30.0, -5.0),
        k_omega: r.uniform(-10.0, -1.0),
        k_p: r.uniform(1.0, 60.0),
        delta_0: r.uniform(-1.0, 1.0),
    };
    Point {
        data,
        meas,
        gains,
        delta: r.uniform(-1.5, 1.5),
        omega_dev: r.uniform(-3.0, 3.0),
        e_q_prime: r.uniform(0.7, 1.3),
        e_d_prime: r.uniform(-0.4, 0.4),
    }
}

/// Law `L`'s unlimited field voltage at `pt` (its states looked up by name).
fn e_f<L: ControlLaw>(pt: &Point, meas: &Measurements) -> f64 {
    let mut x = <L::X as Buf>::zeros();
    for (v, name) in x.as_mut().iter_mut().zip(L::STATE_NAMES) {
        *v = match *name {
            "delta" => pt.delta,
            "omega_dev" => pt.omega_dev,
            "e_q_prime" => pt.e_q_prime,
            "e_d_prime" => pt.e_d_prime,
            other => panic!("{}: no check value for state {other}", L::GROUP),
        };
    }
    let mut nd = [0.0; 2];
    L::field_voltage(
        &x,
        &L::measurements(meas),
        &L::gains(&pt.gains),
        &L::params(&pt.data),
        &mut nd,
    );
    nd[0] / nd[1]
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs())),
        "{what}: {a} vs {b} (diff {:e})",
        a - b
    );
}

#[test]
fn on_the_one_axis_model_the_synthesized_law_is_the_seeds() {
    use dfl_generated::law_alternative::Alternative;
    use dfl_generated::law_exact_flux_decay::ExactFluxDecay;
    use dfl_generated::law_existing::Existing;
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    for k in 0..500 {
        let mut pt = point(&mut r);
        // One-axis measurements: P_e = E'_q I_q, Q_e = E'_q I_d.
        pt.meas.p_e = pt.e_q_prime * pt.meas.i_q;
        pt.meas.q_e = pt.e_q_prime * pt.meas.i_d;
        close(
            e_f::<ExactFluxDecay>(&pt, &pt.meas),
            e_f::<Alternative>(&pt, &pt.meas),
            &format!("point {k}: exact vs (4.18)"),
        );
        // The existing law's own-frame rate rule: dI_d/dt = I_q omega_dev,
        // dI_q/dt = -(Q_e / E'_q) omega_dev.
        let mut rule = pt.meas;
        rule.j_d = pt.meas.i_q * pt.omega_dev;
        rule.j_q = -(pt.meas.q_e / pt.e_q_prime) * pt.omega_dev;
        close(
            e_f::<ExactFluxDecay>(&pt, &rule),
            e_f::<Existing>(&pt, &pt.meas),
            &format!("point {k}: exact under the rotation rule vs (4.15)"),
        );
    }
}

#[test]
fn on_the_two_axis_model_it_is_the_proposed_law_plus_its_left_over_term() {
    use dfl_generated::law_exact_two_axis::ExactTwoAxis;
    use dfl_generated::law_proposed::Proposed;
    let mut r = Rng(0x2545_f491_4f6c_dd1d);
    for k in 0..500 {
        let mut pt = point(&mut r);
        let (d, m) = (pt.data, pt.meas);
        let (i_d, i_q, j_d, j_q) = (m.i_d, m.i_q, m.j_d, m.j_q);
        // Two-axis P_e = E'_d I_d + E'_q I_q + (x'_q - x'_d) I_d I_q.
        pt.meas.p_e =
            pt.e_d_prime * i_d + pt.e_q_prime * i_q + (d.x_q_prime - d.x_d_prime) * i_d * i_q;
        // r = P_e - E_q I_q, E_q = E'_q + (x_d - x'_d) I_d; T'_qo dE'_d/dt = -E'_d +
        // (x_q - x'_q) I_q.
        let r_left = pt.e_d_prime * i_d + (d.x_q_prime - d.x_d) * i_d * i_q;
        let e_d_dot = (-pt.e_d_prime + (d.x_q - d.x_q_prime) * i_q) / d.t_qo_prime;
        let r_dot =
            e_d_dot * i_d + pt.e_d_prime * j_d + (d.x_q_prime - d.x_d) * (j_d * i_q + i_d * j_q);
        let term = -(r_left + d.t_do_prime * r_dot) / i_q;
        close(
            e_f::<ExactTwoAxis>(&pt, &pt.meas),
            e_f::<Proposed>(&pt, &pt.meas) + term,
            &format!("point {k}: exact vs proposed + its left-over term"),
        );
    }
}

#[test]
fn on_genrou_the_closed_loop_holds_along_a_fault_trajectory() {
    use dfl_generated::genrou::Genrou;
    let case =
        Case::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml"))
            .unwrap();
    assert!(case.machines.iter().all(|m| m.model == ModelKind::Genrou));
    let mut worst = 0.0_f64;
    let mut checked = 0;
    // A bus fault at bus 7 from 0.5 s to 0.6 s; the states after the clearing.
    for t_end in [0.7, 0.9, 1.2, 1.6, 2.5, 4.0] {
        let mut sp = SimSpec::new(
            &case,
            "base",
            bus_fault_scenario("7".into(), Vec::new()),
            Law::Exact,
            None,
        );
        sp.t_end = t_end;
        // The current rates as algebraic unknowns, so that the check reads the ones the
        // law measured.
        sp.rate_form = dfl_runtime::plant::RateForm::Implicit;
        let prep = prepare(&case, &sp).unwrap();
        let plant = build_plant(&prep, &sp).unwrap();
        assert!(plant.has_components(), "the governors stay");
        let y0 = initial_vector(&prep, &plant);
        let (res, y) = simulate_plant(&prep, &sp, plant, y0).unwrap();
        assert!(res.stable);
        // A fresh plant in the post-fault network at the end point.
        let mut plant = build_plant(&prep, &sp).unwrap();
        let (_, g, b) = prep.stages.last().unwrap();
        plant.set_network(g, b);
        let n = plant.n();
        let mut f = vec![0.0; n];
        plant.eval(&y, &mut f, None);
        // E_f at the law's value (what the law commands at this state and these
        // measurements), then the state derivatives with it.
        let eo = plant.layout.ef.unwrap();
        let mut y_law = y.clone();
        for i in 0..plant.layout.n_machines {
            y_law[eo + i] = plant.signals[i].u_law;
        }
        plant.eval(&y_law, &mut f, None);
        let ro = plant.layout.rates.expect("implicit current rates");
        let w = plant
            .law_reference()
            .expect("no infinite bus: centre of inertia")
            .to_vec();
        let (mut d_coi, mut w_coi) = (0.0, 0.0);
        for (i, wi) in w.iter().enumerate() {
            d_coi += wi * (y[plant.layout.delta(i)] - plant.control[i].delta_0);
            w_coi += wi * y[plant.layout.omega(i)];
        }
        for i in 0..plant.layout.n_machines {
            let u = plant.signals[i].u_law;
            let c = &plant.control[i];
            if u >= c.e_f_max || u <= c.e_f_min || plant.signals[i].guarded {
                continue;
            }
            let m = &plant.layout.machines[i];
            let x = &y[m.x0..m.x0 + m.nx];
            let net = [plant.signals[i].i_d, plant.signals[i].i_q];
            let j = [y[ro + 2 * i], y[ro + 2 * i + 1]];
            // The governor drives the machine's P_m; the law's reference is the
            // operating point's (docs/case.md, "What runs").
            let g = plant
                .component_output(i, dfl_model_api::Role::Governor)
                .unwrap();
            let ratio = case.machines[i].mva_base.unwrap_or(case.base_mva) / case.base_mva;
            let mut data = plant.machines[i];
            let p_m0 = data.p_m;
            data.p_m = y[g] * ratio;
            let p = Genrou::params(&data);
            let mut xs = [0.0; 6];
            xs.copy_from_slice(x);
            type Y = <Genrou as MachineModel>::Y;
            type DyDx = <Genrou as MachineModel>::DyDx;
            type DyDn = <Genrou as MachineModel>::DyDnet;
            let mut out = <Y as Buf>::zeros();
            Genrou::outputs(&xs, &net, &p, &mut out);
            let mut yx = <DyDx as Buf>::zeros();
            let mut yn = <DyDn as Buf>::zeros();
            Genrou::outputs_jacobian(&xs, &net, &p, &mut yx, &mut yn);
            let (out, yx, yn) = (out.as_ref(), yx.as_ref(), yn.as_ref());
            let ny = Genrou::N_OUTPUTS;
            let k = Genrou::P_E;
            let p_e = out[k];
            let mut p_e_dot = 0.0;
            for c in 0..m.nx {
                p_e_dot += yx[k + ny * c] * f[m.x0 + c];
            }
            p_e_dot += yn[k] * j[0] + yn[k + ny] * j[1];
            let v = -c.k[0] * (y[m.delta] - d_coi - c.delta_0)
                - c.k[1] * (y[m.omega] - w_coi)
                - c.k[2] * (plant.signals[i].p_e - p_m0);
            // The anchored inner reference (Plant::anchor_laws) adds its offset to v.
            let resid = data.t_do_prime * p_e_dot - (v + c.y_offset - (p_e - p_m0));
            worst = worst.max(resid.abs());
            checked += 1;
        }
    }
    assert!(checked >= 12, "{checked} free-law points");
    eprintln!(
        "GENROU closed loop: largest |T'_do dP_e/dt + (P_e - P_m) - v| = {worst:e} over {checked} points"
    );
    assert!(worst < 1e-9, "closed-loop residual {worst:e}");
}

#[test]
fn a_run_that_leaves_the_laws_domain_says_so() {
    // The seed's fault near H1 on the two-axis study: at the fault, machine G2's law has
    // its own-input loop factor below zero (its field voltage drives the current rates
    // it measures, through the fault-on network's self admittance, more than one to
    // one), so the law cannot be solved for E_f: the run fails and names the law, the
    // machine and the factor. Before the fault the factors are well inside (dfl eig).
    let case = Case::default_study();
    let fault = case.fault("near-h1-0.66").unwrap().clone();
    let sp = SimSpec::new(&case, "II", fault, Law::Exact, Some(ModelKind::TwoAxis));
    let Err(e) = dfl_runtime::scenario::simulate(&case, &sp) else {
        panic!("the two-axis exact law cannot ride through this fault");
    };
    let e = e.to_string();
    assert!(
        e.contains("law exact is at or beyond the edge of its domain")
            && e.contains("machine G2 (loop factor -"),
        "{e}"
    );
    let pre = dfl_runtime::eig::analyze(&case, &sp, dfl_runtime::eig::EigStage::Pre).unwrap();
    assert!(
        pre.law_loop_factors.iter().all(|d| *d > 1.0),
        "{:?}",
        pre.law_loop_factors
    );
}

#[test]
fn genrou_and_gensal_exact_law_jacobians_match_finite_differences() {
    // Kundur's full case under the synthesized law (its TGOV1 governors kept) on GENROU
    // and on GENSAL machines (the same data read as salient pole), in the fault-on and
    // post-fault networks of a bus fault, away from the equilibrium.
    for model in [ModelKind::Genrou, ModelKind::Gensal] {
        let mut case = Case::load(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml"),
        )
        .unwrap();
        for m in &mut case.machines {
            m.model = model;
        }
        let sp = SimSpec::new(
            &case,
            "base",
            bus_fault_scenario("7".into(), vec!["7-8#1".into()]),
            Law::Exact,
            None,
        );
        let prep = prepare(&case, &sp).unwrap();
        let mut plant = build_plant(&prep, &sp).unwrap();
        let mut y = initial_vector(&prep, &plant);
        for (k, v) in y.iter_mut().enumerate() {
            *v += 0.01 * ((k as f64 * 1.7).sin() + 0.3);
        }
        for (stage, (_, g, b)) in prep.stages.iter().enumerate() {
            plant.set_network(g, b);
            check_jacobian(&mut plant, &y, &format!("{model:?} stage {stage}"));
        }
    }
}

/// A bolted fault at `bus` from 0.5 s to 0.6 s, cleared by opening `open`.
fn bus_fault_scenario(bus: String, open: Vec<String>) -> dfl_runtime::disturbance::BusFault {
    dfl_runtime::disturbance::BusFault {
        bus,
        r_f: 0.0,
        x_f: 0.0,
        open,
        t0_s: 0.5,
        t1_s: 0.6,
        t2_s: None,
    }
}

/// The modes of `law` on IEEE 39 (GENROU data as two-axis, or on `plant`) with the
/// reference weights `Q = diag(500, 10, 1)` (`lq_reference.toml`) at the pre-fault
/// operating point, rightmost first.
fn ieee39_modes(law: Law, plant: Option<ModelKind>) -> Vec<dfl_runtime::eig::Mode> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee39");
    let mut case = Case::load(dir.join("ieee39_genrou.toml")).unwrap();
    dfl_runtime::import::apply_controller_file(&mut case, &dir.join("lq_reference.toml")).unwrap();
    // The pre-fault equilibrium needs no fault: a bus fault that opens nothing stands in.
    let sp = SimSpec::new(
        &case,
        "base",
        bus_fault_scenario(case.buses[0].name.clone(), Vec::new()),
        law,
        plant,
    );
    dfl_runtime::eig::analyze(&case, &sp, dfl_runtime::eig::EigStage::Pre)
        .unwrap()
        .modes
}

/// The rightmost eigenvalue that is not the common rotation (|λ| > 1e-6).
fn rightmost(modes: &[dfl_runtime::eig::Mode]) -> num_complex::Complex64 {
    modes
        .iter()
        .map(|m| m.eigenvalue)
        .find(|e| e.norm() > 1e-6)
        .unwrap()
}

#[test]
fn on_ieee39_the_exact_law_restores_the_designed_spectrum() {
    // The key figure of docs/laws.md, "The IEEE 39 question". On the two-axis machines
    // the alternative and proposed laws, which linearize E'_q I_q and E_q I_q rather
    // than P_e there, are unstable with the reference per-machine LQ weights; the law
    // synthesized for P_e with the same gains and the same centre-of-inertia reference
    // is stable, and its electromechanical modes are those of the designed chain: the
    // one-axis plant under the alternative law (which is the exact law there), the
    // two-axis E'_d zero dynamics aside.
    for law in [Law::Alternative, Law::Proposed] {
        let r = rightmost(&ieee39_modes(law, None));
        assert!(r.re > 0.5, "law {}: rightmost {r}", law.name());
    }
    let exact = ieee39_modes(Law::Exact, None);
    let r = rightmost(&exact);
    assert!(r.re < 0.0, "law exact: rightmost {r}");
    let chain = ieee39_modes(Law::Alternative, Some(ModelKind::OneAxis));
    let exact_one = ieee39_modes(Law::Exact, Some(ModelKind::OneAxis));
    for (a, b) in chain.iter().zip(&exact_one) {
        assert!(
            (a.eigenvalue - b.eigenvalue).norm() < 1e-6 * (1.0 + a.eigenvalue.norm()),
            "one-axis: alternative {} vs exact {}",
            a.eigenvalue,
            b.eigenvalue
        );
    }
    // Every oscillatory mode of the designed chain is one of the two-axis exact law's.
    for m in chain.iter().filter(|m| m.eigenvalue.im > 1e-3) {
        let near = exact
            .iter()
            .map(|e| (e.eigenvalue - m.eigenvalue).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near < 1e-3 * (1.0 + m.eigenvalue.norm()),
            "chain mode {} not in the two-axis exact spectrum (nearest {near:e})",
            m.eigenvalue
        );
    }
}

/// IEEE 39 with its bus 39 an infinite bus: G39 (the aggregate of the rest of the
/// interconnection, H = 50 s on its 1199 MVA base) replaced by the fixed voltage it holds
/// in the load flow, so that the laws of the other nine machines measure their angles
/// and speeds in the network frame, as the seed's laws are derived, instead of from the
/// centre of inertia.
fn ieee39_with_infinite_bus() -> Case {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee39");
    let mut case = Case::load(dir.join("ieee39_genrou.toml")).unwrap();
    dfl_runtime::import::apply_controller_file(&mut case, &dir.join("lq_reference.toml")).unwrap();
    let slack = case.slack.take().unwrap();
    let g = case.machine(&slack.machine).unwrap().clone();
    let v = case.operating_points[0].setpoint(&g.name).unwrap().v_t_pu;
    case.machines.retain(|m| m.name != g.name);
    for op in &mut case.operating_points {
        op.machines.retain(|m| m.machine != g.name);
    }
    case.controller.machines.retain(|m| m.machine != g.name);
    let b = case.buses.iter_mut().find(|b| b.name == g.bus).unwrap();
    b.kind = dfl_runtime::case::BusKind::Infinite;
    case.infinite_bus = Some(dfl_runtime::case::InfiniteBus {
        bus: g.bus.clone(),
        v_pu: v,
        angle_deg: slack.angle_deg,
    });
    case.validate().unwrap();
    case
}

/// The infinite-bus variant of the IEEE 39 question (docs/laws.md): with the laws'
/// angles and speeds in the network frame instead of from the centre of inertia, the
/// alternative and proposed laws are as unstable as before (a complex pair with real
/// part above 0.5/s, an angle and its machine's `E'_q` dominant) and the existing and
/// exact laws as stable: the reference frame is not the cause.
#[test]
fn on_ieee39_with_an_infinite_bus_the_laws_behave_as_with_the_centre_of_inertia() {
    let case = ieee39_with_infinite_bus();
    for law in [Law::Existing, Law::Alternative, Law::Proposed, Law::Exact] {
        let sp = SimSpec::new(
            &case,
            "base",
            bus_fault_scenario(case.buses[0].name.clone(), Vec::new()),
            law,
            None,
        );
        let a = dfl_runtime::eig::analyze(&case, &sp, dfl_runtime::eig::EigStage::Pre).unwrap();
        let r = rightmost(&a.modes);
        let dom = &a.modes.iter().find(|m| m.eigenvalue == r).unwrap().dominant;
        eprintln!("law {}: rightmost {r:.4} ({})", law.name(), dom.join(", "));
        match law {
            Law::Alternative | Law::Proposed => {
                assert!(
                    r.re > 0.5 && r.im > 0.5,
                    "law {}: rightmost {r}",
                    law.name()
                );
                assert!(
                    dom.iter().any(|d| d.starts_with("delta_"))
                        && dom.iter().any(|d| d.starts_with("e_q_prime_")),
                    "law {}: {dom:?}",
                    law.name()
                );
            }
            _ => assert!(r.re < 0.0, "law {}: rightmost {r}", law.name()),
        }
    }
}

/// A bolted fault on a generator's own terminal bus under the exact law (the full IEEE
/// 14 with its laws-only controller): the machine's `P_e` no longer depends on its field
/// there, its law's own-input loop factor is zero and the law cannot be solved for
/// `E_f`. The plant holds that machine's field at its pre-fault value through the fault
/// stage (and only that machine, only then), the run rides through, and the law takes
/// the field again once the fault is cleared.
#[test]
fn a_terminal_fault_holds_the_field_outside_the_laws_domain() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/ieee14");
    let mut case = Case::load(dir.join("ieee14.toml")).unwrap();
    dfl_runtime::import::apply_controller_file(&mut case, &dir.join("lq_controller.toml")).unwrap();
    let o = dfl_runtime::study::RunOptions {
        law: Law::Exact,
        t_end: Some(2.0),
        out_step: Some(0.01),
        bus_fault: Some(dfl_runtime::study::BusFaultOptions {
            bus: "2".into(),
            r_f: 0.0,
            x_f: 0.0,
            open: vec!["1-2".into()],
        }),
        ..Default::default()
    };
    let sp = dfl_runtime::study::spec_from(&case, "base", &o, None, 0.2, &|_| "field").unwrap();
    let prep = prepare(&case, &sp).unwrap();
    let r = dfl_runtime::scenario::simulate_prepared(&prep, &sp).unwrap();
    assert!(r.stable);
    let g2 = case.machine_index("G2").unwrap();
    assert_eq!(
        r.law_holds,
        vec![dfl_runtime::scenario::LawHold {
            machine: g2,
            from_s: 0.1,
            to_s: 0.2
        }]
    );
    let col = r
        .header
        .iter()
        .position(|h| *h == format!("e_f_{}", g2 + 1))
        .unwrap();
    let at = |t: f64| {
        r.rows
            .iter()
            .find(|row| (row[0] - t).abs() < 1e-9)
            .map(|row| row[col])
            .unwrap()
    };
    let before = at(0.1);
    for t in [0.11, 0.15, 0.19] {
        assert_eq!(at(t), before, "E_f of G2 held at t = {t}");
    }
    assert!(
        (at(0.3) - before).abs() > 1e-3,
        "the law drives E_f again after the clearing: {} vs {before}",
        at(0.3)
    );
    // A fault elsewhere leaves every law in its domain.
    let mut o2 = o.clone();
    o2.bus_fault = Some(dfl_runtime::study::BusFaultOptions {
        bus: "4".into(),
        r_f: 0.0,
        x_f: 0.0,
        open: vec!["2-4".into()],
    });
    let sp2 = dfl_runtime::study::spec_from(&case, "base", &o2, None, 0.2, &|_| "field").unwrap();
    let r2 = dfl_runtime::scenario::simulate(&case, &sp2).unwrap();
    assert!(r2.law_holds.is_empty(), "{:?}", r2.law_holds);
}
